//! Goals solved together: chains that share a spine, and an `IkBody` that crouches on
//! planted feet and looks at what it reaches for.

use super::*;

#[test]
fn two_hands_from_one_spine_both_arrive_in_the_same_frame() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let mut w = Vec::new();
    forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut w);
    let chest = w[skeleton.bone_index("thorax").unwrap()].end.as_vec3();
    let (a, b) = (chest + Vec3::new(-0.15, -0.05, 0.35), chest + Vec3::new(0.2, 0.05, 0.3));
    let ball_a = app.world_mut().spawn(Transform::from_translation(a)).id();
    let ball_b = app.world_mut().spawn(Transform::from_translation(b)).id();
    let chains =
        IkChains(vec![IkChain::new("lowerback", "rfingers", ball_a), IkChain::new("lowerback", "lfingers", ball_b)]);
    app.world_mut().entity_mut(character).insert(chains);
    let hands = [skeleton.bone_index("rfingers").unwrap(), skeleton.bone_index("lfingers").unwrap()];
    let mut both = None;
    for frame in 0..120 {
        app.update();
        let p = placements(&app, character);
        let status = app.world().get::<IkChainStatus>(character).unwrap().outcomes.clone();
        let misses = [(p.ends[hands[0]] - a).length(), (p.ends[hands[1]] - b).length()];
        // No status says converged for a hand that is not there.
        for (s, miss) in status.iter().zip(misses) {
            assert!(!s.converged || miss <= 1.5e-3, "frame {frame}: converged {s:?} but {miss} m off");
            assert!(!s.converged || s.error <= 1e-3);
        }
        if misses.iter().all(|m| *m <= 1e-3) && both.is_none() {
            both = Some(frame);
        }
    }
    let frame = both.expect("both hands within 1 mm in one frame");
    assert!(frame < 10, "took {frame} frames");
    let status = app.world().get::<IkChainStatus>(character).unwrap();
    assert!(status.outcomes.iter().all(|s| s.converged), "{:?}", status.outcomes);
    // The pair solved as one body: the chains' own trackers never ran.
    assert_eq!(app.world().get::<ChainCache>(character).unwrap().solve_count(0), 0);
}

#[test]
fn a_body_crouches_on_planted_feet_and_looks_at_the_ball() {
    let (mut app, character, start, skeleton) = standing_mannequin();
    let bone = |n: &str| skeleton.bone_index(n).unwrap();
    let floor = start.ends[bone("ltoes")].y;
    let ball_at = start.starts[bone("rhumerus")] + Vec3::new(-0.1, 0.0, 0.35);
    let ball = app.world_mut().spawn(Transform::from_translation(Vec3::new(ball_at.x, floor + 0.1, ball_at.z))).id();
    let body = IkBody::new(vec![
        IkGoal::reach("rfingers", "root", ball),
        IkGoal::pin("lfoot"),
        IkGoal::pin("rfoot"),
        IkGoal::look_at("head", "lowerneck", Vec3::Z, ball),
    ])
    .with_free_root();
    app.world_mut().entity_mut(character).insert(body);
    let reached = |a: &mut App| a.world().get::<IkBodyStatus>(character).unwrap().outcome.converged;
    run_until(&mut app, reached);
    app.update();
    let status = app.world().get::<IkBodyStatus>(character).unwrap().clone();
    assert!(status.outcome.converged && status.problem.is_none(), "{status:?}");
    assert!(status.goals[..3].iter().all(|g| g.reached), "{:?}", status.goals);
    assert!(status.slip <= 1e-3);
    let p = placements(&app, character);
    let target = app.world().get::<Transform>(ball).unwrap().translation;
    assert!((p.ends[bone("rfingers")] - target).length() <= 1.5e-3);
    for foot in ["lfoot", "rfoot"] {
        assert!((p.ends[bone(foot)] - start.ends[bone(foot)]).length() <= 1.5e-3, "{foot} moved");
    }
    // People's way to the floor: the trunk bends and the pelvis goes down, by less than a
    // squat; each foot stays flat (its joint held too).
    let drop = start.starts[0].y - p.starts[0].y;
    assert!((0.05..0.3).contains(&drop), "the pelvis dropped {drop} m");
    let up = |q: &BonePlacements| (q.ends[bone("thorax")] - q.starts[bone("thorax")]).normalize();
    let bent = up(&p).angle_between(up(&start)).to_degrees();
    assert!(bent > 30.0, "the trunk bent {bent}°");
    for foot in ["lfoot", "rfoot"] {
        assert!((p.starts[bone(foot)] - start.starts[bone(foot)]).length() <= 1.5e-3, "{foot} tipped");
    }
    // The head looks at the ball (its error is what the status says).
    let head = bone("head");
    let forward = p.rotations[head] * Vec3::Z;
    let angle = forward.angle_between(target - p.starts[head]);
    assert!(angle.to_degrees() < 2.0, "looking {}° off", angle.to_degrees());
    assert!((status.goals[3].error - f64::from(angle)).abs() < 1e-3);
    // Pinned by the tips alone, the feet may roll on their balls: the balls stay, the ankles not.
    let mut tips = app.world().get::<IkBody>(character).unwrap().clone();
    tips.goals[1] = IkGoal::pin_tip("lfoot");
    tips.goals[2] = IkGoal::pin_tip("rfoot");
    app.world_mut().entity_mut(character).insert(tips);
    run_until(&mut app, reached);
    let q = placements(&app, character);
    let rolled = ["lfoot", "rfoot"].map(|f| (q.starts[bone(f)] - start.starts[bone(f)]).length());
    for foot in ["lfoot", "rfoot"] {
        assert!((q.ends[bone(foot)] - start.ends[bone(foot)]).length() <= 1.5e-3, "{foot}'s ball moved");
    }
    assert!(rolled.iter().any(|d| *d > 5e-3), "tip pins: the ankles moved {rolled:?} m");
    // A body with an unknown bone says so, and leaves the animation alone.
    let mut bad = app.world().get::<IkBody>(character).unwrap().clone();
    bad.goals[1].bone = "lfoot_typo".into();
    app.world_mut().entity_mut(character).insert(bad);
    app.update();
    let status = app.world().get::<IkBodyStatus>(character).unwrap();
    assert_eq!(status.problem, Some(IkError::UnknownBone("lfoot_typo".into())));
    assert!(!status.outcome.converged);
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!(pose.values, pose.animated);
}
