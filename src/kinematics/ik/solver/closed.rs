//! A limb inside a longer chain (the trunk down to a fingertip) solved in closed form: the
//! trunk takes the model's share of the turn (else is held, else leans further), then the
//! limb is set for the tip exactly.
//! Where that reaches inside the limits, the iterations are skipped.

use super::measure::clamp_into;
use super::state::{IkSolver, kept_among};
use super::trunk::{trunk_of, trunk_share, turn_trunk};
use crate::kinematics::Skeleton;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::limb::{LimbReach, SwivelAim};
use crate::kinematics::ik::settings::IkSettings;
use glam::DVec3;

/// The trunk's shares of the turn tried, in turn, where neither the model's nor a held trunk
/// lets the limb reach inside its limits.
const LEANS: [f64; 2] = [0.7, 1.0];

impl IkSolver {
    /// Sets `chain`'s limb (`reach`) in closed form for `target`, from `pose` clamped into
    /// the limits, the trunk first turned where the settings have a model: by the model's
    /// share, else held, else by the [`LEANS`] in turn (a shoulder against its limits, the
    /// trunk leans further, as people do). Writes `pose` and returns the tip's error where
    /// one of them reaches within the tolerance, and leaves `pose` alone otherwise.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn limb_in_chain(
        &mut self,
        skeleton: &Skeleton,
        chain: &Chain,
        reach: LimbReach,
        target: DVec3,
        pose: &mut [f64],
        aim: Option<SwivelAim>,
        settings: &IkSettings,
    ) -> Option<f64> {
        let (Some(model), Some(arm)) = (&settings.trunk_share, &chain.arm) else {
            self.start_reach(skeleton, chain, pose, settings);
            reach.two.place_cached(skeleton, &self.reach_pose, &mut self.world, &mut self.trig, &mut self.limb_start);
            let error = self.set_limb(skeleton, reach, target, aim, settings, false)?;
            pose.copy_from_slice(&self.reach_pose);
            return Some(error);
        };
        // The trunk's turn is seen from the start placed in a world of its own: solves from
        // one animation pose clamp and place it once.
        let key = (skeleton.uid(), chain.start, chain.end, chain.dofs.len());
        let trunk = kept_among(&mut self.trunks, key, || trunk_of(skeleton, chain));
        let whole = (skeleton.uid(), chain.start, chain.end, settings.respect_limits);
        if !self.trunk_start.holds_whole(whole, pose) {
            self.start_reach(skeleton, chain, pose, settings);
            let start = &mut self.trunk_start;
            reach.two.place_cached(skeleton, &self.reach_pose, &mut start.world, &mut start.trig, &mut start.held);
            let tip = reach.tip_cached(skeleton, &self.reach_pose, &mut start.world, &mut start.trig);
            start.hold_whole(whole, pose, &self.reach_pose, tip);
        }
        let tip = self.trunk_start.tip;
        // (A lean no larger than the model's share would repeat its try.)
        let share = trunk_share(arm, model, target, &self.trunk_start.world);
        let larger = LEANS.map(|lean| Some(lean).filter(|&l| share.is_some_and(|s| l > s)));
        for lean in share.map(Some).into_iter().chain([None]).chain(larger.into_iter().flatten().map(Some)) {
            self.reach_pose.clear();
            self.reach_pose.extend_from_slice(&self.trunk_start.clamped);
            let placed = match lean {
                Some(share) => {
                    let spine = &self.trunks[trunk].1.spine;
                    let world = &self.trunk_start.world;
                    turn_trunk(spine, share, (target, tip), &mut self.reach_pose, world)
                }
                None => false,
            };
            if placed {
                reach.two.place_cached(
                    skeleton,
                    &self.reach_pose,
                    &mut self.world,
                    &mut self.trig,
                    &mut self.limb_start,
                );
            } else if lean.is_none() {
                // (Held: the start's placement is the one to solve from.)
                self.limb_start.forget();
                let n = self.trunk_start.world.len();
                self.world.resize(n.max(self.world.len()), Default::default());
                self.world[..n].copy_from_slice(&self.trunk_start.world);
            } else {
                continue;
            }
            if let Some(error) = self.set_limb(skeleton, reach, target, aim, settings, true) {
                pose.copy_from_slice(&self.reach_pose);
                return Some(error);
            }
        }
        None
    }

    /// `reach_pose` set to `pose`, clamped into the limits where the settings respect them
    /// (as the iterations start).
    fn start_reach(&mut self, skeleton: &Skeleton, chain: &Chain, pose: &[f64], settings: &IkSettings) {
        self.reach_pose.clear();
        self.reach_pose.extend_from_slice(pose);
        if settings.respect_limits {
            into_limits(skeleton, chain, &mut self.reach_pose);
        }
    }

    /// Sets the limb of the placed `reach_pose` for `target`; the tip's error where that
    /// reaches within the tolerance. The bones below the limb hang as in the start's
    /// placement (`trunk_start`) where `from_start`, else are placed.
    fn set_limb(
        &mut self,
        skeleton: &Skeleton,
        reach: LimbReach,
        target: DVec3,
        aim: Option<SwivelAim>,
        settings: &IkSettings,
        from_start: bool,
    ) -> Option<f64> {
        let limits = settings.respect_limits;
        let tip = match from_start {
            true => reach.tip_seen_in(&mut self.world, &self.trunk_start.world),
            false => reach.tip_cached(skeleton, &self.reach_pose, &mut self.world, &mut self.trig),
        };
        let lower = self.world[reach.two.limb.lower];
        reach.two.solve_from(skeleton, tip, target, &mut self.reach_pose, aim, limits, &mut self.world)?;
        // (The bones below carried with the lower one, which the limb turned: from the
        // start's placement, or from their own.)
        let tip = match from_start {
            true => reach.tip_as_in(&mut self.world, &self.trunk_start.world),
            false => reach.tip_carried(&mut self.world, (lower.rotation, lower.end)),
        };
        let error = (tip - target).length();
        (error <= settings.tolerance).then_some(error)
    }
}

/// Moves each of `chain`'s dofs in `pose` into its limit, and each of its ball joints into
/// its cone (a limb's closed form then keeps its own inside them).
fn into_limits(skeleton: &Skeleton, chain: &Chain, pose: &mut [f64]) {
    let bones = skeleton.bones();
    let limits = chain.dofs.iter().map(|d| (d.index, bones[d.bone].limits[d.index - bones[d.bone].dof_offset]));
    let cones = chain.bones.iter().filter_map(|&b| {
        let bone = &bones[b];
        let k = crate::kinematics::skeleton::ball_rotations(&bone.dofs)?;
        Some((bone.dof_offset + k, bone.cone?))
    });
    clamp_into(pose, limits, cones);
}
