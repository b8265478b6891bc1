//! A chain solved frame after frame: warm start, skip and blend.

use super::IkError;
use super::chain::Chain;
use super::obstacle::Obstacle;
use super::settings::{IkSettings, IkStatus, StopReason, Target};
use super::solver::{IkSolver, Preferred};
use crate::kinematics::Skeleton;
use crate::kinematics::rotation::sin_cos_near_cached;

/// The largest change of a chain dof (radians) from the last answer, carried on by the
/// animation, at which a tracked chain takes the closed form's answer (0.0175, about 1°)...
const CLOSED_FORM_STEP: f64 = 0.0175;

/// ...and, where the last answer was the closed form's too, more by this many radians for
/// each length of the chain's reach the target moved since, up to [`CLOSED_FORM_FOLLOWED`]:
/// a moving target may drag the arm along a limit fast, which is no pop. (On the crowd's
/// loop the mannequin's arm, sliding along its shoulder's limit, turns a dof up to 11.45°
/// per cm the ball moves, 26 radians per reach of its 1.31 m chain.)
const CLOSED_FORM_FOLLOW: f64 = 30.0;

/// The most the target's move adds to [`CLOSED_FORM_STEP`] (0.07, about 4°: at most 5° a
/// frame in all, the bake's bound for a pop).
const CLOSED_FORM_FOLLOWED: f64 = 0.07;

/// One chain followed across frames, as a game solves it.
///
/// Each [`ChainTracker::solve`]:
/// - skips, as below, where nothing changed; else
/// - sets a limb inside a longer chain (the trunk down to a hand) in closed form from the
///   animation, as a solve from it would, where that reaches and lands within 1° of the
///   last answer carried on by the animation (after a reset, anywhere), and where that
///   answer was the closed form's, up to 4° more as the target moves (30 radians for each
///   length of the chain's reach it moved); an arm with no closed form (a ball-jointed
///   elbow, a glTF rig's) takes the held-trunk solve from the animation the same way (the
///   trunk turned by the model's share, the arm iterating alone, as a solve from it would);
///   else iterates:
/// - starts from the last solution, moved along by the animation's own change of each
///   chain dof since then (a chain through a common ancestor starts from the animation,
///   where its fixed start bone is), pulled towards the closed form's answer where there
///   is one too far to take (so that over the frames it comes back to it), else towards
///   the animation;
/// - skips the solve and reuses the last answer when the target, the settings, the
///   obstacles and every pose value the chain reads are as they were, unless another solve
///   from the last answer gets further: it ran out of iterations, or it reached the goal
///   with the pull (towards the animation or the closed form's answer) still moving the
///   pose (a still scene settles over a few frames into the pose the stiffness and the
///   pull ask for, or back onto the closed form);
/// - blends the answer into the pose by `weight` (0 = the pose as it came, 1 = the solve).
#[derive(Debug, Clone, Default)]
pub struct ChainTracker {
    /// Last solution of each chain dof, with its sine and cosine (`sin_cos_near`).
    warm: Vec<(f64, (f64, f64))>,
    /// The incoming (animated) value of each chain dof at that solve.
    warm_from: Vec<f64>,
    /// This frame's incoming value of each chain dof (scratch).
    animated: Vec<f64>,
    /// What the last solve read: the goal, the settings, the pose values and the obstacles.
    goal: Option<Target>,
    settings: Option<IkSettings>,
    input: Vec<f64>,
    obstacles: Vec<Obstacle>,
    status: IkStatus,
    /// Whether the last solve left the pose short of the preferred one where another
    /// solve would move it closer (see `IkSolver::unsettled`): the next frame solves again.
    unsettled: bool,
    /// Whether the last answer was the closed form's.
    closed_last: bool,
    solves: u64,
    /// The root's animated values at a solve of a chain through the common ancestor.
    root_from: Vec<f64>,
    /// The closed form's answer where it lay too far from the last one to take: what this
    /// frame's iterations are pulled towards (empty on a frame that took it, or had none).
    heading: Vec<f64>,
    /// Scratch for a held-trunk solve from the animation (a whole pose).
    held: Vec<f64>,
}

impl ChainTracker {
    /// A tracker with nothing solved yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the last solution: the next solve starts afresh from the pose it is given.
    pub fn reset(&mut self) {
        self.warm.clear();
        self.goal = None;
        self.closed_last = false;
    }

    /// The outcome of the last solve (or skip).
    pub fn status(&self) -> IkStatus {
        self.status
    }

    /// How many solves ran (skips not counted).
    pub fn solve_count(&self) -> u64 {
        self.solves
    }

    /// The last solution of each chain dof, with its sine and cosine (within 2 ulps of
    /// `f64::sin_cos`), in `chain.dofs` order.
    #[cfg_attr(not(feature = "bevy"), allow(dead_code))]
    pub(crate) fn solution(&self) -> &[(f64, (f64, f64))] {
        &self.warm
    }

    /// Moves `chain`'s end towards `target` in `pose`, which holds this frame's animated pose
    /// and gets the blended answer. The tracker must be used with one skeleton and chain
    /// (call [`ChainTracker::reset`] when they change).
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        solver: &mut IkSolver,
        skeleton: &Skeleton,
        chain: &Chain,
        target: &Target,
        pose: &mut [f64],
        obstacles: &[Obstacle],
        settings: &IkSettings,
        weight: f64,
    ) -> Result<IkStatus, IkError> {
        let failed = |tracker: &mut Self, e: IkError| {
            tracker.reset();
            tracker.status = IkStatus::INVALID;
            Err(e)
        };
        if !(0.0..=1.0).contains(&weight) {
            return failed(self, IkError::BadProblem("the weight is not a number in [0, 1]"));
        }
        if pose.len() != skeleton.dof_count() {
            return failed(self, IkError::BadProblem("the pose does not match the skeleton"));
        }
        // The pose values the solve reads: the chain's own and its ancestors' (all of them
        // when obstacles may touch any bone the chain moves).
        let reads = obstacles.is_empty().then_some(&chain.reads[..]);
        let same_input = match reads {
            Some(r) => self.input.len() == r.len() && r.iter().zip(&self.input).all(|(&i, v)| pose[i] == *v),
            None => self.input == pose,
        };
        let known = self.warm.len() == chain.dofs.len();
        let unchanged = known
            && !chain.anchored
            && self.status.reason != StopReason::IterationCap
            && !self.unsettled
            && self.goal.as_ref() == Some(target)
            && self.settings.as_ref() == Some(settings)
            && same_input
            && self.obstacles == obstacles;
        if unchanged {
            blend(chain, pose, self.warm.iter().map(|w| w.0), weight);
            return Ok(self.status);
        }
        let last_target = self.goal.map(|g| g.position);
        self.goal = Some(*target);
        self.settings = Some(*settings);
        self.input.clear();
        match reads {
            Some(r) => self.input.extend(r.iter().map(|&i| pose[i])),
            None => self.input.extend_from_slice(pose),
        }
        self.obstacles.clear();
        self.obstacles.extend_from_slice(obstacles);
        // The solve runs in `pose` itself: keep this frame's animated chain values (and the
        // root's, which a chain through the common ancestor moves), and start each chain dof
        // from its last solution moved on by the animation's change since.
        let carry = known && !chain.anchored;
        self.animated.clear();
        self.animated.extend(chain.dofs.iter().map(|d| pose[d.index]));
        self.warm_from.resize(chain.dofs.len(), 0.0);
        // A limb inside a longer chain first in closed form from the animation itself (the
        // answer a solve from it gives), taken where it lands within `CLOSED_FORM_STEP` of
        // the last answer carried on (and `CLOSED_FORM_FOLLOW` for the target's move): from
        // one frame to the next it does not pop.
        let setup = match solver.set_up(skeleton, chain, target, pose, obstacles, settings) {
            Ok(setup) => setup,
            Err(e) => return failed(self, e),
        };
        let mut closed = None;
        self.heading.clear();
        // (An arm with no closed form: the held-trunk solve from the animation, the same way;
        // neither under obstacles, which `setup` knows of.)
        let answer = solver.reach_in_closed_form(setup, skeleton, chain, target, pose, settings).or_else(|| {
            let status = solver.reach_held(setup, skeleton, chain, target, pose, &mut self.held, settings);
            if status.is_some() {
                for d in &chain.dofs {
                    pose[d.index] = self.held[d.index];
                }
            }
            status
        });
        if let Some(status) = answer {
            let carried = |k: usize| self.warm[k].0 + (self.animated[k] - self.warm_from[k]);
            // (Back from the iterations, 1° alone: the follow is for the closed form's own
            // motion, not a gap.)
            let moved = last_target.filter(|_| self.closed_last).map_or(0.0, |p| (target.position - p).length());
            let follow = if chain.reach > 0.0 { CLOSED_FORM_FOLLOW * moved / chain.reach } else { 0.0 };
            let step = CLOSED_FORM_STEP + follow.min(CLOSED_FORM_FOLLOWED);
            let near = !carry || chain.dofs.iter().enumerate().all(|(k, d)| (pose[d.index] - carried(k)).abs() <= step);
            if near {
                closed = Some(status);
            } else {
                // Too far to take at once: the iterations are pulled towards it.
                self.heading.extend(chain.dofs.iter().map(|d| pose[d.index]));
                for (d, &a) in chain.dofs.iter().zip(&self.animated) {
                    pose[d.index] = a;
                }
            }
        }
        for (k, d) in chain.dofs.iter().enumerate() {
            let animated = self.animated[k];
            if carry && closed.is_none() {
                pose[d.index] = self.warm[k].0 + (animated - self.warm_from[k]);
            }
            self.warm_from[k] = animated;
        }
        let root = &skeleton.bones()[0];
        let root = root.dof_offset..root.dof_offset + root.dofs.len();
        self.root_from.clear();
        if chain.anchored {
            self.root_from.extend_from_slice(&pose[root.clone()]);
        }
        self.solves += 1;
        let solved = match closed {
            Some(status) => Ok(status),
            None => {
                // Pulled towards the closed form's answer where it heads for it, else
                // towards this frame's animation (not towards the warm start).
                // (The closed form's answer has its swivel: pulled towards it, the arm
                // is not turned to a pole after.)
                let (preferred, setup) = match self.heading.is_empty() {
                    true => (Preferred::Chain(&self.warm_from), setup),
                    false => (Preferred::Chain(&self.heading), setup.without_swivel()),
                };
                // (A warm start's sines are the last solution's.)
                solver.seed_chain_sin_cos(&self.warm);
                solver.solve_chain(skeleton, chain, target, pose, preferred, obstacles, settings, Some(setup))
            }
        };
        let status = match solved {
            Ok(status) => status,
            Err(e) => {
                // The pose as it came.
                blend(chain, pose, self.warm_from.iter().copied(), 1.0);
                if chain.anchored {
                    pose[root].copy_from_slice(&self.root_from);
                }
                return failed(self, e);
            }
        };
        self.warm.clear();
        let last = solver.chain_sin_cos();
        self.warm.extend(chain.dofs.iter().enumerate().map(|(k, d)| {
            let mut entry = last.get(k).copied().unwrap_or((f64::NAN, (f64::NAN, f64::NAN)));
            sin_cos_near_cached(&mut entry, pose[d.index]);
            entry
        }));
        if weight != 1.0 {
            for (d, &a) in chain.dofs.iter().zip(&self.warm_from) {
                pose[d.index] = mix(a, pose[d.index], weight);
            }
            // The root moved to hold the start bone: blend it too.
            for (v, &a) in pose[root].iter_mut().zip(&self.root_from) {
                *v = mix(a, *v, weight);
            }
        }
        self.unsettled = solver.unsettled();
        self.closed_last = closed.is_some();
        self.status = status;
        Ok(status)
    }
}

/// `a + (b − a)·w`, and exactly `b` at full weight.
#[inline]
fn mix(a: f64, b: f64, w: f64) -> f64 {
    if w == 1.0 { b } else { a + (b - a) * w }
}

fn blend(chain: &Chain, pose: &mut [f64], solved: impl Iterator<Item = f64>, w: f64) {
    for (d, v) in chain.dofs.iter().zip(solved) {
        pose[d.index] = mix(pose[d.index], v, w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::kinematics::test_support::ball_elbow_mannequin;
    use glam::DVec3;

    /// A tracked arm with a ball-jointed elbow (a glTF rig's) takes, frame by frame, the
    /// held-trunk solve from the animation that `IkSolver::solve` gives (the trunk at the
    /// model's share, the arm swung to the model's pole), and no dof jumps as the animation
    /// sways (before: the whole chain iterated from the last answer).
    #[test]
    fn a_tracked_ball_elbow_arm_takes_the_held_trunk_from_the_animation() {
        let (s, start) = ball_elbow_mannequin();
        let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
        let settings = IkSettings::default();
        let mut world = Vec::new();
        forward_kinematics(&s, &start, &mut world);
        let target = Target::at(world[chain.end].end + DVec3::new(0.15, 0.25, 0.2));
        let (mut tracker, mut solver, mut fresh) = (ChainTracker::new(), IkSolver::new(), IkSolver::new());
        let sway = chain.dofs[0].index;
        let (mut same, mut worst, mut last) = (0, 0.0f64, None::<Vec<f64>>);
        for f in 0..60 {
            let mut animated = start.clone();
            animated[sway] += 0.05 * (f64::from(f) / 8.0).sin();
            let mut pose = animated.clone();
            let status = tracker.solve(&mut solver, &s, &chain, &target, &mut pose, &[], &settings, 1.0).unwrap();
            assert!(status.converged, "frame {f}: {status:?}");
            let mut alone = animated.clone();
            assert!(fresh.solve(&s, &chain, &target, &mut alone, &[], &settings).unwrap().converged);
            same += usize::from(chain.dofs.iter().all(|d| pose[d.index] == alone[d.index]));
            if let Some(was) = &last {
                worst = chain.dofs.iter().map(|d| (pose[d.index] - was[d.index]).abs()).fold(worst, f64::max);
            }
            last = Some(pose);
        }
        assert!(same >= 55, "only {same} of 60 frames took the held solve from the animation");
        assert!(worst < 2f64.to_radians(), "a dof moved {}° in a frame", worst.to_degrees());
        // Held still, the answer is kept: no solve after the first frame or two.
        let solves = tracker.solve_count();
        for _ in 0..10 {
            let mut pose = start.clone();
            assert!(tracker.solve(&mut solver, &s, &chain, &target, &mut pose, &[], &settings, 1.0).unwrap().converged);
        }
        assert!(tracker.solve_count() <= solves + 2, "{} solves in 10 still frames", tracker.solve_count() - solves);
        // Both arms on one solver take turns, each its own held solve.
        let left = Chain::from_names(&s, "lowerback", "lfingers").unwrap();
        let mut other = ChainTracker::new();
        let left_target = Target::at(world[left.end].end + DVec3::new(-0.15, 0.25, 0.2));
        for f in 0..6 {
            let mut animated = start.clone();
            animated[sway] += 0.02 * f64::from(f);
            for (t, c, g) in [(&mut tracker, &chain, &target), (&mut other, &left, &left_target)] {
                let mut pose = animated.clone();
                assert!(t.solve(&mut solver, &s, c, g, &mut pose, &[], &settings, 1.0).unwrap().converged);
                let mut alone = animated.clone();
                fresh.solve(&s, c, g, &mut alone, &[], &settings).unwrap();
                assert!(c.dofs.iter().all(|d| pose[d.index] == alone[d.index]), "frame {f}: {} off", c.end);
            }
        }
    }
}
