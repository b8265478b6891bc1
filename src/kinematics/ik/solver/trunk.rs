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
#[cfg(test)]
use glam::DQuat;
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
    /// What the dofs' world axes are made of (with `M = R₂·R₁·R₀` in channel order and `W =
    /// W_parent·C·M·post`): the first's is `W·postᵀ·e₀`, the second's `W_parent·C·R₂·e₁`
    /// (`C·e₁` and `C·(e₂ × e₁)`, by the last angle's cosine and sine), the last's
    /// `W_parent·C·e₂`.
    first_axis: DVec3,
    second_axis: [DVec3; 2],
    last_axis: DVec3,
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
            let e = dofs.map(|(_, a)| DVec3::AXES[a]);
            let post_t = bone.post().map(|p| p.transpose());
            Some(SpineJoint {
                first_axis: post_t.map_or(e[0], |p| p * e[0]),
                second_axis: [bone.axis * e[1], bone.axis * e[2].cross(e[1])],
                last_axis: bone.axis * e[2],
                bone: b,
                parent,
                dofs: dofs.map(|(i, _)| i),
                order: AxisOrder(dofs.map(|(_, a)| a)),
                limits: dofs.map(|(i, _)| bone.limits[i - bone.dof_offset]),
                axis: bone.axis,
                post_t,
                cone: cone.map(|(c, k)| (c, bone.dof_offset + k)),
            })
        })
        .collect()
}

/// A chain's trunk, found once: its spine ball joints (root first), and which of the chain's
/// dofs are the trunk's (spine and clavicle).
#[derive(Debug, Clone)]
pub(super) struct Trunk {
    pub(super) spine: Vec<SpineJoint>,
    pub(super) dofs: Vec<bool>,
}

/// `chain`'s trunk: its spine joints ([`spine_of`]), and which of its dofs are the trunk's.
pub(super) fn trunk_of(skeleton: &Skeleton, chain: &Chain) -> Trunk {
    let bones = skeleton.bones();
    let trunk = |b: usize| matches!(BodyRegion::of(&bones[b].name), BodyRegion::Spine | BodyRegion::Clavicle);
    Trunk { spine: spine_of(skeleton, chain), dofs: chain.dofs.iter().map(|d| trunk(d.bone)).collect() }
}

/// The model's share of the trunk's turn for `arm` reaching `target`, seen from the
/// shoulder placed in `world`; `None` where the arm's place gives no reach.
pub(super) fn trunk_share(arm: &Limb, model: &TrunkModel, target: DVec3, world: &[BoneWorld]) -> Option<f64> {
    let place = arm.arm_place(world, target)?;
    place.reach_seen_from(place.clavicle, place.shoulder, arm.length(world)).map(|reach| model.share(reach))
}

/// Turns `spine` ([`spine_of`] a chain) in `pose` (placed in `world`, the chain's tip at
/// `tip`) by `share` of the turn about the lowest one's joint that would carry the tip onto
/// `target`, spread evenly over the joints, each inside its limits; whether any moved.
///
/// Each joint's angles move by its part of the turn to first order (the turn's vector in its
/// three dofs' world axes at the pose), then clamped: the limb set after it is exact for
/// whatever the trunk did, so the trunk needs only the model's share, not a decomposition.
/// Within 30° of gimbal lock, where the axes span little of a turn, or where the joint's
/// angles are outside their limits, its turned rotation is decomposed instead.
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
    let omega = axis * turn;
    for joint in spine {
        let limits = joint.limits;
        let now = joint.dofs.map(|i| pose[i]);
        let parent = &world[joint.parent].rotation;
        let (sin, cos) = sin_cos_near(now[2]);
        let a = [
            world[joint.bone].rotation * joint.first_axis,
            *parent * (joint.second_axis[0] * cos + joint.second_axis[1] * sin),
            *parent * joint.last_axis,
        ];
        let across = [a[1].cross(a[2]), a[2].cross(a[0]), a[0].cross(a[1])];
        let det = a[0].dot(across[0]);
        // (|det| is the cosine of the middle angle: within 30° of gimbal lock, or from angles
        // outside their limits (by whole turns, say), decomposed.)
        let inside = (0..3).all(|k| limits[k].contains(now[k]));
        let angles = if det.abs() > 0.5 && inside {
            let per_det = 1.0 / det;
            [0, 1, 2].map(|k| limits[k].clamp(now[k] + omega.dot(across[k]) * per_det))
        } else {
            turned_exactly(joint, turn, axis, now, world)
        };
        for (&i, v) in joint.dofs.iter().zip(angles) {
            pose[i] = v;
        }
        if let Some((cone, rx)) = joint.cone {
            cone.clamp_angles(&mut pose[rx..rx + 3]);
        }
    }
    true
}

/// A joint's angles turned by `turn` about the world `axis`, its parent's turn undone (with W
/// = frame·M·post, M' = frameᵀ·R·W·postᵀ), the triple nearest `now` inside the limits, else
/// the nearest clamped.
fn turned_exactly(joint: &SpineJoint, turn: f64, axis: DVec3, now: [f64; 3], world: &[BoneWorld]) -> [f64; 3] {
    let (sin, cos) = sin_cos_near(turn);
    let r = UnitTurn { cos, sin }.about(axis);
    let frame = mat_mul(&world[joint.parent].rotation, &joint.axis);
    let turned_world = mat_mul(&r, &world[joint.bone].rotation);
    let turned = frame.transpose() * joint.post_t.map_or(turned_world, |p| mat_mul(&turned_world, &p));
    let (order, limits) = (joint.order, joint.limits);
    angles_inside(order, turned, now, limits).unwrap_or_else(|| {
        let t = nearest_twin(euler_angles_near(order, turned), now);
        [0, 1, 2].map(|k| limits[k].clamp(t[k]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::kinematics::test_support::{Lcg, mannequin_idle};

    /// Each spine joint turns by its part of the turn about the world axis, its parent's turn
    /// undone: to first order (within a few percent of the turn for a tenth of a radian), and
    /// as the exact decomposition does.
    #[test]
    fn each_spine_joint_takes_its_part_of_the_turn() {
        let (mut skeleton, start) = mannequin_idle();
        // (Wide limits: nothing clamps.)
        for b in 0..skeleton.bones().len() {
            for k in 0..skeleton.bones()[b].dofs.len() {
                skeleton.set_limit(b, k, Limit::between(-10.0, 10.0));
            }
        }
        let chain = Chain::from_names(&skeleton, "lowerback", "rfingers").unwrap();
        let spine = spine_of(&skeleton, &chain);
        assert!(spine.len() >= 2, "{} spine joints", spine.len());
        let (mut rng, mut world, mut after) = (Lcg(5), Vec::new(), Vec::new());
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let mut pose = start.clone();
            for d in &chain.dofs {
                pose[d.index] += 0.8 * (rng.next() - 0.5);
            }
            forward_kinematics(&skeleton, &pose, &mut world);
            let tip = world[chain.end].end;
            let base = world[spine[0].bone].start;
            let target = base + DQuat::from_axis_angle(DVec3::new(0.3, 0.8, -0.5).normalize(), 0.6) * (tip - base);
            let share = 0.5;
            let mut turned = pose.clone();
            assert!(turn_trunk(&spine, share, (target, tip), &mut turned, &world));
            forward_kinematics(&skeleton, &turned, &mut after);
            let (from, to) = (tip - base, target - base);
            let part = share * from.angle_between(to) / spine.len() as f64;
            let r = DMat3::from_axis_angle(from.cross(to).normalize(), part);
            for joint in &spine {
                // Its rotation under its parent, turned by its part in the world.
                let parent_before = world[joint.parent].rotation;
                let parent_after = after[joint.parent].rotation;
                let local_after = parent_after.transpose() * after[joint.bone].rotation;
                let want = parent_before.transpose() * r * world[joint.bone].rotation;
                let gap = (local_after - want).abs().to_cols_array().into_iter().fold(0.0, f64::max);
                worst = worst.max(gap / part);
            }
        }
        assert!(worst < 0.05, "off by {worst} of the turn");
    }

    /// A joint whose angle stands a whole turn outside its limits is turned as from inside
    /// them (decomposed), not clamped half a turn away.
    #[test]
    fn a_joint_a_turn_outside_its_limits_turns_from_inside() {
        let (skeleton, start) = mannequin_idle();
        let chain = Chain::from_names(&skeleton, "lowerback", "rfingers").unwrap();
        let spine = spine_of(&skeleton, &chain);
        let first = spine[0].dofs[0];
        let mut world = Vec::new();
        forward_kinematics(&skeleton, &start, &mut world);
        let tip = world[chain.end].end;
        let target = tip + DVec3::new(0.2, 0.3, 0.1);
        let (mut inside, mut turned) = (start.clone(), start.clone());
        turned[first] += std::f64::consts::TAU;
        assert!(!spine[0].limits[0].contains(turned[first]), "the test needs an angle outside");
        assert!(turn_trunk(&spine, 0.5, (target, tip), &mut inside, &world));
        assert!(turn_trunk(&spine, 0.5, (target, tip), &mut turned, &world));
        assert!(spine[0].limits[0].contains(turned[first]), "{} outside", turned[first]);
        assert!((turned[first] - inside[first]).abs() < 0.05, "{} against {}", turned[first], inside[first]);
    }
}
