//! A solve's checks of its preferred pose, its set-up, and the restarts from other seeds
//! of a solve that stalls short of a target within reach.

use super::state::{IkSolver, Preferred};
use crate::kinematics::Skeleton;
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::{IkSettings, IkStatus, StopReason, Target};

/// Seeds a stalled solve restarts from, while iterations are left: the neutral pose, then
/// poses spread over the limits.
const RESTARTS: usize = 8;

impl IkSolver {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn solve_inner(
        &mut self,
        skeleton: &Skeleton,
        chains: &[Chain],
        targets: &[Target],
        pose: &mut [f64],
        preferred: Preferred,
        obstacles: &[Obstacle],
        settings: &IkSettings,
    ) -> Result<IkStatus, IkError> {
        match preferred {
            Preferred::Start => {}
            Preferred::Pose(p) if p.len() != pose.len() || p.iter().any(|v| !v.is_finite()) => {
                return Err(IkError::BadProblem("the preferred pose does not match the pose"));
            }
            Preferred::Pose(_) => {}
            Preferred::Chain(p) if chains.len() != 1 || p.len() != chains[0].dofs.len() => {
                return Err(IkError::BadProblem("the preferred values do not match the chain"));
            }
            // (The tracker's preferred values are the pose's own.)
            Preferred::Chain(p) if p.iter().any(|v| !v.is_finite()) => return Err(IkError::NonFinitePose),
            Preferred::Chain(_) => {}
        }
        settings.validate()?;
        self.validate(skeleton, chains, targets, pose, obstacles)?;
        // (The iterations place `world` their own way.)
        self.limb_start.forget();
        self.prepare(skeleton, chains, targets, !obstacles.is_empty());
        self.preferred.clear();
        match preferred {
            Preferred::Start => self.preferred.extend(self.plan.dofs.iter().map(|d| pose[d.index])),
            Preferred::Pose(p) => self.preferred.extend(self.plan.dofs.iter().map(|d| p[d.index])),
            // (One chain: the solver's dofs are the chain's, in its order.)
            Preferred::Chain(p) => self.preferred.extend_from_slice(p),
        }
        let first = self.solve_once(skeleton, chains, pose, obstacles, settings);
        // A stall short of a target within reach is often a local minimum against the
        // limits: try again from other seeds (the neutral pose, all chain dofs 0 clamped,
        // then poses spread over the limits) while iterations are left, and keep the best
        // end. Not with obstacles (a seed may not be clear) or an anchored chain.
        let within_reach =
            targets.iter().zip(chains).all(|(t, c)| (t.position - self.world[c.start].start).length() <= c.reach);
        // (Not with a trunk held: a seed would move it. The whole chain is tried after.)
        let held = self.holding_trunk;
        let restart = |s: &IkStatus| {
            s.reason == StopReason::Stalled && obstacles.is_empty() && !chains[0].anchored && within_reach && !held
        };
        if !restart(&first) || first.iterations >= settings.max_iterations {
            return Ok(first);
        }
        self.best.clear();
        self.best.extend(self.plan.dofs.iter().map(|d| pose[d.index]));
        let (mut best, mut used, mut best_is_last) = (first, first.iterations, true);
        for seed in 0..RESTARTS {
            if used >= settings.max_iterations {
                break;
            }
            for (k, (d, l)) in self.plan.dofs.iter().zip(&self.plan.limits).enumerate() {
                pose[d.index] = if seed == 0 {
                    l.clamp(0.0)
                } else {
                    // (A low-discrepancy spread: each seed and dof its own fraction of the range.)
                    let f = (0.5 + seed as f64 * 0.618_033_988_75 + k as f64 * 0.754_877_666_2).fract();
                    let (lo, hi) = (l.min.max(-std::f64::consts::PI), l.max.min(std::f64::consts::PI));
                    lo + (hi - lo) * f
                };
            }
            let budget = IkSettings { max_iterations: settings.max_iterations - used, ..*settings };
            let next = self.solve_once(skeleton, chains, pose, obstacles, &budget);
            used += next.iterations;
            best_is_last = next.error < best.error;
            if best_is_last {
                best = next;
                self.best.clear();
                self.best.extend(self.plan.dofs.iter().map(|d| pose[d.index]));
            }
            if next.converged || !restart(&next) {
                break;
            }
        }
        if !best_is_last {
            for (d, v) in self.plan.dofs.iter().zip(&self.best) {
                pose[d.index] = *v;
            }
            self.update_world(skeleton, pose);
            // An answer that stalled short of the goal: nothing to polish.
            self.unsettled = false;
        }
        Ok(IkStatus { iterations: used, ..best })
    }
}
