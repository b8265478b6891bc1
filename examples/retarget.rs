//! One motion on two rigs that differ in everything: the skinned mannequin (CMU names, a
//! T-pose, metres, identity bone axes) and the second rig (Mixamo names, an A-pose, bone
//! axes along the bones, centimetres under a 0.01 `Armature`, a long torso on short legs),
//! both `IkRig`s driven by `IkRetarget`; the source skeleton walks beside them.
//!
//! `cargo run --release --features inspector --example retarget` plays the mannequin's walk;
//! `-- --asf A.asf --amc M.amc [--scale S]` or `-- --bvh B.bvh [--scale S]` plays yours (a
//! CMU subject in metres at `--scale 0.0564`, a BVH in centimetres at `--scale 0.01`).
//!
//! The panel sets the speed, foot planting, in place and whether the source is shown, and
//! says what each rig's map did. Right-drag orbits, scroll zooms, F1 opens the inspector.
//! `--screenshot out.png --frames N` saves a screenshot after N frames and exits.

mod common;

use bevy::prelude::*;
use bevy_acclaim_ik::ecs::RetargetCache;
use bevy_acclaim_ik::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};
use common::*;

/// The second rig's glTF (written by `make_mannequin`).
const SECOND_RIG_GLB: &str = "second_rig/second_rig.glb";
/// Where the three stand across: the source, the mannequin, the second rig.
const SOURCE_X: f32 = -1.9;
const MANNEQUIN_X: f32 = -0.6;
const SECOND_RIG_X: f32 = 0.6;
/// The walk starts over after this long (whole laps of the motion), so that the rigs,
/// whose strides differ, stay together.
const WALKWAY_SECONDS: f64 = 4.0;

/// A retargeted rig, by its label in the panel.
#[derive(Component)]
struct Rig(&'static str);

/// The source skeleton, drawn with bone meshes.
#[derive(Component)]
struct Source;

/// A walker (a rig or the source): where it stands across, and where its motion's first
/// frame puts its hips, which the walker's entity is moved back by so that each starts
/// from its own spot (a capture starts wherever its subject stood).
#[derive(Component)]
struct Walker {
    home: f32,
    first: Option<Vec2>,
}

impl Walker {
    fn at(home: f32) -> Self {
        Self { home, first: None }
    }
}

/// The one clock the rigs and the source play on, and the panel's settings.
#[derive(Resource)]
struct Playback {
    time: f64,
    speed: f64,
    playing: bool,
    plant_feet: bool,
    in_place: bool,
    show_source: bool,
    /// The motion's label.
    motion: String,
    handle: Handle<MotionAsset>,
    skeleton: Handle<SkeletonAsset>,
    /// Frames every walker has been posed at time 0 (the clock starts after a few).
    settled: u32,
    /// The middle of the walkers' hips, which the camera follows.
    center: Vec3,
}

fn main() {
    let args = ExampleArgs::parse();
    if args.files.asf.is_some() && args.files.amc.is_none() {
        eprintln!("--asf needs the --amc to play on the rigs");
        std::process::exit(2);
    }
    window_app_with("bevy_acclaim_ik: retarget", args)
        .add_systems(Startup, setup)
        .add_systems(Update, (drive, follow).chain())
        .add_systems(EguiPrimaryContextPass, panel)
        .run();
}

fn setup(mut scene: SceneSetup, assets: Res<AssetServer>) {
    let (skeleton, motion) = scene.character_files("walk.amc");
    let motion = motion.expect("a motion (checked in main)");
    let files = &scene.args.files;
    let label = |p: &Option<std::path::PathBuf>| {
        p.as_ref().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned())
    };
    let name = label(&files.bvh).or(label(&files.amc)).unwrap_or_else(|| "walk.amc (the mannequin's)".into());
    for (x, glb, tag) in [(MANNEQUIN_X, MANNEQUIN_GLB, "mannequin"), (SECOND_RIG_X, SECOND_RIG_GLB, "second rig")] {
        let rig = scene
            .commands
            .spawn((
                WorldAssetRoot(assets.load(GltfAssetLabel::Scene(0).from_asset(glb))),
                IkRig::default(),
                IkRetarget::new(skeleton.clone(), motion.clone()),
                Transform::from_xyz(x, 0.0, 0.0),
                Name::new(tag),
                Rig(tag),
                Walker::at(x),
            ))
            .id();
        // The library's panel shows the frame rate (the rigs have no chains to edit).
        scene.panel.character.get_or_insert(rig);
    }
    let source_skeleton = skeleton.clone();
    let bones = scene.bone_meshes();
    let player = MotionPlayer { playing: false, ..MotionPlayer::new(motion.clone()) };
    scene.commands.spawn((
        AcclaimCharacter::new(skeleton),
        player,
        bones,
        Transform::from_xyz(SOURCE_X, 0.0, 0.0),
        Name::new("source"),
        Source,
        Walker::at(SOURCE_X),
    ));
    scene.commands.insert_resource(Playback {
        time: 0.0,
        speed: 1.0,
        playing: true,
        plant_feet: true,
        in_place: false,
        show_source: true,
        motion: name,
        handle: motion,
        skeleton: source_skeleton,
        settled: 0,
        center: Vec3::new(MANNEQUIN_X, 0.0, 0.0),
    });
}

/// Advances the clock (starting over at the walkway's end) and sets it, with the panel's
/// settings, on the rigs and the source; holds it at 0 until every walker is posed, to
/// take where its first frame puts it.
#[allow(clippy::type_complexity)] // a Bevy system's parameters
fn drive(
    time: Res<Time>,
    mut playback: ResMut<Playback>,
    motions: Res<Assets<MotionAsset>>,
    mut rigs: Query<(&mut IkRetarget, Option<&RetargetCache>, &mut Transform, &mut Walker), Without<Source>>,
    mut source: Query<(&mut MotionPlayer, &mut Visibility, &BonePlacements, &mut Transform, &mut Walker), With<Source>>,
) {
    let Some(duration) = motions.get(&playback.handle).map(|m| m.motion.duration()) else { return };
    let walkway = if duration > 0.0 { duration * (WALKWAY_SECONDS / duration).ceil() } else { WALKWAY_SECONDS };
    // Each walker's hips in its own space: the retargeted pose's, and the source's.
    let rig_hips = |cache: Option<&RetargetCache>| {
        let cache = cache?;
        let hips = cache.plan()?.humanoids()[1].hips;
        cache.pose().world.get(hips).map(|w| w.start.as_vec3())
    };
    let mut hips: Vec<Option<Vec3>> = rigs.iter().map(|(_, cache, _, _)| rig_hips(cache)).collect();
    // The source's hips as the plans found them (its root may be a node on the ground).
    let source_hips = rigs.iter().find_map(|(_, cache, _, _)| Some(cache?.plan()?.humanoids()[0].hips));
    hips.extend(source.iter().map(|(.., placements, _, _)| placements.starts.get(source_hips?).copied()));
    if playback.settled < 3 {
        // Posed at time 0 for a few frames: the first frame's hips are the anchors. (A rig
        // the motion cannot play on says why in the panel; the others play.)
        let failed = rigs.iter().any(|(r, ..)| r.problem.is_some());
        let posed = hips.iter().all(Option::is_some) || failed;
        playback.settled = if posed { playback.settled + 1 } else { 0 };
        let walkers = rigs.iter_mut().map(|(.., w)| w).chain(source.iter_mut().map(|(.., w)| w));
        for (mut walker, at) in walkers.zip(&hips) {
            walker.first = at.map(|p| p.xz());
        }
    } else if playback.playing {
        playback.time += time.delta_secs_f64() * playback.speed;
        if playback.time >= walkway {
            playback.time = 0.0;
        }
    }
    let (in_place, now) = (playback.in_place, playback.time);
    // Home across, less the first frame's place (in place, the motion holds the hips there).
    let place = |walker: &Walker, t: &mut Transform| {
        let first = if in_place { Vec2::ZERO } else { walker.first.unwrap_or_default() };
        let at = Vec3::new(walker.home - first.x, 0.0, -first.y);
        if t.translation != at {
            t.translation = at;
        }
    };
    for (mut r, _, mut t, walker) in &mut rigs {
        r.playing = false;
        r.time = now;
        r.settings.plant_feet = playback.plant_feet;
        r.settings.in_place = in_place;
        place(&walker, &mut t);
    }
    for (mut player, mut visibility, _, mut t, walker) in &mut source {
        player.time = now;
        player.in_place = in_place;
        let shown = if playback.show_source { Visibility::Inherited } else { Visibility::Hidden };
        visibility.set_if_neq(shown);
        place(&walker, &mut t);
    }
    // The middle of the hips, in the world.
    let walkers = rigs.iter().map(|(_, _, t, _)| t.translation).chain(source.iter().map(|(.., t, _)| t.translation));
    let placed: Vec<Vec3> = walkers.zip(&hips).filter_map(|(t, at)| at.map(|p| t + p)).collect();
    if !placed.is_empty() {
        playback.center = placed.iter().sum::<Vec3>() / placed.len() as f32;
    }
}

/// The camera follows the walkers from the front.
fn follow(playback: Res<Playback>, mut cameras: Query<&mut OrbitCamera>, mut placed: Local<bool>) {
    for mut camera in &mut cameras {
        if !*placed {
            (camera.radius, camera.yaw, camera.pitch) = (4.7, 0.35, 0.16);
        }
        camera.focus = Vec3::new(playback.center.x, 0.85, playback.center.z);
    }
    *placed = true;
}

/// The panel: the motion, speed, planting, in place, the source, and each rig's map.
fn panel(
    mut contexts: EguiContexts,
    mut playback: ResMut<Playback>,
    rigs: Query<(&Rig, &IkRetarget)>,
    assets: Res<AssetServer>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let red = egui::Color32::from_rgb(230, 90, 80);
    egui::Window::new("retarget").anchor(egui::Align2::LEFT_TOP, [10.0, 10.0]).default_width(280.0).show(ctx, |ui| {
        ui.label(format!("motion: {}", playback.motion));
        let states =
            [("skeleton", assets.load_state(&playback.skeleton)), ("motion", assets.load_state(&playback.handle))];
        for (what, state) in states {
            if let bevy::asset::LoadState::Failed(e) = state {
                // (The message's first line: the rest is the error's backtrace.)
                let why = e.to_string();
                ui.colored_label(red, format!("the {what} did not load: {}", why.lines().next().unwrap_or_default()));
            }
        }
        ui.label("left to right: the source, the mannequin, the second rig");
        ui.horizontal(|ui| {
            ui.checkbox(&mut playback.playing, "play");
            ui.add(egui::Slider::new(&mut playback.speed, 0.0..=2.0).text("speed"));
        });
        ui.checkbox(&mut playback.plant_feet, "foot planting");
        ui.checkbox(&mut playback.in_place, "in place");
        ui.checkbox(&mut playback.show_source, "source skeleton");
        let mut rigs: Vec<_> = rigs.iter().collect();
        rigs.sort_by_key(|(rig, _)| rig.0);
        for (rig, retarget) in rigs {
            ui.separator();
            match (&retarget.problem, &retarget.report) {
                (Some(why), _) => {
                    ui.colored_label(red, format!("{}: {why}", rig.0));
                }
                (None, Some(report)) => {
                    ui.label(format!("{}: {} mapped, {} unmapped", rig.0, report.mapped.len(), report.unmapped.len()));
                    egui::CollapsingHeader::new(format!("{} map", rig.0)).show(ui, |ui| {
                        for (bone, joint, source) in &report.mapped {
                            ui.label(format!("{bone} ← {source} ({joint:?})"));
                        }
                        ui.label(format!("unmapped: {}", report.unmapped.join(", ")));
                    });
                }
                (None, None) => {
                    ui.label(format!("{}: loading…", rig.0));
                }
            }
        }
    });
    Ok(())
}
