//! A limb serving a goal below its lower bone (a hand's tip), set in closed form: the
//! bones below turn with the lower one, so their tip is solved for exactly.

use super::{SwivelAim, TwoBone};
use crate::kinematics::forward::{TrigCache, bone_world_cached, place_bone};
use crate::kinematics::ik::swivel::Limb;
use crate::kinematics::{BoneWorld, Skeleton};
use glam::{DMat3, DVec3};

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
        // (The ancestors stay where they are; a solve places the limb again. The bones below
        // turn with the lower one: their tip is solved for exactly, in one round.)
        self.two.place(skeleton, pose, world, true);
        let tip = self.tip(skeleton, pose, world);
        self.two.solve_from(skeleton, tip, goal, pose, aim, limits, world);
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
        for &b in self.below() {
            world[b] = bone_world_cached(skeleton, pose, b, world, trig);
        }
        world[self.goal_bone()].end
    }

    /// Moves the bones below the limb in `world` with the lower bone, which turned from
    /// `was` (its rotation and end before), and returns the goal bone's tip (within a few
    /// ulps of their FK: they are fixed to it, their dofs unchanged).
    pub(crate) fn tip_carried(&self, world: &mut [BoneWorld], was: (DMat3, DVec3)) -> DVec3 {
        let lower = world[self.two.limb.lower];
        let turn = lower.rotation * was.0.transpose();
        for &b in self.below() {
            world[b] = carried(world[b], turn, was.1, lower.end);
        }
        world[self.goal_bone()].end
    }

    /// Places the bones below the limb in `world` (the limb placed) as they hang from the
    /// lower bone in `start` (the same pose but for the limb and its ancestors), and returns
    /// the goal bone's tip.
    pub(crate) fn tip_as_in(&self, world: &mut [BoneWorld], start: &[BoneWorld]) -> DVec3 {
        let (lower, was) = (world[self.two.limb.lower], start[self.two.limb.lower]);
        let turn = lower.rotation * was.rotation.transpose();
        for &b in self.below() {
            world[b] = carried(start[b], turn, was.end, lower.end);
        }
        world[self.goal_bone()].end
    }

    /// The goal bone's tip as [`LimbReach::tip_as_in`] places it, with only the first bone
    /// below the limb placed (the hand, whose joint a limb of no length reads): the rest are
    /// placed once the limb is set.
    pub(crate) fn tip_seen_in(&self, world: &mut [BoneWorld], start: &[BoneWorld]) -> DVec3 {
        let (lower, was) = (world[self.two.limb.lower], start[self.two.limb.lower]);
        let turn = lower.rotation * was.rotation.transpose();
        if let Some(&first) = self.below().first() {
            world[first] = carried(start[first], turn, was.end, lower.end);
        }
        lower.end + turn * (start[self.goal_bone()].end - was.end)
    }

    /// Places the bones below the limb in `world` (the limb placed) and returns the goal
    /// bone's tip.
    pub(crate) fn tip(&self, skeleton: &Skeleton, pose: &[f64], world: &mut [BoneWorld]) -> DVec3 {
        for &b in self.below() {
            place_bone(skeleton, pose, world, b);
        }
        world[self.goal_bone()].end
    }

    /// The bones below the lower one down to the goal's, root first.
    fn below(&self) -> &[usize] {
        &self.below[..self.depth]
    }

    /// The bone whose tip the goal is on.
    fn goal_bone(&self) -> usize {
        self.below().last().copied().unwrap_or(self.two.limb.lower)
    }
}

/// `w` turned by `turn` about `from`, then moved from `from` to `to`.
#[inline]
fn carried(w: BoneWorld, turn: DMat3, from: DVec3, to: DVec3) -> BoneWorld {
    BoneWorld { rotation: turn * w.rotation, start: to + turn * (w.start - from), end: to + turn * (w.end - from) }
}
