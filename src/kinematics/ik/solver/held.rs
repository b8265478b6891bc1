//! A chain whose arm has no closed form (a ball-jointed forearm, as BVH and glTF rigs
//! have): the trunk first takes the model's share of the turn, as it does before a closed
//! form, then the arm alone iterates, the spine and clavicle held. Where that falls short,
//! the whole chain iterates from where it started.

use super::state::{IkSolver, Preferred, kept_among};
use super::trunk::{trunk_of, trunk_share, turn_trunk};
use crate::kinematics::ik::IkError;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::obstacle::Obstacle;
use crate::kinematics::ik::settings::{IkSettings, IkStatus, Target};
use crate::kinematics::{Skeleton, forward_kinematics};
use glam::DVec3;

/// The arm's stretch (the target's distance from the shoulder over the arm's span) past
/// which the trunk is not held.
const HELD_STRETCH: f64 = 0.97;

impl IkSolver {
    /// The trunk model's share of the turn towards `target` where [`IkSolver::hold_trunk`]
    /// would hold `chain`'s trunk from `pose` (`world` placed from it): a model and
    /// iterations in the settings, an arm, trunk dofs in the chain, and the target short of
    /// [`HELD_STRETCH`] of the arm's span. Where `Some`, `held_mask` holds the trunk's dofs.
    pub(super) fn trunk_holds(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: DVec3,
        pose: &[f64],
        settings: &IkSettings,
    ) -> Option<f64> {
        let (Some(model), Some(arm)) = (&settings.trunk_share, &chain.arm) else { return None };
        if settings.max_iterations == 0 {
            return None;
        }
        let key = (skeleton.uid(), chain.start, chain.end, chain.dofs.len());
        let at = kept_among(&mut self.trunks, key, || trunk_of(skeleton, chain));
        let held = &self.trunks[at].1.dofs;
        if !held.iter().any(|&h| h) {
            return None;
        }
        self.held_mask.clear();
        self.held_mask.extend_from_slice(held);
        forward_kinematics(skeleton, pose, &mut self.world);
        // (A target at or past the arm's full stretch from its shoulder would stall the arm
        // alone: the whole chain takes it at once.)
        let arm_bones = chain.bones.iter().copied().filter(|&b| skeleton.is_ancestor_or_self(arm.upper, b));
        let span = self.span(skeleton, arm_bones, arm.upper);
        if (target - self.world[arm.upper].start).length() > HELD_STRETCH * span {
            return None;
        }
        trunk_share(arm, model, target, &self.world)
    }

    /// Turns `chain`'s trunk in `pose` by the trunk model's share of the turn towards
    /// `target`, and holds its spine and clavicle for the iterations that follow (until
    /// [`IkSolver::release_trunk`]), whatever stiffness the chain gives them; whether it did,
    /// the pose as it came kept to go back to.
    pub(super) fn hold_trunk(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: DVec3,
        pose: &mut [f64],
        settings: &IkSettings,
    ) -> bool {
        let Some(share) = self.trunk_holds(skeleton, chain, target, pose, settings) else { return false };
        self.trunk_saved.clear();
        self.trunk_saved.extend_from_slice(pose);
        let key = (skeleton.uid(), chain.start, chain.end, chain.dofs.len());
        let at = kept_among(&mut self.trunks, key, || trunk_of(skeleton, chain));
        let spine = &self.trunks[at].1.spine;
        turn_trunk(spine, share, (target, self.world[chain.end].end), pose, &self.world);
        self.holding_trunk = true;
        true
    }

    /// After iterations with the trunk held ([`IkSolver::hold_trunk`]) that gave `held`: lets
    /// the trunk move again and, where they fell short, iterates the whole chain from the
    /// pose as it came, in the iterations left. Of two answers short of the target, the
    /// nearer is kept; the status counts the iterations of both.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn release_trunk(
        &mut self,
        skeleton: &Skeleton,
        (chains, targets): (&[Chain], &[Target]),
        pose: &mut [f64],
        preferred: Preferred,
        obstacles: &[Obstacle],
        settings: &IkSettings,
        held: Result<IkStatus, IkError>,
    ) -> Result<IkStatus, IkError> {
        self.holding_trunk = false;
        let held = match held {
            Ok(s) if s.converged => return Ok(s),
            Ok(s) => Some(s),
            Err(_) => None,
        };
        let used = held.map_or(0, |s| s.iterations);
        let left = IkSettings { max_iterations: settings.max_iterations.saturating_sub(used), ..*settings };
        if let Some(h) = held.filter(|_| left.max_iterations == 0) {
            // (No iterations left: the held answer stands, as placed.)
            return Ok(h);
        }
        self.trunk_best.clear();
        self.trunk_best.extend_from_slice(pose);
        pose.copy_from_slice(&self.trunk_saved);
        // (The arm's model sees the target from the start's shoulder again, not the turned one.)
        self.swivel_seen_from = None;
        let whole = self.solve_inner(skeleton, chains, targets, pose, preferred, obstacles, &left);
        match (whole, held) {
            (Ok(w), Some(h)) if !w.converged && w.error > h.error => {
                pose.copy_from_slice(&self.trunk_best);
                self.update_world(skeleton, pose);
                Ok(IkStatus { iterations: used + w.iterations, ..h })
            }
            (Ok(w), _) => Ok(IkStatus { iterations: used + w.iterations, ..w }),
            (Err(_), Some(h)) => {
                pose.copy_from_slice(&self.trunk_best);
                self.update_world(skeleton, pose);
                Ok(h)
            }
            (Err(e), None) => Err(e),
        }
    }
}
