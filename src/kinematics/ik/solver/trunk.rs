//! The trunk's share of a reach, before a limb inside a longer chain is set in closed
//! form: the spine turns by the [`TrunkModel`]'s share of the turn that would carry the
//! chain's tip onto the target, spread evenly over its ball joints.

use crate::kinematics::channel::AxisOrder;
use crate::kinematics::ik::chain::Chain;
use crate::kinematics::ik::stiffness::BodyRegion;
use crate::kinematics::ik::swivel::Limb;
use crate::kinematics::ik::trunk_model::TrunkModel;
use crate::kinematics::rotation::{
    UnitTurn, angles_inside, atan2_near, euler_angles_near, mat_mul, nearest_twin, sin_cos_near,
};
use crate::kinematics::{BoneWorld, ConeLimit, Limit, Skeleton};
use glam::{DMat3, DVec3};

/// A spine ball joint of a chain, with what its turn reads of its bone, found once.
#[derive(Debug, Clone, Copy)]
pub(super) struct SpineJoint {
    bone: usize,
    parent: usize,
    /// Its three rotation dofs' pose indices, in channel order, their axes and limits.
    dofs: [usize; 3],
    order: AxisOrder,
    limits: [Limit; 3],
    /// The bone's axis frame `C` and its `postᵀ` (`None` for the identity).
    axis: DMat3,
    post_t: Option<DMat3>,
    /// Its cone, with the pose index of its `rx`.
    cone: Option<(ConeLimit, usize)>,
}

/// The spine ball joints of `chain` (named so, three rotation dofs, a parent), root first.
pub(super) fn spine_of(skeleton: &Skeleton, chain: &Chain) -> Vec<SpineJoint> {
    let bones = skeleton.bones();
    chain
        .bones
        .iter()
        .rev()
        .filter_map(|&b| {
            let bone = &bones[b];
            let rotations: Vec<(usize, usize)> = bone.rotation_dofs().collect();
            let (BodyRegion::Spine, &[r0, r1, r2], Some(parent)) =
                (BodyRegion::of(&bone.name), &rotations[..], bone.parent)
            else {
                return None;
            };
            let dofs = [r0, r1, r2];
            let cone = bone.cone.zip(crate::kinematics::skeleton::ball_rotations(&bone.dofs));
            Some(SpineJoint {
                bone: b,
                parent,
                dofs: dofs.map(|(i, _)| i),
                order: AxisOrder(dofs.map(|(_, a)| a)),
                limits: dofs.map(|(i, _)| bone.limits[i - bone.dof_offset]),
                axis: bone.axis,
                post_t: bone.post().map(|p| p.transpose()),
                cone: cone.map(|(c, k)| (c, bone.dof_offset + k)),
            })
        })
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
    spine: &[SpineJoint],
    share: f64,
    (target, tip): (DVec3, DVec3),
    pose: &mut [f64],
    world: &[BoneWorld],
) -> bool {
    let Some(lowest) = spine.first() else { return false };
    let base = world[lowest.bone].start;
    let (from, to) = (tip - base, target - base);
    let cross = from.cross(to);
    let Some(axis) = cross.try_normalize() else { return false };
    let turn = share * atan2_near(cross.length(), from.dot(to)) / spine.len() as f64;
    if !(turn.is_finite() && turn > 0.0) {
        return false;
    }
    // Each bone turned about the world axis by its part, its parent's turn undone: with W =
    // frame·M·post, M' = frameᵀ·R·W·postᵀ, the frame from the placement before the turn.
    let (sin, cos) = sin_cos_near(turn);
    let r = UnitTurn { cos, sin }.about(axis);
    for joint in spine {
        let frame = mat_mul(&world[joint.parent].rotation, &joint.axis);
        let turned_world = mat_mul(&r, &world[joint.bone].rotation);
        let turned = frame.transpose() * joint.post_t.map_or(turned_world, |p| mat_mul(&turned_world, &p));
        let (order, limits) = (joint.order, joint.limits);
        let now = joint.dofs.map(|i| pose[i]);
        // The triple nearest the pose inside the limits; where none is, the nearest clamped.
        let angles = angles_inside(order, turned, now, limits).unwrap_or_else(|| {
            let t = nearest_twin(euler_angles_near(order, turned), now);
            [0, 1, 2].map(|k| limits[k].clamp(t[k]))
        });
        for (&i, v) in joint.dofs.iter().zip(angles) {
            pose[i] = v;
        }
        if let Some((cone, rx)) = joint.cone {
            cone.clamp_angles(&mut pose[rx..rx + 3]);
        }
    }
    true
}
