//! glTF files through Bevy's own glTF loader, headless (no renderer): the scene spawns, its
//! animation plays on its `AnimationPlayer`, and an `IkRig` chain layers over it.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy::world_serialization::WorldInstanceReady;
use bevy_acclaim_ik::AcclaimIkPlugin;
use bevy_acclaim_ik::ecs::*;
use std::time::Duration;

pub(crate) fn app(root: &str) -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin { file_path: root.to_string(), ..default() },
        TransformPlugin,
        bevy::image::ImagePlugin::default(),
        bevy::mesh::MeshPlugin,
        AnimationPlugin,
        bevy::world_serialization::WorldSerializationPlugin,
        bevy::gltf::GltfPlugin::default(),
        AcclaimIkPlugin::default(),
    ));
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)));
    // The glTF loader registers in `finish` (which `App::run` would call).
    app.finish();
    app.cleanup();
    app
}

/// The clip to play once the scene is in.
#[derive(Component)]
pub(crate) struct Play(pub(crate) Handle<AnimationGraph>, pub(crate) AnimationNodeIndex);

pub(crate) fn play_when_ready(
    ready: On<WorldInstanceReady>,
    mut commands: Commands,
    play: Query<&Play>,
    children: Query<&Children>,
    mut players: Query<&mut AnimationPlayer>,
) {
    let Ok(Play(graph, node)) = play.get(ready.entity) else { return };
    for e in children.iter_descendants(ready.entity) {
        if let Ok(mut player) = players.get_mut(e) {
            player.play(*node).repeat();
            commands.entity(e).insert(AnimationGraphHandle(graph.clone()));
        }
    }
}

pub(crate) fn named(app: &mut App, root: Entity, name: &str) -> Entity {
    let mut q = app.world_mut().query::<(Entity, &Name)>();
    let found: Vec<Entity> = q.iter(app.world()).filter(|(_, n)| n.as_str() == name).map(|(e, _)| e).collect();
    let world = app.world();
    *found
        .iter()
        .find(|&&e| {
            let mut at = e;
            while let Some(p) = world.get::<ChildOf>(at) {
                at = p.parent();
                if at == root {
                    return true;
                }
            }
            false
        })
        .unwrap_or_else(|| panic!("no joint `{name}` under the scene"))
}

/// Spawns the scene twice, both playing the clip: with an `IkRig` and `extra`, and alone;
/// waits until the rig is built.
fn rig_and_plain(
    app: &mut App,
    (scene, graph, node): (Handle<WorldAsset>, Handle<AnimationGraph>, AnimationNodeIndex),
    extra: impl Bundle,
) -> (Entity, Entity) {
    let rig =
        app.world_mut().spawn((WorldAssetRoot(scene.clone()), Play(graph.clone(), node), IkRig::default(), extra)).id();
    app.world_mut().entity_mut(rig).observe(play_when_ready);
    let plain = app.world_mut().spawn((WorldAssetRoot(scene), Play(graph, node))).id();
    app.world_mut().entity_mut(plain).observe(play_when_ready);
    let mut waited = 0;
    while app.world().get::<IkRig>(rig).unwrap().joint_count == 0 {
        app.update();
        std::thread::sleep(Duration::from_millis(2));
        waited += 1;
        assert!(waited < 10000, "the scene did not spawn");
    }
    (rig, plain)
}

/// Where the joint `name` under `root` is in the world.
fn at(app: &mut App, root: Entity, name: &str) -> Vec3 {
    let e = named(app, root, name);
    app.world().get::<GlobalTransform>(e).unwrap().translation()
}

/// Loads `file` and its first scene and clip `clip`, as a graph to play.
pub(crate) fn load_scene(
    app: &mut App,
    file: &str,
    clip: usize,
) -> (Handle<WorldAsset>, Handle<AnimationGraph>, AnimationNodeIndex) {
    let assets = app.world().resource::<AssetServer>().clone();
    // The file once, and its scene and clip from it (two labelled loads may read it twice,
    // and the second read would replace the spawned instances).
    let file: Handle<bevy::gltf::Gltf> = assets.load(file.to_string());
    let mut waited = 0;
    while !assets.is_loaded_with_dependencies(&file) {
        app.update();
        std::thread::sleep(Duration::from_millis(2));
        waited += 1;
        assert!(waited < 5000, "the file did not load: {:?}", assets.load_state(&file));
    }
    let gltf = app.world().resource::<Assets<bevy::gltf::Gltf>>().get(&file).unwrap();
    let (scene, clip) = (gltf.scenes[0].clone(), gltf.animations[clip].clone());
    let (graph, node) = AnimationGraph::from_clip(clip);
    let graph = app.world_mut().resource_mut::<Assets<AnimationGraph>>().add(graph);
    (scene, graph, node)
}

/// Spawns `file`'s scene twice, both playing animation `clip`: one with a rig reaching for
/// where `end` is in a bent pose of the clip's first frames, one without. Runs `frames`
/// frames and checks, every frame once the rig is built, that the chain holds the target
/// and that joints outside the chain move exactly as the clip plays them.
fn reach_over_clip(root: &str, file: &str, clip: usize, start: &str, end: &str, outside: &str) {
    let mut app = app(root);
    let (scene, graph, node) = load_scene(&mut app, file, clip);
    let mut waited = 0;
    let target = app.world_mut().spawn(Transform::default()).id();
    let spawn = |app: &mut App, rig: bool| {
        let mut e = app.world_mut().spawn((WorldAssetRoot(scene.clone()), Play(graph.clone(), node)));
        if rig {
            e.insert((IkRig::default(), IkChains(vec![IkChain::new(start, end, target)])));
        }
        e.observe(play_when_ready);
        e.id()
    };
    let (reaching, plain) = (spawn(&mut app, true), spawn(&mut app, false));
    // Until the rig is built and the clip has moved the joints.
    while app.world().get::<IkRig>(reaching).unwrap().joint_count == 0 {
        app.update();
        std::thread::sleep(Duration::from_millis(2));
        waited += 1;
        assert!(waited < 10000, "the scene did not spawn");
    }
    for _ in 0..3 {
        app.update();
    }
    // A reachable goal: the plain copy's `end`, moved a little towards its `start`.
    let (plain_end, plain_start) = (named(&mut app, plain, end), named(&mut app, plain, start));
    let (e, s) = (
        app.world().get::<GlobalTransform>(plain_end).unwrap().translation(),
        app.world().get::<GlobalTransform>(plain_start).unwrap().translation(),
    );
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = e + (s - e) * 0.25;
    let reaching_end = named(&mut app, reaching, end);
    let (a, b) = (named(&mut app, reaching, outside), named(&mut app, plain, outside));
    let mut converged = 0;
    let first = *app.world().get::<Transform>(b).unwrap();
    let mut played = 0.0f32;
    for frame in 0..120 {
        app.update();
        let status = app.world().get::<IkChainStatus>(reaching).unwrap();
        assert_eq!(status.problems.first().cloned().flatten(), None, "frame {frame}");
        let outcome = status.outcomes[0];
        let goal = app.world().get::<Transform>(target).unwrap().translation;
        let end_at = app.world().get::<GlobalTransform>(reaching_end).expect("the instance stays");
        let miss = end_at.translation().distance(goal);
        if outcome.converged {
            converged += 1;
            assert!(miss <= 2e-3, "frame {frame}: {miss} from the goal, {outcome:?}");
        }
        let (ta, tb) = (*app.world().get::<Transform>(a).unwrap(), *app.world().get::<Transform>(b).unwrap());
        played = played.max(tb.rotation.angle_between(first.rotation));
        assert!(ta.rotation.abs_diff_eq(tb.rotation, 1e-6), "frame {frame}: `{outside}` left the clip");
        assert!(ta.translation.abs_diff_eq(tb.translation, 1e-5), "frame {frame}: `{outside}` left the clip");
    }
    assert!(converged >= 118, "converged on {converged} of 120 frames");
    assert!(played > 0.01, "the clip did not move `{outside}` ({played} rad)");
}

#[test]
fn the_skinned_mannequin_loads_and_reaches_over_its_idle_clip() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/assets");
    reach_over_clip(root, "mannequin/mannequin.glb", 0, "lowerback", "rfingers_end", "lfemur");
}

#[test]
fn the_skinned_mannequin_picks_a_ball_up_from_the_floor_on_planted_feet() {
    let mut app = app(concat!(env!("CARGO_MANIFEST_DIR"), "/assets"));
    let (scene, graph, node) = load_scene(&mut app, "mannequin/mannequin.glb", 0);
    let ball = app.world_mut().spawn(Transform::from_xyz(-0.3, 0.07, 0.45)).id();
    let body = IkBody::new(vec![
        IkGoal::reach("rfingers_end", "root", ball),
        IkGoal::pin("lfoot"),
        IkGoal::pin("ltoes"),
        IkGoal::pin("rfoot"),
        IkGoal::pin("rtoes"),
        IkGoal::look_at("head", "lowerneck", Vec3::Z, ball),
    ])
    .with_free_root();
    let (picking, plain) = rig_and_plain(&mut app, (scene, graph, node), ());
    let mut reached = 0;
    // The body starts over the playing clip (its pose off the rest, some joints beyond the
    // humanoid limits the rig gives them).
    for _ in 0..5 {
        app.update();
    }
    app.world_mut().entity_mut(picking).insert(body);
    for frame in 0..90 {
        app.update();
        if frame < 30 {
            continue;
        }
        let status = app.world().get::<IkBodyStatus>(picking).unwrap().clone();
        assert_eq!(status.problem, None);
        let hand = at(&mut app, picking, "rfingers_end");
        let miss = hand.distance(Vec3::new(-0.3, 0.07, 0.45));
        if status.outcome.converged {
            reached += 1;
            assert!(miss <= 2e-3, "frame {frame}: the hand is {miss} m off, {status:?}");
        }
        // The feet stay where the idle clip plants them; the pelvis goes down.
        for foot in ["lfoot", "ltoes", "rfoot", "rtoes"] {
            let slip = at(&mut app, picking, foot).distance(at(&mut app, plain, foot));
            assert!(slip <= 2e-3, "frame {frame}: {foot} slid {slip} m");
        }
        let drop = at(&mut app, plain, "root").y - at(&mut app, picking, "root").y;
        assert!(drop > 0.15, "frame {frame}: the pelvis dropped {drop} m");
        // A crouch, not a fold: the pelvis stays over the feet and above the knees' height
        // from the floor, and the scene's nodes above the hips do not move.
        let (pelvis, ankle) = (at(&mut app, picking, "root"), at(&mut app, picking, "lfoot"));
        assert!(pelvis.y - ankle.y > 0.3, "frame {frame}: the pelvis is {} m above the ankle", pelvis.y - ankle.y);
        let above = |app: &mut App, root: Entity| {
            let hips = named(app, root, "root");
            let parent = app.world().get::<ChildOf>(hips).unwrap().parent();
            *app.world().get::<Transform>(parent).unwrap()
        };
        assert_eq!(above(&mut app, picking), above(&mut app, plain), "frame {frame}: the scene above the hips moved");
    }
    assert!(reached >= 58, "the hand was at the ball on {reached} of 60 frames");
}

#[test]
#[ignore = "needs ../shared (the glTF sample fox)"]
fn the_fox_loads_and_a_leg_reaches_over_its_walk() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/gltf");
    // Fox.glb's clips: Survey, Walk, Run.
    reach_over_clip(root, "Fox.glb", 1, "b_RightLeg01_019", "b_RightFoot02_022", "b_LeftLeg01_015");
}

#[test]
fn the_skinned_mannequin_stands_on_raised_ground() {
    // `IkGround` on a glTF rig over its own clip: on ground 10 cm above the clip's floor, the
    // planted feet stand 10 cm above where the clip alone puts them.
    const RAISE: f32 = 0.1;
    let mut app = app(concat!(env!("CARGO_MANIFEST_DIR"), "/assets"));
    let (scene, graph, node) = load_scene(&mut app, "mannequin/mannequin.glb", 0);
    let ground = IkGround::on_height(|_| Some((RAISE, Vec3::Y)));
    let (raised, plain) = rig_and_plain(&mut app, (scene, graph, node), ground);
    let (mut planted, mut worst) = (0, 0.0f32);
    for frame in 0..120 {
        app.update();
        let status = app.world().get::<IkGroundStatus>(raised).unwrap().clone();
        assert_eq!(status.problem, None, "frame {frame}");
        // Once the pelvis has climbed (at most a leg length a second).
        if frame < 60 {
            continue;
        }
        assert_eq!(status.feet.len(), 2);
        for (ball, foot) in ["ltoes", "rtoes"].into_iter().zip(&status.feet) {
            if foot.stance.planted() {
                planted += 1;
                let rise = at(&mut app, raised, ball).y - at(&mut app, plain, ball).y;
                worst = worst.max((rise - RAISE).abs());
            }
        }
    }
    println!("glTF mannequin on raised ground: {planted} planted foot-frames, worst ball {:.2} mm off", worst * 1e3);
    assert!(planted >= 60, "{planted} planted foot-frames");
    assert!(worst <= 5e-3, "a planted ball is {worst} m off the raised ground's height");
}
