//! Forward kinematics, root to leaves.

use super::rotation::axis_rotation;
use super::skeleton::{Bone, Skeleton};
use crate::acclaim::Channel;
use glam::{DMat3, DVec3};

/// World placement of one bone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoneWorld {
    /// Joint position (the parent's end).
    pub start: DVec3,
    /// Tip position.
    pub end: DVec3,
    /// World rotation `W`.
    pub rotation: DMat3,
}

impl Default for BoneWorld {
    fn default() -> Self {
        Self { start: DVec3::ZERO, end: DVec3::ZERO, rotation: DMat3::IDENTITY }
    }
}

/// A bone's local motion from its dof values: rotation `M`, translation and length change.
#[inline]
pub(crate) fn local_motion(bone: &Bone, values: &[f64]) -> (DMat3, DVec3, f64) {
    let mut m = DMat3::IDENTITY;
    let mut first = true;
    let mut t = DVec3::ZERO;
    let mut dl = 0.0;
    for (c, &v) in bone.dofs.iter().zip(values) {
        match c {
            Channel::Rx | Channel::Ry | Channel::Rz => {
                let r = axis_rotation(*c as usize - Channel::Rx as usize, v);
                m = if first { r } else { r * m };
                first = false;
            }
            Channel::Tx | Channel::Ty | Channel::Tz => t[*c as usize] += v,
            Channel::L => dl += v,
        }
    }
    (m, t, dl)
}

/// Computes every bone's start, end and world rotation for `pose`.
///
/// Conventions: `W_root = O·M_root` (O from the root `orientation`), and
/// `W_bone = W_parent·C·M·Cᵀ`; a bone's start is its parent's end plus any
/// `tx ty tz` offset, taken in the frame `W_parent·C`; its end is
/// `start + W·direction·(length + l)`. `out` is resized to the bone count.
pub fn forward_kinematics(skeleton: &Skeleton, pose: &[f64], out: &mut Vec<BoneWorld>) {
    out.resize(skeleton.bones.len(), BoneWorld::default());
    forward_kinematics_of(skeleton, pose, &skeleton.order, out);
}

/// Recomputes only `bones` (parent-first); other entries of `out` must be current.
pub fn forward_kinematics_of(skeleton: &Skeleton, pose: &[f64], bones: &[usize], out: &mut [BoneWorld]) {
    for &i in bones {
        out[i] = bone_world(skeleton, pose, i, out);
    }
}

#[inline]
pub(crate) fn bone_world(skeleton: &Skeleton, pose: &[f64], i: usize, out: &[BoneWorld]) -> BoneWorld {
    let bone = &skeleton.bones[i];
    let values = &pose[bone.dof_offset..bone.dof_offset + bone.dofs.len()];
    let (m, t, dl) = local_motion(bone, values);
    match bone.parent {
        None => {
            let start = skeleton.root_position + t;
            BoneWorld { start, end: start, rotation: bone.axis * m }
        }
        Some(p) => {
            let parent = out[p];
            let frame = parent.rotation * bone.axis;
            let rotation = frame * m * bone.axis.transpose();
            let start = parent.end + frame * t;
            let end = start + rotation * (bone.direction * (bone.length + dl));
            BoneWorld { start, end, rotation }
        }
    }
}
