//! A chain whose arm has no closed form (a ball-jointed forearm, as BVH and glTF rigs
//! have): the trunk first takes the model's share of the turn, as it does before a closed
//! form, then the arm alone iterates, the spine and clavicle held. Where that falls short,
//! the whole chain iterates from where it started.

use super::state::{IkSolver, kept_for};
use super::trunk::{spine_of, trunk_share, turn_trunk};
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::settings::IkSettings;
use crate::kinematics::ik::stiffness::BodyRegion;
use crate::kinematics::{Skeleton, forward_kinematics};
use glam::DVec3;

impl IkSolver {
    /// Turns `chain`'s trunk in `pose` by the trunk model's share of the turn towards
    /// `target`, and holds its spine and clavicle for the iterations that follow (until
    /// [`IkSolver::release_trunk`]); whether it did, the pose as it came kept to go back to.
    pub(super) fn hold_trunk(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        target: DVec3,
        pose: &mut [f64],
        settings: &IkSettings,
    ) -> bool {
        let (Some(model), Some(arm)) = (&settings.trunk_share, &chain.arm) else { return false };
        let key = (skeleton.uid(), chain.start, chain.end);
        let bones = skeleton.bones();
        let held = kept_for(&mut self.trunk_held, key, || {
            let trunk = |b: usize| matches!(BodyRegion::of(&bones[b].name), BodyRegion::Spine | BodyRegion::Clavicle);
            chain.dofs.iter().map(|d| trunk(d.bone)).collect()
        });
        if !held.iter().any(|&h| h) {
            return false;
        }
        forward_kinematics(skeleton, pose, &mut self.world);
        let Some(share) = trunk_share(arm, model, target, &self.world) else { return false };
        self.trunk_saved.clear();
        self.trunk_saved.extend_from_slice(pose);
        let spine = kept_for(&mut self.trunk_spine, key, || spine_of(skeleton, chain));
        turn_trunk(skeleton, spine, share, (target, self.world[chain.end].end), pose, &self.world);
        self.holding_trunk = true;
        true
    }

    /// Lets the trunk [`IkSolver::hold_trunk`] held move again; with `back`, puts `pose` back
    /// as it came.
    pub(super) fn release_trunk(&mut self, pose: &mut [f64], back: bool) {
        self.holding_trunk = false;
        if back {
            pose.copy_from_slice(&self.trunk_saved);
        }
    }
}
