//! Playback and the pose: motion players, edits of the pose, and the forward pass.

use super::*;

#[test]
fn playback_advances_and_interpolates() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    app.world_mut().entity_mut(character).insert(MotionPlayer::new(motion.clone()));
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    let m = app.world().resource::<Assets<MotionAsset>>().get(&motion).unwrap().motion.clone();
    let skeleton = skeleton_of(&app, character);
    let t0 = app.world().get::<MotionPlayer>(character).unwrap().time;
    for _ in 0..11 {
        app.update();
    }
    let player = app.world().get::<MotionPlayer>(character).unwrap();
    // Durations are whole nanoseconds.
    assert!((player.time - t0 - 11.0 / 240.0).abs() < 1e-7, "{} {t0}", player.time);
    // At 240 Hz against 120 fps data every other frame lies halfway between two frames.
    let frame = m.frame_at(player.time, true);
    let mut want = vec![0.0; m.dofs_per_frame];
    m.sample(&skeleton, frame, &mut want);
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!(pose.animated, want);
    assert_eq!(pose.values, want);
    assert!(frame.fract() > 0.0 && frame > 1.0, "frame {frame}");
    let (a, b) = (m.frame(frame as usize), m.frame(frame as usize + 1));
    let root_x = pose.values[0];
    assert!(root_x >= a[0].min(b[0]) - 1e-12 && root_x <= a[0].max(b[0]) + 1e-12);
    // The bones follow the motion: the root bone's Transform is the root position.
    let root_bone = app.world().get::<SpawnedSkeleton>(character).unwrap().bones[0];
    let t = app.world().get::<Transform>(root_bone).unwrap().translation;
    assert!((t.x as f64 - pose.values[0]).abs() < 1e-4);
}

#[test]
fn weight_zero_leaves_the_animation_alone() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    let target = app.world_mut().spawn(Transform::from_xyz(-0.3, 1.2, 0.4)).id();
    let mut chain = IkChain::new("lowerback", "rfingers", target);
    chain.blend = 0.0;
    app.world_mut().entity_mut(character).insert((MotionPlayer::new(motion), IkChains(vec![chain])));
    for _ in 0..4 {
        app.update();
    }
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!(pose.values, pose.animated);
    assert_ne!(chain_status(&app, character).reason, StopReason::NotSolved);
    // Weight 1 moves the chain.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].blend = 1.0;
    app.update();
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_ne!(pose.values, pose.animated);
}

#[test]
fn a_looping_walk_walks_on_and_in_place_stays_on_the_spot() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    app.world_mut().entity_mut(character).insert(MotionPlayer::new(motion));
    // The mannequin's root channels are TX TY TZ RX RY RZ.
    let root = |app: &App| {
        let v = &app.world().get::<CharacterPose>(character).unwrap().animated;
        (v[0], v[2])
    };
    // 1.5 s at 240 Hz: one and a half laps of a one-second cycle at 1.1 m/s, never stepping back.
    let (mut z, mut step_back) = (root(&app).1, 0.0f64);
    for _ in 0..360 {
        app.update();
        let now = root(&app).1;
        step_back = step_back.max(z - now);
        z = now;
    }
    assert!((z - 1.65).abs() < 0.05, "root at z = {z} after 1.5 s");
    assert!(step_back <= 0.0, "the root stepped back by {step_back} at the loop");
    app.world_mut().get_mut::<MotionPlayer>(character).unwrap().in_place = true;
    for _ in 0..100 {
        app.update();
        assert_eq!(root(&app), (0.0, 0.0));
    }
}

#[test]
fn an_edit_of_bone_dofs_moves_the_pose() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    app.update();
    let index = skeleton.bone_index("lhumerus").unwrap();
    let bone = app.world().get::<SpawnedSkeleton>(character).unwrap().bones[index];
    app.world_mut().get_mut::<BoneDofs>(bone).unwrap().values = vec![0.1, -0.2, 0.3];
    app.update();
    let b = &skeleton.bones()[index];
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!(pose.values[b.dof_offset..b.dof_offset + 3], [0.1, -0.2, 0.3]);
    // A NaN edit is refused.
    app.world_mut().get_mut::<BoneDofs>(bone).unwrap().values = vec![f64::NAN, 0.0, 0.0];
    app.update();
    assert_eq!(app.world().get::<CharacterPose>(character).unwrap().values[b.dof_offset], 0.1);
}

#[test]
fn a_pose_set_by_the_user_is_the_animation_the_chains_start_from() {
    let (mut app, character, skeleton, goal) = converged_reach();
    // A frame whose solve moves the arm (the bones' dofs mirror it)...
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal + Vec3::new(0.0, 0.03, 0.03);
    app.update();
    // ...then a new base pose, as a game sets one (the rest pose, the spine turned).
    let mut base = vec![0.0; skeleton.dof_count()];
    let spine = &skeleton.bones()[skeleton.bone_index("upperback").unwrap()];
    base[spine.dof_offset] = 0.1;
    let mut pose = app.world_mut().get_mut::<CharacterPose>(character).unwrap();
    pose.animated.clone_from(&base);
    pose.values.clone_from(&base);
    app.update();
    // The arm's last answer is no edit: the animation stays the pose that was set.
    assert_eq!(app.world().get::<CharacterPose>(character).unwrap().animated, base);
    // The bones' dofs still mirror the pose, and an edit of them still moves it.
    let index = skeleton.bone_index("rhumerus").unwrap();
    let bone = app.world().get::<SpawnedSkeleton>(character).unwrap().bones[index];
    let b = &skeleton.bones()[index];
    let values = app.world().get::<CharacterPose>(character).unwrap().values.clone();
    assert_eq!(app.world().get::<BoneDofs>(bone).unwrap().values, values[b.dof_offset..b.dof_offset + 3]);
    app.world_mut().get_mut::<BoneDofs>(bone).unwrap().values = vec![0.1, -0.2, 0.3];
    app.update();
    assert_eq!(
        app.world().get::<CharacterPose>(character).unwrap().animated[b.dof_offset..b.dof_offset + 3],
        [0.1, -0.2, 0.3]
    );
}

#[test]
fn a_motion_that_does_not_loop_holds_its_last_frame() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    let m = app.world().resource::<Assets<MotionAsset>>().get(&motion).unwrap().motion.clone();
    let mut player = MotionPlayer::new(motion);
    player.looping = false;
    app.world_mut().entity_mut(character).insert(player);
    // 1.25 s of a 1 s motion.
    for _ in 0..300 {
        app.update();
    }
    assert_eq!(app.world().get::<MotionPlayer>(character).unwrap().time, m.duration());
    let last = m.frame(m.frame_count() - 1);
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert!(pose.animated.iter().zip(last).all(|(a, b)| (a - b).abs() < 1e-9));
}

#[test]
fn a_reloaded_motion_replaces_the_frames() {
    let dir = std::env::temp_dir().join(format!("acclaim_amc_reload_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A root and one bone without dofs: the motion holds only root lines.
    let asf = ":version 1.10\n:name tiny\n:units\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  \
               position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    id 1\n    name hip\n    \
               direction 0 1 0\n    length 1\n    axis 0 0 0 XYZ\n  end\n:hierarchy\n  begin\n    root hip\n  end\n";
    std::fs::write(dir.join("02.asf"), asf).unwrap();
    let amc = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0.9 0 0 0 0\n2\nroot 0 0.95 0 0 0 0\n";
    std::fs::write(dir.join("02_01.amc"), amc).unwrap();
    let mut app = app_with_root(dir.to_str().unwrap());
    let handle = app.world().resource::<AssetServer>().load::<MotionAsset>("02_01.amc");
    let root_y = |a: &App| a.world().resource::<Assets<MotionAsset>>().get(&handle).map(|m| m.motion.frame(0)[1]);
    run_until(&mut app, |a| root_y(a).is_some());
    assert_eq!(root_y(&app), Some(0.9));
    std::fs::write(dir.join("02_01.amc"), amc.replace("0 0.9 0", "0 1.1 0")).unwrap();
    app.world().resource::<AssetServer>().reload("02_01.amc");
    run_until(&mut app, |a| root_y(a) == Some(1.1));
    std::fs::remove_dir_all(&dir).ok();
}

/// `BonePlacements` as the whole forward pass of the final pose gives it, to `f32`
/// rounding (the pass takes sines within 2 ulps; a stale bone is off by far more).
fn world_is_fk_of_pose(app: &App, character: Entity, skeleton: &Skeleton) -> bool {
    let mut fk: Vec<BoneWorld> = Vec::new();
    forward_kinematics(skeleton, &app.world().get::<CharacterPose>(character).unwrap().values, &mut fk);
    let w = app.world().get::<BonePlacements>(character).unwrap();
    fk.iter().enumerate().all(|(i, b)| {
        let q = bevy::math::DQuat::from_mat3(&b.rotation).as_quat();
        w.starts[i].abs_diff_eq(b.start.as_vec3(), 1e-6)
            && w.ends[i].abs_diff_eq(b.end.as_vec3(), 1e-6)
            && Vec4::from(w.rotations[i]).abs_diff_eq(Vec4::from(q), 1e-6)
    })
}

#[test]
fn character_world_is_the_forward_pass_of_the_pose() {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let target = app.world_mut().spawn(Transform::from_translation(reachable_point(&skeleton))).id();
    app.world_mut().entity_mut(character).insert(IkChains(vec![IkChain::new("lowerback", "rfingers", target)]));
    // A goal that moves every frame with the rest pose under it: only the upper body moves.
    for f in 0..12 {
        app.world_mut().get_mut::<Transform>(target).unwrap().translation =
            reachable_point(&skeleton) + Vec3::new(0.01 * f as f32, 0.0, 0.0);
        app.update();
        assert!(world_is_fk_of_pose(&app, character, &skeleton), "frame {f}");
    }
    // Then the walk: every bone moves.
    let motion = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    app.world_mut().entity_mut(character).insert(MotionPlayer::new(motion.clone()));
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&motion).is_some());
    let left_foot = skeleton.bone_index("lfoot").unwrap();
    let foot = app.world().get::<BonePlacements>(character).unwrap().ends[left_foot];
    for f in 0..6 {
        app.update();
        assert!(world_is_fk_of_pose(&app, character, &skeleton), "walk frame {f}");
    }
    assert_ne!(app.world().get::<BonePlacements>(character).unwrap().ends[left_foot], foot, "the legs walk");
    // An edit of `BonePlacements` from elsewhere lasts a frame: the next pass writes over it.
    app.world_mut().get_mut::<MotionPlayer>(character).unwrap().speed = 0.0;
    app.update();
    app.world_mut().get_mut::<BonePlacements>(character).unwrap().ends[left_foot] = Vec3::splat(9.0);
    app.update();
    assert!(world_is_fk_of_pose(&app, character, &skeleton), "after an edit");
}

/// In a crowd of two skeletons, spawned interleaved, with a motion at a different speed
/// each (so no two poses are alike), every character gets its own pose's pass (the Forward
/// pass's per-thread buffers, shared from character to character, leak nothing into the
/// next one's placements).
#[test]
fn a_mixed_crowd_has_each_pose_placed() {
    use bevy::math::{DMat3, DVec3};
    use bevy_acclaim_ik::kinematics::{BoneSpec, SkeletonBuilder};
    use std::sync::Arc;
    let mut app = app();
    let first = load_character(&mut app, MANNEQUIN);
    let mannequin = app.world().get::<AcclaimCharacter>(first).unwrap().skeleton.clone();
    let mut builder = SkeletonBuilder::new(BoneSpec::new("root"));
    let arm = builder.add(0, BoneSpec::ball("arm", DVec3::ZERO, DMat3::IDENTITY).with_direction(DVec3::Y, 1.0));
    builder.add(arm, BoneSpec::ball("forearm", DVec3::ZERO, DMat3::IDENTITY).with_direction(DVec3::X, 0.5));
    let arm_skeleton = Arc::new(builder.build().unwrap());
    let asset = SkeletonAsset { asf: None, skeleton: arm_skeleton.clone(), warnings: Vec::new() };
    let arm_handle = app.world_mut().resource_mut::<Assets<SkeletonAsset>>().add(asset);
    let walk = app.world().resource::<AssetServer>().load::<MotionAsset>(WALK);
    let mut crowd = vec![first];
    for k in 0..10 {
        // (Runs of each skeleton: the pass switches skeletons mid-crowd.)
        let handle = if matches!(k, 5 | 6 | 9) { arm_handle.clone() } else { mannequin.clone() };
        let character = app.world_mut().spawn(AcclaimCharacter { skeleton: handle, spawn_bones: false }).id();
        crowd.push(character);
    }
    run_until(&mut app, |a| crowd.iter().all(|&c| spawned(a, c)));
    run_until(&mut app, |a| a.world().resource::<Assets<MotionAsset>>().get(&walk).is_some());
    for (k, &c) in crowd.iter().enumerate() {
        // (A player for all, so that all share one table in spawn order: the walk does not
        // fit the other skeleton, which keeps the pose set here.)
        let mut player = MotionPlayer::new(walk.clone());
        player.speed = 0.5 + 0.25 * k as f32;
        app.world_mut().entity_mut(c).insert(player);
        if skeleton_of(&app, c).uid() == arm_skeleton.uid() {
            let values: Vec<f64> = (0..arm_skeleton.dof_count()).map(|d| 0.1 * (k + d) as f64).collect();
            app.world_mut().get_mut::<CharacterPose>(c).unwrap().animated = values;
        }
    }
    let mut arms = 0;
    for f in 0..4 {
        app.update();
        for &c in &crowd {
            let skeleton = skeleton_of(&app, c);
            arms += (skeleton.uid() == arm_skeleton.uid()) as usize;
            assert!(world_is_fk_of_pose(&app, c, &skeleton), "frame {f}, character {c}");
        }
        let pose = |c: Entity| app.world().get::<CharacterPose>(c).unwrap().values.clone();
        assert_ne!(pose(crowd[0]), pose(crowd[1]), "the poses differ");
    }
    assert_eq!(arms, 4 * 3, "three of the other skeleton");
}
