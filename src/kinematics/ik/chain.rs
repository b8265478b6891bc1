//! Chains of bones between a start and an end bone.

use super::IkError;
use super::settings::ArmSwivel;
use super::stiffness::BodyRegion;
use super::swivel::{ArmLimb, Limb};
use crate::kinematics::{BoneWorld, Skeleton, forward_kinematics};

/// One rotational dof of a chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainDof {
    /// Index in the pose.
    pub index: usize,
    /// Bone that owns it.
    pub bone: usize,
    /// Whether it lies on the start side of a chain through a common ancestor
    /// (its motion is seen from the fixed start bone, so it acts reversed).
    pub reversed: bool,
}

/// The bones and dofs between `start` and `end`.
///
/// If `start` is an ancestor of `end`, the chain is `end → … → start`. Otherwise it
/// runs from `end` up to the common ancestor and down to `start`, and `start` is held
/// fixed in the world: moving a start-side joint moves the rest of the body around it.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The last bone allowed to move.
    pub start: usize,
    /// The effector bone (its end point is what reaches).
    pub end: usize,
    /// Lowest common ancestor of `start` and `end`.
    pub common_ancestor: usize,
    /// Bones that may move, from `end` towards `start`.
    pub bones: Vec<usize>,
    /// Rotational dofs of those bones.
    pub dofs: Vec<ChainDof>,
    /// Whether `start` is held fixed (the chain runs through a common ancestor).
    pub anchored: bool,
    /// Stiffness of each dof in `dofs`, in `[0, 1]` (0 moves freely, 1 not at all): from
    /// [`BodyRegion`] by bone name, or set with [`Chain::with_stiffness`]. A stiff dof moves
    /// only as far as the free ones cannot reach.
    pub stiffness: Vec<f64>,
    /// Sum of bone lengths and joint offsets along the chain.
    pub reach: f64,
    /// Pose indices the chain's placement depends on: every dof of its bones and of
    /// their ancestors, ascending. Without obstacles, a solve of a chain that is not
    /// anchored reads no others.
    pub reads: Vec<usize>,
    /// The arm among the chain's bones, if it has one: a converged reach turns it to its
    /// default swivel ([`IkSettings::arm_swivel`](super::IkSettings::arm_swivel)).
    pub arm: Option<ArmLimb>,
    /// The leg among the chain's bones, if it has one (and no arm): a converged reach turns
    /// it so the knee points where the feet face ([`IkSettings::knee_swivel`](super::IkSettings::knee_swivel)).
    pub leg: Option<Limb>,
}

impl Chain {
    /// The chain between bones named `start` and `end`.
    pub fn from_names(skeleton: &Skeleton, start: &str, end: &str) -> Result<Self, IkError> {
        let find = |n: &str| skeleton.bone_index(n).ok_or_else(|| IkError::UnknownBone(n.to_string()));
        Self::new(skeleton, find(start)?, find(end)?)
    }

    /// The chain between bone indices `start` and `end`.
    pub fn new(skeleton: &Skeleton, start: usize, end: usize) -> Result<Self, IkError> {
        let count = skeleton.bones().len();
        if start >= count || end >= count {
            return Err(IkError::UnknownBone(format!("index {}", start.max(end))));
        }
        let up = |mut b: usize, stop: usize, out: &mut Vec<usize>| {
            while b != stop {
                out.push(b);
                b = skeleton.bones()[b].parent.expect("stop is an ancestor");
            }
        };
        let mut bones = Vec::new();
        let (common_ancestor, anchored, end_side);
        if skeleton.is_ancestor_or_self(start, end) {
            up(end, start, &mut bones);
            bones.push(start);
            common_ancestor = start;
            anchored = false;
            end_side = bones.len();
        } else {
            let mut ca = start;
            while !skeleton.is_ancestor_or_self(ca, end) {
                ca = skeleton.bones()[ca].parent.expect("root is everyone's ancestor");
            }
            up(end, ca, &mut bones);
            end_side = bones.len();
            let mut start_side = Vec::new();
            up(start, ca, &mut start_side);
            bones.extend(start_side.into_iter().rev());
            common_ancestor = ca;
            anchored = true;
        }
        let mut dofs = Vec::new();
        for (i, &b) in bones.iter().enumerate() {
            let bone = &skeleton.bones()[b];
            for (k, c) in bone.dofs.iter().enumerate() {
                if c.rotation_axis().is_some() {
                    dofs.push(ChainDof { index: bone.dof_offset + k, bone: b, reversed: i >= end_side });
                }
            }
        }
        if dofs.is_empty() {
            return Err(IkError::NoDofs);
        }
        if anchored && skeleton.bones()[0].dofs.len() != 6 {
            return Err(IkError::FixedRoot);
        }
        // Bone lengths and the offsets between the moving joints (the start bone's own
        // offset, before its joint, does not move).
        let reach = bones
            .iter()
            .map(|&b| {
                let bone = &skeleton.bones()[b];
                bone.length + if b == start && !anchored { 0.0 } else { bone.offset.length() }
            })
            .sum::<f64>();
        let mut reads = Vec::new();
        for (q, bone) in skeleton.bones().iter().enumerate() {
            if bones.iter().any(|&b| skeleton.is_ancestor_or_self(q, b)) {
                reads.extend(bone.dof_offset..bone.dof_offset + bone.dofs.len());
            }
        }
        reads.sort_unstable();
        let stiffness = dofs.iter().map(|d| BodyRegion::of(&skeleton.bones()[d.bone].name).stiffness()).collect();
        // (Not through a common ancestor: there the turn would move the anchored side.)
        let arm = if anchored { None } else { ArmLimb::find(skeleton, &bones) };
        let leg = if anchored || arm.is_some() { None } else { Limb::find_leg(skeleton, &bones) };
        Ok(Self { start, end, common_ancestor, bones, dofs, anchored, stiffness, reach, reads, arm, leg })
    }

    /// The chain with every dof of bone `bone` at `stiffness` (in `[0, 1]`).
    pub fn with_stiffness(mut self, skeleton: &Skeleton, bone: &str, stiffness: f64) -> Result<Self, IkError> {
        let index = skeleton.bone_index(bone);
        let bad = || IkError::BadStiffness { bone: bone.to_string(), stiffness };
        if !(0.0..=1.0).contains(&stiffness) || index.is_none_or(|b| !self.bones.contains(&b)) {
            return Err(bad());
        }
        for (d, s) in self.dofs.iter().zip(&mut self.stiffness) {
            if Some(d.bone) == index {
                *s = stiffness;
            }
        }
        Ok(self)
    }

    /// Whether chain dof `dof` moves bone `bone` (as seen with `start` fixed).
    #[inline]
    pub fn moves(skeleton: &Skeleton, dof: &ChainDof, bone: usize) -> bool {
        skeleton.is_ancestor_or_self(dof.bone, bone) != dof.reversed
    }
}

// (A limb's swivel of a chain's pose lives with the chain: the limb's module knows no chains.)
impl Limb {
    /// Turns the limb of `pose` about the line from its upper joint to the tip of `chain`'s
    /// end bone so that the middle joint points along its pole ([`Limb::pole_for`]; `swivel`
    /// is the arm's, a fixed angle or a model, unused by a leg), as far as the upper bone's
    /// limits and cone allow. `world` is scratch for the FK. The angle turned (radians; 0,
    /// and `pose` untouched, for less than a nanoradian).
    pub fn swivel(
        &self,
        skeleton: &Skeleton,
        chain: &Chain,
        pose: &mut [f64],
        swivel: impl Into<ArmSwivel>,
        world: &mut Vec<BoneWorld>,
    ) -> f64 {
        forward_kinematics(skeleton, pose, world);
        self.swivel_placed(skeleton, world, world[chain.end].end, pose, swivel.into(), None)
            .map_or(0.0, |(_, _, angle)| angle)
    }
}
