//! A skeleton built in code, not from a file: the builder's checks, ball joints against
//! FK composed by hand, and limit edits that reach the solver.

use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{
    BoneSpec, COORDINATE_LIMIT, Channel, Limit, Skeleton, SkeletonBuilder, SkeletonError, axis_rotation,
    forward_kinematics,
};
use glam::{DMat3, DVec3};

/// root → shoulder → elbow → wrist → hand, ball joints with rotated rests and offsets.
fn arm() -> Skeleton {
    let mut b = SkeletonBuilder::new(
        BoneSpec::new("root").with_offset(DVec3::new(1.0, 2.0, 3.0)).with_rest(axis_rotation(2, 0.5)),
    );
    let shoulder = b.add(0, BoneSpec::ball("shoulder", DVec3::new(0.2, 0.0, 0.0), axis_rotation(1, 0.3)));
    let elbow = b.add(shoulder, BoneSpec::ball("elbow", DVec3::new(0.0, 0.3, 0.0), axis_rotation(0, -0.4)));
    let wrist = b.add(elbow, BoneSpec::ball("wrist", DVec3::new(0.0, 0.25, 0.05), DMat3::IDENTITY));
    b.add(wrist, BoneSpec::new("hand").with_offset(DVec3::new(0.0, 0.1, 0.0)));
    b.build().unwrap()
}

#[test]
fn ball_joints_match_fk_composed_by_hand() {
    let s = arm();
    assert_eq!(s.dof_count(), 9);
    let pose = [0.1, -0.7, 0.4, 1.1, 0.2, -0.3, -0.5, 0.6, 0.05];
    let mut world = Vec::new();
    forward_kinematics(&s, &pose, &mut world);
    // world = parent·[rest·Rz·Ry·Rx | offset], by hand.
    let local = |b: usize| {
        let bone = &s.bones()[b];
        let m = if bone.dofs.is_empty() {
            DMat3::IDENTITY
        } else {
            let q = &pose[bone.dof_offset..bone.dof_offset + 3];
            axis_rotation(2, q[2]) * axis_rotation(1, q[1]) * axis_rotation(0, q[0])
        };
        (bone.rest * m, bone.offset)
    };
    let (mut r, mut p) = local(0);
    assert!((world[0].start - p).length() < 1e-15 && world[0].rotation.abs_diff_eq(r, 1e-15));
    for (b, w) in world.iter().enumerate().skip(1) {
        let (lr, lt) = local(b);
        p += r * lt;
        r *= lr;
        assert!((w.start - p).length() < 1e-14, "bone {b}: {} vs {p}", w.start);
        assert!(w.rotation.abs_diff_eq(r, 1e-14), "bone {b}");
        assert_eq!(w.end, w.start, "a bone with no length ends where it starts");
    }
}

#[test]
fn ball_joint_chain_reaches() {
    let s = arm();
    let chain = Chain::from_names(&s, "shoulder", "hand").unwrap();
    assert!((chain.reach - (0.3 + 0.0650f64.sqrt() + 0.1)).abs() < 1e-12, "reach counts the offsets: {}", chain.reach);
    let mut world = Vec::new();
    let mut pose = vec![0.0; 9];
    // A reachable target: where the hand is at another pose.
    forward_kinematics(&s, &[0.3, 0.2, -0.4, 0.9, -0.1, 0.2, 0.1, 0.0, 0.3], &mut world);
    let goal = world[4].start;
    let status = IkSolver::new().solve(&s, &chain, &Target::at(goal), &mut pose, &[], &IkSettings::default()).unwrap();
    forward_kinematics(&s, &pose, &mut world);
    assert!(status.converged, "{status:?}");
    assert!((world[4].start - goal).length() <= IkSettings::default().tolerance, "{status:?}");
}

#[test]
fn a_limit_edit_reaches_a_solver_set_up_before_it() {
    let mut s = arm();
    let chain = Chain::from_names(&s, "shoulder", "hand").unwrap();
    let mut solver = IkSolver::new();
    let target = Target::at(DVec3::new(1.1, 2.6, 3.3));
    let mut pose = vec![0.0; 9];
    solver.solve(&s, &chain, &target, &mut pose, &[], &IkSettings::default()).unwrap();
    let uid = s.uid();
    let elbow = s.bone_index("elbow").unwrap();
    for k in 0..3 {
        assert!(s.set_limit(elbow, k, Limit { min: -0.01, max: 0.01 }));
    }
    assert_ne!(s.uid(), uid, "an edit is a new model for caches");
    assert!(!s.set_limit(elbow, 3, Limit::FREE), "no fourth dof");
    assert!(!s.set_limit(elbow, 0, Limit { min: 1.0, max: -1.0 }), "reversed");
    assert!(!s.set_limit(elbow, 0, Limit { min: f64::NAN, max: 0.0 }), "NaN");
    let mut pose = vec![0.0; 9];
    solver.solve(&s, &chain, &target, &mut pose, &[], &IkSettings::default()).unwrap();
    let o = s.bones()[elbow].dof_offset;
    assert!(pose[o..o + 3].iter().all(|v| v.abs() <= 0.01 + 1e-15), "the new limits hold: {:?}", &pose[o..o + 3]);
}

#[test]
fn the_builder_refuses_bad_hierarchies_and_values() {
    let root = || BoneSpec::new("root");
    let build = |f: &dyn Fn(&mut SkeletonBuilder)| {
        let mut b = SkeletonBuilder::new(root());
        f(&mut b);
        b.build().unwrap_err()
    };
    assert!(matches!(
        build(&|b| {
            b.add(7, BoneSpec::new("a"));
        }),
        SkeletonError::UnknownParent { parent: 7, .. }
    ));
    let cycle = build(&|b| {
        b.add(2, BoneSpec::new("a"));
        b.add(1, BoneSpec::new("b"));
    });
    assert!(matches!(cycle, SkeletonError::Cycle(_)), "{cycle}");
    assert!(matches!(
        build(&|b| {
            b.add(0, BoneSpec::new("root"));
        }),
        SkeletonError::DuplicateName(_)
    ));
    let limits = BoneSpec::new("a").with_dofs(&[Channel::Rx, Channel::Ry]).with_limits(vec![Limit::FREE]);
    assert!(matches!(
        build(&|b| {
            b.add(0, limits.clone());
        }),
        SkeletonError::LimitCount { limits: 1, dofs: 2, .. }
    ));
    let twice = BoneSpec::new("a").with_dofs(&[Channel::Rx, Channel::Rx]);
    assert!(matches!(
        build(&|b| {
            b.add(0, twice.clone());
        }),
        SkeletonError::RepeatedDof(_)
    ));
    let sheared = BoneSpec::new("a").with_rest(DMat3::from_diagonal(DVec3::new(1.0, 2.0, 1.0)));
    assert!(matches!(
        build(&|b| {
            b.add(0, sheared.clone());
        }),
        SkeletonError::BadValue { what: "rest", .. }
    ));
    let far = BoneSpec::new("a").with_offset(DVec3::new(f64::INFINITY, 0.0, 0.0));
    let e = build(&|b| {
        b.add(0, far.clone());
    });
    assert!(e.to_string().contains("`a`"), "the error names the bone: {e}");
    // Finite but past the coordinate limit: two such offsets would add to infinity in FK.
    let huge = BoneSpec::new("a").with_offset(DVec3::new(0.0, 1e200, 0.0));
    let e = build(&|b| {
        b.add(0, huge.clone());
    });
    assert!(matches!(e, SkeletonError::BadValue { what: "offset", .. }), "{e}");
    assert!(e.to_string().contains("beyond 1e100"), "the error says the limit: {e}");
    let long = BoneSpec::new("a").with_direction(DVec3::Y, -2.0 * COORDINATE_LIMIT);
    assert!(matches!(
        build(&|b| {
            b.add(0, long.clone());
        }),
        SkeletonError::BadValue { what: "direction or length", .. }
    ));
    let edge =
        BoneSpec::new("a").with_offset(DVec3::splat(COORDINATE_LIMIT)).with_direction(DVec3::Y, COORDINATE_LIMIT);
    let mut b = SkeletonBuilder::new(root());
    b.add(0, edge);
    assert!(b.build().is_ok(), "the limit itself is taken");
    // A parent added after its child is fine: indices are kept.
    let mut b = SkeletonBuilder::new(root());
    b.add(2, BoneSpec::new("child"));
    b.add(0, BoneSpec::new("parent"));
    let s = b.build().unwrap();
    assert_eq!(s.bones()[1].parent, Some(2));
    assert_eq!(s.order(), &[0, 2, 1]);
}

/// A ball joint held at the triple's singularity (`ry` at 90°, where `rx` and `rz` turn
/// about one axis) still turns about the lost axis: the solver steps it as one rotation.
#[test]
fn a_ball_joint_at_gimbal_lock_turns_every_way() {
    let s = arm();
    let chain = Chain::from_names(&s, "wrist", "hand").unwrap();
    let wrist = &s.bones()[s.bone_index("wrist").unwrap()];
    let settings = IkSettings { pull: 0.0, max_iterations: 30, ..IkSettings::default() };
    let mut solver = IkSolver::new();
    let mut worst = 0;
    for k in 0..24 {
        // Goals: the wrist turned from the locked pose about random axes by up to 0.6 rad.
        let mut locked = vec![0.0; s.dof_count()];
        locked[wrist.dof_offset + 1] = std::f64::consts::FRAC_PI_2;
        let mut world = Vec::new();
        forward_kinematics(&s, &locked, &mut world);
        let f = k as f64;
        let axis = DVec3::new((f * 1.3).sin(), (f * 0.7).cos(), (f * 2.1).sin()).normalize();
        let turn = glam::DQuat::from_axis_angle(axis, 0.2 + 0.4 * (f * 0.37).sin().abs());
        let w = &world[wrist_index(&s)];
        let goal_rotation = glam::DQuat::from_mat3(&w.rotation) * turn;
        let tip = w.start
            + goal_rotation * (glam::DQuat::from_mat3(&w.rotation).inverse() * (world[chain.end].start - w.start));
        let target = Target::at(tip).with_orientation(goal_rotation);
        let mut pose = locked.clone();
        let status = solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap();
        assert!(status.converged, "goal {k}: {status:?}");
        worst = worst.max(status.iterations);
    }
    // (Angle by angle, the lost axis costs 7 iterations; as one rotation, 2.)
    assert!(worst <= 4, "a goal took {worst} iterations from the locked pose");
}

fn wrist_index(s: &Skeleton) -> usize {
    s.bone_index("wrist").unwrap()
}
