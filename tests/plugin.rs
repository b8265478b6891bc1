//! The Bevy plugin, headless: MinimalPlugins + AssetPlugin + TransformPlugin, no renderer.

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_acclaim_ik::AcclaimIkPlugin;
use bevy_acclaim_ik::ecs::*;
use bevy_acclaim_ik::kinematics::ik::{IkError, IkSettings, IkStatus, Shape, StopReason};
use bevy_acclaim_ik::kinematics::{BoneWorld, Skeleton, forward_kinematics};
use std::time::Duration;

/// The project's mannequin and its walk (the walk's `.meta` names the skeleton).
const MANNEQUIN: &str = "mannequin/mannequin.asf";
const WALK: &str = "mannequin/walk.amc";

fn app_with_root(root: &str) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin { file_path: root.to_string(), ..default() },
        TransformPlugin,
        AcclaimIkPlugin::default(),
    ));
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 240.0)));
    app
}

fn app() -> App {
    app_with_root(concat!(env!("CARGO_MANIFEST_DIR"), "/assets"))
}

/// Updates until `done` holds (assets load on other threads).
fn run_until(app: &mut App, mut done: impl FnMut(&mut App) -> bool) {
    for _ in 0..2000 {
        app.update();
        if done(app) {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("condition not reached");
}

fn spawned(app: &mut App, character: Entity) -> bool {
    app.world().get::<SpawnedSkeleton>(character).is_some()
}

fn skeleton_of(app: &App, character: Entity) -> std::sync::Arc<Skeleton> {
    app.world().get::<SpawnedSkeleton>(character).unwrap().skeleton.clone()
}

fn load_character(app: &mut App, path: &str) -> Entity {
    let handle = app.world().resource::<AssetServer>().load::<SkeletonAsset>(path.to_string());
    let character = app.world_mut().spawn(AcclaimCharacter::new(handle)).id();
    run_until(app, |a| spawned(a, character));
    character
}

/// Where the right hand is in a reachable pose (upper-back and arm dofs changed).
fn reachable_point(skeleton: &Skeleton) -> Vec3 {
    reachable_goal(skeleton, &["rhumerus", "rradius", "upperback"], "rfingers").0
}

/// Solves the character's first chain has run (skips not counted).
fn solve_count(app: &App, character: Entity) -> u64 {
    app.world().get::<ChainCache>(character).unwrap().solve_count(0)
}

fn chain_status(app: &App, character: Entity) -> IkStatus {
    app.world().get::<IkChainStatus>(character).and_then(|s| s.outcomes.first().copied()).unwrap_or_default()
}

fn all_bone_transforms_finite(app: &mut App) -> bool {
    let world = app.world_mut();
    let mut q = world.query_filtered::<(&Transform, &GlobalTransform), With<Bone>>();
    q.iter(world).all(|(t, g)| t.translation.is_finite() && t.rotation.is_finite() && g.translation().is_finite())
}

/// A mannequin whose right arm (`lowerback` → `rfingers`, set up by `chain`)
/// reaches for a reachable goal; nothing is solved yet.
fn reaching(chain: impl FnOnce(IkChain) -> IkChain) -> (App, Entity, std::sync::Arc<Skeleton>, Vec3) {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    let skeleton = skeleton_of(&app, character);
    let goal = reachable_point(&skeleton);
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let chain = chain(IkChain::new("lowerback", "rfingers", target));
    app.world_mut().entity_mut(character).insert(IkChains(vec![chain]));
    (app, character, skeleton, goal)
}

/// [`reaching`] with the default chain, run until it has converged.
fn converged_reach() -> (App, Entity, std::sync::Arc<Skeleton>, Vec3) {
    let (mut app, character, skeleton, goal) = reaching(|c| c);
    run_until(&mut app, |a| chain_status(a, character).converged);
    // A still scene goes on solving while the pull settles the pose (a few frames).
    let pose = |a: &App| a.world().get::<CharacterPose>(character).unwrap().values.clone();
    let mut settled = false;
    for _ in 0..60 {
        let before = pose(&app);
        app.update();
        if pose(&app) == before {
            settled = true;
            break;
        }
    }
    assert!(settled, "the pose still moves after 60 still frames");
    assert!(chain_status(&app, character).converged);
    (app, character, skeleton, goal)
}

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
    let obstacle =
        app.world_mut().spawn((Obstacle::new(Shape::Sphere { radius: 0.06 }), Transform::from_translation(mid))).id();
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
    chain.weight = 0.0;
    app.world_mut().entity_mut(character).insert((MotionPlayer::new(motion), IkChains(vec![chain])));
    for _ in 0..4 {
        app.update();
    }
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_eq!(pose.values, pose.animated);
    assert_ne!(chain_status(&app, character).reason, StopReason::NotSolved);
    // Weight 1 moves the chain.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].weight = 1.0;
    app.update();
    let pose = app.world().get::<CharacterPose>(character).unwrap();
    assert_ne!(pose.values, pose.animated);
}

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
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].end = "tail".into();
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
    assert_eq!(world.query::<&Bone>().iter(world).count(), 0, "bones go with their character");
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
fn unchanged_goal_is_not_solved_again() {
    let (mut app, character, skeleton, _) = converged_reach();
    let before = app.world().get::<CharacterPose>(character).unwrap().values.clone();
    let solves = solve_count(&app, character);
    app.update();
    app.update();
    // Not solved again: the same answer, bit for bit, and still reported converged.
    assert_eq!(solve_count(&app, character), solves);
    assert_eq!(app.world().get::<CharacterPose>(character).unwrap().values, before);
    assert!(chain_status(&app, character).converged);
    assert_eq!(chain_status(&app, character).min_clearance, f64::INFINITY);
    // An obstacle appearing next to the arm triggers a new solve (which now sees it).
    let w = app.world().get::<CharacterWorld>(character).unwrap();
    let upper = skeleton.bone_index("rhumerus").unwrap();
    let elbow = w.ends[upper];
    // Beside the elbow, off the plane of the upper arm and forearm.
    let side = away_from_body(w, &skeleton);
    app.world_mut()
        .spawn((Obstacle::new(Shape::Sphere { radius: 0.03 }), Transform::from_translation(elbow + side * 0.035)));
    app.update();
    app.update();
    let status = chain_status(&app, character);
    assert!(status.min_clearance.is_finite() && status.min_clearance >= -1e-4, "{status:?}");
}

#[test]
fn a_change_the_chain_reads_solves_again_and_one_it_does_not_keeps_the_answer() {
    let (mut app, character, skeleton, goal) = converged_reach();
    let hand = skeleton.bone_index("rfingers").unwrap();
    let chain_dofs = |app: &App| {
        let v = &app.world().get::<CharacterPose>(character).unwrap().values;
        let b = &skeleton.bones()[skeleton.bone_index("rhumerus").unwrap()];
        v[b.dof_offset..b.dof_offset + b.dofs.len()].to_vec()
    };
    // A leg dof: not read by the chain, so its answer stays bit for bit.
    let (before, solves) = (chain_dofs(&app), solve_count(&app, character));
    let femur = &skeleton.bones()[skeleton.bone_index("lfemur").unwrap()];
    app.world_mut().get_mut::<CharacterPose>(character).unwrap().animated[femur.dof_offset] = 0.3;
    app.update();
    assert_eq!(chain_dofs(&app), before);
    assert_eq!(solve_count(&app, character), solves, "a leg change solved the arm again");
    // A root rotation moves the whole chain: the solve runs again and the hand stays on the goal.
    let root = &skeleton.bones()[0];
    let rx = root.dofs.iter().position(|c| c.rotation_axis() == Some(0)).unwrap();
    app.world_mut().get_mut::<CharacterPose>(character).unwrap().animated[root.dof_offset + rx] = 0.2;
    app.update();
    app.update();
    let end = app.world().get::<CharacterWorld>(character).unwrap().ends[hand];
    assert!((end - goal).length() <= 2e-3, "hand at {end}, goal {goal}");
    assert_ne!(chain_dofs(&app), before);
}

#[test]
fn a_solve_cut_short_by_the_iteration_cap_goes_on_next_frame() {
    let (mut app, character, _, _) = reaching(|c| c.with_settings(IkSettings { max_iterations: 1, ..default() }));
    run_until(&mut app, |a| chain_status(a, character).iterations == 1);
    assert_eq!(chain_status(&app, character).reason, StopReason::IterationCap);
    // Nothing moves, yet each frame's single iteration carries on from the last.
    run_until(&mut app, |a| chain_status(a, character).converged);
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

/// A direction from the right elbow square to the forearm and away from the chest.
fn away_from_body(w: &CharacterWorld, skeleton: &Skeleton) -> Vec3 {
    let (upper, fore) = (skeleton.bone_index("rhumerus").unwrap(), skeleton.bone_index("rradius").unwrap());
    let out = w.ends[upper] - w.ends[skeleton.bone_index("thorax").unwrap()];
    let along = (w.ends[fore] - w.starts[fore]).normalize();
    (out - along * out.dot(along)).normalize()
}

/// Moves `target` to `to` in `Update` (before the plugin's sets), once.
fn move_in_update(app: &mut App, target: Entity, to: Vec3) {
    let mut done = false;
    app.add_systems(Update, move |mut transforms: Query<&mut Transform>| {
        if !done {
            transforms.get_mut(target).unwrap().translation = to;
            done = true;
        }
    });
}

#[test]
fn a_target_moved_in_update_is_reached_the_same_frame() {
    let (mut app, character, skeleton, goal) = converged_reach();
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    let goal2 = goal + Vec3::new(0.03, -0.03, 0.02);
    move_in_update(&mut app, target, goal2);
    app.update();
    let hand = app.world().get::<CharacterWorld>(character).unwrap().ends[skeleton.bone_index("rfingers").unwrap()];
    assert!((hand - goal2).length() <= 2e-3, "hand at {hand}, the target moved to {goal2} this frame");
}

#[test]
fn a_character_moved_with_its_goal_sees_the_obstacles_move() {
    let (mut app, character, skeleton, _) = reaching(|c| c);
    app.world_mut().entity_mut(character).insert(Transform::default());
    run_until(&mut app, |a| chain_status(a, character).converged);
    // An obstacle 2 m to the side of the elbow: far from everything, then on the elbow once
    // the character and its goal move 2 m towards it.
    let elbow = app.world().get::<CharacterWorld>(character).unwrap().ends[skeleton.bone_index("rhumerus").unwrap()];
    let shift = Vec3::new(2.0, 0.0, 0.0);
    app.world_mut().spawn((Obstacle::new(Shape::Sphere { radius: 0.03 }), Transform::from_translation(elbow + shift)));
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
    app.world_mut().spawn((Obstacle::new(Shape::Sphere { radius: f64::NAN }), Transform::default()));
    run_until(&mut app, |a| chain_status(a, character).converged);
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].weight = f64::NAN;
    app.update();
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].weight = 1.0;
    app.update();
    assert!(chain_status(&app, character).converged);
}

/// Where the end of `bones`' chain lands, and its world rotation, in a reachable pose of
/// `bones` (each dof at 0.3 of the way from its lower limit, capped at ±1 rad).
fn reachable_goal(skeleton: &Skeleton, bones: &[&str], end: &str) -> (Vec3, Quat) {
    let mut pose = vec![0.0; skeleton.dof_count()];
    for name in bones {
        let b = &skeleton.bones()[skeleton.bone_index(name).unwrap()];
        for k in 0..b.dofs.len() {
            let l = b.limits[k];
            pose[b.dof_offset + k] = l.min.max(-1.0) * 0.3 + l.max.min(1.0) * 0.7;
        }
    }
    let mut w: Vec<BoneWorld> = Vec::new();
    forward_kinematics(skeleton, &pose, &mut w);
    let e = &w[skeleton.bone_index(end).unwrap()];
    (e.end.as_vec3(), bevy::math::DQuat::from_mat3(&e.rotation).as_quat())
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
    let hand = app.world().get::<CharacterWorld>(character).unwrap().ends[hand_index];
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
    let w = app.world().get::<CharacterWorld>(character).unwrap();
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
    let w = app.world().get::<CharacterWorld>(character).unwrap();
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
    let w = app.world().get::<CharacterWorld>(character).unwrap();
    assert!((w.ends[skeleton.bone_index("rfingers").unwrap()] - goal).length() <= 2e-3);
    assert!((w.ends[left] - held).length() <= 1e-4, "the held hand moved to {}", w.ends[left]);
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
fn a_chain_reports_turning_unstable() {
    let (mut app, character, _, _) = reaching(|c| c);
    let events = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let seen = events.clone();
    app.add_observer(move |ev: On<ChainStabilityChanged>| seen.lock().unwrap().push((ev.chain, ev.stable)));
    run_until(&mut app, |a| chain_status(a, character).converged);
    // Out of reach: the chain stops short, and says so once.
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = Vec3::new(-5.0, 1.0, 0.0);
    for _ in 0..5 {
        app.update();
    }
    assert!(!chain_status(&app, character).converged);
    assert_eq!(*events.lock().unwrap(), [(0, true), (0, false)]);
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

#[test]
fn a_refused_chain_says_why() {
    let (mut app, character, _, _) = reaching(|c| IkChain { end: "rfinger".into(), ..c });
    for _ in 0..3 {
        app.update();
    }
    let problem = |app: &App| app.world().get::<IkChainStatus>(character).unwrap().problems[0].clone();
    assert_eq!(problem(&app), Some(IkError::UnknownBone("rfinger".into())));
    assert_eq!(chain_status(&app, character).reason, StopReason::InvalidInput);
    // Fixed: the problem goes, the chain reaches.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].end = "rfingers".into();
    run_until(&mut app, |a| chain_status(a, character).converged);
    assert_eq!(problem(&app), None);
}

#[derive(Resource, Default)]
struct StatusChanges(usize);

#[test]
fn the_status_changes_only_when_an_outcome_does() {
    let (mut app, character, _, goal) = converged_reach();
    app.init_resource::<StatusChanges>()
        .add_systems(Last, |changed: Query<(), Changed<IkChainStatus>>, mut seen: ResMut<StatusChanges>| {
            seen.0 += changed.iter().count()
        });
    app.update();
    app.world_mut().resource_mut::<StatusChanges>().0 = 0;
    for _ in 0..5 {
        app.update();
    }
    assert_eq!(app.world().resource::<StatusChanges>().0, 0, "nothing changed, yet the status was written");
    let target = app.world().get::<IkChains>(character).unwrap().0[0].target.unwrap();
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal + Vec3::new(0.02, 0.0, 0.0);
    app.update();
    assert!(app.world().resource::<StatusChanges>().0 > 0);
}

#[test]
fn a_chain_turned_back_on_solves_afresh() {
    let (mut app, character, skeleton, _) = converged_reach();
    // A far obstacle: the solves see obstacles from here on.
    app.world_mut().spawn((Obstacle::new(Shape::Sphere { radius: 0.03 }), Transform::from_xyz(5.0, 5.0, 5.0)));
    run_until(&mut app, |a| chain_status(a, character).min_clearance.is_finite());
    run_until(&mut app, |a| chain_status(a, character).converged);
    let w = app.world().get::<CharacterWorld>(character).unwrap().clone();
    let upper = skeleton.bone_index("rhumerus").unwrap();
    let side = away_from_body(&w, &skeleton);
    // Off: pure animation, and not converged.
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].enabled = false;
    app.update();
    let off = chain_status(&app, character);
    assert_eq!((off.reason, off.converged), (StopReason::NotSolved, false));
    // An obstacle appears next to the elbow while the chain is off, and stays.
    let at = w.ends[upper] + side * 0.035;
    app.world_mut().spawn((Obstacle::new(Shape::Sphere { radius: 0.03 }), Transform::from_translation(at)));
    app.update();
    app.update();
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].enabled = true;
    app.update();
    let on = chain_status(&app, character);
    assert!(on.min_clearance < 0.1, "the old answer was replayed: {on:?}");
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
    let hand = app.world().get::<CharacterWorld>(character).unwrap().ends[skeleton.bone_index("rfingers").unwrap()];
    assert!((hand - goal).length() <= 2e-3, "the arm alone reaches: {hand} vs {goal}");
    app.world_mut().get_mut::<IkChains>(character).unwrap().0[0].stiffness[0].stiffness = 1.5;
    app.update();
    let status = app.world().get::<IkChainStatus>(character).unwrap();
    assert!(matches!(status.problems[0], Some(IkError::BadStiffness { .. })), "{:?}", status.problems[0]);
}

#[test]
fn a_bvh_character_plays_its_motion_and_reaches() {
    use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
    use bevy_acclaim_ik::bvh::{Bvh, write_bvh};
    use bevy_acclaim_ik::kinematics::{LoadOptions, Motion};
    // The mannequin's walk as BVH, in a folder of its own.
    let dir = std::env::temp_dir().join(format!("bevy_acclaim_ik_bvh_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let o = LoadOptions::default();
    let s = Skeleton::from_asf(&asf, &o).unwrap();
    let bvh = Bvh::from_model(&s, &Motion::from_amc(&amc, &s, &o)).unwrap();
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
        app.world().get::<CharacterWorld>(character).unwrap().starts[skeleton.bone_index("rfingers_end").unwrap()];
    assert!((hand - Vec3::new(-0.35, 0.45, 0.3)).length() <= 2e-3, "{hand}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `CharacterWorld` as the whole forward pass of the final pose gives it, to `f32`
/// rounding (the pass takes sines within 2 ulps; a stale bone is off by far more).
fn world_is_fk_of_pose(app: &App, character: Entity, skeleton: &Skeleton) -> bool {
    let mut fk: Vec<BoneWorld> = Vec::new();
    forward_kinematics(skeleton, &app.world().get::<CharacterPose>(character).unwrap().values, &mut fk);
    let w = app.world().get::<CharacterWorld>(character).unwrap();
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
    let foot = app.world().get::<CharacterWorld>(character).unwrap().ends[left_foot];
    for f in 0..6 {
        app.update();
        assert!(world_is_fk_of_pose(&app, character, &skeleton), "walk frame {f}");
    }
    assert_ne!(app.world().get::<CharacterWorld>(character).unwrap().ends[left_foot], foot, "the legs walk");
    // An edit of `CharacterWorld` from elsewhere lasts a frame: the next pass writes over it.
    app.world_mut().get_mut::<MotionPlayer>(character).unwrap().speed = 0.0;
    app.update();
    app.world_mut().get_mut::<CharacterWorld>(character).unwrap().ends[left_foot] = Vec3::splat(9.0);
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
        player.speed = 0.5 + 0.25 * k as f64;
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
