//! The trunk's share of a reach, before a limb inside a longer chain is set in closed
//! form: the spine turns by the [`TrunkModel`]'s share of the turn that would carry the
//! chain's tip onto the target, spread evenly over its ball joints.

use crate::kinematics::channel::AxisOrder;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::stiffness::BodyRegion;
use crate::kinematics::ik::swivel::Limb;
use crate::kinematics::ik::trunk_model::TrunkModel;
use crate::kinematics::rotation::{angles_inside, euler_angles_near, nearest_twin};
use crate::kinematics::{BoneWorld, Skeleton};
use glam::{DMat3, DVec3};

/// The spine ball joints of `chain` (named so, three rotation dofs), root first.
pub(super) fn spine_of(skeleton: &Skeleton, chain: &Chain) -> Vec<usize> {
    let bones = skeleton.bones();
    chain
        .bones
        .iter()
        .rev()
        .copied()
        .filter(|&b| BodyRegion::of(&bones[b].name) == BodyRegion::Spine && bones[b].rotation_dofs().count() == 3)
        .collect()
}

/// The model's share of the trunk's turn for `arm` reaching `target`, seen from the
/// shoulder placed in `world`; `None` where the arm's place gives no reach.
pub(super) fn trunk_share(arm: &Limb, model: &TrunkModel, target: DVec3, world: &[BoneWorld]) -> Option<f64> {
    let place = arm.arm_place(world, target)?;
    place.reach_seen_from(place.clavicle, place.shoulder, arm.length(world)).map(|reach| model.share(reach))
}

/// Turns `spine` ([`spine_of`] a chain) in `pose` (placed in `world`, the chain's tip at
/// `tip`) by `share` of the turn about the lowest one's joint that would carry the tip onto
/// `target`, each inside its limits; whether any moved.
pub(super) fn turn_trunk(
    skeleton: &Skeleton,
    spine: &[usize],
    share: f64,
    (target, tip): (DVec3, DVec3),
    pose: &mut [f64],
    world: &[BoneWorld],
) -> bool {
    let bones = skeleton.bones();
    let n = spine.len();
    let Some(&lowest) = spine.first() else { return false };
    let base = world[lowest].start;
    let (from, to) = (tip - base, target - base);
    let Some(axis) = from.cross(to).try_normalize() else { return false };
    let turn = share * from.angle_between(to) / n as f64;
    if !(turn.is_finite() && turn > 0.0) {
        return false;
    }
    // Each bone turned about the world axis by its part, its parent's turn undone: with W =
    // frame·M·post, M' = frameᵀ·R·W·postᵀ, the frame from the placement before the turn.
    let r = DMat3::from_axis_angle(axis, turn);
    for &b in spine {
        let bone = &bones[b];
        let Some(parent) = bone.parent else { continue };
        let frame = world[parent].rotation * bone.axis;
        let turned_world = r * world[b].rotation;
        let turned = frame.transpose() * bone.post().map_or(turned_world, |p| turned_world * p.transpose());
        let mut dofs = [(0usize, 0usize); 3];
        for (slot, d) in dofs.iter_mut().zip(bone.rotation_dofs()) {
            *slot = d;
        }
        let order = AxisOrder(dofs.map(|(_, a)| a));
        let now = dofs.map(|(i, _)| pose[i]);
        let limits = dofs.map(|(i, _)| bone.limits[i - bone.dof_offset]);
        // The triple nearest the pose inside the limits; where none is, the nearest clamped.
        let angles = angles_inside(order, turned, now, limits).unwrap_or_else(|| {
            let t = nearest_twin(euler_angles_near(order, turned), now);
            [0, 1, 2].map(|k| limits[k].clamp(t[k]))
        });
        for ((i, _), v) in dofs.iter().zip(angles) {
            pose[*i] = v;
        }
        if let Some(cone) = bone.cone
            && let Some(k) = crate::kinematics::skeleton::ball_rotations(&bone.dofs)
        {
            let rx = bone.dof_offset + k;
            cone.clamp_angles(&mut pose[rx..rx + 3]);
        }
    }
    true
}
