//! Characters reach: targets, obstacles, several chains, world placement, stiffness.

use super::*;

#[test]
fn character_reaches_its_target() {
    let (mut app, character, skeleton, goal) = reaching(|c| c);
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    let stable = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = stable.clone();
    app.add_observer(move |ev: On<ChainStabilityChanged>| seen.lock().unwrap().push(ev.stable));
    run_until(&mut app, |a| chain_status(a, character).converged);
    app.update();
    let status = chain_status(&app, character);
    assert_eq!(status.reason, StopReason::Converged);
    assert!(status.error <= 1e-3);
    // The hand bone entity's tip, through Bevy's transform propagation.
    let hand = app.world().get::<SpawnedSkeleton>(character).unwrap().bones[skeleton.bone_index("rfingers").unwrap()];
    let placement = *app.world().get::<BonePlacement>(hand).unwrap();
    assert!((placement.end - goal).length() <= 2e-3);
    let gt = app.world().get::<GlobalTransform>(hand).unwrap();
    assert!((gt.translation() - placement.start).length() < 1e-3);
    // Dofs inside the limits.
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert!(pose.values.iter().zip(skeleton.limits()).all(|(v, l)| *v >= l.min - 1e-9 && *v <= l.max + 1e-9));
    assert_eq!(stable.lock().unwrap().first(), Some(&true));
    // Move the target away: it follows, warm-started.
    let goal2 = goal + Vec3::new(0.03, -0.03, 0.02);
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal2;
    app.update();
    app.update();
    let status = chain_status(&app, character);
    assert!(status.converged, "{status:?}");
    assert!(status.iterations <= 10, "warm start took {} iterations", status.iterations);
}

#[test]
fn obstacle_entity_is_not_entered() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let mut w = Vec::new();
    forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut w);
    let hand = w[skeleton.bone_index("rfingers").unwrap()].end.as_vec3();
    let goal = reachable_point(&skeleton);
    let mid = hand.lerp(goal, 0.5);
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let obstacle = app.world_mut().spawn((IkObstacle::sphere(0.06), Transform::from_translation(mid))).id();
    app.world_mut().entity_mut(character).insert(IkChains(vec![IkChain::new("lowerback", "rfingers", target)]));
    for _ in 0..5 {
        app.update();
    }
    let status = chain_status(&app, character);
    assert!(status.min_clearance >= -1e-4, "{status:?}");
    // It did solve, with the obstacle in view, and the hand got closer.
    assert!(status.iterations > 0 && status.min_clearance.is_finite(), "{status:?}");
    assert!(status.error < f64::from((hand - goal).length()), "{status:?}");
    // Independent check on every bone, from an f64 forward pass of the final pose.
    let pose = &app.world().get::<CharacterPose>(character).unwrap().values;
    let mut world = Vec::new();
    forward_kinematics(&skeleton_of(&app, character), pose, &mut world);
    let c = mid.as_dvec3();
    for b in &world {
        let (s, e) = (&b.start, &b.end);
        let d = *e - *s;
        let t = if d.length_squared() > 0.0 { ((c - *s).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
        assert!((*s + d * t - c).length() - 0.06 >= -1e-4);
    }
    app.world_mut().despawn(obstacle);
    app.update();
}

#[test]
fn a_target_moved_in_update_is_reached_the_same_frame() {
    let (mut app, character, skeleton, goal) = converged_reach();
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    let goal2 = goal + Vec3::new(0.03, -0.03, 0.02);
    move_in_update(&mut app, target, goal2);
    app.update();
    let hand = app.world().get::<BonePlacements>(character).unwrap().ends[skeleton.bone_index("rfingers").unwrap()];
    assert!((hand - goal2).length() <= 2e-3, "hand at {hand}, the target moved to {goal2} this frame");
}

#[test]
fn a_character_moved_with_its_goal_sees_the_obstacles_move() {
    let (mut app, character, skeleton, _) = reaching(|c| c);
    app.world_mut().entity_mut(character).insert(Transform::default());
    run_until(&mut app, |a| chain_status(a, character).converged);
    // An obstacle 2 m to the side of the elbow: far from everything, then on the elbow once
    // the character and its goal move 2 m towards it.
    let elbow = app.world().get::<BonePlacements>(character).unwrap().ends[skeleton.bone_index("rhumerus").unwrap()];
    let shift = Vec3::new(2.0, 0.0, 0.0);
    app.world_mut().spawn((IkObstacle::sphere(0.03), Transform::from_translation(elbow + shift)));
    app.update();
    app.update();
    let far = chain_status(&app, character);
    assert!(far.min_clearance > 0.5, "{far:?}");
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    let goal = app.world().get::<Transform>(target).unwrap().translation;
    app.world_mut().get_mut::<Transform>(character).unwrap().translation += shift;
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal + shift;
    app.update();
    let near = chain_status(&app, character);
    assert!(near.min_clearance < 0.1, "the solve was skipped: {near:?}");
}

#[test]
fn a_rotated_and_scaled_character_reaches_in_world_space() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let (local_goal, _) = reachable_goal(&skeleton, &["rhumerus", "rradius", "upperback"], "rfingers");
    let placed =
        Transform::from_xyz(2.0, 0.5, -1.0).with_rotation(Quat::from_rotation_y(1.2)).with_scale(Vec3::splat(2.0));
    let target = app.world_mut().spawn(Transform::from_translation(placed.transform_point(local_goal))).id();
    app.world_mut()
        .entity_mut(character)
        .insert((placed, IkChains(vec![IkChain::new("lowerback", "rfingers", target)])));
    run_until(&mut app, |a| chain_status(a, character).converged);
    app.update();
    // In the character's space the hand is on the goal; in the world, its bone entity is where
    // the character's transform puts it.
    let hand_index = skeleton.bone_index("rfingers").unwrap();
    let hand = app.world().get::<BonePlacements>(character).unwrap().ends[hand_index];
    assert!((hand - local_goal).length() <= 2e-3, "hand {hand}, goal {local_goal}");
    let bone = app.world().get::<SpawnedSkeleton>(character).unwrap().bones[hand_index];
    let start = app.world().get::<BonePlacement>(bone).unwrap().start;
    let gt = app.world().get::<GlobalTransform>(bone).unwrap().translation();
    assert!((gt - placed.transform_point(start)).length() < 1e-3, "{gt} vs {}", placed.transform_point(start));
}

#[test]
fn match_rotation_turns_the_hand_to_the_target() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let (goal, rotation) =
        reachable_goal(&skeleton, &["rhumerus", "rradius", "rwrist", "rhand", "upperback"], "rfingers");
    let target = app.world_mut().spawn(Transform::from_translation(goal).with_rotation(rotation)).id();
    let chain = IkChain::new("lowerback", "rfingers", target).matching_rotation();
    app.world_mut().entity_mut(character).insert(IkChains(vec![chain]));
    run_until(&mut app, |a| chain_status(a, character).converged);
    app.update();
    let w = app.world().get::<BonePlacements>(character).unwrap();
    let hand = skeleton.bone_index("rfingers").unwrap();
    assert!((w.ends[hand] - goal).length() <= 2e-3);
    assert!(w.rotations[hand].angle_between(rotation) <= 2e-3, "{}", w.rotations[hand].angle_between(rotation));
}

#[test]
fn several_chains_on_one_character_and_one_through_the_common_ancestor() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let (arm_goal, _) = reachable_goal(&skeleton, &["rhumerus", "rradius"], "rfingers");
    let (leg_goal, _) = reachable_goal(&skeleton, &["lfemur", "ltibia"], "ltoes");
    let arm = app.world_mut().spawn(Transform::from_translation(arm_goal)).id();
    let leg = app.world_mut().spawn(Transform::from_translation(leg_goal)).id();
    let chains = IkChains(vec![IkChain::new("thorax", "rfingers", arm), IkChain::new("lfemur", "ltoes", leg)]);
    app.world_mut().entity_mut(character).insert(chains);
    let both = |a: &mut App| {
        a.world()
            .get::<IkChainStatus>(character)
            .is_some_and(|s| s.outcomes.len() == 2 && s.outcomes.iter().all(|c| c.converged))
    };
    run_until(&mut app, both);
    app.update();
    let w = app.world().get::<BonePlacements>(character).unwrap();
    assert!((w.ends[skeleton.bone_index("rfingers").unwrap()] - arm_goal).length() <= 2e-3);
    assert!((w.ends[skeleton.bone_index("ltoes").unwrap()] - leg_goal).length() <= 2e-3);

    // Left hand to right hand, through the thorax: the left hand stays where the animation
    // (here the rest pose) has it.
    let left = skeleton.bone_index("lfingers").unwrap();
    let mut rest: Vec<BoneWorld> = Vec::new();
    forward_kinematics(&skeleton, &app.world().get::<CharacterPose>(character).unwrap().animated, &mut rest);
    let held = rest[left].end.as_vec3();
    let (goal, _) = reachable_goal(&skeleton, &["rclavicle", "rhumerus", "rradius"], "rfingers");
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    app.world_mut().entity_mut(character).insert(IkChains(vec![IkChain::new("lfingers", "rfingers", target)]));
    run_until(&mut app, |a| chain_status(a, character).converged);
    app.update();
    let w = app.world().get::<BonePlacements>(character).unwrap();
    assert!((w.ends[skeleton.bone_index("rfingers").unwrap()] - goal).length() <= 2e-3);
    assert!((w.ends[left] - held).length() <= 1e-4, "the held hand moved to {}", w.ends[left]);
}

#[test]
fn a_locked_spine_stays_with_the_animation_and_a_bad_stiffness_says_so() {
    let spine = ["lowerback", "upperback", "thorax"];
    let (mut app, character, skeleton, goal) = reaching(|c| spine.iter().fold(c, |c, b| c.with_stiffness(*b, 1.0)));
    run_until(&mut app, |a| chain_status(a, character).converged);
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    for b in spine {
        let bone = &skeleton.bones()[skeleton.bone_index(b).unwrap()];
        let r = bone.dof_offset..bone.dof_offset + bone.dofs.len();
        assert_eq!(pose.values[r.clone()], pose.animated[r], "{b} is locked");
    }
    let hand = app.world().get::<BonePlacements>(character).unwrap().ends[skeleton.bone_index("rfingers").unwrap()];
    assert!((hand - goal).length() <= 2e-3, "the arm alone reaches: {hand} vs {goal}");
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].stiffness[0].stiffness = 1.5;
    app.update();
    let status = app.world().get::<IkChainStatus>(character).unwrap();
    assert!(matches!(status.problems[0], Some(IkError::BadStiffness { .. })), "{:?}", status.problems[0]);
}

#[test]
fn a_bvh_character_plays_its_motion_and_reaches() {
    use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
    use bevy_acclaim_ik::bvh::{Bvh, write_bvh};
    use bevy_acclaim_ik::kinematics::LoadOptions;
    // The mannequin's walk as BVH, in a folder of its own.
    let dir = std::env::temp_dir().join(format!("bevy_acclaim_ik_bvh_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let o = LoadOptions::default();
    let s = skeleton_from_asf(&asf, &o).unwrap();
    let bvh = Bvh::from_model(&s, &motion_from_amc(&amc, &s, &o)).unwrap();
    std::fs::write(dir.join("walk.bvh"), write_bvh(&bvh)).unwrap();
    let mut app = app_with_root(dir.to_str().unwrap());
    let server = app.world().resource::<AssetServer>().clone();
    let skeleton = server.load::<SkeletonAsset>("walk.bvh");
    let motion = server.load::<MotionAsset>("walk.bvh#motion");
    let ball = app.world_mut().spawn(Transform::from_xyz(-0.35, 0.45, 0.3)).id();
    let chains = IkChains(vec![IkChain::new("lowerback", "rfingers_end", ball)]);
    let character =
        app.world_mut().spawn((AcclaimCharacter::new(skeleton), chains, MotionPlayer::new(motion.clone()))).id();
    run_until(&mut app, |a| chain_status(a, character).converged);
    let m = app.world().resource::<Assets<MotionAsset>>().get(&motion).unwrap().motion.clone();
    assert_eq!(m.frame_count(), bvh.frames);
    assert!((m.frame_rate - 120.0).abs() < 1e-9, "the frame time sets the rate: {}", m.frame_rate);
    let skeleton = skeleton_of(&app, character);
    let hand =
        app.world().get::<BonePlacements>(character).unwrap().starts[skeleton.bone_index("rfingers_end").unwrap()];
    assert!((hand - Vec3::new(-0.35, 0.45, 0.3)).length() <= 2e-3, "{hand}");
    let _ = std::fs::remove_dir_all(&dir);
}
