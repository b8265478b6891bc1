//! Whole-body goals on the mannequin (idle frame 0): a crouch to the floor on planted feet,
//! two hands from one spine, a head that looks, an elbow that points, an arm that starts
//! at the swivel model's pole.

use bevy_acclaim_ik::kinematics::ik::{Body, BodySolver, Goal, IkSettings};
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, Skeleton, forward_kinematics};
use glam::DVec3;

fn mannequin() -> (Skeleton, Vec<f64>, Vec<BoneWorld>) {
    let (skeleton, motion) = crate::bench::asf_motion(
        "assets/mannequin/mannequin.asf",
        "assets/mannequin/idle.amc",
        &LoadOptions::default(),
    )
    .unwrap();
    let pose = motion.frame(0).to_vec();
    let mut world = Vec::new();
    forward_kinematics(&skeleton, &pose, &mut world);
    (skeleton, pose, world)
}

fn bone(s: &Skeleton, name: &str) -> usize {
    s.bone_index(name).unwrap()
}

fn within_limits(s: &Skeleton, pose: &[f64]) -> bool {
    pose.iter().zip(s.limits()).all(|(v, l)| *v >= l.min - 1e-12 && *v <= l.max + 1e-12)
}

/// The right hand's goal and both feet pinned where they stand, with a free root.
fn standing(s: &Skeleton, w: &[BoneWorld], hand_at: DVec3) -> Body {
    let (l, r) = (bone(s, "lfoot"), bone(s, "rfoot"));
    let goals =
        vec![Goal::position(bone(s, "rfingers"), 0, hand_at), Goal::plant(l, w[l].end), Goal::plant(r, w[r].end)];
    Body::new(s, goals, true).unwrap()
}

#[test]
fn a_ball_on_the_floor_is_reached_by_crouching_on_planted_feet() {
    let (s, start, w) = mannequin();
    let ball = DVec3::new(-0.25, 0.08, 0.35);
    let body = standing(&s, &w, ball);
    let mut pose = start.clone();
    let status = BodySolver::new().solve(&s, &body, &mut pose, None, &[], &IkSettings::default()).unwrap();
    assert!(status.status.converged, "{status:?}");
    assert!(status.slip <= 1e-3, "the feet slid {} m", status.slip);
    assert!(within_limits(&s, &pose));
    let mut after = Vec::new();
    forward_kinematics(&s, &pose, &mut after);
    assert!((after[bone(&s, "rfingers")].end - ball).length() <= 1e-3);
    // As people reach the floor: the trunk bent forward, the knees bent, the pelvis down
    // by less than a squat's (people's median 0.14 m, knees 79°); the feet flat where they were.
    let drop = w[0].start.y - after[0].start.y;
    assert!((0.08..0.3).contains(&drop), "the pelvis dropped {drop} m");
    let up = |w: &[BoneWorld], b: &str| (w[bone(&s, b)].end - w[bone(&s, b)].start).normalize();
    let bent = up(&after, "thorax").angle_between(up(&w, "thorax")).to_degrees();
    assert!(bent > 30.0, "the trunk bent {bent}°");
    let knee = |b: &str| pose[s.bones()[bone(&s, b)].dof_offset].to_degrees();
    let flexion = knee("ltibia").max(knee("rtibia"));
    assert!((40.0..110.0).contains(&flexion), "the knees bent {flexion}° at most");
    for foot in ["lfoot", "rfoot"] {
        let b = bone(&s, foot);
        assert!((after[b].end - w[b].end).length() <= 1e-3, "{foot}'s ball moved");
        let heel = (after[b].start - w[b].start).length();
        assert!(heel <= 1e-3, "{foot}'s joint moved {heel} m");
    }
    // Without the free root, the same ball is out of reach of the back and arm.
    let fixed = Body::new(&s, vec![Goal::position(bone(&s, "rfingers"), 0, ball)], false).unwrap();
    let mut p = start.clone();
    let status = BodySolver::new().solve(&s, &fixed, &mut p, None, &[], &IkSettings::default()).unwrap();
    assert!(!status.status.converged && status.status.error > 0.1, "{status:?}");
}

#[test]
fn two_hands_from_one_spine_both_arrive() {
    let (s, start, w) = mannequin();
    let chest = w[bone(&s, "thorax")].end;
    let (a, b) = (chest + DVec3::new(-0.15, -0.05, 0.35), chest + DVec3::new(0.2, 0.05, 0.3));
    let spine = bone(&s, "lowerback");
    let goals = vec![Goal::position(bone(&s, "rfingers"), spine, a), Goal::position(bone(&s, "lfingers"), spine, b)];
    let body = Body::new(&s, goals, false).unwrap();
    let mut pose = start.clone();
    let mut solver = BodySolver::new();
    let status = solver.solve(&s, &body, &mut pose, None, &[], &IkSettings::default()).unwrap();
    assert!(status.status.converged, "{status:?}");
    assert!(solver.goal_errors().iter().all(|e| *e <= 1e-3), "{:?}", solver.goal_errors());
    let mut after = Vec::new();
    forward_kinematics(&s, &pose, &mut after);
    assert!((after[bone(&s, "rfingers")].end - a).length() <= 1e-3);
    assert!((after[bone(&s, "lfingers")].end - b).length() <= 1e-3);
    // The root and legs were not part of it.
    assert_eq!(pose[..6], start[..6]);
}

#[test]
fn the_head_looks_at_what_the_hand_reaches_for() {
    let (s, start, w) = mannequin();
    let head = bone(&s, "head");
    let ball = w[bone(&s, "rhumerus")].start + DVec3::new(-0.2, -0.3, 0.4);
    let mut body = standing(&s, &w, ball);
    let mut goals = body.goals().to_vec();
    goals.push(Goal::aim(head, bone(&s, "lowerneck"), DVec3::Z, ball));
    body = Body::new(&s, goals, true).unwrap();
    let mut solver = BodySolver::new();
    let mut pose = start.clone();
    let status = solver.solve(&s, &body, &mut pose, None, &[], &IkSettings::default()).unwrap();
    assert!(status.status.converged, "{status:?}");
    let mut after = Vec::new();
    forward_kinematics(&s, &pose, &mut after);
    let forward = after[head].rotation * DVec3::Z;
    let angle = forward.angle_between(ball - after[head].start);
    assert!(angle.to_degrees() < 2.0, "the head looks {}° off the ball", angle.to_degrees());
    assert!((solver.goal_errors()[3] - angle).abs() < 1e-9);
    assert!(within_limits(&s, &pose));
    // Behind the head is beyond the head's own limits (the neck and pelvis left out): the
    // hand still arrives, and the aim says how far off it is.
    let behind = after[head].start - DVec3::Z * 2.0;
    let goals = vec![
        Goal::position(bone(&s, "rfingers"), bone(&s, "rclavicle"), ball),
        Goal::aim(head, head, DVec3::Z, behind),
    ];
    let body = Body::new(&s, goals, false).unwrap();
    let mut p = start.clone();
    let status = solver.solve(&s, &body, &mut p, None, &[], &IkSettings::default()).unwrap();
    assert!(status.status.converged, "{status:?}");
    let (hand_error, aim_error) = (solver.goal_errors()[0], solver.goal_errors()[1]);
    assert!(hand_error <= 1e-3 && aim_error > 1.5 && aim_error < std::f64::consts::PI, "{hand_error} {aim_error}");
    assert!(within_limits(&s, &p));
}

#[test]
fn a_pole_swings_the_elbow_without_costing_the_reach() {
    let (s, start, w) = mannequin();
    let ball = w[bone(&s, "rhumerus")].start + DVec3::new(-0.25, -0.15, 0.35);
    let (hand, radius) = (bone(&s, "rfingers"), bone(&s, "rradius"));
    let spine = bone(&s, "rclavicle");
    // The elbow's height above the shoulder–wrist line, solved with a pole above or below.
    let elbow_height = |pole: Option<DVec3>| {
        let mut goals = vec![Goal::position(hand, spine, ball)];
        goals.extend(pole.map(|p| Goal::pole(radius, p)));
        let body = Body::new(&s, goals, false).unwrap();
        let mut pose = start.clone();
        let status = BodySolver::new().solve(&s, &body, &mut pose, None, &[], &IkSettings::default()).unwrap();
        assert!(status.status.converged, "{status:?}");
        let mut after = Vec::new();
        forward_kinematics(&s, &pose, &mut after);
        assert!((after[hand].end - ball).length() <= 1e-3);
        let (shoulder, elbow, wrist) = (after[radius - 1].start, after[radius].start, after[radius].end);
        let u = (wrist - shoulder).normalize();
        let off = (elbow - shoulder) - (elbow - shoulder).dot(u) * u;
        off.y / off.length()
    };
    let free = elbow_height(None);
    let up = elbow_height(Some(w[radius].start + DVec3::Y));
    let down = elbow_height(Some(w[radius].start - DVec3::Y * 2.0));
    assert!(up > free.max(0.5) && down < free.min(-0.5), "elbow direction: up {up}, free {free}, down {down}");
}

/// With the swivel model on (the default), a body's arm starts its solve swung to the
/// model's pole: its elbow ends nearer that pole than when it starts as the reach needs
/// least (the fixed pole, which a body does not swing to).
#[test]
fn an_arm_in_a_body_starts_at_the_swivel_models_pole() {
    use bevy_acclaim_ik::kinematics::ik::{ARM_SWIVEL, ArmSwivel, Chain};
    let (s, start, w) = mannequin();
    let (hand, radius, humerus) = (bone(&s, "rfingers"), bone(&s, "rradius"), bone(&s, "rhumerus"));
    let arm = Chain::from_names(&s, "rhumerus", "rradius").unwrap().arm.unwrap();
    let off_pole = |settings: &IkSettings| {
        let mut angles = Vec::new();
        for k in 0..12 {
            let t = f64::from(k);
            let ball = w[humerus].start + DVec3::new(-0.15 - 0.02 * t, -0.3 + 0.06 * t, 0.2 + 0.01 * t);
            let body = Body::new(&s, vec![Goal::position(hand, bone(&s, "rclavicle"), ball)], false).unwrap();
            let mut pose = start.clone();
            let status = BodySolver::new().solve(&s, &body, &mut pose, None, &[], settings).unwrap();
            assert!(status.status.converged, "{ball}: {status:?}");
            let mut after = Vec::new();
            forward_kinematics(&s, &pose, &mut after);
            // (The model sees the goal, the fingers' tip, as the wrist, and turns the arm
            // about the line to it.)
            let (shoulder, tip) = (after[humerus].start, after[hand].end);
            let line = (tip - shoulder).normalize();
            let off = |v: DVec3| (v - line * v.dot(line)).normalize();
            let pole = arm.pole_for(&after, tip, ArmSwivel::HUMAN);
            angles.push(off(after[radius].start - shoulder).angle_between(off(pole)));
        }
        crate::bench::median(&mut angles)
    };
    assert_eq!(IkSettings::default().arm_swivel, Some(ArmSwivel::HUMAN));
    let human = off_pole(&IkSettings::default());
    let fixed = off_pole(&IkSettings { arm_swivel: Some(ArmSwivel::Fixed(ARM_SWIVEL)), ..IkSettings::default() });
    println!(
        "the elbow a median {human:.3} rad off the model's pole (started at the fixed pole's least reach: {fixed:.3})"
    );
    assert!(human < 0.8 * fixed, "{human} rad off the model's pole, {fixed} without");
}

/// A CMU subject's skeleton in metres (`13.asf` at 0.0254 / 0.45), standing at `13_39`'s
/// first frame: 60 floor reaches of the right hand (0.05–0.25 m up, 0.15–0.6 m in front,
/// across 0.6 m) on planted feet with a free root. None of it set the body's stiffness (the
/// mannequin's reaches did); the people the figures come from are the (floor
/// deposits by people never seen: the pelvis down a median 0.14 m, the knees bent 79°).
#[test]
#[ignore = "needs ../shared (CMU subject 13)"]
fn a_cmu_skeleton_reaches_the_floor_as_people_do_trunk_and_knees_together() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/acclaim/cmu/13");
    let options = LoadOptions { scale: 0.0254 / 0.45, ..LoadOptions::default() };
    let (s, motion) =
        crate::bench::asf_motion(&format!("{root}/13.asf"), &format!("{root}/13_39.amc"), &options).unwrap();
    let start = motion.frame(0).to_vec();
    let mut w = Vec::new();
    forward_kinematics(&s, &start, &mut w);
    let mut body = standing(&s, &w, DVec3::ZERO);
    let mut solver = BodySolver::new();
    let (mut drops, mut knees) = (Vec::new(), Vec::new());
    let knee = |p: &[f64], b: &str| p[s.bones()[bone(&s, b)].dof_offset].to_degrees();
    for across in [-0.45, -0.3, -0.15, 0.0, 0.15] {
        for ahead in [0.15, 0.3, 0.45, 0.6] {
            for up in [0.05, 0.15, 0.25] {
                let ball = DVec3::new(w[0].start.x + across, up, w[0].start.z + ahead);
                body.set_task(0, bevy_acclaim_ik::kinematics::ik::Task::Position(ball));
                let mut pose = start.clone();
                let status = solver.solve(&s, &body, &mut pose, None, &[], &IkSettings::default()).unwrap();
                assert!(status.status.converged && status.slip <= 2e-3, "{ball}: {status:?}");
                drops.push(w[0].start.y - solver.world()[0].start.y);
                knees.push(0.5 * (knee(&pose, "ltibia") + knee(&pose, "rtibia")));
            }
        }
    }
    let (drop, flexion) = (crate::bench::median(&mut drops), crate::bench::median(&mut knees));
    assert!((drop - 0.14).abs() <= 0.10, "the pelvis dropped a median {drop} m");
    assert!((flexion - 79.0).abs() <= 20.0, "the knees bent a median {flexion}°");
}
