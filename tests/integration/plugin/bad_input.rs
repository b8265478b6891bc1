//! Bad input, reloads and despawns: each is reported (or mended), never a panic.

use super::*;

#[test]
fn nan_target_is_invalid_and_never_reaches_a_transform() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let target = app.world_mut().spawn(Transform::from_xyz(f32::NAN, 1.0, 2.0)).id();
    app.world_mut().entity_mut(character).insert(IkChains(vec![IkChain::new("lowerback", "rfingers", target)]));
    for _ in 0..3 {
        app.update();
    }
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
    assert!(all_bone_transforms_finite(&mut app));
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert!(pose.values.iter().all(|v| v.is_finite()));
    // Unknown bone names are invalid too, not a panic.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].ends = ChainEnds::named("lowerback", "tail");
    app.update();
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
}

#[test]
fn despawning_targets_and_characters_mid_run() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let target = app.world_mut().spawn(Transform::from_xyz(-0.3, 1.1, 0.45)).id();
    app.world_mut().entity_mut(character).insert(IkChains(vec![IkChain::new("lowerback", "rfingers", target)]));
    app.update();
    app.world_mut().despawn(target);
    app.update();
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
    app.world_mut().despawn(character);
    app.update();
    app.update();
    let world = app.world_mut();
    assert_eq!(world.query::<&CharacterBone>().iter(world).count(), 0, "bones go with their character");
}

#[test]
fn broken_reload_keeps_the_last_good_skeleton() {
    let dir = std::env::temp_dir().join(format!("acclaim_reload_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read_to_string("assets/mannequin/mannequin.asf").unwrap();
    std::fs::write(dir.join("s.asf"), &good).unwrap();
    let mut app = app_with_root(dir.to_str().unwrap());
    let character = load_character(&mut app, "s.asf");
    let bones_before = app.world().get::<SpawnedSkeleton>(character).unwrap().bones.clone();
    let handle = app.world().get::<AcclaimCharacter>(character).unwrap().skeleton.clone();

    // A broken edit: the load fails with a message naming the line; the old asset stays.
    std::fs::write(dir.join("s.asf"), good.replacen("length 0.430000", "length 0.43x", 1)).unwrap();
    app.world().resource::<AssetServer>().reload("s.asf");
    run_until(&mut app, |a| matches!(a.world().resource::<AssetServer>().load_state(&handle), LoadState::Failed(_)));
    let LoadState::Failed(err) = app.world().resource::<AssetServer>().load_state(&handle) else { unreachable!() };
    assert!(err.to_string().contains("line 28"), "{err}");
    for _ in 0..3 {
        app.update();
    }
    assert!(app.world().resource::<Assets<SkeletonAsset>>().get(&handle).is_some());
    assert_eq!(app.world().get::<SpawnedSkeleton>(character).unwrap().bones, bones_before);

    // A fixed edit is picked up: the character is rebuilt with the new lengths.
    std::fs::write(dir.join("s.asf"), good.replacen("length 0.430000", "length 0.5", 1)).unwrap();
    app.world().resource::<AssetServer>().reload("s.asf");
    run_until(&mut app, |a| {
        let s = skeleton_of(a, character);
        (s.bones()[s.bone_index("lfemur").unwrap()].length - 0.5).abs() < 1e-12
    });
    assert_ne!(app.world().get::<SpawnedSkeleton>(character).unwrap().bones, bones_before);

    // A missing asset fails without a panic; its character never spawns.
    let missing = app.world().resource::<AssetServer>().load::<SkeletonAsset>("nope.asf");
    let ghost = app.world_mut().spawn(AcclaimCharacter::new(missing.clone())).id();
    run_until(&mut app, |a| matches!(a.world().resource::<AssetServer>().load_state(&missing), LoadState::Failed(_)));
    app.update();
    assert!(app.world().get::<SpawnedSkeleton>(ghost).is_none());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn motion_errors_name_the_line() {
    let dir = std::env::temp_dir().join(format!("acclaim_amc_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy("assets/mannequin/mannequin.asf", dir.join("02.asf")).unwrap();
    std::fs::write(dir.join("02_99.amc"), ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nlowerback 1 2\n").unwrap();
    let mut app = app_with_root(dir.to_str().unwrap());
    let handle = app.world().resource::<AssetServer>().load::<MotionAsset>("02_99.amc");
    run_until(&mut app, |a| matches!(a.world().resource::<AssetServer>().load_state(&handle), LoadState::Failed(_)));
    let LoadState::Failed(err) = app.world().resource::<AssetServer>().load_state(&handle) else { unreachable!() };
    assert!(err.to_string().contains("line 5"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_shortened_pose_is_mended_not_a_panic() {
    let (mut app, character, skeleton, _) = converged_reach();
    app.world_mut().get_mut::<CharacterPose>(character).unwrap().animated.truncate(5);
    app.update();
    app.update();
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!((pose.animated.len(), pose.values.len()), (skeleton.dof_count(), skeleton.dof_count()));
    assert!(all_bone_transforms_finite(&mut app));
}

#[test]
fn a_bad_frame_rate_fails_the_load_and_an_empty_motion_plays_nothing() {
    let mut app = app();
    let handle = app
        .world()
        .resource::<AssetServer>()
        .load_builder()
        .with_settings(|s: &mut AmcSettings| s.frame_rate = 0.0)
        .load::<MotionAsset>(WALK);
    run_until(&mut app, |a| matches!(a.world().resource::<AssetServer>().load_state(&handle), LoadState::Failed(_)));
    let LoadState::Failed(err) = app.world().resource::<AssetServer>().load_state(&handle) else { unreachable!() };
    assert!(err.to_string().contains("frame_rate"), "{err}");
    // A valid AMC with no frames: the player leaves the pose alone.
    let dir = std::env::temp_dir().join(format!("acclaim_empty_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy("assets/mannequin/mannequin.asf", dir.join("02.asf")).unwrap();
    std::fs::write(dir.join("02_98.amc"), ":FULLY-SPECIFIED\n:DEGREES\n").unwrap();
    let mut app = app_with_root(dir.to_str().unwrap());
    let character = load_character(&mut app, "02.asf");
    let empty = app.world().resource::<AssetServer>().load::<MotionAsset>("02_98.amc");
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&empty).is_some());
    let m = app.world().resource::<Assets<MotionAsset>>().get(&empty).unwrap().motion.clone();
    assert_eq!((m.frame_count(), m.get(0)), (0, None));
    let mut player = MotionPlayer::new(empty);
    player.looping = false;
    app.world_mut().entity_mut(character).insert(player);
    for _ in 0..3 {
        app.update();
    }
    assert!(app.world().get::<CharacterPose>(character).unwrap().animated.iter().all(|v| *v == 0.0));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_nan_weight_is_invalid_and_a_broken_obstacle_is_left_out() {
    let (mut app, character, _, _) = reaching(|c| c);
    let broken = app.world_mut().spawn((IkObstacle::sphere(f32::NAN), Transform::default())).id();
    run_until(&mut app, |a| chain_status(a, character).converged);
    // The chain solved without it, and its status names it.
    let problem = |a: &App| a.world().get::<IkChainStatus>(character).unwrap().problems[0].clone();
    let named = format!("{broken}");
    assert!(
        matches!(problem(&app), Some(IkError::ObstacleLeftOut(why)) if why.contains(&named)),
        "{:?}",
        problem(&app)
    );
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].blend = f32::NAN;
    app.update();
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].blend = 1.0;
    app.update();
    assert!(chain_status(&app, character).converged);
}

#[test]
fn a_refused_chain_says_why() {
    let (mut app, character, _, _) = reaching(|c| IkChain { ends: ChainEnds::named("lowerback", "rfinger"), ..c });
    for _ in 0..3 {
        app.update();
    }
    let problem = |app: &App| app.world().get::<IkChainStatus>(character).unwrap().problems[0].clone();
    assert_eq!(problem(&app), Some(IkError::UnknownBone("rfinger".into())));
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
    // Fixed: the problem goes, the chain reaches.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].ends = ChainEnds::named("lowerback", "rfingers");
    run_until(&mut app, |a| chain_status(a, character).converged);
    assert_eq!(problem(&app), None);
}

#[test]
fn a_character_under_a_parent_without_transform_says_so() {
    let (mut app, character, _, _) = converged_reach();
    let bare = app.world_mut().spawn_empty().id();
    app.world_mut().entity_mut(character).insert(ChildOf(bare));
    app.update();
    let status = app.world().get::<IkChainStatus>(character).unwrap();
    assert_eq!(status.outcomes[0].reason, StopReason::InvalidInput);
    let why = status.problems[0].as_ref().map(|p| p.to_string()).unwrap_or_default();
    assert!(why.contains("transform"), "{why}");
    // Placed again, it solves again.
    app.world_mut().entity_mut(character).remove::<ChildOf>();
    run_until(&mut app, |a| chain_status(a, character).converged);
    assert!(app.world().get::<IkChainStatus>(character).unwrap().problems[0].is_none());
}

#[test]
fn settings_out_of_range_are_a_problem_not_a_burnt_frame() {
    let (mut app, character, _, _) = reaching(|c| c);
    run_until(&mut app, |a| chain_status(a, character).converged);
    let bad = [
        IkSettings { tolerance: f64::NAN, ..default() },
        IkSettings { max_angle_step: -0.5, ..default() },
        IkSettings { pull: 2.0, ..default() },
    ];
    for settings in bad {
        app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].settings = settings;
        app.update();
        let status = app.world().get::<IkChainStatus>(character).unwrap();
        assert_eq!(status.outcomes[0].reason, StopReason::InvalidInput, "{settings:?}");
        assert_eq!(status.outcomes[0].iterations, 0, "{settings:?}");
        assert!(matches!(status.problems[0], Some(IkError::BadSettings(_))), "{:?}", status.problems[0]);
        assert!(all_bone_transforms_finite(&mut app));
    }
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].settings = IkSettings::default();
    app.update();
    assert!(chain_status(&app, character).converged);
}

/// Cuts every list of `BonePlacements` to `len`s, between the forward pass and the sync.
fn cut_world(lens: [usize; 3]) -> impl FnMut(Query<&mut BonePlacements>) {
    move |mut worlds: Query<&mut BonePlacements>| {
        for mut w in &mut worlds {
            w.starts.truncate(lens[0]);
            w.ends.truncate(lens[1]);
            w.rotations.truncate(lens[2]);
        }
    }
}

#[test]
fn a_character_world_of_unequal_lists_is_not_a_panic() {
    for lens in [[31, 31, 5], [31, 5, 31], [5, 31, 31], [0, 31, 31]] {
        let (mut app, character, _, _) = reaching(|c| c);
        app.add_systems(PostUpdate, cut_world(lens).after(AcclaimIkSystems::Forward).before(AcclaimIkSystems::Sync));
        for _ in 0..3 {
            app.update();
        }
        assert!(all_bone_transforms_finite(&mut app), "{lens:?}");
        // Bones with a placement of their own and their parent's still follow the pose.
        assert!(app.world().get::<SpawnedSkeleton>(character).is_some());
    }
}
