//! Retargeting in the plugin, headless: a CMU-style motion (the project's ASF/AMC walk)
//! played on the skinned mannequin's glTF rig by `IkRetarget`, with a chain layered on top,
//! and the same motion baked into an `AnimationClip` that the rig's `AnimationPlayer` plays.

use super::gltf_scene::{app, load_scene, named};
use bevy::prelude::*;
use bevy_acclaim_ik::ecs::*;
use bevy_acclaim_ik::kinematics::retarget::{BoneMap, RetargetSettings};
use std::time::Duration;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets");

/// Spawns the mannequin's scene with `extra`, and runs until its rig is built.
fn spawn_rig(app: &mut App, extra: impl Bundle) -> Entity {
    let (scene, _, _) = load_scene(app, "mannequin/mannequin.glb", 0);
    let rig = app.world_mut().spawn((WorldAssetRoot(scene), IkRig::default(), extra)).id();
    for waited in 0.. {
        if app.world().get::<IkRig>(rig).unwrap().joint_count > 0 {
            break;
        }
        assert!(waited < 10000, "the scene did not spawn");
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
    rig
}

fn walk(app: &App) -> (Handle<SkeletonAsset>, Handle<MotionAsset>) {
    let assets = app.world().resource::<AssetServer>();
    (assets.load("mannequin/mannequin.asf"), assets.load("mannequin/walk.amc"))
}

#[test]
fn a_motion_of_another_skeleton_walks_the_rig_with_a_chain_on_top() {
    let mut app = app(ROOT);
    let (skeleton, motion) = walk(&app);
    let in_place = RetargetSettings { in_place: true, ..RetargetSettings::default() };
    let ball = app.world_mut().spawn(Transform::from_xyz(-0.45, 1.3, 0.3)).id();
    let chains = IkChains(vec![IkChain::new("lowerback", "rfingers_end", ball)]);
    let rig = spawn_rig(&mut app, (IkRetarget::new(skeleton.clone(), motion.clone()).with_settings(in_place), chains));
    let walker = spawn_rig(&mut app, IkRetarget::new(skeleton, motion));
    let hips = named(&mut app, walker, "root");
    let (thigh, hand) = (named(&mut app, walker, "lfemur"), named(&mut app, rig, "rfingers_end"));
    let start = app.world().get::<GlobalTransform>(hips).unwrap().translation();
    let (mut turns, mut planted, mut reached) = (Vec::new(), 0, 0);
    for frame in 0..90 {
        app.update();
        let r = app.world().get::<IkRetarget>(walker).unwrap();
        assert_eq!(r.problem, None, "frame {frame}");
        if let Some(cache) = app.world().get::<RetargetCache>(walker) {
            planted += cache.pose().planted.iter().filter(|p| **p).count();
        }
        turns.push(app.world().get::<Transform>(thigh).unwrap().rotation);
        // The chain layers over the retargeted walk: the hand holds the ball.
        let status = app.world().get::<IkChainStatus>(rig).unwrap().outcomes.first().copied();
        let at = app.world().get::<GlobalTransform>(hand).unwrap().translation();
        let goal = app.world().get::<Transform>(ball).unwrap().translation;
        if status.is_some_and(|s| s.converged) {
            assert!(at.distance(goal) < 2e-3, "frame {frame}: the hand is {} from the ball", at.distance(goal));
            reached += 1;
        }
    }
    let report = app.world().get::<IkRetarget>(walker).unwrap().report.clone().expect("the plan is built");
    assert!(report.mapped.len() >= 20, "{report:?}");
    assert!(report.unmapped.iter().any(|n| n == "lthumb"), "{:?}", report.unmapped);
    // It walks forward (+Z) with the motion, its thigh swings, its feet plant.
    let moved = app.world().get::<GlobalTransform>(hips).unwrap().translation() - start;
    assert!(moved.z > 0.3, "the hips moved {moved}");
    let swing = turns.iter().map(|q| q.angle_between(turns[0])).fold(0.0, f32::max);
    assert!(swing > 0.3, "the thigh swung {swing} rad");
    assert!(planted > 60, "{planted} foot-frames planted");
    assert!(reached >= 80, "the chain held the ball on {reached} of 90 frames");
    // In place, the other rig's hips stay over its origin.
    let rig_hips = named(&mut app, rig, "root");
    let at = app.world().get::<GlobalTransform>(rig_hips).unwrap().translation();
    assert!(at.x.abs() < 0.05 && at.z.abs() < 0.05, "in place, the hips are at {at}");
}

#[test]
fn a_map_naming_a_missing_bone_is_reported_not_played() {
    let mut app = app(ROOT);
    let (skeleton, motion) = walk(&app);
    let map = BoneMap::new().with(bevy_acclaim_ik::kinematics::HumanJoint::Hips, "pelvis_of_another_rig");
    let rig = spawn_rig(&mut app, IkRetarget::new(skeleton, motion).with_map(map));
    for _ in 0..200 {
        app.update();
        std::thread::sleep(Duration::from_millis(1));
        if app.world().get::<IkRetarget>(rig).unwrap().problem.is_some() {
            break;
        }
    }
    let problem = app.world().get::<IkRetarget>(rig).unwrap().problem.clone().expect("a problem");
    assert!(problem.contains("pelvis_of_another_rig"), "{problem}");
}

#[test]
fn a_baked_clip_plays_the_retargeted_motion_on_the_rigs_player() {
    let mut app = app(ROOT);
    let (skeleton, motion) = walk(&app);
    let rig = spawn_rig(&mut app, ());
    for _ in 0..1000 {
        let assets = app.world().resource::<AssetServer>();
        if assets.is_loaded(&skeleton) && assets.is_loaded(&motion) {
            break;
        }
        app.update();
        std::thread::sleep(Duration::from_millis(1));
    }
    let world = app.world();
    let source = world.resource::<Assets<SkeletonAsset>>().get(&skeleton).unwrap().skeleton.clone();
    let walk = world.resource::<Assets<MotionAsset>>().get(&motion).unwrap().motion.clone();
    let joints = world.get::<RigJoints>(rig).unwrap();
    let spawned = world.get::<SpawnedSkeleton>(rig).unwrap();
    let targets = |e: Entity| world.get::<bevy::animation::AnimationTargetId>(e).copied();
    let settings = RetargetSettings::default();
    let clip =
        bake_retarget_clip(&source, &walk, joints, &spawned.skeleton, &BoneMap::new(), &settings, targets).unwrap();
    assert!((clip.duration() as f64 - walk.duration()).abs() < 1e-6, "{}", clip.duration());
    let thigh = named(&mut app, rig, "lfemur");
    let id = *app.world().get::<bevy::animation::AnimationTargetId>(thigh).unwrap();
    assert!(clip.curves_for_target(id).is_some_and(|c| !c.is_empty()));
    // Played on the scene's own player, frame 24 of the 120 fps walk is at 0.2 s.
    let clip = app.world_mut().resource_mut::<Assets<AnimationClip>>().add(clip);
    let (graph, node) = AnimationGraph::from_clip(clip);
    let graph = app.world_mut().resource_mut::<Assets<AnimationGraph>>().add(graph);
    let mut players = app.world_mut().query::<(Entity, &mut AnimationPlayer)>();
    let (player, _) = players.iter(app.world()).next().expect("the scene has a player");
    app.world_mut().entity_mut(player).insert(AnimationGraphHandle(graph));
    app.world_mut().get_mut::<AnimationPlayer>(player).unwrap().play(node);
    let start = app.world().get::<Transform>(thigh).unwrap().rotation;
    for _ in 0..13 {
        app.update();
    }
    let played = app.world().get::<Transform>(thigh).unwrap().rotation;
    assert!(played.angle_between(start) > 0.01, "the clip did not move the thigh");
    // The same frame retargeted directly.
    let plan = bevy_acclaim_ik::kinematics::retarget::Retarget::new(
        &source,
        &BoneMap::new(),
        &app.world().get::<SpawnedSkeleton>(rig).unwrap().skeleton,
        &BoneMap::new(),
    )
    .unwrap()
    .with_motion_floor(&walk);
    let bone = app.world().get::<SpawnedSkeleton>(rig).unwrap().skeleton.bone_index("lfemur").unwrap();
    let (mut state, mut pose) = Default::default();
    let mut seen = Vec::new();
    for f in 0..walk.frame_count() {
        plan.retarget(
            walk.frame(f),
            if f == 0 { 0.0 } else { 1.0 / walk.frame_rate },
            &settings,
            &mut state,
            &mut pose,
        )
        .unwrap();
        seen.push(pose.local[bone].as_quat());
    }
    let nearest = seen.iter().map(|q| q.angle_between(played)).fold(f32::MAX, f32::min);
    assert!(nearest < 1e-3, "the played thigh is {nearest} rad from every retargeted frame");
}
