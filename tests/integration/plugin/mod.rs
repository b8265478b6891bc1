//! The Bevy plugin, headless: MinimalPlugins + AssetPlugin + TransformPlugin, no renderer.
//! The helpers are here, the tests in a module per topic.

use bevy::asset::LoadState;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_acclaim_ik::AcclaimIkPlugin;
use bevy_acclaim_ik::ecs::*;
use bevy_acclaim_ik::kinematics::ik::{IkError, IkSettings, IkStatus, StopReason};
use bevy_acclaim_ik::kinematics::{BoneWorld, Skeleton, forward_kinematics};
use std::time::Duration;

mod bad_input;
mod body;
mod edits;
mod ground;
mod playback;
mod reach;
mod tracking;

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
    let mut q = world.query_filtered::<(&Transform, &GlobalTransform), With<CharacterBone>>();
    q.iter(world).all(|(t, g)| t.translation.is_finite() && t.rotation.is_finite() && g.translation().is_finite())
}

/// The character's bone placements.
fn placements(app: &App, character: Entity) -> BonePlacements {
    app.world().get::<BonePlacements>(character).unwrap().clone()
}

/// The mannequin loaded and placed in its rest pose: the app, the character, its placements
/// and its skeleton.
fn standing_mannequin() -> (App, Entity, BonePlacements, std::sync::Arc<Skeleton>) {
    let mut app = app();
    let character = load_character(&mut app, MANNEQUIN);
    app.update();
    let start = placements(&app, character);
    let skeleton = skeleton_of(&app, character);
    (app, character, start, skeleton)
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

/// A direction from the right elbow square to the forearm and away from the chest.
fn away_from_body(w: &BonePlacements, skeleton: &Skeleton) -> Vec3 {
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
