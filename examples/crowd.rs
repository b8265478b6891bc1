//! A crowd of characters, each reaching for its own moving ball.
//!
//! ```text
//! cargo run --release --example crowd -- --characters 10000 --headless --frames 300 [--threads T] [--bones]
//! cargo run --release --features render --example crowd -- --characters 400
//! ```
//!
//! Headless, it times the plugin's system sets (Playback + Solve + Forward + Sync) each
//! frame and ends with `frame_ms median=X p95=Y characters=N converged=M`.

#[cfg(feature = "render")]
mod common;
#[cfg(not(feature = "render"))]
#[path = "common/files.rs"]
mod files;
#[cfg(feature = "render")]
use common::files;

use bevy::app::TaskPoolThreadAssignmentPolicy;
use bevy::prelude::*;
use bevy_acclaim_ik::ecs::SpawnedSkeleton;
use bevy_acclaim_ik::prelude::*;
use std::time::{Duration, Instant};

#[derive(Resource, Default)]
struct FrameTimes {
    start: Option<Instant>,
    ms: Vec<f64>,
    /// Per-set marks of the current frame, and per-set times of all frames.
    marks: Vec<Instant>,
    sets: [Vec<f64>; 4],
}

fn mark(mut times: ResMut<FrameTimes>) {
    times.marks.push(Instant::now());
}

#[derive(Component)]
struct Ball {
    center: Vec3,
    phase: f32,
}

struct Args {
    characters: usize,
    headless: bool,
    frames: usize,
    threads: Option<usize>,
    bones: bool,
    files: files::CharacterFiles,
}

fn parse_args() -> Result<Args, String> {
    let mut a =
        Args { characters: 1000, headless: false, frames: 300, threads: None, bones: false, files: Default::default() };
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut it = raw.iter();
    while let Some(flag) = it.next() {
        let mut value = |name: &str| -> Result<usize, String> {
            it.next().and_then(|v| v.parse().ok()).ok_or(format!("{name} needs a number"))
        };
        match flag.as_str() {
            "--characters" => a.characters = value("--characters")?,
            "--frames" => a.frames = value("--frames")?,
            "--threads" => a.threads = Some(value("--threads")?),
            "--headless" => a.headless = true,
            "--asf" | "--scale" => {
                let v = it.next().ok_or(format!("{flag} needs a value"))?;
                a.files.set(flag, v);
            }
            "--amc" => return Err("the crowd plays no motion: it takes --asf and --scale only".into()),
            "--bones" => a.bones = true,
            // Accepted by every window example (see reach_ball); the crowd ignores them headless.
            "--screenshot" => {
                it.next();
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(a)
}

/// Metres between neighbours on the grid.
const SPACING: f32 = 2.2;

/// Grid placement, [`SPACING`] apart.
fn grid(i: usize, n: usize) -> Vec3 {
    let side = (n as f32).sqrt().ceil() as usize;
    Vec3::new((i % side) as f32, 0.0, (i / side) as f32) * SPACING
}

/// Height of the root over the ground, metres: the mannequin's, and about a CMU subject's
/// at `--scale 0.0564`.
const HIP_HEIGHT: f32 = 0.97;

fn setup(mut commands: Commands, assets: Res<AssetServer>, args: Res<CrowdArgs>) {
    // The skeleton only: the crowd plays no motion and stands in the rest pose.
    let skeleton = args.files.skeleton(&assets);
    for i in 0..args.characters {
        let origin = grid(i, args.characters);
        // In front of the right shoulder of the rest pose (the root is at hip height).
        let center = origin + Vec3::new(-0.56, 0.45 + HIP_HEIGHT, 0.22);
        let ball = commands.spawn((Ball { center, phase: i as f32 * 0.37 }, Transform::from_translation(center))).id();
        let mut character = AcclaimCharacter::new(skeleton.clone());
        character.spawn_bones = args.bones;
        commands.spawn((
            character,
            Transform::from_translation(origin + Vec3::Y * HIP_HEIGHT),
            IkChains(vec![IkChain::new("lowerback", "rfingers", ball)]),
        ));
    }
}

#[derive(Resource)]
struct CrowdArgs {
    characters: usize,
    bones: bool,
    files: files::CharacterFiles,
}

/// Every ball moves every frame along a smooth loop.
fn move_balls(time: Res<Time>, mut balls: Query<(&Ball, &mut Transform)>) {
    let t = time.elapsed_secs();
    balls.par_iter_mut().for_each(|(ball, mut tr)| {
        let a = t * 1.5 + ball.phase;
        tr.translation = ball.center + Vec3::new(0.14 * a.cos(), 0.11 * (0.7 * a).sin(), 0.14 * a.sin());
    });
}

fn start_clock(mut times: ResMut<FrameTimes>) {
    let now = Instant::now();
    times.start = Some(now);
    times.marks.clear();
    times.marks.push(now);
}

fn stop_clock(mut times: ResMut<FrameTimes>) {
    let Some(s) = times.start.take() else { return };
    let now = Instant::now();
    times.ms.push((now - s).as_secs_f64() * 1e3);
    times.marks.push(now);
    if times.marks.len() == 5 {
        for i in 0..4 {
            let d = (times.marks[i + 1] - times.marks[i]).as_secs_f64() * 1e3;
            times.sets[i].push(d);
        }
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[cfg(feature = "render")]
fn draw(
    mut gizmos: Gizmos,
    characters: Query<(&GlobalTransform, &BonePlacements)>,
    balls: Query<&Transform, With<Ball>>,
) {
    for (gt, world) in &characters {
        for (s, e) in world.starts.iter().zip(&world.ends) {
            gizmos.line(gt.transform_point(*s), gt.transform_point(*e), Color::srgb(0.9, 0.8, 0.6));
        }
    }
    for t in &balls {
        gizmos.sphere(Isometry3d::from_translation(t.translation), 0.034, Color::srgb(1.0, 0.3, 0.2));
    }
}

#[cfg(feature = "render")]
fn windowed(app: &mut App, n: usize) {
    app.add_plugins((DefaultPlugins, common::ExamplePlugin)).add_systems(Update, draw).add_systems(
        PostStartup,
        move |mut cams: Query<&mut common::OrbitCamera>| {
            let side = (n as f32).sqrt().ceil() * SPACING;
            for mut o in &mut cams {
                o.focus = Vec3::new(side * 0.5, 0.5, side * 0.5);
                o.radius = side * 1.1 + 3.0;
                o.pitch = 0.6;
            }
        },
    );
}

/// Every core for the compute pool (where `par_iter` runs). Bevy's default gives IO and
/// async a quarter each, which on two cores leaves compute a single thread.
fn compute_heavy(threads: Option<usize>) -> TaskPoolOptions {
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let few = |max| TaskPoolThreadAssignmentPolicy {
        min_threads: 1,
        max_threads: max,
        percent: 0.0,
        on_thread_spawn: None,
        on_thread_destroy: None,
    };
    TaskPoolOptions {
        min_total_threads: n,
        max_total_threads: n + 2,
        io: few(1),
        async_compute: few(1),
        compute: TaskPoolThreadAssignmentPolicy {
            min_threads: n,
            max_threads: n,
            percent: 1.0,
            on_thread_spawn: None,
            on_thread_destroy: None,
        },
    }
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("crowd: {e}");
            std::process::exit(1);
        }
    };
    let mut app = App::new();
    args.files.register_sources(&mut app);
    if args.headless {
        let task_pool = TaskPoolPlugin { task_pool_options: compute_heavy(args.threads) };
        app.add_plugins((MinimalPlugins.set(task_pool), AssetPlugin::default(), TransformPlugin));
        app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)));
    } else {
        #[cfg(feature = "render")]
        windowed(&mut app, args.characters);
        #[cfg(not(feature = "render"))]
        {
            eprintln!("crowd: a window needs `--features render`; use --headless");
            std::process::exit(1);
        }
    }
    app.add_plugins(AcclaimIkPlugin::default())
        .insert_resource(CrowdArgs { characters: args.characters, bones: args.bones, files: args.files.clone() })
        .init_resource::<FrameTimes>()
        .add_systems(Startup, setup)
        .add_systems(Update, move_balls)
        .add_systems(
            PostUpdate,
            (
                start_clock.before(AcclaimIkSystems::Playback),
                mark.after(AcclaimIkSystems::Playback).before(AcclaimIkSystems::Solve),
                mark.after(AcclaimIkSystems::Solve).before(AcclaimIkSystems::Forward),
                mark.after(AcclaimIkSystems::Forward).before(AcclaimIkSystems::Sync),
                stop_clock.after(AcclaimIkSystems::Sync),
            )
                .chain(),
        );
    if !args.headless {
        app.run();
        return;
    }
    app.finish();
    app.cleanup();
    // Wait for the skeleton, then let every character spawn and settle on its ball.
    let t0 = Instant::now();
    loop {
        app.update();
        let world = app.world_mut();
        let ready = world.query::<&SpawnedSkeleton>().iter(world).count();
        if ready == args.characters {
            break;
        }
        let failed = world
            .query::<&AcclaimCharacter>()
            .iter(world)
            .next()
            .is_some_and(|c| world.resource::<AssetServer>().load_state(&c.skeleton).is_failed());
        if failed || t0.elapsed() > Duration::from_secs(120) {
            eprintln!("crowd: the skeleton did not load (run with `cargo run`, or set BEVY_ASSET_ROOT to the repo)");
            std::process::exit(1);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    for _ in 0..10 {
        app.update();
    }
    app.world_mut().resource_mut::<FrameTimes>().ms.clear();
    for _ in 0..args.frames {
        app.update();
    }
    let world = app.world_mut();
    let converged =
        world.query::<&IkChainStatus>().iter(world).filter(|c| c.outcomes.first().is_some_and(|c| c.converged)).count();
    let iterations: f64 = world
        .query::<&IkChainStatus>()
        .iter(world)
        .filter_map(|c| c.outcomes.first())
        .map(|c| c.iterations as f64)
        .sum();
    let iterated = world
        .query::<&IkChainStatus>()
        .iter(world)
        .filter(|c| c.outcomes.first().is_some_and(|c| c.iterations > 0))
        .count();
    // (A chain skipped on a still frame keeps its last solve's outcome.)
    eprintln!(
        "last outcomes: mean iterations {:.2}; {iterated} of {} characters' last outcome iterated (the rest closed form)",
        iterations / args.characters.max(1) as f64,
        args.characters
    );
    let mut times = std::mem::take(&mut *world.resource_mut::<FrameTimes>());
    let mut sets = String::new();
    for (name, v) in ["playback", "solve", "forward", "sync"].iter().zip(times.sets.iter_mut()) {
        if !v.is_empty() {
            sets.push_str(&format!(" {name}={:.3}", percentile(v, 0.5)));
        }
    }
    eprintln!("set medians (ms):{sets}");
    let mut ms = times.ms;
    let median = percentile(&mut ms, 0.5);
    let p95 = percentile(&mut ms, 0.95);
    println!("frame_ms median={median:.3} p95={p95:.3} characters={} converged={converged}", args.characters);
}
