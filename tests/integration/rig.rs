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
        .insert((IkRig::default(), IkChains(vec![IkChain::new("shoulder", "hand", target).with_blend(0.0)])));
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
    // Placed while the chain is off (the arm back at its animated pose), so the solve that
    // follows starts outside it and must bend round it to where the arm was.
    app.world_mut().get_mut::<IkChains>(rig).unwrap().0[0].enabled = false;
    app.update();
    app.world_mut().spawn((IkObstacle::sphere(0.02), Transform::from_translation((wrist + elbow) / 2.0)));
    app.world_mut().get_mut::<IkChains>(rig).unwrap().0[0].enabled = true;
    for _ in 0..5 {
        app.update();
    }
    let outcome = status(&app, rig).0.unwrap();
    assert!(outcome.min_clearance.is_finite() && outcome.min_clearance >= -1e-9, "{outcome:?}");
    assert!(outcome.start_clearance >= 0.0, "{outcome:?}");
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

/// The animated rotation dofs of joint `name` in the rig's pose.
fn animated_rotation(app: &App, rig: Entity, name: &str) -> [f64; 3] {
    let skeleton = &app.world().get::<SpawnedSkeleton>(rig).unwrap().skeleton;
    let bone = &skeleton.bones()[skeleton.bone_index(name).unwrap()];
    let pose = app.world().get::<CharacterPose>(rig).unwrap();
    let v = &pose.animated[bone.dof_offset + 3..bone.dof_offset + 6];
    [v[0], v[1], v[2]]
}

#[test]
fn a_half_weight_on_a_still_rig_stays_half_way() {
    let mut app = app();
    let goal = reachable_target(&mut app, &mut Lcg(21));
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let (rig, joints) = spawn_hierarchy(app.world_mut(), "rig");
    app.update();
    let start = hand(&app, &joints).distance(goal);
    // (Without the pull, whose polish would move the solved pose over many frames.)
    let settings = bevy_acclaim_ik::kinematics::ik::IkSettings { pull: 0.0, ..default() };
    let chain = IkChain::new("shoulder", "hand", target).with_blend(0.5).with_settings(settings);
    app.world_mut().entity_mut(rig).insert((IkRig::default(), IkChains(vec![chain])));
    app.update();
    let half_way = hand(&app, &joints).distance(goal);
    let mut at_100 = 0.0;
    for frame in 0..200 {
        app.update();
        // Nothing animates the rig: its animated pose stays the rest, not IK's last answer.
        for name in ["shoulder", "elbow", "wrist"] {
            let a = animated_rotation(&app, rig, name);
            assert!(a.iter().all(|v| v.abs() < 1e-6), "frame {frame}: {name}'s animated pose crept to {a:?}");
        }
        if frame == 100 {
            at_100 = hand(&app, &joints).distance(goal);
        }
    }
    let end = hand(&app, &joints).distance(goal);
    assert!(half_way > 0.05 * start && half_way < 0.95 * start, "{start} → {half_way}");
    assert!((end - half_way).abs() < 1e-6, "the hand crept from {half_way} to {end} from the target");
    assert!((end - at_100).abs() < 1e-6, "the hand still moves: {at_100} → {end}");
}

#[test]
fn a_chain_turned_off_gives_the_joints_back_to_the_animation() {
    let (mut app, rig, joints, _) = converged_rig();
    let moved = ["shoulder", "elbow", "wrist"]
        .iter()
        .filter(|n| *app.world().get::<Transform>(joints[index(n)]).unwrap() != layout()[index(n)].2)
        .count();
    assert!(moved > 0, "the chain moved no joint");
    app.world_mut().get_mut::<IkChains>(rig).unwrap().0[0].enabled = false;
    app.update();
    app.update();
    for (i, (name, _, rest)) in layout().iter().enumerate() {
        let t = app.world().get::<Transform>(joints[i]).unwrap();
        assert!(t.rotation.abs_diff_eq(rest.rotation, 1e-6), "{name}: {t:?}, not its animated {rest:?}");
    }
    // And on again: it reaches again.
    app.world_mut().get_mut::<IkChains>(rig).unwrap().0[0].enabled = true;
    app.update();
    assert!(status(&app, rig).0.unwrap().converged);
}

#[test]
fn under_a_clip_of_some_joints_the_others_keep_their_animated_pose() {
    let mut app = app();
    let goal = reachable_target(&mut app, &mut Lcg(9));
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    // The clip turns the elbow and moves the hips; the shoulder and wrist are not animated.
    let (half, half_joints) = animated(&mut app, "a");
    let (off, off_joints) = animated(&mut app, "b");
    let (_, plain_joints) = animated(&mut app, "c");
    let chain = IkChain::new("shoulder", "hand", target);
    app.world_mut().entity_mut(half).insert((IkRig::default(), IkChains(vec![chain.clone().with_blend(0.5)])));
    app.world_mut().entity_mut(off).insert((IkRig::default(), IkChains(vec![chain])));
    let t = |app: &App, joints: &[Entity], name: &str| *app.world().get::<Transform>(joints[index(name)]).unwrap();
    for frame in 0..200 {
        if frame == 100 {
            app.world_mut().get_mut::<IkChains>(off).unwrap().0[0].enabled = false;
        }
        app.update();
        if frame < 2 {
            continue;
        }
        for name in ["shoulder", "wrist"] {
            let a = animated_rotation(&app, half, name);
            assert!(a.iter().all(|v| v.abs() < 1e-6), "frame {frame}: {name}'s animated pose crept to {a:?}");
        }
        // The elbow's animated pose is the clip's.
        let elbow = t(&app, &plain_joints, "elbow").rotation;
        let rest = layout()[index("elbow")].2.rotation;
        let [x, y, z] = animated_rotation(&app, half, "elbow");
        let read = rest.as_dquat() * bevy::math::DQuat::from_euler(EulerRot::ZYX, z, y, x);
        assert!(read.as_quat().abs_diff_eq(elbow, 1e-5), "frame {frame}: elbow {read:?} vs the clip's {elbow:?}");
        if frame > 101 {
            // Turned off: every joint is the clip's again.
            for name in ["hips", "shoulder", "elbow", "wrist", "hand"] {
                let (a, b) = (t(&app, &off_joints, name), t(&app, &plain_joints, name));
                assert!(a.rotation.abs_diff_eq(b.rotation, 1e-6), "frame {frame}, {name}: {a:?} vs {b:?}");
            }
        }
    }
    // Half way: the half-weight hand is off the target, and not where the clip has it.
    let miss = hand(&app, &half_joints).distance(goal);
    let plain = hand(&app, &plain_joints).distance(goal);
    assert!(miss > 1e-3 && miss < 0.95 * plain, "half-weight hand {miss} from the target, the clip's {plain}");
}

/// Adds a finger (with a tip) below the hand, scaled by `scale`; returns the finger and tip.
fn add_finger(app: &mut App, joints: &[Entity], scale: Vec3) -> (Entity, Entity) {
    let finger =
        app.world_mut().spawn((Name::new("finger"), Transform::from_xyz(0.05, 0.0, 0.0).with_scale(scale))).id();
    app.world_mut().entity_mut(finger).insert(ChildOf(joints[index("hand")]));
    let tip =
        app.world_mut().spawn((Name::new("finger_tip"), Transform::from_xyz(0.03, 0.0, 0.0), ChildOf(finger))).id();
    (finger, tip)
}

#[test]
fn a_rounded_finger_scale_builds_and_a_skewed_one_refuses_only_its_chains() {
    let mut app = app();
    let goal = reachable_target(&mut app, &mut Lcg(21));
    let target = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let tip_goal = app.world_mut().spawn(Transform::from_translation(goal)).id();
    let (rig, joints) = spawn_hierarchy(app.world_mut(), "rig");
    // As a Mixamo export writes a scale of 1 on a finger.
    let (finger, _) = add_finger(&mut app, &joints, Vec3::new(0.99999946, 1.0000005, 0.99999934));
    let chains = IkChains(vec![IkChain::new("shoulder", "hand", target), IkChain::new("hand", "finger_tip", tip_goal)]);
    app.world_mut().entity_mut(rig).insert((IkRig::default(), chains));
    app.update();
    let built = app.world().get::<IkRig>(rig).unwrap();
    assert_eq!((built.joint_count, built.problem.clone()), (9, None));
    assert!(built.unsupported_joints.is_empty(), "{:?}", built.unsupported_joints);
    assert!(status(&app, rig).0.unwrap().converged, "{:?}", status(&app, rig));
    // Truly skewed: the finger's chain says why, the arm's still reaches.
    app.world_mut().get_mut::<Transform>(finger).unwrap().scale = Vec3::new(1.0, 2.0, 1.0);
    let near = goal + Vec3::new(0.01, -0.02, 0.0);
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = near;
    app.update();
    let s = app.world().get::<IkChainStatus>(rig).unwrap();
    assert!(s.outcomes[0].converged, "{:?} {:?}", s.outcomes[0], s.problems[0]);
    assert_eq!(s.problems[0], None);
    assert!(
        matches!(&s.problems[1], Some(IkError::UnsupportedJoint(why)) if why.contains("finger")),
        "{:?}",
        s.problems[1]
    );
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().unsupported_joints.len(), 1);
    assert!(hand(&app, &joints).distance(near) <= 0.5e-3 + 1e-5);
}

#[test]
fn a_prop_parented_to_the_hand_keeps_the_rig_and_its_pose() {
    let (mut app, rig, joints, _) = converged_rig();
    // Without the pull's polish, a reached goal is not solved again.
    app.world_mut().get_mut::<IkChains>(rig).unwrap().0[0].settings.pull = 0.0;
    let count = |app: &App| app.world().get::<ChainCache>(rig).unwrap().solve_count(0);
    for _ in 0..3 {
        app.update();
    }
    let solves = count(&app);
    app.update();
    assert_eq!(count(&app), solves, "the still chain has not settled");
    let uid = app.world().get::<SpawnedSkeleton>(rig).unwrap().skeleton.uid();
    let before = hand(&app, &joints);
    let prop = app.world_mut().spawn((Name::new("sword"), Transform::from_xyz(0.1, 0.0, 0.0))).id();
    app.world_mut().entity_mut(prop).insert(ChildOf(joints[index("hand")]));
    for _ in 0..3 {
        app.update();
    }
    assert_eq!(app.world().get::<SpawnedSkeleton>(rig).unwrap().skeleton.uid(), uid, "the rig was rebuilt");
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().joint_count, 7);
    assert_eq!(count(&app), solves, "the chain solved afresh");
    assert_eq!(hand(&app, &joints), before);
}

#[test]
fn a_chain_cached_on_a_rig_rebuilt_smaller_is_not_offered() {
    let (mut app, rig, joints, _) = converged_rig();
    let names = |app: &App| {
        let skeleton = app.world().get::<SpawnedSkeleton>(rig).unwrap().skeleton.clone();
        let cache = app.world().get::<ChainCache>(rig).unwrap();
        cache
            .resolved_chain(0, &skeleton)
            .map(|c| c.bones.iter().map(|&b| skeleton.bones().get(b).map(|b| b.name.clone())).collect::<Vec<_>>())
    };
    let arm = ["shoulder", "elbow", "wrist", "hand"].map(|n| Some(n.to_string()));
    let mut before = names(&app).expect("the chain is resolved");
    before.sort();
    let mut want = arm.to_vec();
    want.sort();
    assert_eq!(before, want);
    // Off, then the head (a bone before the arm in the rig's order) despawned: the rig
    // rebuilds with fewer bones while the cached chain still holds the old indices.
    app.world_mut().get_mut::<IkChains>(rig).unwrap().0[0].enabled = false;
    app.update();
    app.world_mut().entity_mut(joints[index("head")]).despawn();
    app.update();
    assert_eq!(app.world().get::<IkRig>(rig).unwrap().joint_count, 6);
    // What the cache offers (a panel lists its bones) is a chain of this skeleton or nothing.
    if let Some(mut now) = names(&app) {
        now.sort();
        assert_eq!(now, want);
    }
}
