//! Inverse kinematics through the public API: each test runs on the project's mannequin and,
//! ignored unless `../shared` is beside the repository, on CMU subject 02.

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::ik::{
    ARM_SWIVEL, ArmSwivel, Chain, IkError, IkSettings, IkSolver, Obstacle, StopReason, Target,
};
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, Motion, Skeleton, forward_kinematics};
use glam::{DQuat, DVec3};
use proptest::prelude::*;

use crate::random_acclaim;

fn load(asf: &str, amc: &str) -> (Skeleton, Motion) {
    load_bytes(&std::fs::read(asf).unwrap(), &std::fs::read(amc).unwrap())
}

fn load_bytes(asf: &[u8], amc: &[u8]) -> (Skeleton, Motion) {
    load_scaled(asf, amc, 1.0)
}

fn load_scaled(asf: &[u8], amc: &[u8], scale: f64) -> (Skeleton, Motion) {
    let a = parse_asf(asf).unwrap();
    let m = parse_amc(amc, &a).unwrap();
    let o = LoadOptions { scale, ..LoadOptions::default() };
    let s = skeleton_from_asf(&a, &o).unwrap();
    let motion = motion_from_amc(&m, &s, &o);
    (s, motion)
}

/// The mannequin standing (idle frame 0), at CMU 02's size: at scale 18 its femur is as
/// long as 02's, so the distances below mean the same on both skeletons.
fn mannequin() -> (Skeleton, Vec<f64>) {
    let (s, m) = mannequin_motion("idle");
    let p = m.frame(0).to_vec();
    (s, p)
}

/// The mannequin at [`MANNEQUIN_SCALE`] with one of its motions.
fn mannequin_motion(motion: &str) -> (Skeleton, Motion) {
    let asf = std::fs::read("assets/mannequin/mannequin.asf").unwrap();
    let amc = std::fs::read(format!("assets/mannequin/{motion}.amc")).unwrap();
    load_scaled(&asf, &amc, MANNEQUIN_SCALE)
}

const MANNEQUIN_SCALE: f64 = 18.0;

/// CMU subject 02, frame 0 of 02_01, read from `../shared`.
fn cmu() -> (Skeleton, Vec<f64>) {
    let (s, m) = load("../shared/acclaim/cmu/02/02.asf", "../shared/acclaim/cmu/02/02_01.amc");
    let p = m.frame(0).to_vec();
    (s, p)
}

/// Each named test body runs on the mannequin, and on CMU 02 where `../shared` is present.
macro_rules! on_both_skeletons {
    ($($name:ident),* $(,)?) => {
        mod mannequin {
            $(#[test] fn $name() { super::$name(super::mannequin()) })*
        }
        mod cmu_02 {
            $(#[test] #[ignore = "needs ../shared (CMU subject 02)"] fn $name() { super::$name(super::cmu()) })*
        }
    };
}

on_both_skeletons!(
    reachable_targets_converge_on_every_chain_kind,
    every_method_reaches,
    invalid_input_is_refused_and_pose_unchanged,
    unreachable_target_gets_as_close_as_the_chain_allows,
    obstacle_in_the_way_is_never_entered,
    stacked_hands_and_orientation,
    the_arm_swivel_turns_the_elbow_towards_its_pole,
    the_knee_swivel_turns_the_knee_where_the_feet_face,
);

/// The angle between the elbow's way off the shoulder–tip line and the pole `swivel` gives
/// it, seen along that line (a model seeing the tip from the shoulder of `start`, where the
/// solve began).
fn off_pole(s: &Skeleton, chain: &Chain, pose: &[f64], swivel: ArmSwivel, start: &[f64]) -> f64 {
    let arm = chain.arm.expect("an arm");
    let (w, from) = (world(s, pose), world(s, start));
    let shoulder = w[arm.upper].start;
    let tip = w[chain.end].end;
    let axis = (tip - shoulder).normalize();
    let off = |v: DVec3| (v - axis * v.dot(axis)).normalize();
    let seen = [from[s.bones()[arm.upper].parent.unwrap()].start, from[arm.upper].start];
    off(w[arm.lower].start - shoulder).angle_between(off(arm.pole_seen(&w, tip, swivel, Some(seen))))
}

/// With the arm's swivel on (the default), a reach still ends on its target and inside the
/// limits, with the elbow far nearer its pole than without; and the swivel itself, turned
/// on a solved pose, keeps the hand where it is and never turns the elbow away.
fn the_arm_swivel_turns_the_elbow_towards_its_pole((s, base): (Skeleton, Vec<f64>)) {
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let arm = chain.arm.expect("rhumerus and rradius are an arm");
    assert_eq!((s.bones()[arm.upper].name.as_str(), s.bones()[arm.lower].name.as_str()), ("rhumerus", "rradius"));
    let (off, on) = (IkSettings { arm_swivel: None, ..IkSettings::default() }, IkSettings::default());
    assert_eq!(on.arm_swivel, Some(ArmSwivel::HUMAN), "on by default");
    let mut rng = Lcg(11);
    let mut solver = IkSolver::new();
    let (mut without, mut with, mut scratch) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..60 {
        let target = Target::at(world(&s, &random_chain_pose(&s, &chain, &base, &mut rng))[chain.end].end);
        let (mut plain, mut turned) = (base.clone(), base.clone());
        let a = solver.solve(&s, &chain, &target, &mut plain, &[], &off).unwrap();
        let b = solver.solve(&s, &chain, &target, &mut turned, &[], &on).unwrap();
        if !(a.converged && b.converged) {
            continue;
        }
        let hand = |p: &[f64]| (world(&s, p)[chain.end].end - target.position).length();
        assert!(hand(&turned) <= on.tolerance * (1.0 + 1e-9), "the swivel moved the hand: {}", hand(&turned));
        assert_in_limits(&s, &chain, &turned);
        // The swivel alone, on the plain answer.
        let mut swivelled = plain.clone();
        arm.swivel(&s, &chain, &mut swivelled, ARM_SWIVEL, &mut scratch);
        assert!((hand(&swivelled) - hand(&plain)).abs() < 1e-9, "the turn moved the hand");
        assert_in_limits(&s, &chain, &swivelled);
        let fixed = ArmSwivel::Fixed(ARM_SWIVEL);
        let (before, after) =
            (off_pole(&s, &chain, &plain, fixed, &base), off_pole(&s, &chain, &swivelled, fixed, &base));
        assert!(after <= before + 1e-9, "the elbow turned away from its pole: {before} → {after}");
        without.push(off_pole(&s, &chain, &plain, ArmSwivel::HUMAN, &base));
        with.push(off_pole(&s, &chain, &turned, ArmSwivel::HUMAN, &base));
    }
    assert!(with.len() >= 50, "{} of 60 reached", with.len());
    let (m_without, m_with) = (crate::bench::median(&mut without), crate::bench::median(&mut with));
    assert!(
        m_with < 0.5 * m_without,
        "the elbow is a median {m_with} rad off its pole with the swivel, {m_without} without"
    );
}

/// Targets a limb can reach inside its limits (the tip of a random pose inside them) are
/// all reached: a limb alone is solved in closed form, and where that cannot keep inside
/// the limits the iterations take over (a stall against a limit restarts from other seeds).
/// Before the closed form, three of these 1,200 ended 1.2–1.5 mm short, the elbow or knee
/// all but straight, where the Jacobian is singular.
#[test]
fn limbs_reach_targets_inside_their_limits() {
    let (s, base) = mannequin();
    let mut solver = IkSolver::new();
    let mut missed = Vec::new();
    for (start, end) in [("rhumerus", "rradius"), ("lhumerus", "lradius"), ("rfemur", "rtibia"), ("lfemur", "ltibia")] {
        let chain = Chain::from_names(&s, start, end).unwrap();
        let mut rng = Lcg(5);
        for i in 0..300 {
            let target = Target::at(world(&s, &random_chain_pose(&s, &chain, &base, &mut rng))[chain.end].end);
            let mut pose = base.clone();
            let status = solver.solve(&s, &chain, &target, &mut pose, &[], &IkSettings::default()).unwrap();
            assert_in_limits(&s, &chain, &pose);
            if !status.converged {
                missed.push((start, i, status.reason, status.iterations, status.error));
            }
        }
    }
    assert!(missed.is_empty(), "{} of 1200 missed: {missed:?}", missed.len());
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A pose with the chain's dofs drawn inside their limits (±90° where unlimited).
fn random_chain_pose(s: &Skeleton, chain: &Chain, base: &[f64], rng: &mut Lcg) -> Vec<f64> {
    let mut p = base.to_vec();
    for d in &chain.dofs {
        let b = &s.bones()[d.bone];
        let l = b.limits[d.index - b.dof_offset];
        let (lo, hi) = (l.min.max(-1.5), l.max.min(1.5));
        p[d.index] = lo + (hi - lo) * rng.next();
    }
    p
}

fn world(s: &Skeleton, pose: &[f64]) -> Vec<BoneWorld> {
    let mut w = Vec::new();
    forward_kinematics(s, pose, &mut w);
    w
}

fn assert_in_limits(s: &Skeleton, chain: &Chain, pose: &[f64]) {
    for d in &chain.dofs {
        let b = &s.bones()[d.bone];
        let l = b.limits[d.index - b.dof_offset];
        assert!(l.min <= pose[d.index] && pose[d.index] <= l.max, "{} outside limits", b.name);
    }
    assert!(pose.iter().all(|v| v.is_finite()));
}

fn clearance(s: &Skeleton, pose: &[f64], obstacles: &[Obstacle]) -> f64 {
    let w = world(s, pose);
    let mut min = f64::INFINITY;
    for o in obstacles {
        for (b, bw) in s.bones().iter().zip(&w) {
            if b.length > 0.0 {
                min = min.min(o.segment_contact(bw.start, bw.end).distance);
            }
        }
    }
    min
}

fn reachable_targets_converge_on_every_chain_kind((s, base): (Skeleton, Vec<f64>)) {
    let settings = IkSettings::default();
    let mut solver = IkSolver::new();
    let mut rng = Lcg(11);
    for (start, end) in [
        ("lowerback", "rfingers"),
        ("lowerback", "lfingers"),
        ("lfingers", "rfingers"),
        ("lhipjoint", "ltoes"),
        ("root", "head"),
    ] {
        let chain = Chain::from_names(&s, start, end).unwrap();
        let mut converged = 0;
        let trials = 60;
        for _ in 0..trials {
            let goal_pose = random_chain_pose(&s, &chain, &base, &mut rng);
            let mut goal_world = world(&s, &goal_pose);
            if chain.anchored {
                // With the start bone held, the goal is where the end lands relative to it.
                let (w0, wg) = (world(&s, &base), goal_world.clone());
                let r = w0[chain.start].rotation * wg[chain.start].rotation.transpose();
                goal_world[chain.end].end = r * (wg[chain.end].end - wg[chain.start].start) + w0[chain.start].start;
            }
            let target = Target::at(goal_world[chain.end].end);
            let mut pose = base.clone();
            let before = world(&s, &base);
            let status = solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap();
            assert_in_limits(&s, &chain, &pose);
            let after = world(&s, &pose);
            assert!(((after[chain.end].end - target.position).length() - status.error).abs() < 1e-9);
            if !status.converged {
                println!("  miss: {status:?}");
            }
            if status.converged {
                converged += 1;
                assert_eq!(status.reason, StopReason::Converged);
                assert!(status.error <= settings.tolerance);
            }
            if chain.anchored {
                let (a, b) = (before[chain.start], after[chain.start]);
                assert!((a.start - b.start).length() < 1e-9, "{start}->{end}: start bone moved");
                assert!((a.rotation - b.rotation).abs().to_cols_array().iter().all(|d| *d < 1e-9));
            }
        }
        println!("{start} -> {end}: {converged}/{trials} converged");
        // Goals come from other poses, so a miss is a local minimum against the limits.
        assert!(converged * 100 >= trials * 95, "{start} -> {end}: {converged}/{trials}");
    }
}

fn every_method_reaches((s, base): (Skeleton, Vec<f64>)) {
    use bevy_acclaim_ik::kinematics::ik::IkMethod;
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let mut rng = Lcg(3);
    let goals: Vec<DVec3> =
        (0..30).map(|_| world(&s, &random_chain_pose(&s, &chain, &base, &mut rng))[chain.end].end).collect();
    for name in ["pinv", "dls", "sdls", "transpose"] {
        let method = IkMethod::from_name(name).unwrap();
        let settings = IkSettings { method, max_iterations: 1000, ..IkSettings::default() };
        let mut solver = IkSolver::new();
        let ok = goals
            .iter()
            .filter(|g| {
                let mut pose = base.clone();
                solver.solve(&s, &chain, &Target::at(**g), &mut pose, &[], &settings).unwrap().converged
            })
            .count();
        println!("{name}: {ok}/30");
        assert!(ok >= if name == "transpose" { 20 } else { 29 }, "{name}: {ok}/30");
    }
    // Adaptive DLS, and DLS without the clamping loop (dofs pinned at a limit stay in the
    // Jacobian, the step is clamped): both reach, inside the limits.
    let variants = [
        (
            "adaptive dls",
            IkSettings {
                method: IkMethod::DampedLeastSquares { damping: 0.01, adaptive: true },
                ..IkSettings::default()
            },
        ),
        ("dls without the clamping loop", IkSettings { clamping_loop: false, ..IkSettings::default() }),
    ];
    for (name, settings) in variants {
        let mut solver = IkSolver::new();
        let mut ok = 0;
        for g in &goals {
            let mut pose = base.clone();
            let status = solver.solve(&s, &chain, &Target::at(*g), &mut pose, &[], &settings).unwrap();
            assert_in_limits(&s, &chain, &pose);
            assert!(((world(&s, &pose)[chain.end].end - *g).length() - status.error).abs() < 1e-9);
            ok += status.converged as usize;
        }
        println!("{name}: {ok}/30");
        assert!(ok >= 27, "{name}: {ok}/30");
    }
}

fn invalid_input_is_refused_and_pose_unchanged((s, base): (Skeleton, Vec<f64>)) {
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let mut solver = IkSolver::new();
    let settings = IkSettings::default();
    for bad in [DVec3::new(f64::NAN, 0.0, 0.0), DVec3::new(0.0, f64::INFINITY, 0.0)] {
        let mut pose = base.clone();
        let e = solver.solve(&s, &chain, &Target::at(bad), &mut pose, &[], &settings).unwrap_err();
        assert_eq!(e, IkError::NonFiniteTarget);
        assert_eq!(pose, base);
    }
    let bad_box = Obstacle::cuboid(DVec3::ZERO, DVec3::splat(f64::NAN));
    let mut pose = base.clone();
    assert!(solver.solve(&s, &chain, &Target::at(DVec3::ONE), &mut pose, &[bad_box], &settings).is_err());
    assert_eq!(pose, base);
    // lhipjoint has no dofs.
    assert_eq!(Chain::from_names(&s, "lhipjoint", "lhipjoint").unwrap_err(), IkError::NoDofs);
    assert!(matches!(Chain::from_names(&s, "lowerback", "tail").unwrap_err(), IkError::UnknownBone(_)));
}

fn unreachable_target_gets_as_close_as_the_chain_allows((s, base): (Skeleton, Vec<f64>)) {
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let w0 = world(&s, &base);
    let shoulder = w0[s.bone_index("rhumerus").unwrap()].start;
    let target = shoulder + DVec3::new(-1.0, 0.3, 0.2).normalize() * chain.reach * 3.0;
    let mut pose = base.clone();
    let status =
        IkSolver::new().solve(&s, &chain, &Target::at(target), &mut pose, &[], &IkSettings::default()).unwrap();
    assert!(!status.converged);
    assert!(matches!(status.reason, StopReason::Stalled | StopReason::IterationCap));
    assert_in_limits(&s, &chain, &pose);
    // No random pose within the limits gets closer.
    let mut rng = Lcg(5);
    let best = (0..3000)
        .map(|_| (world(&s, &random_chain_pose(&s, &chain, &base, &mut rng))[chain.end].end - target).length())
        .fold(f64::INFINITY, f64::min);
    assert!(status.error <= best + 1e-6, "solver {} vs sampled {best}", status.error);
}

fn obstacle_in_the_way_is_never_entered((s, base): (Skeleton, Vec<f64>)) {
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let w0 = world(&s, &base);
    let hand = w0[chain.end].end;
    let mut rng = Lcg(9);
    let mut solver = IkSolver::new();
    let (mut runs, mut reached) = (0, 0);
    for i in 0..40 {
        let goal = world(&s, &random_chain_pose(&s, &chain, &base, &mut rng))[chain.end].end;
        let mid = hand.lerp(goal, 0.5);
        let size = chain.reach * 0.06;
        let obstacles = if i % 2 == 0 {
            vec![Obstacle::cuboid(mid, DVec3::splat(size))]
        } else {
            vec![Obstacle::sphere(mid, size)]
        };
        if clearance(&s, &base, &obstacles) <= 0.0 {
            continue;
        }
        runs += 1;
        let mut pose = base.clone();
        let status =
            solver.solve(&s, &chain, &Target::at(goal), &mut pose, &obstacles, &IkSettings::default()).unwrap();
        assert!(status.min_clearance >= -1e-4, "run {i}: {}", status.min_clearance);
        assert!(clearance(&s, &pose, &obstacles) >= -1e-4);
        assert_in_limits(&s, &chain, &pose);
        reached += status.converged as usize;
    }
    println!("{reached}/{runs} reached around the obstacle");
    assert!(runs >= 20);
    // Most goals are reached around the obstacle (34/37 on the mannequin, 36/37 on CMU 02).
    assert!(reached * 10 >= runs * 8, "only {reached}/{runs} reached around the obstacle");
    // A target inside the obstacle: the chain stops short.
    let blocked = Obstacle::sphere(w0[chain.end].end + DVec3::new(-3.0, 2.0, 1.0), 1.0);
    let mut pose = base.clone();
    let status =
        solver.solve(&s, &chain, &Target::at(blocked.center), &mut pose, &[blocked], &IkSettings::default()).unwrap();
    assert!(!status.converged);
    assert!(clearance(&s, &pose, &[blocked]) >= -1e-4);
}

fn stacked_hands_and_orientation((s, base): (Skeleton, Vec<f64>)) {
    let right = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    let left = Chain::from_names(&s, "lowerback", "lfingers").unwrap();
    let mut rng = Lcg(21);
    let mut solver = IkSolver::new();
    let mut ok = 0;
    for _ in 0..20 {
        // A pose moving both arms (and the shared spine) gives reachable pairs.
        let mut goal = random_chain_pose(&s, &right, &base, &mut rng);
        goal = random_chain_pose(&s, &left, &goal, &mut rng);
        let w = world(&s, &goal);
        let targets = [Target::at(w[right.end].end), Target { weight: 0.5, ..Target::at(w[left.end].end) }];
        let mut pose = base.clone();
        let st = solver
            .solve_stacked(&s, &[right.clone(), left.clone()], &targets, &mut pose, &[], &IkSettings::default())
            .unwrap();
        let after = world(&s, &pose);
        if st.converged {
            ok += 1;
            assert!((after[right.end].end - targets[0].position).length() <= 1e-3);
            assert!((after[left.end].end - targets[1].position).length() <= 1e-3);
        }
    }
    assert!(ok >= 18, "{ok}/20 stacked");
    // Position and orientation of the right hand.
    let mut ok = 0;
    for _ in 0..20 {
        let goal = random_chain_pose(&s, &right, &base, &mut rng);
        let w = world(&s, &goal);
        let hand = s.bone_index("rfingers").unwrap();
        let t = Target { orientation: Some(DQuat::from_mat3(&w[hand].rotation)), ..Target::at(w[hand].end) };
        let mut pose = base.clone();
        let st = solver.solve(&s, &right, &t, &mut pose, &[], &IkSettings::default()).unwrap();
        if st.converged {
            ok += 1;
            let r = world(&s, &pose)[hand].rotation;
            let q = DQuat::from_mat3(&r);
            assert!(q.angle_between(t.orientation.unwrap()) <= 1.1e-3);
        }
    }
    assert!(ok >= 17, "{ok}/20 with orientation");
}

fn weird_target() -> impl Strategy<Value = DVec3> {
    let coord = prop_oneof![
        -60.0..60.0f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-f64::INFINITY),
        Just(1e300),
        Just(-1e12),
        Just(0.0),
    ];
    (coord.clone(), coord.clone(), coord).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn any_target_keeps_the_pose_sane(
        target in weird_target(),
        on_joint in 0usize..40,
        skeleton in 0usize..4,
        seed in any::<u64>(),
        chain_pick in 0usize..5,
        with_obstacle in any::<bool>(),
    ) {
        let (s, m) = match skeleton {
            0 => mannequin_motion("idle"),
            1 => mannequin_motion("walk"),
            // Random skeletons of our own: any tree, axis order, dof subset and unit.
            _ => {
                let g = random_acclaim::generate(seed);
                load_bytes(g.asf.as_bytes(), g.amc.as_bytes())
            }
        };
        let base = m.frame(0).to_vec();
        let n = s.bones().len();
        let (a, b) = ((chain_pick * 7 + 3) % n, (chain_pick * 13 + on_joint) % n);
        let Ok(chain) = Chain::new(&s, a, b) else { return Ok(()) };
        let w0 = world(&s, &base);
        // Some targets sit exactly on a joint of the chain.
        let target = if on_joint < 8 { w0[chain.bones[on_joint % chain.bones.len()]].start } else { target };
        let obstacles = if with_obstacle {
            vec![Obstacle::sphere(w0[chain.end].end.lerp(w0[chain.start].start, 0.5) + DVec3::X * 2.0, 0.5)]
        } else {
            vec![]
        };
        // The solve starts by clamping the chain into its limits: that is the start pose.
        let mut clamped = base.clone();
        for d in &chain.dofs {
            let b = &s.bones()[d.bone];
            clamped[d.index] = b.limits[d.index - b.dof_offset].clamp(clamped[d.index]);
        }
        let start_clear = clearance(&s, &clamped, &obstacles) > 0.0;
        let mut pose = base.clone();
        match IkSolver::new().solve(&s, &chain, &Target::at(target), &mut pose, &obstacles, &IkSettings::default()) {
            Ok(status) => {
                prop_assert!(status.error.is_finite());
                assert_in_limits(&s, &chain, &pose);
                prop_assert!(world(&s, &pose).iter().all(|w| w.end.is_finite()));
                if start_clear && status.start_clearance > 0.0 {
                    prop_assert!(status.min_clearance >= -1e-4);
                    prop_assert!(clearance(&s, &pose, &obstacles) >= -1e-4);
                }
                prop_assert!(status.min_clearance >= status.start_clearance.min(0.0) - 1e-4);
            }
            Err(e) => {
                prop_assert!(!target.is_finite() || target.abs().max_element() > 1e100 || matches!(e, IkError::FixedRoot | IkError::NoDofs));
                prop_assert_eq!(&pose, &base);
            }
        }
    }
}

/// With the knee's swivel on (the default), a leg's reach still ends on its target and
/// inside the limits, with the knee far nearer where the feet face than without.
fn the_knee_swivel_turns_the_knee_where_the_feet_face((s, base): (Skeleton, Vec<f64>)) {
    let chain = Chain::from_names(&s, "lfemur", "ltoes").unwrap();
    let leg = chain.leg.expect("lfemur and ltibia are a leg");
    assert_eq!((s.bones()[leg.upper].name.as_str(), s.bones()[leg.lower].name.as_str()), ("lfemur", "ltibia"));
    let (off, on) = (IkSettings { knee_swivel: false, ..IkSettings::default() }, IkSettings::default());
    assert!(on.knee_swivel, "on by default");
    let off_pole = |p: &[f64]| {
        let w = world(&s, p);
        // Off the line from the hip to the ankle.
        let hip = w[leg.upper].start;
        let axis = (w[leg.lower].end - hip).normalize();
        let off = |v: DVec3| (v - axis * v.dot(axis)).normalize();
        off(w[leg.lower].start - hip).angle_between(off(leg.pole(&w, 0.0)))
    };
    let mut rng = Lcg(5);
    let mut solver = IkSolver::new();
    let (mut without, mut with) = (Vec::new(), Vec::new());
    // Foot placements: the toes moved about their place in the pose, up to a third of the
    // leg's length across the ground and a quarter up.
    let rest = world(&s, &base);
    let length = (rest[leg.upper].start - rest[chain.end].end).length();
    for _ in 0..60 {
        let mut at = |k: f64| (rng.next() * 2.0 - 1.0) * k * length;
        let shift = DVec3::new(at(0.33), at(0.125).abs(), at(0.33));
        let target = Target::at(rest[chain.end].end + shift);
        let (mut plain, mut turned) = (base.clone(), base.clone());
        let a = solver.solve(&s, &chain, &target, &mut plain, &[], &off).unwrap();
        let b = solver.solve(&s, &chain, &target, &mut turned, &[], &on).unwrap();
        if !(a.converged && b.converged) {
            continue;
        }
        let tip = (world(&s, &turned)[chain.end].end - target.position).length();
        assert!(tip <= on.tolerance * (1.0 + 1e-9), "the swivel moved the foot: {tip}");
        assert_in_limits(&s, &chain, &turned);
        without.push(off_pole(&plain));
        with.push(off_pole(&turned));
    }
    assert!(with.len() >= 40, "{} of 60 reached", with.len());
    let (m_without, m_with) = (crate::bench::median(&mut without), crate::bench::median(&mut with));
    println!("knee off its pole: median {m_with:.3} rad with the swivel, {m_without:.3} without");
    assert!(
        m_with < 0.5 * m_without,
        "the knee is a median {m_with} rad off its pole with the swivel, {m_without} without"
    );
}

/// A chain that is a limb alone (an upper bone with three rotation dofs, a hinge below) is
/// solved in closed form: no iteration, the end on the target to rounding, inside the
/// limits, and the elbow or knee at its pole wherever the limits leave it there.
#[test]
fn a_limb_alone_is_solved_in_closed_form() {
    let (s, base) = mannequin();
    let mut solver = IkSolver::new();
    let fixed = IkSettings { arm_swivel: Some(ArmSwivel::Fixed(ARM_SWIVEL)), ..IkSettings::default() };
    for settings in [IkSettings::default(), fixed] {
        let swivel = settings.arm_swivel.unwrap();
        for (start, end) in [("rhumerus", "rradius"), ("lfemur", "ltibia")] {
            let chain = Chain::from_names(&s, start, end).unwrap();
            let limb = chain.arm.or(chain.leg).expect("a limb");
            let mut rng = Lcg(9);
            let (mut closed, mut at_pole) = (0, 0);
            for _ in 0..200 {
                let target = Target::at(world(&s, &random_chain_pose(&s, &chain, &base, &mut rng))[chain.end].end);
                let mut pose = base.clone();
                let status = solver.solve(&s, &chain, &target, &mut pose, &[], &settings).unwrap();
                assert!(status.converged, "{start}: {status:?}");
                assert_in_limits(&s, &chain, &pose);
                let w = world(&s, &pose);
                assert!(((w[chain.end].end - target.position).length() - status.error).abs() < 1e-12);
                if status.iterations == 0 {
                    closed += 1;
                    assert!(status.error < 1e-9, "{start}: a closed form {} off", status.error);
                    let upper = w[limb.upper].start;
                    let line = (target.position - upper).normalize();
                    let off = |v: DVec3| (v - line * v.dot(line)).normalize();
                    let angle =
                        off(w[limb.lower].start - upper).angle_between(off(limb.pole_for(&w, target.position, swivel)));
                    at_pole += (angle < 1e-6) as usize;
                }
            }
            println!(
                "{start} ({swivel:?}): {closed} of 200 in closed form, {at_pole} with the middle joint at its pole"
            );
            assert!(closed >= 190, "{start}: {closed} of 200 in closed form");
            assert!(at_pole >= 100, "{start}: {at_pole} of {closed} at the pole");
        }
    }
}

/// One solver moving between limbs and skeletons solves each as a fresh solver does, bit
/// for bit: what it keeps of the last limb serves that limb of that skeleton only (here
/// an arm, a leg, and the arm of a copy whose bones' axis frames are turned, bone for bone
/// the same indices).
#[test]
fn a_solver_moving_between_limbs_solves_each_as_a_fresh_one() {
    let (s, base) = mannequin();
    let asf = std::fs::read_to_string("assets/mannequin/mannequin.asf").unwrap();
    let turned_asf = asf.replace("axis 0 0 0 XYZ", "axis 12 -25 40 XYZ");
    assert_ne!(turned_asf, asf);
    let amc = std::fs::read("assets/mannequin/idle.amc").unwrap();
    let (turned, motion) = load_scaled(turned_asf.as_bytes(), &amc, MANNEQUIN_SCALE);
    let turned_base = motion.frame(0).to_vec();
    let limbs = [
        (&s, &base, "rhumerus", "rradius"),
        (&s, &base, "lfemur", "ltibia"),
        (&turned, &turned_base, "rhumerus", "rradius"),
    ];
    let (mut shared, mut rng) = (IkSolver::new(), Lcg(5));
    for round in 0..90 {
        let (sk, start, upper, lower) = limbs[round % limbs.len()];
        let chain = Chain::from_names(sk, upper, lower).unwrap();
        let target = Target::at(world(sk, &random_chain_pose(sk, &chain, start, &mut rng))[chain.end].end);
        let (mut kept, mut fresh) = (start.clone(), start.clone());
        let settings = IkSettings::default();
        let a = shared.solve(sk, &chain, &target, &mut kept, &[], &settings).unwrap();
        let b = IkSolver::new().solve(sk, &chain, &target, &mut fresh, &[], &settings).unwrap();
        assert_eq!((a, &kept), (b, &fresh), "round {round}");
        assert!(a.converged && a.iterations == 0, "round {round}: {a:?}");
    }
}
