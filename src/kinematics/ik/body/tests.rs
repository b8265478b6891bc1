//! The body solver's Jacobian against central differences, and its ranks.

use super::solver::BodySolver;
use super::{Body, Goal, Task};
use crate::acclaim::{parse_asf, skeleton_from_asf};
use crate::kinematics::ik::{IkSettings, Obstacle};
use crate::kinematics::test_support::{Lcg, mannequin_idle as mannequin};
use crate::kinematics::{LoadOptions, Skeleton, forward_kinematics};
use glam::{DQuat, DVec3};

fn bone(s: &Skeleton, name: &str) -> usize {
    s.bone_index(name).unwrap()
}

/// The solver's Jacobian of `body` at `pose` (unweighted, goal-major) and the same by
/// central differences of the weighted errors (`d(err)/dθ = −J·weight`).
fn columns(s: &Skeleton, body: &Body, pose: &[f64]) -> (Vec<DVec3>, Vec<DVec3>) {
    let mut solver = BodySolver::new();
    let settings = IkSettings { max_iterations: 0, ..Default::default() };
    solver.solve(s, body, &mut pose.to_vec(), None, &[], &settings).unwrap();
    solver.fk(s, pose);
    solver.evaluate(body);
    solver.jacobian(s, body);
    let (n, h) = (body.dofs().len(), 1e-6);
    let jac = solver.jac.clone();
    let mut numeric = vec![DVec3::ZERO; jac.len()];
    for (k, d) in body.dofs().iter().enumerate() {
        let mut at = |v: f64| {
            let mut p = pose.to_vec();
            p[d.index] += v;
            solver.fk(s, &p);
            solver.evaluate(body);
            solver.err.clone()
        };
        let (plus, minus) = (at(h), at(-h));
        for g in 0..body.goals().len() {
            numeric[g * n + k] = -(plus[g] - minus[g]) / (2.0 * h);
        }
    }
    (jac, numeric)
}

/// `m` turned by 0.01 rad.
fn turned(m: glam::DMat3) -> DQuat {
    DQuat::from_rotation_y(0.01) * DQuat::from_mat3(&m)
}

/// Every kind of goal, a free root, and targets a little off the current pose (so the
/// aim's and the pole's linear models hold).
fn all_goals(s: &Skeleton, pose: &[f64]) -> Body {
    let mut w = Vec::new();
    forward_kinematics(s, pose, &mut w);
    let (hand, head, radius, foot) = (bone(s, "rfingers"), bone(s, "head"), bone(s, "rradius"), bone(s, "lfoot"));
    let forward = w[head].rotation * DVec3::Z;
    let look = w[head].start + (forward + DVec3::new(0.005, -0.0025, 0.0)) * 2.0;
    // Beside the elbow, a few degrees round the arm's line from where it is.
    let (shoulder, wrist) = (w[bone(s, "rhumerus")].start, w[radius].end);
    let line = (wrist - shoulder).normalize();
    let elbow_side = shoulder + DQuat::from_axis_angle(line, 0.005) * (w[radius].start - shoulder) * 1.5;
    let goals = vec![
        Goal::position(hand, bone(s, "lowerback"), w[hand].end + DVec3::new(0.1, 0.2, 0.3)),
        Goal::pin(foot, w[foot].end + DVec3::new(0.0, 0.0, 0.01)),
        Goal::orientation(bone(s, "lhand"), bone(s, "lhumerus"), turned(w[bone(s, "lhand")].rotation)).with_weight(0.5),
        Goal::aim(head, bone(s, "lowerneck"), DVec3::Z, look),
        Goal::pole(radius, elbow_side).with_weight(2.0),
    ];
    Body::new(s, goals, true).unwrap()
}

/// The mannequin's idle pose and its placement.
fn placed() -> (Skeleton, Vec<f64>, Vec<crate::kinematics::BoneWorld>) {
    let (s, pose) = mannequin();
    let mut w = Vec::new();
    forward_kinematics(&s, &pose, &mut w);
    (s, pose, w)
}
#[test]
fn jacobian_columns_match_central_differences() {
    let (s, mut pose) = mannequin();
    // Off the rest of the idle pose, so no joint sits at a special angle.
    for (i, v) in pose.iter_mut().enumerate() {
        *v += 0.05 * ((i * 7 % 11) as f64 / 11.0 - 0.5);
    }
    let body = all_goals(&s, &pose);
    let (jac, numeric) = columns(&s, &body, &pose);
    let n = body.dofs().len();
    let mut worst = [0.0f64; 5];
    for k in 0..n {
        for g in 0..body.goals().len() {
            let analytic = jac[g * n + k] * body.goals()[g].weight;
            if !body.moves(g, k) {
                assert_eq!(analytic, DVec3::ZERO, "goal {g} has a column for dof {k}, which does not move it");
                continue;
            }
            worst[g] = worst[g].max((numeric[g * n + k] - analytic).length());
        }
    }
    // Positions and pins exactly (to the differences' rounding); the orientation, the aim
    // and the pole to their linear models, about their errors of 0.005 to 0.01 rad.
    assert!(worst[0] < 1e-7 && worst[1] < 1e-7, "{worst:?}");
    assert!(worst[2] < 5e-3 && worst[3] < 1e-2 && worst[4] < 2e-2, "{worst:?}");
    // Every goal has columns, and the root's translation moves the hand but not its turn.
    let t = body.dofs().iter().position(|d| d.translation == Some(1)).unwrap();
    assert_eq!(jac[t], DVec3::Y);
    assert_eq!(jac[2 * n + t], DVec3::ZERO);
}

#[test]
fn pins_hold_while_the_hand_over_reaches() {
    let (s, pose, w) = placed();
    let (hand, l, r) = (bone(&s, "rfingers"), bone(&s, "lfoot"), bone(&s, "rfoot"));
    let goals = vec![
        Goal::position(hand, 0, w[hand].end + DVec3::new(-3.0, 0.5, 2.0)),
        Goal::pin(l, w[l].end),
        Goal::pin(r, w[r].end),
    ];
    let body = Body::new(&s, goals, true).unwrap();
    let mut p = pose.clone();
    let status = BodySolver::new().solve(&s, &body, &mut p, None, &[], &IkSettings::default()).unwrap();
    assert!(!status.status.converged, "3 m away is out of reach");
    assert!(status.slip <= 1e-3, "the feet slid {} m", status.slip);
    let mut after = Vec::new();
    forward_kinematics(&s, &p, &mut after);
    let before = (w[hand].end - body.goals()[0].task.point().unwrap()).length();
    let now = (after[hand].end - body.goals()[0].task.point().unwrap()).length();
    assert!(now < before - 0.3, "the hand came {} m closer", before - now);
}

#[test]
fn a_planted_foot_moved_keeps_its_turn_and_its_joint_is_not_a_goal_of_its_own() {
    let (s, pose, w) = placed();
    let (l, r) = (bone(&s, "lfoot"), bone(&s, "rfoot"));
    let step = DVec3::new(0.05, 0.0, 0.1);
    let planted = |plant: bool| {
        let hold = |b: usize, at: DVec3| if plant { Goal::plant(b, at) } else { Goal::pin(b, at) };
        let body = Body::new(&s, vec![hold(l, w[l].end + step), hold(r, w[r].end)], true).unwrap();
        let mut p = pose.clone();
        let mut solver = BodySolver::new();
        let status = solver.solve(&s, &body, &mut p, None, &[], &IkSettings::default()).unwrap();
        assert!(status.status.converged, "{status:?}");
        assert_eq!((body.goals().len(), solver.goal_errors().len()), (2, 2));
        let mut after = Vec::new();
        forward_kinematics(&s, &p, &mut after);
        (after[l].start - w[l].start - step).length().max((after[r].start - w[r].start).length())
    };
    // A plant carries the foot's joint with its tip; a pin lets the foot turn on its tip.
    assert!(planted(true) <= 1e-3, "a planted foot's joint is {} m off", planted(true));
    assert!(planted(false) > 2e-3, "a pinned foot's joint stayed within {} m", planted(false));
    let mut body = Body::new(&s, vec![Goal::plant(l, w[l].end)], true).unwrap();
    body.set_weight(0, 0.5);
    assert!(body.goals.iter().all(|g| g.weight == 0.5), "the joint's hold weighs as its plant");
    // A plant made a position goal holds its joint no longer: it solves as a position goal.
    let goal = |task: Task| {
        let mut body = Body::new(&s, vec![Goal::plant(l, w[l].end), Goal::pin(r, w[r].end)], true).unwrap();
        body.set_task(0, task);
        let mut p = pose.clone();
        let status = BodySolver::new().solve(&s, &body, &mut p, None, &[], &IkSettings::default()).unwrap();
        (status.status.converged, p)
    };
    let position = Task::Position(w[l].end + DVec3::new(0.0, 0.15, 0.1));
    let (made, p) = goal(position);
    let body = Body::new(&s, vec![Goal { from: 0, ..Goal::position(l, 0, DVec3::ZERO) }, Goal::pin(r, w[r].end)], true);
    let mut body = body.unwrap();
    body.set_task(0, position);
    let mut q = pose.clone();
    let status = BodySolver::new().solve(&s, &body, &mut q, None, &[], &IkSettings::default()).unwrap();
    assert!(made && status.status.converged);
    let gap = p.iter().zip(&q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(gap < 1e-9, "a plant made a position goal solves {gap} rad from a position goal");
}

#[test]
fn a_plants_error_is_its_tips_or_its_joints_the_larger() {
    let (s, pose, w) = placed();
    let (l, shin) = (bone(&s, "lfoot"), bone(&s, "ltibia"));
    // The joint held where the preferred pose (the knee bent more) has it from the tip, by
    // the foot's own dofs, which cannot move it: its error shows in the plant's.
    let mut preferred = pose.clone();
    preferred[s.bones()[shin].dof_offset] += 0.4;
    let mut pw = Vec::new();
    forward_kinematics(&s, &preferred, &mut pw);
    let body = Body::new(&s, vec![Goal { from: l, ..Goal::plant(l, w[l].end) }], false).unwrap();
    let mut p = pose.clone();
    let mut solver = BodySolver::new();
    let status = solver.solve(&s, &body, &mut p, Some(&preferred), &[], &IkSettings::default()).unwrap();
    let mut after = Vec::new();
    forward_kinematics(&s, &p, &mut after);
    let joint = (w[l].end + (pw[l].start - pw[l].end) - after[l].start).length();
    let tip = (w[l].end - after[l].end).length();
    assert!(joint > 0.01, "the joint is {joint} m off");
    assert_eq!(solver.goal_errors().len(), 1);
    assert!(
        (solver.goal_errors()[0] - joint.max(tip)).abs() < 1e-9,
        "{:?}, joint {joint}, tip {tip}",
        solver.goal_errors()
    );
    assert!((status.slip - joint.max(tip)).abs() < 1e-9, "{status:?}");
}

#[test]
fn a_planted_foot_of_no_length_holds_its_toes_joint() {
    use crate::kinematics::{BoneSpec, SkeletonBuilder};
    use glam::DMat3;
    // A glTF rig's leg: ball joints, each bone ending where it starts.
    let mut builder = SkeletonBuilder::new(BoneSpec::new("root"));
    let thigh = builder.add(0, BoneSpec::ball("thigh", DVec3::new(0.1, 1.0, 0.0), DMat3::IDENTITY));
    let shin = builder.add(thigh, BoneSpec::ball("shin", DVec3::new(0.0, -0.5, 0.02), DMat3::IDENTITY));
    let foot = builder.add(shin, BoneSpec::ball("foot", DVec3::new(0.0, -0.5, -0.02), DMat3::IDENTITY));
    let toes = builder.add(foot, BoneSpec::new("toes").with_offset(DVec3::new(0.0, -0.05, 0.15)));
    let s = builder.build().unwrap();
    let pose = vec![0.0; s.dof_count()];
    let mut w = Vec::new();
    forward_kinematics(&s, &pose, &mut w);
    assert_eq!(w[foot].start, w[foot].end, "a bone of no length");
    let step = DVec3::new(0.03, 0.05, 0.04);
    let toes_off = |plant: bool| {
        let goal = if plant { Goal::plant(foot, w[foot].end + step) } else { Goal::pin(foot, w[foot].end + step) };
        let body = Body::new(&s, vec![goal], false).unwrap();
        let mut p = pose.clone();
        let status = BodySolver::new().solve(&s, &body, &mut p, None, &[], &IkSettings::default()).unwrap();
        assert!(status.status.converged, "{status:?}");
        let mut after = Vec::new();
        forward_kinematics(&s, &p, &mut after);
        (after[toes].start - w[toes].start - step).length()
    };
    assert!(toes_off(true) <= 1e-3, "a planted foot's toes are {} m off", toes_off(true));
    assert!(toes_off(false) > 2e-3, "a pinned foot's toes stayed within {} m", toes_off(false));
}

#[test]
fn bad_bodies_are_refused() {
    let (s, pose) = mannequin();
    let (hand, foot) = (bone(&s, "rfingers"), bone(&s, "lfoot"));
    let err = |goals: Vec<Goal>| Body::new(&s, goals, false).unwrap_err().to_string();
    assert!(err(vec![Goal::position(hand, foot, DVec3::ZERO)]).contains("ancestor"));
    assert!(err(vec![Goal::pole(0, DVec3::ZERO)]).contains("parent"));
    assert!(err(vec![Goal::position(hand, 0, DVec3::ZERO).with_weight(-1.0)]).contains("not finite"));
    // A root without free dofs has none to hold a pin on a bone without rotations.
    assert!(err(vec![Goal::pin(bone(&s, "lhipjoint"), DVec3::ZERO)]).contains("no rotational dofs"));
    let mut body = Body::new(&s, vec![Goal::position(hand, 0, DVec3::ZERO)], false).unwrap();
    body.set_task(0, Task::Position(DVec3::NAN));
    let mut p = pose.clone();
    let mut solver = BodySolver::new();
    assert!(solver.solve(&s, &body, &mut p, None, &[], &IkSettings::default()).is_err());
    assert_eq!(p, pose, "a refused solve leaves the pose alone");
    let other = skeleton_from_asf(
        &parse_asf(include_bytes!("../../../../assets/mannequin/mannequin.asf")).unwrap(),
        &LoadOptions { scale: 2.0, ..Default::default() },
    )
    .unwrap();
    body.set_task(0, Task::Position(DVec3::ZERO));
    assert!(solver.solve(&other, &body, &mut p, None, &[], &IkSettings::default()).is_err(), "another skeleton");
}

#[test]
fn a_rigs_free_root_is_its_hips_and_moves_along_their_frame() {
    use crate::kinematics::{BoneSpec, Channel, SkeletonBuilder};
    use glam::DMat3;
    // A glTF-like rig: a dof-less root, hips with a translation and a ball under a turned
    // frame, and two legs.
    let turned = DMat3::from_quat(DQuat::from_rotation_z(0.4) * DQuat::from_rotation_x(0.3));
    let dofs = [Channel::Tx, Channel::Ty, Channel::Tz, Channel::Rx, Channel::Ry, Channel::Rz];
    let mut b = SkeletonBuilder::new(BoneSpec::new("(rig)").with_rest(turned));
    let hips = b.add(0, BoneSpec::ball("hips", DVec3::new(0.0, 1.0, 0.0), turned).with_dofs(&dofs));
    let mut tips = Vec::new();
    for (side, x) in [("l", 0.1), ("r", -0.1)] {
        // (Every joint translates too, as a glTF rig's do; only the free root's are dofs.)
        let ball = |name: String, at: DVec3, rest: DMat3| BoneSpec::ball(name, at, rest).with_dofs(&dofs);
        let thigh = b.add(hips, ball(format!("{side}thigh"), DVec3::new(x, -0.1, 0.0), turned));
        let shin = b.add(thigh, ball(format!("{side}shin"), DVec3::new(0.0, -0.45, 0.0), DMat3::IDENTITY));
        let foot = ball(format!("{side}foot"), DVec3::new(0.0, -0.45, 0.05), turned.transpose());
        tips.push(b.add(shin, foot));
    }
    let s = b.build().unwrap();
    let pose: Vec<f64> = (0..s.dof_count()).map(|i| 0.05 * ((i * 5 % 7) as f64 - 3.0)).collect();
    let goals = vec![Goal::position(tips[0], hips, DVec3::new(0.2, 0.1, 0.3)), Goal::pin(tips[1], DVec3::ZERO)];
    let body = Body::new(&s, goals, true).unwrap();
    assert_eq!(body.free_bone(), Some(hips));
    assert_eq!(body.dofs().iter().filter(|d| d.translation.is_some()).count(), 3);
    let (jac, numeric) = columns(&s, &body, &pose);
    let n = body.dofs().len();
    for (k, d) in body.dofs().iter().enumerate() {
        for g in 0..2 {
            let (numeric, analytic) = (numeric[g * n + k], jac[g * n + k]);
            assert!((numeric - analytic).length() < 1e-7, "goal {g} dof {}: {numeric} vs {analytic}", d.index);
        }
    }
}

/// A hand sent beyond what the arm alone reaches bends the spine, unless the spine is
/// locked (stiffness 1): then it stays as it was, however the stiffness relaxes.
#[test]
fn a_locked_spine_stays_put_for_a_far_reach() {
    let (s, pose) = mannequin();
    let mut world = Vec::new();
    forward_kinematics(&s, &pose, &mut world);
    let hand = bone(&s, "rfingers");
    let far = world[hand].end + DVec3::new(0.0, 0.1, 0.45);
    let goals = vec![Goal::position(hand, bone(&s, "lowerback"), far)];
    let spine = ["lowerback", "upperback", "thorax"];
    let moved = |body: &Body| {
        let mut p = pose.clone();
        BodySolver::new().solve(&s, body, &mut p, None, &[], &IkSettings::default()).unwrap();
        spine
            .iter()
            .map(|b| {
                let b = &s.bones()[bone(&s, b)];
                (b.dof_offset..b.dof_offset + b.dofs.len()).map(|i| (p[i] - pose[i]).abs()).sum::<f64>()
            })
            .sum::<f64>()
    };
    let free = Body::new(&s, goals.clone(), false).unwrap();
    let locked = spine.iter().fold(Body::new(&s, goals, false).unwrap(), |b, n| b.with_stiffness(&s, n, 1.0).unwrap());
    assert!(moved(&free) > 1e-3, "the far reach bends the spine: {}", moved(&free));
    assert_eq!(moved(&locked), 0.0, "a locked spine stays put");
}

/// A cold solve starts the hand's arm in closed form: the same goals met in fewer
/// iterations, for targets the arm reaches alone and for ones the body must lean to.
#[test]
fn a_cold_solve_starts_the_arm_in_closed_form() {
    let (s, pose, w) = placed();
    let (hand, l, r) = (bone(&s, "rfingers"), bone(&s, "lfoot"), bone(&s, "rfoot"));
    let (humerus, radius) = (bone(&s, "rhumerus"), bone(&s, "rradius"));
    let mut rng = Lcg(3);
    let (mut seeded, mut plain, mut arm_alone) = (0, 0, 0);
    for n in 0..24 {
        // The hand where an arm pose inside the limits puts it, and further out for every other.
        let mut aim = pose.clone();
        for b in [humerus, radius] {
            let bone = &s.bones()[b];
            for (k, l) in bone.limits.iter().enumerate() {
                aim[bone.dof_offset + k] = rng.inside(*l);
            }
        }
        let mut at = Vec::new();
        forward_kinematics(&s, &aim, &mut at);
        let out = if n % 2 == 0 { 0.0 } else { 0.3 };
        let target = at[hand].end + (at[hand].end - w[humerus].start).normalize() * out;
        let goals = vec![Goal::position(hand, 0, target), Goal::pin(l, w[l].end), Goal::pin(r, w[r].end)];
        let body = Body::new(&s, goals, true).unwrap();
        let solve = |closed_form_limbs| {
            let settings = IkSettings { closed_form_limbs, ..Default::default() };
            BodySolver::new().solve(&s, &body, &mut pose.clone(), None, &[], &settings).unwrap()
        };
        let (with, without) = (solve(true), solve(false));
        // (A few of those further out are out of reach either way.)
        if !without.status.converged {
            continue;
        }
        assert!(with.status.converged && with.slip <= 1e-3, "{n}: {with:?}");
        seeded += with.status.iterations;
        plain += without.status.iterations;
        // (Two: the reach, then the step towards the pose it started from.)
        arm_alone += usize::from(out == 0.0 && with.status.iterations <= 2);
    }
    assert!(seeded * 10 < plain * 8, "{seeded} iterations with the closed form, {plain} without");
    assert!(arm_alone >= 6, "only {arm_alone} of 12 targets the arm reaches alone took at most two iterations");
}

/// The closed-form start leaves a locked limb alone, and a solve with obstacles as it
/// would be without it.
#[test]
fn the_closed_form_start_keeps_locked_dofs_and_obstacles_out() {
    let (s, pose, w) = placed();
    let (hand, l, r) = (bone(&s, "rfingers"), bone(&s, "lfoot"), bone(&s, "rfoot"));
    let target = w[hand].end + DVec3::new(0.1, 0.2, 0.15);
    let goals = vec![Goal::position(hand, 0, target), Goal::pin(l, w[l].end), Goal::pin(r, w[r].end)];
    let solve = |body: &Body, obstacles: &[Obstacle], closed_form_limbs| {
        let settings = IkSettings { closed_form_limbs, ..Default::default() };
        let mut p = pose.clone();
        let status = BodySolver::new().solve(&s, body, &mut p, None, obstacles, &settings).unwrap();
        (p, status)
    };
    // (Free, the arm reaches this target in closed form, and the solve differs.)
    let free = Body::new(&s, goals.clone(), true).unwrap();
    assert_ne!(solve(&free, &[], true).0, solve(&free, &[], false).0);
    let locked = free.clone().with_stiffness(&s, "rhumerus", 1.0).unwrap();
    let (p, status) = solve(&locked, &[], true);
    let upper = &s.bones()[bone(&s, "rhumerus")];
    let range = upper.dof_offset..upper.dof_offset + upper.dofs.len();
    assert_eq!(p[range.clone()], pose[range], "the locked upper arm moved ({status:?})");
    let far = [Obstacle::sphere(w[hand].end + DVec3::new(0.0, -5.0, 0.0), 0.1)];
    assert_eq!(solve(&free, &far, true), solve(&free, &far, false));
}

#[test]
fn a_goal_of_weight_zero_holds_no_solve_back() {
    // A left hand faded out (weight 0) 3 m away: the right hand and the feet are reached
    // and the solve says so (before, the faded goal's error kept it from converging).
    let (s, pose, w) = placed();
    let (right, left, l, r) = (bone(&s, "rfingers"), bone(&s, "lfingers"), bone(&s, "lfoot"), bone(&s, "rfoot"));
    let goals = vec![
        Goal::position(right, 0, w[right].end + DVec3::new(0.0, 0.1, 0.2)),
        Goal::position(left, 0, w[left].end + DVec3::new(3.0, 0.0, 0.0)),
        Goal::pin(l, w[l].end),
        Goal::pin(r, w[r].end),
    ];
    let mut body = Body::new(&s, goals, true).unwrap();
    body.set_weight(1, 0.0);
    let mut p = pose.clone();
    let status = BodySolver::new().solve(&s, &body, &mut p, None, &[], &IkSettings::default()).unwrap();
    assert!(status.status.converged && status.slip <= 1e-3, "{status:?}");
    let mut after = Vec::new();
    forward_kinematics(&s, &p, &mut after);
    assert!((after[right].end - body.goals()[0].task.point().unwrap()).length() <= 1e-3);
}

#[test]
fn a_tracker_carries_its_warm_start_only_to_the_same_dofs() {
    // Solved for the right arm, then given the left arm's body (as many dofs): it starts
    // afresh, as a new tracker does, not from the right arm's values put on the left's dofs.
    let (s, pose, w) = placed();
    let arm = |hand: &str, from: &str| {
        let h = bone(&s, hand);
        Body::new(&s, vec![Goal::position(h, bone(&s, from), w[h].end + DVec3::new(0.0, 0.15, 0.2))], false).unwrap()
    };
    let (right, left) = (arm("rfingers", "rclavicle"), arm("lfingers", "lclavicle"));
    assert_eq!(right.dofs().len(), left.dofs().len());
    let settings = IkSettings::default();
    let mut used = super::BodyTracker::new();
    let mut p = pose.clone();
    used.solve(&mut BodySolver::new(), &s, &right, &mut p, &[], &settings, 1.0).unwrap();
    let (mut a, mut b) = (pose.clone(), pose.clone());
    used.solve(&mut BodySolver::new(), &s, &left, &mut a, &[], &settings, 1.0).unwrap();
    super::BodyTracker::new().solve(&mut BodySolver::new(), &s, &left, &mut b, &[], &settings, 1.0).unwrap();
    assert_eq!(a, b);
}

#[test]
fn a_nan_stiffness_is_ignored() {
    let (s, _, w) = placed();
    let hand = bone(&s, "rfingers");
    let mut body = Body::new(&s, vec![Goal::position(hand, 0, w[hand].end)], false).unwrap();
    let i = body.dofs()[0].index;
    body.set_dof_stiffness(i, 0.25);
    body.set_dof_stiffness(i, f64::NAN);
    assert_eq!(body.stiffness[0], 0.25);
}
