//! A limb serving a goal below its lower bone (a hand's tip), set in closed form: the
//! bones below turn with the lower one, so their tip is solved for exactly.

use super::{SwivelAim, TwoBone};
use crate::kinematics::forward::{TrigCache, bone_world_cached, place_bone};
use crate::kinematics::ik::swivel::Limb;
use crate::kinematics::{BoneWorld, Skeleton};
use glam::DVec3;

/// Bones below a seeded limb's lower one at most (deeper: no seed).
const MAX_BELOW: usize = 8;

/// A limb that serves a goal on a bone at or below its lower one (a hand's tip): set in
/// closed form before the iterations that move the rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LimbReach {
    /// The limb.
    pub(crate) two: TwoBone,
    /// The bones below the lower one down to the goal's, root first.
    below: [usize; MAX_BELOW],
    depth: usize,
}

impl LimbReach {
    /// `limb` serving a goal on bone `end` (the lower bone or one below it), if it can be
    /// solved in closed form; [`TwoBone::stretching`] where `stretch`.
    pub(crate) fn new(skeleton: &Skeleton, limb: Limb, end: usize, stretch: bool) -> Option<Self> {
        let two = TwoBone::new(skeleton, limb)?;
        let two = if stretch { two.stretching() } else { two };
        let (mut below, mut depth, mut at) = ([0; MAX_BELOW], 0, end);
        while at != limb.lower {
            if depth == MAX_BELOW {
                return None;
            }
            below[depth] = at;
            depth += 1;
            at = skeleton.bones()[at].parent?;
        }
        below[..depth].reverse();
        Some(Self { two, below, depth })
    }

    /// Sets the limb of `pose` so that the goal bone's tip comes to `goal` (as near as the
    /// limb reaches, from where the rest of `pose` puts the limb), the bones below the limb
    /// held as `pose` has them; swung to `aim`, inside the limits when `limits`. Leaves the
    /// limb as it was where no such pose is. `world` is scratch for the FK.
    pub(crate) fn reach(
        &self,
        skeleton: &Skeleton,
        goal: DVec3,
        pose: &mut [f64],
        aim: Option<SwivelAim>,
        limits: bool,
        world: &mut Vec<BoneWorld>,
    ) {
        self.two.place(skeleton, pose, world, true);
        self.reach_placed(skeleton, goal, pose, aim, limits, world);
    }

    /// [`LimbReach::reach`] with the limb and its ancestors already placed in `world`
    /// ([`TwoBone::place`] or [`TwoBone::place_cached`]); the tip's distance from `goal`
    /// where a pose was found.
    pub(crate) fn reach_placed(
        &self,
        skeleton: &Skeleton,
        goal: DVec3,
        pose: &mut [f64],
        aim: Option<SwivelAim>,
        limits: bool,
        world: &mut [BoneWorld],
    ) -> Option<f64> {
        let tip = self.tip(skeleton, pose, world);
        self.reach_from(skeleton, tip, goal, pose, aim, limits, world)
    }

    /// [`LimbReach::reach_placed`] with the bones below already placed, the goal bone's
    /// tip at `tip`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn reach_from(
        &self,
        skeleton: &Skeleton,
        tip: DVec3,
        goal: DVec3,
        pose: &mut [f64],
        aim: Option<SwivelAim>,
        limits: bool,
        world: &mut [BoneWorld],
    ) -> Option<f64> {
        // (The ancestors stay where they are; a solve places the limb again. The bones below
        // turn with the lower one: their tip is solved for exactly, in one round.)
        self.two.solve_from(skeleton, tip, goal, pose, aim, limits, world)
    }

    /// [`LimbReach::tip`], each sine and cosine from `trig` while its dof's value is unchanged.
    pub(crate) fn tip_cached(
        &self,
        skeleton: &Skeleton,
        pose: &[f64],
        world: &mut [BoneWorld],
        trig: &mut TrigCache,
    ) -> DVec3 {
        trig.fit(pose.len());
        for &b in &self.below[..self.depth] {
            world[b] = bone_world_cached(skeleton, pose, b, world, trig);
        }
        let last = self.below[..self.depth].last().copied().unwrap_or(self.two.limb.lower);
        world[last].end
    }

    /// Places the bones below the limb in `world` (the limb placed) and returns the goal
    /// bone's tip.
    pub(crate) fn tip(&self, skeleton: &Skeleton, pose: &[f64], world: &mut [BoneWorld]) -> DVec3 {
        for &b in &self.below[..self.depth] {
            place_bone(skeleton, pose, world, b);
        }
        let last = self.below[..self.depth].last().copied().unwrap_or(self.two.limb.lower);
        world[last].end
    }
}
