//! Swing-twist (cone) limits of ball joints, in the solver: every solve ends inside every
//! cone, and targets reachable inside the cones are reached.

use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{BoneSpec, ConeLimit, Skeleton, SkeletonBuilder, forward_kinematics};
use glam::{DMat3, DQuat, DVec3, EulerRot};

/// A three-joint arm of ball joints with rotated rests, each with `cone` if given.
fn arm(cone: Option<ConeLimit>) -> Skeleton {
    let mut b = SkeletonBuilder::new(BoneSpec::new("base"));
    let ball = |name: &str, offset: DVec3, rest: DMat3| {
        let spec = BoneSpec::ball(name, offset, rest);
        match cone {
            Some(c) => spec.with_cone(c),
            None => spec,
        }
    };
    let shoulder = b.add(0, ball("shoulder", DVec3::ZERO, DMat3::from_rotation_z(0.3)));
    let elbow = b.add(shoulder, ball("elbow", DVec3::new(0.0, 0.4, 0.0), DMat3::from_rotation_x(-0.2)));
    let wrist = b.add(elbow, ball("wrist", DVec3::new(0.0, 0.35, 0.0), DMat3::IDENTITY));
    b.add(wrist, BoneSpec::new("tip").with_offset(DVec3::new(0.0, 0.15, 0.0)));
    b.build().unwrap()
}

fn angles(pose: &[f64], s: &Skeleton, bone: &str) -> DQuat {
    let b = &s.bones()[s.bone_index(bone).unwrap()];
    let v = &pose[b.dof_offset..b.dof_offset + 3];
    DQuat::from_euler(EulerRot::ZYX, v[2], v[1], v[0])
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[test]
fn solves_end_inside_every_cone_and_reach_what_the_cones_allow() {
    // The twist axis is the bone's own direction (y in each rest frame).
    let cone = ConeLimit::new(DVec3::Y, 0.7, (-0.4, 0.4));
    let (limited, free) = (arm(Some(cone)), arm(None));
    let joints = ["shoulder", "elbow", "wrist"];
    let chain = Chain::from_names(&limited, "shoulder", "tip").unwrap();
    let mut rng = Lcg(17);
    let mut solver = IkSolver::new();
    let settings = IkSettings::default();
    let (mut reached, mut outside_free, mut on_edge, mut world) = (0, 0, 0, Vec::new());
    let count = 200;
    for _ in 0..count {
        // A pose inside the cones, and where it puts the tip.
        let mut pose = vec![0.0; limited.dof_count()];
        for v in pose.iter_mut() {
            *v = rng.next() * 1.5;
        }
        for name in joints {
            let b = &limited.bones()[limited.bone_index(name).unwrap()];
            cone.clamp_angles(&mut pose[b.dof_offset..b.dof_offset + 3]);
        }
        forward_kinematics(&limited, &pose, &mut world);
        let goal = world[chain.end].start;
        // A start inside the cones.
        let mut start: Vec<f64> = (0..pose.len()).map(|_| rng.next() * 0.5).collect();
        for name in joints {
            let b = &limited.bones()[limited.bone_index(name).unwrap()];
            cone.clamp_angles(&mut start[b.dof_offset..b.dof_offset + 3]);
        }
        let mut solved = start.clone();
        let status = solver.solve(&limited, &chain, &Target::at(goal), &mut solved, &[], &settings).unwrap();
        for name in joints {
            let q = angles(&solved, &limited, name);
            assert!(cone.contains(q), "{name} left its cone: {status:?}");
            let (swing, twist) = cone.swing_twist(q);
            on_edge += ((swing.to_axis_angle().1 - 0.7).abs() < 1e-6 || (twist.abs() - 0.4).abs() < 1e-6) as usize;
        }
        if status.converged {
            reached += 1;
            forward_kinematics(&limited, &solved, &mut world);
            assert!(world[chain.end].start.distance(goal) <= settings.tolerance * (1.0 + 1e-9));
        }
        // Without the cones the same solve often leaves them: the limit is what holds it.
        let mut unlimited = start.clone();
        solver
            .solve(
                &free,
                &Chain::from_names(&free, "shoulder", "tip").unwrap(),
                &Target::at(goal),
                &mut unlimited,
                &[],
                &settings,
            )
            .unwrap();
        outside_free += joints.iter().any(|n| !cone.contains(angles(&unlimited, &free, n))) as usize;
    }
    // The cone is a projection after each step (no clamping loop as for per-axis limits):
    // 175 of 200 when written; a floor against regressions.
    assert!(reached * 100 >= 85 * count, "{reached} of {count} reached");
    assert!(outside_free * 4 >= count, "only {outside_free} of {count} unlimited solves left a cone");
    // And the limited ones were held at the edge of a cone.
    assert!(on_edge * 10 >= count, "only {on_edge} joints ended on a cone's edge");
}

#[test]
fn a_cone_needs_a_ball_joint_and_sane_numbers() {
    let bad_axis = ConeLimit { axis: DVec3::ZERO, swing: 0.5, twist_min: 0.0, twist_max: 0.0 };
    let hinge = BoneSpec::new("hinge").with_dofs(&[bevy_acclaim_ik::kinematics::Channel::Rx]);
    for spec in [
        BoneSpec::ball("b", DVec3::Y, DMat3::IDENTITY).with_cone(bad_axis),
        BoneSpec::ball("b", DVec3::Y, DMat3::IDENTITY).with_cone(ConeLimit::new(DVec3::Y, 4.0, (0.0, 0.0))),
        hinge.with_cone(ConeLimit::new(DVec3::Y, 0.5, (0.0, 0.0))),
    ] {
        let mut b = SkeletonBuilder::new(BoneSpec::new("root"));
        b.add(0, spec);
        assert!(matches!(b.build(), Err(bevy_acclaim_ik::kinematics::SkeletonError::BadCone(_))));
    }
    let mut s = arm(None);
    let uid = s.uid();
    assert!(s.set_cone(1, Some(ConeLimit::new(DVec3::Y, 0.5, (-0.1, 0.1)))));
    assert_ne!(s.uid(), uid);
    assert!(!s.set_cone(0, Some(ConeLimit::new(DVec3::Y, 0.5, (-0.1, 0.1)))), "the base has no rotations");
}
