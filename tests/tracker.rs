//! A chain followed frame after frame, without an App: warm start, skip, blend.

use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
use bevy_acclaim_ik::kinematics::ik::{Chain, ChainTracker, IkSettings, IkSolver, Obstacle, Shape, Target};
use bevy_acclaim_ik::kinematics::{LoadOptions, Motion, Skeleton, forward_kinematics};
use glam::{DQuat, DVec3};

/// The mannequin with its walk, and the chain lowerback → rfingers.
fn walk() -> (Skeleton, Motion, Chain) {
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let o = LoadOptions::default();
    let s = Skeleton::from_asf(&asf, &o).unwrap();
    let m = Motion::from_amc(&amc, &s, &o);
    let chain = Chain::from_names(&s, "lowerback", "rfingers").unwrap();
    (s, m, chain)
}

/// In front of the right hand at frame 0, within reach.
fn reachable(s: &Skeleton, pose: &[f64]) -> Target {
    let mut world = Vec::new();
    forward_kinematics(s, pose, &mut world);
    let hand = world[s.bone_index("rfingers").unwrap()].end;
    Target::at(hand + DVec3::new(0.0, 0.15, 0.2))
}

fn hand(s: &Skeleton, pose: &[f64]) -> DVec3 {
    let mut world = Vec::new();
    forward_kinematics(s, pose, &mut world);
    world[s.bone_index("rfingers").unwrap()].end
}

#[test]
fn an_unchanged_problem_is_not_solved_again() {
    let (s, m, chain) = walk();
    let (mut tracker, mut solver, settings) = (ChainTracker::new(), IkSolver::new(), IkSettings::default());
    let target = reachable(&s, m.frame(0));
    let mut first = m.frame(0).to_vec();
    let a = tracker.solve(&mut solver, &s, &chain, &target, &mut first, &[], &settings, 1.0).unwrap();
    assert!(a.converged, "{a:?}");
    assert_eq!(tracker.solve_count(), 1);
    let mut again = m.frame(0).to_vec();
    let b = tracker.solve(&mut solver, &s, &chain, &target, &mut again, &[], &settings, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 1, "skipped");
    assert_eq!(first, again, "the same answer");
    assert!(a.same_as(&b));
    // A dof the chain does not read (the left knee) changes nothing either.
    let knee = s.bones()[s.bone_index("ltibia").unwrap()].dof_offset;
    let mut other = m.frame(0).to_vec();
    other[knee] += 0.3;
    tracker.solve(&mut solver, &s, &chain, &target, &mut other, &[], &settings, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 1, "a dof outside the chain's reads");
    // Each of these does.
    let mut moved = m.frame(0).to_vec();
    let spine = chain.dofs[chain.dofs.len() - 1].index;
    moved[spine] += 0.01;
    tracker.solve(&mut solver, &s, &chain, &target, &mut moved, &[], &settings, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 2, "the animation moved a chain dof");
    let far = Target::at(target.position + DVec3::X * 0.01);
    tracker.solve(&mut solver, &s, &chain, &far, &mut m.frame(0).to_vec(), &[], &settings, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 3, "the target moved");
    let tighter = IkSettings { tolerance: settings.tolerance / 2.0, ..settings };
    tracker.solve(&mut solver, &s, &chain, &far, &mut m.frame(0).to_vec(), &[], &tighter, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 4, "the settings changed");
    let ball = [Obstacle {
        shape: Shape::Sphere { radius: 0.05 },
        center: DVec3::new(0.0, -5.0, 0.0),
        rotation: DQuat::IDENTITY,
    }];
    tracker.solve(&mut solver, &s, &chain, &far, &mut m.frame(0).to_vec(), &ball, &tighter, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 5, "an obstacle appeared");
    tracker.reset();
    tracker.solve(&mut solver, &s, &chain, &far, &mut m.frame(0).to_vec(), &ball, &tighter, 1.0).unwrap();
    assert_eq!(tracker.solve_count(), 6, "reset");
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
fn each_frame_starts_from_the_last_answer() {
    let (s, m, chain) = walk();
    let (mut solver, settings) = (IkSolver::new(), IkSettings::default());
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
