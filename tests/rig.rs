//! IK rigs on entity hierarchies (as a spawned glTF scene has: `Name`, `Transform`,
//! `ChildOf`), headless. Reachable targets come from a twin hierarchy posed by hand and
//! placed by Bevy's own transform propagation, so nothing here trusts our forward pass.

use bevy::animation::{AnimatedBy, AnimationTargetId, animated_field};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_acclaim_ik::AcclaimIkPlugin;
use bevy_acclaim_ik::ecs::*;
use bevy_acclaim_ik::kinematics::ik::{IkError, StopReason};
use std::time::Duration;

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin::default(),
        TransformPlugin,
        AnimationPlugin,
        AcclaimIkPlugin::default(),
    ));
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)));
    app
}

/// Joint names, parents (index into this list, `None` = the root) and local transforms: a
/// rotated, translated and scaled root, a scaled spine, a side branch (head) and an arm.
fn layout() -> Vec<(&'static str, Option<usize>, Transform)> {
    let t = |x, y, z| Transform::from_xyz(x, y, z);
    vec![
        ("hips", None, t(0.0, 1.0, 0.0).with_rotation(Quat::from_rotation_x(0.3))),
        ("spine", Some(0), t(0.0, 0.5, 0.0).with_rotation(Quat::from_rotation_z(0.2)).with_scale(Vec3::splat(2.0))),
        ("head", Some(1), t(0.0, 0.3, 0.0)),
        ("shoulder", Some(1), t(0.2, 0.2, 0.0).with_rotation(Quat::from_rotation_y(0.4))),
        ("elbow", Some(3), t(0.3, 0.0, 0.0)),
        ("wrist", Some(4), t(0.3, 0.0, 0.0).with_rotation(Quat::from_rotation_z(-0.3))),
        ("hand", Some(5), t(0.1, 0.0, 0.0)),
    ]
}

fn root_transform() -> Transform {
    Transform::from_xyz(1.0, 0.0, -2.0).with_rotation(Quat::from_rotation_y(0.7)).with_scale(Vec3::splat(0.5))
}

/// Spawns the hierarchy under a new root; returns the root and the joints in `joints()` order.
fn spawn_hierarchy(world: &mut World, name: &str) -> (Entity, Vec<Entity>) {
    let root = world.spawn((Name::new(name.to_string()), root_transform())).id();
    let mut entities: Vec<Entity> = Vec::new();
    for (n, parent, t) in layout() {
        let parent = parent.map_or(root, |p| entities[p]);
        entities.push(world.spawn((Name::new(n), t, ChildOf(parent))).id());
    }
    (root, entities)
}

fn index(name: &str) -> usize {
    layout().iter().position(|j| j.0 == name).unwrap()
}

struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn angle(&mut self) -> f32 {
        (self.unit() - 0.5) * 1.6
    }
}

/// A reachable point: where the hand is with the arm joints turned at random.
fn reachable_target(app: &mut App, rng: &mut Lcg) -> Vec3 {
    let (twin, joints) = spawn_hierarchy(app.world_mut(), "twin");
    for name in ["shoulder", "elbow", "wrist"] {
        let mut t = app.world_mut().get_mut::<Transform>(joints[index(name)]).unwrap();
        t.rotation *= Quat::from_euler(EulerRot::XYZ, rng.angle(), rng.angle(), rng.angle());
    }
    app.update();
    let p = app.world().get::<GlobalTransform>(joints[index("hand")]).unwrap().translation();
    app.world_mut().entity_mut(twin).despawn();
    p
}

/// A target at `goal`, and a rig `rig` whose chain reaches from the shoulder to the hand for
/// it: the rig, its joints and the target.
fn reaching_rig(app: &mut App, goal: Vec3, rig: IkRig) -> (Entity, Vec<Entity>, Entity) {
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let (root, joints) = spawn_hierarchy(app.world_mut(), "rig");
    app.world_mut().entity_mut(root).insert((rig, IkChains(vec![IkChain::new("shoulder", "hand", target)])));
    (root, joints, target)
}

type Events = std::sync::Arc<std::sync::Mutex<Vec<ChainStabilityChanged>>>;

/// A rig that has reached a target, and every `ChainStabilityChanged` it fired.
fn converged_rig() -> (App, Entity, Vec<Entity>, Events) {
    let mut app = app();
    let goal = reachable_target(&mut app, &mut Lcg(21));
    let (rig, joints, _) = reaching_rig(&mut app, goal, IkRig::default());
    let events = Events::default();
    let seen = events.clone();
    app.world_mut().add_observer(move |e: On<ChainStabilityChanged>| seen.lock().unwrap().push(*e.event()));
    app.update();
    assert!(status(&app, rig).0.unwrap().converged);
    (app, rig, joints, events)
}

fn status(app: &App, rig: Entity) -> (Option<bevy_acclaim_ik::kinematics::ik::IkStatus>, Option<IkError>) {
    let s = app.world().get::<IkChainStatus>(rig).unwrap();
    (s.outcomes.first().copied(), s.problems.first().cloned().flatten())
}

fn hand(app: &App, joints: &[Entity]) -> Vec3 {
    app.world().get::<GlobalTransform>(joints[index("hand")]).unwrap().translation()
}

#[test]
fn a_rig_reaches_under_rotated_translated_and_scaled_parents() {
    let mut app = app();
    let mut rng = Lcg(11);
    let (rig, joints, target) = reaching_rig(&mut app, Vec3::ZERO, IkRig::default());
    let untouched: Vec<(usize, Transform)> =
        ["hips", "spine", "head", "hand"].iter().map(|n| (index(n), layout()[index(n)].2)).collect();
    for round in 0..8 {
        let goal = reachable_target(&mut app, &mut rng);
        app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal;
        app.update();
        let (outcome, problem) = status(&app, rig);
        assert_eq!(problem, None);
        let outcome = outcome.unwrap();
        assert!(outcome.converged, "round {round}: {outcome:?}");
        // Tolerance 1e-3 in the rig's units; the root's scale is 0.5.
        let miss = hand(&app, &joints).distance(goal);
        assert!(miss <= 0.5e-3 + 1e-5, "round {round}: the hand is {miss} from the target");
        assert!((miss - 0.5 * outcome.error as f32).abs() < 1e-5, "round {round}: {miss} vs {outcome:?}");
        for (i, t) in &untouched {
            assert_eq!(app.world().get::<Transform>(joints[*i]).unwrap(), t, "{} moved", layout()[*i].0);
        }
    }
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().joint_count, 7);
}

#[test]
fn chains_name_joints_by_entity() {
    let mut app = app();
    let goal = reachable_target(&mut app, &mut Lcg(5));
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let (rig, joints) = spawn_hierarchy(app.world_mut(), "rig");
    let chain = IkChain::between(joints[index("shoulder")], joints[index("hand")], target);
    let wrong = IkChain::between(target, joints[index("hand")], target);
    app.world_mut().entity_mut(rig).insert((IkRig::default(), IkChains(vec![chain, wrong])));
    app.update();
    app.update();
    let s = app.world().get::<IkChainStatus>(rig).unwrap();
    assert!(s.outcomes[0].converged, "{:?}", s.outcomes[0]);
    assert!(matches!(s.problems[1], Some(IkError::UnknownBone(_))), "{:?}", s.problems[1]);
    assert!(hand(&app, &joints).distance(goal) <= 0.5e-3 + 1e-5);
}

#[test]
fn renamed_despawned_and_reparented_joints_get_a_status() {
    let mut app = app();
    let goal = reachable_target(&mut app, &mut Lcg(3));
    let (rig, joints, _) = reaching_rig(&mut app, goal, IkRig::default());
    let converged = |app: &App| status(app, rig).0.is_some_and(|s| s.converged);
    app.update();
    assert!(converged(&app));

    // Renamed: the chain's end is gone by that name.
    *app.world_mut().get_mut::<Name>(joints[index("hand")]).unwrap() = Name::new("palm");
    app.update();
    assert_eq!(status(&app, rig).1, Some(IkError::UnknownBone("hand".into())));
    assert!(!converged(&app));
    *app.world_mut().get_mut::<Name>(joints[index("hand")]).unwrap() = Name::new("hand");
    app.update();
    assert!(converged(&app), "{:?}", status(&app, rig));

    // Re-parented under the head: the shoulder no longer leads to the hand.
    app.world_mut().entity_mut(joints[index("hand")]).insert(ChildOf(joints[index("head")]));
    app.update();
    assert!(status(&app, rig).1.is_some(), "{:?}", status(&app, rig));
    app.world_mut().entity_mut(joints[index("hand")]).insert(ChildOf(joints[index("wrist")]));
    app.update();
    assert!(converged(&app), "{:?}", status(&app, rig));

    // Despawned (with the hand below it).
    app.world_mut().entity_mut(joints[index("wrist")]).despawn();
    app.update();
    assert_eq!(status(&app, rig).1, Some(IkError::UnknownBone("hand".into())));
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().joint_count, 5);
}

/// The animation target id of joint `i` under a root named `root`: the names from the root down.
fn target_id(root: &str, i: usize) -> AnimationTargetId {
    let mut path = vec![i];
    while let Some(p) = layout()[*path.last().unwrap()].1 {
        path.push(p);
    }
    let names: Vec<Name> = std::iter::once(Name::new(root.to_string()))
        .chain(path.iter().rev().map(|&k| Name::new(layout()[k].0)))
        .collect();
    AnimationTargetId::from_names(names.iter())
}

/// A clip turning the elbow and moving the hips (a translation the rig must follow).
fn clip(root: &str) -> AnimationClip {
    let mut clip = AnimationClip::default();
    let times = [0.0, 0.5, 1.0, 1.5, 2.0];
    let elbow = layout()[index("elbow")].2.rotation;
    let turns = [0.0, 0.6, 1.2, 0.4, 0.0].map(|a| elbow * Quat::from_rotation_z(a));
    let curve = UnevenSampleAutoCurve::new(times.into_iter().zip(turns)).unwrap();
    clip.add_curve_to_target(
        target_id(root, index("elbow")),
        AnimatableCurve::new(animated_field!(Transform::rotation), curve),
    );
    let hips = [0.0, 0.1, 0.0, -0.1, 0.0].map(|d| Vec3::new(0.0, 1.0 + d, d));
    let curve = UnevenSampleAutoCurve::new(times.into_iter().zip(hips)).unwrap();
    clip.add_curve_to_target(
        target_id(root, index("hips")),
        AnimatableCurve::new(animated_field!(Transform::translation), curve),
    );
    clip
}

/// Spawns a hierarchy playing `clip` in a loop.
fn animated(app: &mut App, name: &str) -> (Entity, Vec<Entity>) {
    let (root, joints) = spawn_hierarchy(app.world_mut(), name);
    let clip = app.world_mut().resource_mut::<Assets<AnimationClip>>().add(clip(name));
    let (graph, node) = AnimationGraph::from_clip(clip);
    let graph = app.world_mut().resource_mut::<Assets<AnimationGraph>>().add(graph);
    let mut player = AnimationPlayer::default();
    player.play(node).repeat();
    app.world_mut().entity_mut(root).insert((player, AnimationGraphHandle(graph)));
    for (i, &e) in joints.iter().enumerate() {
        app.world_mut().entity_mut(e).insert((target_id(name, i), AnimatedBy(root)));
    }
    (root, joints)
}

#[test]
fn ik_layers_over_an_animation_clip() {
    let mut app = app();
    let mut rng = Lcg(9);
    let goal = reachable_target(&mut app, &mut rng);
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    // The same clip on three copies: reaching, at weight 0, and with no rig at all.
    let (reaching, reaching_joints) = animated(&mut app, "a");
    let (weightless, weightless_joints) = animated(&mut app, "b");
    let (_, plain_joints) = animated(&mut app, "c");
    app.world_mut()
        .entity_mut(reaching)
        .insert((IkRig::default(), IkChains(vec![IkChain::new("shoulder", "hand", target)])));
    app.world_mut()
        .entity_mut(weightless)
        .insert((IkRig::default(), IkChains(vec![IkChain::new("shoulder", "hand", target).with_weight(0.0)])));
    let mut hips_moved = 0.0f32;
    for frame in 0..150 {
        app.update();
        if frame < 2 {
            continue;
        }
        let t = |joints: &[Entity], name: &str| *app.world().get::<Transform>(joints[index(name)]).unwrap();
        // At weight 0 the clip plays untouched.
        for name in ["hips", "elbow", "shoulder", "wrist"] {
            let (w, p) = (t(&weightless_joints, name), t(&plain_joints, name));
            assert!(w.rotation.abs_diff_eq(p.rotation, 1e-6), "frame {frame}, {name}: {w:?} vs {p:?}");
            assert!(w.translation.distance(p.translation) < 1e-6, "frame {frame}, {name}");
        }
        // The reaching copy follows the animated hips and still holds the target.
        assert_eq!(t(&reaching_joints, "hips").translation, t(&plain_joints, "hips").translation);
        hips_moved = hips_moved.max(t(&plain_joints, "hips").translation.distance(Vec3::Y));
        let (outcome, problem) = status(&app, reaching);
        assert_eq!(problem, None);
        assert!(outcome.unwrap().converged, "frame {frame}: {outcome:?}");
        assert!(hand(&app, &reaching_joints).distance(goal) <= 0.5e-3 + 1e-5, "frame {frame}");
    }
    assert!(hips_moved > 0.05, "the clip did not play: {hips_moved}");
}

#[test]
fn rig_chains_steer_round_obstacles_and_report_stability() {
    let (mut app, rig, joints, events) = converged_rig();
    // A sphere on the wrist's path: the chain bends round it, or says it cannot.
    let wrist = app.world().get::<GlobalTransform>(joints[index("wrist")]).unwrap().translation();
    let elbow = app.world().get::<GlobalTransform>(joints[index("elbow")]).unwrap().translation();
    let shape = bevy_acclaim_ik::kinematics::ik::Shape::Sphere { radius: 0.02 };
    app.world_mut().spawn((Obstacle::new(shape), Transform::from_translation((wrist + elbow) / 2.0)));
    for _ in 0..5 {
        app.update();
    }
    let outcome = status(&app, rig).0.unwrap();
    assert!(outcome.min_clearance.is_finite() && outcome.min_clearance >= -1e-9, "{outcome:?}");
    let events = events.lock().unwrap();
    assert_eq!(events.first().map(|e| (e.entity, e.stable)), Some((rig, true)), "{events:?}");
}

#[test]
fn rig_joints_keep_to_their_cones() {
    use bevy_acclaim_ik::kinematics::ConeLimit;
    let mut app = app();
    let mut rng = Lcg(33);
    // The forearm runs along the elbow's x axis: it may swing 0.35 rad and twist 0.2.
    let cone = ConeLimit::new(Vec3::X.as_dvec3(), 0.35, (-0.2, 0.2));
    let (rig, joints, target) = reaching_rig(&mut app, Vec3::ZERO, IkRig::default().with_cone("elbow", cone));
    let rest = layout()[index("elbow")].2.rotation.as_dquat();
    let (mut converged, mut held) = (0, 0);
    for _ in 0..20 {
        let goal = reachable_target(&mut app, &mut rng);
        app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal;
        app.update();
        converged += status(&app, rig).0.unwrap().converged as usize;
        let elbow = app.world().get::<Transform>(joints[index("elbow")]).unwrap().rotation.as_dquat();
        let local = rest.inverse() * elbow;
        // (f32 transforms: inside to their rounding.)
        let (swing, twist) = cone.swing_twist(local);
        let angle = swing.to_axis_angle().1;
        assert!(angle <= 0.35 + 1e-5 && twist.abs() <= 0.2 + 1e-5, "{swing:?} {twist}");
        held += (angle > 0.35 - 1e-4 || twist.abs() > 0.2 - 1e-4) as usize;
    }
    assert!(converged >= 10, "{converged} of 20 converged");
    assert!(held > 0, "the elbow never reached its cone's edge");
    // A cone naming no joint: the rig says so, and builds again once it is fixed.
    app.world_mut().get_mut::<IkRig>(rig).unwrap().cones[0].0 = "knee".into();
    app.update();
    let problem = app.world().get::<IkRig>(rig).unwrap().problem.clone();
    assert!(problem.as_deref().is_some_and(|p| p.contains("knee")), "{problem:?}");
    app.world_mut().get_mut::<IkRig>(rig).unwrap().cones[0].0 = "elbow".into();
    app.update();
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().problem, None);
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().joint_count, 7);
    // Rebuilt from the joints it knew, the elbow kept its first rest: the cone did not move
    // (solves after the rebuild still keep it inside the cone about the first rest).
    for _ in 0..5 {
        let goal = reachable_target(&mut app, &mut rng);
        app.world_mut().get_mut::<Transform>(target).unwrap().translation = goal;
        app.update();
        let elbow = app.world().get::<Transform>(joints[index("elbow")]).unwrap().rotation.as_dquat();
        let (swing, twist) = cone.swing_twist(rest.inverse() * elbow);
        assert!(swing.to_axis_angle().1 <= 0.35 + 1e-5 && twist.abs() <= 0.2 + 1e-5, "{swing:?} {twist}");
    }
}

#[test]
fn a_rig_that_stops_building_reports_its_stable_chains_unstable() {
    use bevy_acclaim_ik::kinematics::ConeLimit;
    let (mut app, rig, _, events) = converged_rig();
    // A cone on a joint the hierarchy does not have: the rig cannot build.
    let cone = ConeLimit::new(Vec3::X.as_dvec3(), 0.35, (-0.2, 0.2));
    app.world_mut().get_mut::<IkRig>(rig).unwrap().cones.push(("knee".into(), cone));
    app.update();
    let (outcome, problem) = status(&app, rig);
    assert_eq!(outcome.unwrap().reason, StopReason::InvalidInput);
    assert!(matches!(problem, Some(IkError::BadProblem(_))), "{problem:?}");
    let stable = |events: &std::sync::Mutex<Vec<ChainStabilityChanged>>| {
        events.lock().unwrap().iter().map(|e| e.stable).collect::<Vec<_>>()
    };
    assert_eq!(stable(&events), [true, false]);
    // Mended: it builds, reaches and says so.
    app.world_mut().get_mut::<IkRig>(rig).unwrap().cones.clear();
    for _ in 0..3 {
        app.update();
    }
    assert!(status(&app, rig).0.unwrap().converged);
    assert_eq!(stable(&events), [true, false, true]);
}
