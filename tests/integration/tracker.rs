//! A chain followed frame after frame, without an App: warm start, skip, blend.

use bevy_acclaim_ik::kinematics::ik::{Chain, ChainTracker, IkError, IkSettings, IkSolver, Obstacle, Shape, Target};
use bevy_acclaim_ik::kinematics::{LoadOptions, Motion, Skeleton, forward_kinematics};
use glam::{DQuat, DVec3};

/// The mannequin with its walk, and the chain lowerback → rfingers.
fn walk() -> (Skeleton, Motion, Chain) {
    mannequin("walk.amc")
}

/// The mannequin with one of its motions, and the chain lowerback → rfingers.
fn mannequin(motion: &str) -> (Skeleton, Motion, Chain) {
    let amc = format!("assets/mannequin/{motion}");
    let (s, m) = crate::bench::asf_motion("assets/mannequin/mannequin.asf", &amc, &LoadOptions::default()).unwrap();
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    (s, m, chain)
}

/// In front of the right hand at frame 0, within reach.
fn reachable(s: &Skeleton, pose: &[f64]) -> Target {
    Target::at(hand(s, pose) + DVec3::new(0.0, 0.15, 0.2))
}

fn hand(s: &Skeleton, pose: &[f64]) -> DVec3 {
    let mut world = Vec::new();
    forward_kinematics(s, pose, &mut world);
    world[s.bone_index("rfingers").unwrap()].end
}

/// Five more still frames of `pose` for `target`: each skipped (no solve counted), the pose
/// left as `expected`.
fn assert_skipped(
    tracker: &mut ChainTracker,
    solver: &mut IkSolver,
    (s, chain): (&Skeleton, &Chain),
    (target, pose): (&Target, &[f64]),
    settings: &IkSettings,
    expected: &[f64],
) {
    let solves = tracker.solve_count();
    for _ in 0..5 {
        let mut p = pose.to_vec();
        tracker.solve(solver, s, chain, target, &mut p, &[], settings, 1.0).unwrap();
        assert_eq!(p, expected);
    }
    assert_eq!(tracker.solve_count(), solves);
}

/// Solves `pose` (a still frame) for `target` frame after frame until the tracker skips
/// (the pose has settled); the settled pose and the frames it took.
fn settle(
    tracker: &mut ChainTracker,
    solver: &mut IkSolver,
    (s, chain): (&Skeleton, &Chain),
    (target, pose, obstacles): (&Target, &[f64], &[Obstacle]),
    settings: &IkSettings,
) -> (Vec<f64>, u64) {
    for frame in 0..200 {
        let before = tracker.solve_count();
        let mut p = pose.to_vec();
        let status = tracker.solve(solver, s, chain, target, &mut p, obstacles, settings, 1.0).unwrap();
        assert!(status.converged, "frame {frame}: {status:?}");
        assert!((hand(s, &p) - target.position).length() <= settings.tolerance * (1.0 + 1e-9), "frame {frame}");
        if tracker.solve_count() == before {
            return (p, frame);
        }
    }
    panic!("still solving after 200 still frames");
}

#[test]
fn an_unchanged_problem_is_not_solved_again() {
    let (s, m, chain) = walk();
    let (mut tracker, mut solver, settings) = (ChainTracker::new(), IkSolver::new(), IkSettings::default());
    let target = reachable(&s, m.frame(0));
    // Solved until the pull has nothing more to do (see the next test), then skipped.
    let (first, _) = settle(&mut tracker, &mut solver, (&s, &chain), (&target, m.frame(0), &[]), &settings);
    let (solves, a) = (tracker.solve_count(), tracker.status());
    assert!(a.converged, "{a:?}");
    let mut again = m.frame(0).to_vec();
    let b = tracker.solve(&mut solver, &s, &chain, &target, &mut again, &[], &settings, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), solves, "skipped");
    assert_eq!(first, again, "the same answer");
    assert!(a.same_as(&b));
    // A dof the chain does not read (the left knee) changes nothing either.
    let knee = s.bones()[s.bone_index("ltibia").unwrap()].dof_offset;
    let mut other = m.frame(0).to_vec();
    other[knee] += 0.3;
    tracker.solve(&mut solver, &s, &chain, &target, &mut other, &[], &settings, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), solves, "a dof outside the chain's reads");
    // Each of these does: from a settled answer, one change, one solve (then settled again).
    let mut moved = m.frame(0).to_vec();
    let spine = chain.dofs[chain.dofs.len() - 1].index;
    moved[spine] += 0.01;
    let far = Target::at(target.position + DVec3::X * 0.01);
    let tighter = IkSettings { tolerance: settings.tolerance / 2.0, ..settings };
    let ball = [Obstacle {
        shape: Shape::Sphere { radius: 0.05 },
        center: DVec3::new(0.0, -5.0, 0.0),
        rotation: DQuat::IDENTITY,
    }];
    let changes: [(&str, &Target, &[Obstacle], &IkSettings); 4] = [
        ("the animation moved a chain dof", &target, &[], &settings),
        ("the target moved", &far, &[], &settings),
        ("the settings changed", &far, &[], &tighter),
        ("an obstacle appeared", &far, &ball, &tighter),
    ];
    for (why, goal, obstacles, settings) in changes {
        let before = tracker.solve_count();
        tracker.solve(&mut solver, &s, &chain, goal, &mut moved.clone(), obstacles, settings, 1.0).unwrap();
        assert_eq!(tracker.solve_count(), before + 1, "{why}");
        settle(&mut tracker, &mut solver, (&s, &chain), (goal, &moved, obstacles), settings);
    }
    let before = tracker.solve_count();
    tracker.reset();
    tracker.solve(&mut solver, &s, &chain, &far, &mut moved.clone(), &ball, &tighter, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), before + 1, "reset");
}

/// How far the spine (lower back to thorax) is from `start`: the sum of its dofs' changes.
fn spine_bend(s: &Skeleton, chain: &Chain, start: &[f64], pose: &[f64]) -> f64 {
    let spine = ["lowerback", "upperback", "thorax"].map(|n| s.bone_index(n).unwrap());
    chain.dofs.iter().filter(|d| spine.contains(&d.bone)).map(|d| (pose[d.index] - start[d.index]).abs()).sum()
}

#[test]
fn a_still_scene_settles_into_the_preferred_pose() {
    // The mannequin standing in its idle pose, reaching for reach_ball's ball.
    let (s, m, chain) = mannequin("idle.amc");
    let idle = m.frame(0).to_vec();
    let target = Target::at(DVec3::new(-0.45, 1.35, 0.35));
    // The iterations (a closed form lands where it lands: see the next test).
    let settings = IkSettings { closed_form_limbs: false, ..IkSettings::default() };
    let (mut tracker, mut solver) = (ChainTracker::new(), IkSolver::new());
    let mut cold = idle.clone();
    tracker.solve(&mut solver, &s, &chain, &target, &mut cold, &[], &settings, 1.0).unwrap();
    // The same frame again and again: each solve pulls the stiff spine back towards the
    // animation while the hand stays within tolerance, until there is nothing to gain.
    let (settled, frames) = settle(&mut tracker, &mut solver, (&s, &chain), (&target, &idle, &[]), &settings);
    let (bent, after) = (spine_bend(&s, &chain, &idle, &cold), spine_bend(&s, &chain, &idle, &settled));
    println!("spine bend {bent:.3} rad cold, {after:.3} rad after {frames} still frames");
    assert!(frames <= 30, "settled after {frames} frames");
    assert!(after < 0.5 * bent, "the spine bent {bent} cold and {after} settled");
    // The arm does the reaching: the spine moved far less than the chain as a whole.
    let all: f64 = chain.dofs.iter().map(|d| (settled[d.index] - idle[d.index]).abs()).sum();
    assert!(after < 0.05 * all, "spine {after} of {all}");
    // Settled: skipped from now on, the pose as it was.
    assert_skipped(&mut tracker, &mut solver, (&s, &chain), (&target, &idle), &settings, &settled);
}

#[test]
fn a_tracked_reach_in_closed_form_is_the_solve_from_the_animation_and_holds_still() {
    // The same scene with the defaults: the arm and the trunk's share set in closed form from
    // the animation, the pose a solve from it gives, with no iteration and nothing to settle.
    let (s, m, chain) = mannequin("idle.amc");
    let idle = m.frame(0).to_vec();
    let target = Target::at(DVec3::new(-0.45, 1.35, 0.35));
    let (mut tracker, mut solver, settings) = (ChainTracker::new(), IkSolver::new(), IkSettings::default());
    let mut tracked = idle.clone();
    let status = tracker.solve(&mut solver, &s, &chain, &target, &mut tracked, &[], &settings, 1.0).unwrap();
    assert!(status.converged && status.iterations == 0, "{status:?}");
    let mut once = idle.clone();
    IkSolver::new().solve(&s, &chain, &target, &mut once, &[], &settings).unwrap();
    assert_eq!(tracked, once);
    let bent = spine_bend(&s, &chain, &idle, &tracked);
    assert!(bent > 0.0, "the trunk took no share");
    // Still frames: skipped, the pose as it was.
    assert_skipped(&mut tracker, &mut solver, (&s, &chain), (&target, &idle), &settings, &tracked);
    // A target moving a little each frame: the closed form from the animation each frame,
    // no dof turning by more than a degree from one frame to the next.
    let mut last = tracked.clone();
    for f in 1..=60 {
        let a = f as f64 * 0.02;
        let moving = Target::at(target.position + DVec3::new(0.03 * a.sin(), 0.02 * a.cos() - 0.02, 0.0));
        let mut p = idle.clone();
        let status = tracker.solve(&mut solver, &s, &chain, &moving, &mut p, &[], &settings, 1.0).unwrap();
        assert!(status.converged && status.iterations == 0, "frame {f}: {status:?}");
        let step = chain.dofs.iter().map(|d| (p[d.index] - last[d.index]).abs()).fold(0.0, f64::max);
        assert!(step <= 1f64.to_radians(), "frame {f}: a dof turned {}°", step.to_degrees());
        last = p;
    }
}

#[test]
fn a_target_that_drags_the_arm_along_a_limit_stays_in_closed_form() {
    // The crowd's loop in front of the rest pose: where the arm slides along its upper
    // bone's limit, the closed form turns a dof up to 4.2° a frame while the ball moves
    // 0.37 cm. Each frame is the closed form from the animation (no iteration), whatever
    // came before, and no dof turns more than the target's move allows.
    let (s, _, chain) = mannequin("idle.amc");
    let rest = vec![0.0; s.dof_count()];
    let (mut tracker, mut solver, settings) = (ChainTracker::new(), IkSolver::new(), IkSettings::default());
    let ball = |f: usize| {
        let a = f as f64 / 60.0 * 1.5;
        DVec3::new(-0.56, 0.45, 0.22) + DVec3::new(0.14 * a.cos(), 0.11 * (0.7 * a).sin(), 0.14 * a.sin())
    };
    let (mut last, mut fastest) = (rest.clone(), 0.0f64);
    for f in 0..400 {
        let target = Target::at(ball(f));
        let mut p = rest.clone();
        let status = tracker.solve(&mut solver, &s, &chain, &target, &mut p, &[], &settings, 1.0).unwrap();
        assert!(status.converged && status.iterations == 0, "frame {f}: {status:?}");
        let mut once = rest.clone();
        IkSolver::new().solve(&s, &chain, &target, &mut once, &[], &settings).unwrap();
        assert_eq!(p, once, "frame {f}");
        if f > 0 {
            fastest = fastest.max(chain.dofs.iter().map(|d| (p[d.index] - last[d.index]).abs()).fold(0.0, f64::max));
        }
        last = p;
    }
    // (The slide is there: the old 1° would have sent it to the iterations. No pop: under
    // the bake's 5°.)
    assert!(fastest > 3f64.to_radians() && fastest < 5f64.to_radians(), "fastest {:.2}°", fastest.to_degrees());
}

/// `pose` solved by iterating (the closed form off) until it settles for `target`: a last
/// answer away from the closed form's.
fn off_the_closed_form(
    s: &Skeleton,
    chain: &Chain,
    target: &Target,
    pose: &[f64],
) -> (ChainTracker, IkSolver, Vec<f64>) {
    let (mut tracker, mut solver) = (ChainTracker::new(), IkSolver::new());
    let iterating = IkSettings { closed_form_limbs: false, ..IkSettings::default() };
    let (last, settled_in) = settle(&mut tracker, &mut solver, (s, chain), (target, pose, &[]), &iterating);
    assert!(settled_in < 100, "the iterations did not settle");
    (tracker, solver, last)
}

#[test]
fn without_a_pull_a_still_scene_off_the_closed_form_holds_still() {
    // Nothing pulls it towards the closed form: the still frames are skipped, not solved
    // again for ever.
    let (s, m, chain) = mannequin("idle.amc");
    let (target, idle) = (Target::at(DVec3::new(-0.45, 1.35, 0.35)), m.frame(0).to_vec());
    let (mut tracker, mut solver, _) = off_the_closed_form(&s, &chain, &target, &idle);
    let settings = IkSettings { pull: 0.0, ..IkSettings::default() };
    let (_, frames) = settle(&mut tracker, &mut solver, (&s, &chain), (&target, &idle, &[]), &settings);
    assert!(frames <= 2, "{frames} frames");
}

#[test]
fn a_moving_target_brings_the_arm_back_onto_the_closed_form_without_a_pop() {
    // Off the closed form, the target then moving: the gap is closed by the pull, a little
    // each frame, not jumped because the target moves.
    let (s, m, chain) = mannequin("idle.amc");
    let (start, rest) = (DVec3::new(-0.45, 1.35, 0.35), m.frame(0).to_vec());
    let (mut tracker, mut solver, mut last) = off_the_closed_form(&s, &chain, &Target::at(start), &rest);
    let settings = IkSettings::default();
    let (mut back, mut worst) = (None, 0.0f64);
    for f in 1..=300 {
        let a = f as f64 * 0.05;
        let target = Target::at(start + DVec3::new(0.04 * a.sin(), 0.03 * (1.0 - a.cos()), 0.0));
        let mut p = rest.clone();
        let status = tracker.solve(&mut solver, &s, &chain, &target, &mut p, &[], &settings, 1.0).unwrap();
        assert!(status.converged, "frame {f}: {status:?}");
        worst = worst.max(chain.dofs.iter().map(|d| (p[d.index] - last[d.index]).abs()).fold(0.0, f64::max));
        let mut once = rest.clone();
        IkSolver::new().solve(&s, &chain, &target, &mut once, &[], &settings).unwrap();
        if back.is_none() && status.iterations == 0 && p == once {
            back = Some(f);
        }
        last = p;
    }
    eprintln!("back in closed form at frame {back:?}, largest step {:.2}°", worst.to_degrees());
    // (Measured: back at frame 147, at most 0.90° a frame.)
    assert!(back.is_some_and(|f| f <= 250), "not back on the closed form: {back:?}");
    assert!(worst <= 2f64.to_radians(), "a dof turned {:.2}° in a frame", worst.to_degrees());
}

#[test]
fn a_tracked_reach_off_the_closed_form_comes_back_to_it_without_a_pop() {
    // Frames solved by iterating (the closed form off) leave the last answer away from the
    // closed form's; with it on again, each frame's iterations are pulled towards it, until
    // it is near enough to take. (Before, the tracker stayed off it for good.)
    let (s, m, chain) = mannequin("idle.amc");
    let idle = m.frame(0).to_vec();
    let target = Target::at(DVec3::new(-0.45, 1.35, 0.35));
    let (mut tracker, mut solver, mut last) = off_the_closed_form(&s, &chain, &target, &idle);
    let mut closed_form = idle.clone();
    IkSolver::new().solve(&s, &chain, &target, &mut closed_form, &[], &IkSettings::default()).unwrap();
    let gap = |p: &[f64]| chain.dofs.iter().map(|d| (p[d.index] - closed_form[d.index]).abs()).fold(0.0, f64::max);
    assert!(gap(&last) > 5f64.to_radians(), "the iterations' answer is the closed form's: no test");
    let settings = IkSettings::default();
    let (mut frames, mut worst) = (0, 0.0f64);
    while frames < 300 {
        frames += 1;
        let mut p = idle.clone();
        let status = tracker.solve(&mut solver, &s, &chain, &target, &mut p, &[], &settings, 1.0).unwrap();
        assert!(status.converged, "frame {frames}: {status:?}");
        worst = worst.max(chain.dofs.iter().map(|d| (p[d.index] - last[d.index]).abs()).fold(0.0, f64::max));
        last = p;
        if status.iterations == 0 && gap(&last) == 0.0 {
            break;
        }
    }
    eprintln!("back in closed form after {frames} frames, largest step {:.2}°", worst.to_degrees());
    assert_eq!(gap(&last), 0.0, "still {:.2}° from the closed form after {frames} frames", gap(&last).to_degrees());
    // (A glide: 42 frames, at most 1.45° a frame when measured.)
    assert!(frames <= 100 && worst <= 2f64.to_radians(), "a dof turned {:.2}° in a frame", worst.to_degrees());
    // Back, it holds still.
    assert_skipped(&mut tracker, &mut solver, (&s, &chain), (&target, &idle), &settings, &last);
}

#[test]
fn the_weight_blends_from_the_animation() {
    let (s, m, chain) = walk();
    let (mut solver, settings) = (IkSolver::new(), IkSettings::default());
    let anim = m.frame(0).to_vec();
    let target = reachable(&s, &anim);
    let mut full = anim.clone();
    ChainTracker::new().solve(&mut solver, &s, &chain, &target, &mut full, &[], &settings, 1.0).unwrap();
    assert!((hand(&s, &full) - target.position).length() <= settings.tolerance);
    let mut none = anim.clone();
    ChainTracker::new().solve(&mut solver, &s, &chain, &target, &mut none, &[], &settings, 0.0).unwrap();
    assert_eq!(none, anim, "weight 0 is the animation");
    let mut half = anim.clone();
    ChainTracker::new().solve(&mut solver, &s, &chain, &target, &mut half, &[], &settings, 0.5).unwrap();
    for d in &chain.dofs {
        let mid = (anim[d.index] + full[d.index]) / 2.0;
        assert!((half[d.index] - mid).abs() < 1e-12, "halfway: {} vs {mid}", half[d.index]);
    }
    for bad in [f64::NAN, -0.1, 1.5] {
        let mut p = anim.clone();
        assert!(
            ChainTracker::new().solve(&mut solver, &s, &chain, &target, &mut p, &[], &settings, bad).is_err(),
            "{bad}"
        );
        assert_eq!(p, anim, "a refused weight leaves the pose");
    }
}

#[test]
fn a_refused_solve_after_warm_frames_leaves_the_pose_as_it_came() {
    let (s, m, chain) = walk();
    let through = Chain::from_names(&s, "lfingers", "rfingers").unwrap();
    let (mut solver, settings) = (IkSolver::new(), IkSettings::default());
    for chain in [&chain, &through] {
        let mut tracker = ChainTracker::new();
        for f in 0..3 {
            let mut pose = m.frame(f).to_vec();
            let target = reachable(&s, m.frame(0));
            tracker.solve(&mut solver, &s, chain, &target, &mut pose, &[], &settings, 1.0).unwrap();
        }
        // The warm start moves the lowerback chain's dofs before the solver refuses (the chain
        // through the common ancestor starts from the animation).
        let anim = m.frame(3).to_vec();
        let mut pose = anim.clone();
        let nan = Target::at(DVec3::NAN);
        assert!(tracker.solve(&mut solver, &s, chain, &nan, &mut pose, &[], &settings, 1.0).is_err());
        assert_eq!(pose, anim);
        // A NaN in one of the chain's own dofs is named as a pose that is not finite.
        let mut broken = anim.clone();
        broken[chain.dofs[0].index] = f64::NAN;
        let mut pose = broken.clone();
        let target = reachable(&s, &anim);
        let refused = tracker.solve(&mut solver, &s, chain, &target, &mut pose, &[], &settings, 1.0);
        assert_eq!(refused.unwrap_err(), IkError::NonFinitePose);
        let bits = |p: &[f64]| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&pose), bits(&broken));
        let mut pose = anim.clone();
        // And the next good solve starts afresh from the animation.
        let target = reachable(&s, &anim);
        let status = tracker.solve(&mut solver, &s, chain, &target, &mut pose, &[], &settings, 1.0).unwrap();
        assert!(status.converged, "{status:?}");
    }
}

#[test]
fn each_frame_starts_from_the_last_answer() {
    let (s, m, chain) = walk();
    // (The iterations' warm start: a closed form would reach cold and warm alike.)
    let (mut solver, settings) = (IkSolver::new(), IkSettings { closed_form_limbs: false, ..IkSettings::default() });
    let target = reachable(&s, m.frame(0));
    let mut tracker = ChainTracker::new();
    let (mut warm_iterations, mut cold_iterations) = (0, 0);
    for f in 0..30 {
        let mut pose = m.frame(f).to_vec();
        let warm = tracker.solve(&mut solver, &s, &chain, &target, &mut pose, &[], &settings, 1.0).unwrap();
        let mut cold_pose = m.frame(f).to_vec();
        let cold =
            ChainTracker::new().solve(&mut solver, &s, &chain, &target, &mut cold_pose, &[], &settings, 1.0).unwrap();
        assert!(warm.converged && cold.converged, "frame {f}: {warm:?} {cold:?}");
        if f > 0 {
            warm_iterations += warm.iterations;
            cold_iterations += cold.iterations;
        }
    }
    assert!(warm_iterations * 2 <= cold_iterations, "warm {warm_iterations} vs cold {cold_iterations} iterations");
}

/// The walk in place (the root's horizontal translation held at frame 0), `laps` times.
fn walk_in_place(s: &Skeleton, m: &Motion, laps: usize) -> Vec<Vec<f64>> {
    let root = &s.bones()[0];
    let x = root.dofs.iter().position(|c| *c == bevy_acclaim_ik::kinematics::Channel::Tx).unwrap();
    let z = root.dofs.iter().position(|c| *c == bevy_acclaim_ik::kinematics::Channel::Tz).unwrap();
    let first = m.frame(0).to_vec();
    (0..laps * m.frame_count())
        .map(|f| {
            let mut p = m.frame(f % m.frame_count()).to_vec();
            p[root.dof_offset + x] = first[root.dof_offset + x];
            p[root.dof_offset + z] = first[root.dof_offset + z];
            p
        })
        .collect()
}

/// Follows a fixed target over the walk in place; returns the share of frames with the hand
/// on the target and the largest change of a chain dof from one frame to the next beyond
/// the animation's own (the animation held to the dof's limits, which the solve keeps).
fn follow(s: &Skeleton, m: &Motion, laps: usize, chain: &Chain, target: Target) -> (f64, f64) {
    let frames = walk_in_place(s, m, laps);
    let (mut tracker, mut solver, settings) = (ChainTracker::new(), IkSolver::new(), IkSettings::default());
    let mut on_target = 0;
    let mut last_offset: Option<Vec<f64>> = None;
    let mut worst = 0.0f64;
    for anim in &frames {
        let mut pose = anim.clone();
        let status = tracker.solve(&mut solver, s, chain, &target, &mut pose, &[], &settings, 1.0).unwrap();
        if status.converged && (hand(s, &pose) - target.position).length() <= settings.tolerance {
            on_target += 1;
        }
        let offset: Vec<f64> = chain
            .dofs
            .iter()
            .map(|d| {
                let b = &s.bones()[d.bone];
                pose[d.index] - b.limits[d.index - b.dof_offset].clamp(anim[d.index])
            })
            .collect();
        if let Some(last) = &last_offset {
            for (a, b) in offset.iter().zip(last) {
                worst = worst.max((a - b).abs());
            }
        }
        last_offset = Some(offset);
    }
    (on_target as f64 / frames.len() as f64, worst.to_degrees())
}

/// `follow`'s figures for `what`: on target in at least 99 % of the frames, and no frame
/// more than 5° beyond the animation.
fn holds_without_pops(what: &str, (share, worst): (f64, f64)) {
    println!(
        "{what}: hand on target in {:.1} % of frames; largest change beyond the animation {worst:.2}°",
        share * 100.0
    );
    assert!(share >= 0.99, "{what}: on target in {share}");
    assert!(worst <= 5.0, "{what}: a frame jumps {worst}° beyond the animation");
}

#[test]
fn a_fixed_target_over_the_walk_holds_the_hand_without_pops() {
    let (s, m, chain) = walk();
    let target = Target::at(hand(&s, m.frame(0)) + DVec3::new(0.0, 0.1, 0.25));
    // Twice round the looping walk, over its seam.
    holds_without_pops("mannequin", follow(&s, &m, 2, &chain, target));
}

#[test]
#[ignore = "needs ../shared (CMU 02)"]
fn a_fixed_target_over_a_cmu_walk_holds_the_hand_without_pops() {
    let (cmu_asf, cmu_amc) = ("../shared/acclaim/cmu/02/02.asf", "../shared/acclaim/cmu/02/02_01.amc");
    let (s, m) = crate::bench::asf_motion(cmu_asf, cmu_amc, &LoadOptions::default()).unwrap();
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    // Ahead of the first frame's hand (the walk heads along +z) and a little up.
    let target = Target::at(hand(&s, m.frame(0)) + DVec3::new(0.0, 3.0, 1.5));
    // Once: the capture does not loop.
    holds_without_pops("CMU 02_01", follow(&s, &m, 1, &chain, target));
}
