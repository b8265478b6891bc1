//! Anatomical limits on a glTF-style humanoid: a Mixamo-named rig generated here, in an
//! A-pose rest with each joint's +Y along its bone (as Mixamo exports), in centimetres
//! under a 0.01 armature scale, facing +Z with its left at +X.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_acclaim_ik::AcclaimIkPlugin;
use bevy_acclaim_ik::ecs::*;
use bevy_acclaim_ik::kinematics::HumanJoint;
use std::time::Duration;

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), TransformPlugin, AcclaimIkPlugin::default()));
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)));
    app
}

/// Joint names, parents and rest positions (cm, armature space): an A-pose, arms 45° down.
fn joints() -> Vec<(&'static str, Option<usize>, Vec3)> {
    let d = std::f32::consts::FRAC_1_SQRT_2;
    let mut j: Vec<(&'static str, Option<usize>, Vec3)> = vec![
        ("Hips", None, Vec3::new(0.0, 100.0, 0.0)),
        ("Spine", Some(0), Vec3::new(0.0, 110.0, 0.0)),
        ("Spine1", Some(1), Vec3::new(0.0, 122.0, 0.0)),
        ("Spine2", Some(2), Vec3::new(0.0, 135.0, 0.0)),
        ("Neck", Some(3), Vec3::new(0.0, 150.0, 0.0)),
        ("Head", Some(4), Vec3::new(0.0, 160.0, 1.0)),
        ("HeadTop_End", Some(5), Vec3::new(0.0, 178.0, 1.0)),
        ("Prop", Some(3), Vec3::new(0.0, 135.0, -15.0)),
    ];
    for (side, x) in [("Left", 1.0f32), ("Right", -1.0)] {
        let name = |part: &str| -> &'static str { Box::leak(format!("{side}{part}").into_boxed_str()) };
        let n = j.len();
        let shoulder = Vec3::new(x * 3.0, 142.0, 0.0);
        let arm = Vec3::new(x * 15.0, 142.0, 0.0);
        let elbow = arm + Vec3::new(x * d, -d, 0.0) * 28.0;
        let wrist = elbow + Vec3::new(x * d, -d, 0.0) * 25.0;
        let finger = wrist + Vec3::new(x * d, -d, 0.0) * 10.0;
        j.push((name("Shoulder"), Some(3), shoulder));
        j.push((name("Arm"), Some(n), arm));
        j.push((name("ForeArm"), Some(n + 1), elbow));
        j.push((name("Hand"), Some(n + 2), wrist));
        j.push((name("HandIndex1"), Some(n + 3), finger));
        let m = j.len();
        j.push((name("UpLeg"), Some(0), Vec3::new(x * 9.0, 93.0, 0.0)));
        j.push((name("Leg"), Some(m), Vec3::new(x * 9.0, 50.0, 0.0)));
        j.push((name("Foot"), Some(m + 1), Vec3::new(x * 9.0, 8.0, 0.0)));
        j.push((name("ToeBase"), Some(m + 2), Vec3::new(x * 9.0, 2.0, 13.0)));
        j.push((name("Toe_End"), Some(m + 3), Vec3::new(x * 9.0, 2.0, 20.0)));
    }
    j
}

/// Spawns the rig: each joint turned so its +Y points at its first child.
fn spawn(world: &mut World) -> (Entity, Vec<Entity>) {
    let layout = joints();
    let aim = |i: usize| {
        let child = layout.iter().position(|c| c.1 == Some(i));
        child.map_or(Quat::IDENTITY, |c| Quat::from_rotation_arc(Vec3::Y, (layout[c].2 - layout[i].2).normalize()))
    };
    let root = world.spawn((Name::new("Armature"), Transform::from_scale(Vec3::splat(0.01)))).id();
    let mut entities: Vec<Entity> = Vec::new();
    for (i, (name, parent, at)) in layout.iter().enumerate() {
        let (parent_entity, parent_at, parent_turn) =
            parent.map_or((root, Vec3::ZERO, Quat::IDENTITY), |p| (entities[p], layout[p].2, aim(p)));
        let t = Transform::from_translation(parent_turn.inverse() * (*at - parent_at))
            .with_rotation(parent_turn.inverse() * aim(i));
        entities.push(world.spawn((Name::new(format!("mixamorig:{name}")), t, ChildOf(parent_entity))).id());
    }
    (root, entities)
}

fn index(name: &str) -> usize {
    joints().iter().position(|j| j.0 == name).unwrap()
}

#[test]
fn a_mixamo_rig_gets_limits_by_name_and_its_knee_bends_one_way() {
    let mut app = app();
    let (root, entities) = spawn(app.world_mut());
    let at = |app: &App, name: &str| app.world().get::<GlobalTransform>(entities[index(name)]).unwrap().translation();
    app.update();
    let (hip, ankle) = (at(&app, "LeftUpLeg"), at(&app, "LeftFoot"));
    // The heel drawn up behind, as when kneeling: the leg must fold. (From a straight leg,
    // a goal straight up the leg's line gives the knee no first move either way.)
    let target = app.world_mut().spawn(Transform::from_translation(hip + Vec3::new(0.0, -0.45, -0.1))).id();
    let chain = IkChain::new("mixamorig:LeftUpLeg", "mixamorig:LeftFoot", target);
    app.world_mut().entity_mut(root).insert((IkRig::default(), IkChains(vec![chain])));
    for _ in 0..5 {
        app.update();
    }
    let skeleton = app.world().get::<SpawnedSkeleton>(root).unwrap().skeleton.clone();
    // Every joint with a humanoid name and a child has a limit; the hips, an end and an
    // unknown name stay free.
    for b in skeleton.bones().iter().skip(1) {
        let short = b.name.trim_start_matches("mixamorig:");
        let named = HumanJoint::from_name(&b.name).is_some_and(|j| j != HumanJoint::Hips);
        let expected = named && !b.children.is_empty();
        assert_eq!(b.cone.is_some(), expected, "{short}: cone {:?}", b.cone);
    }
    let status = app.world().get::<IkChainStatus>(root).unwrap().outcomes[0];
    assert!(status.converged, "{status:?}");
    let target_at = app.world().get::<Transform>(target).unwrap().translation;
    assert!((at(&app, "LeftFoot") - target_at).length() < 2e-3);
    // The knee went forward of the hip–ankle line (the shin back): the way a knee bends.
    let (hip, knee, ankle_now) = (at(&app, "LeftUpLeg"), at(&app, "LeftLeg"), at(&app, "LeftFoot"));
    let line = (ankle_now - hip).normalize();
    let off = (knee - hip) - (knee - hip).dot(line) * line;
    assert!(off.z > 0.1, "the knee points {off:?}");
    assert!(ankle.y < hip.y, "sanity");
    let inside = |app: &App| {
        let pose = &app.world().get::<CharacterPose>(root).unwrap().values;
        for b in skeleton.bones() {
            if let Some(cone) = b.cone {
                let i = b.dof_offset + 3;
                let q = bevy::math::DQuat::from_euler(bevy::math::EulerRot::ZYX, pose[i + 2], pose[i + 1], pose[i]);
                assert!(cone.contains(q), "{} leaves its limit", b.name);
            }
        }
    };
    inside(&app);
    // A foot raised in front, where a free knee could as well bend backwards: the hip
    // lifts and the knee still bends forward.
    let front = hip + Vec3::new(0.0, -0.5, 0.3);
    app.world_mut().get_mut::<Transform>(target).unwrap().translation = front;
    for _ in 0..5 {
        app.update();
    }
    let status = app.world().get::<IkChainStatus>(root).unwrap().outcomes[0];
    assert!(status.converged, "{status:?}");
    let (hip, knee, ankle_now) = (at(&app, "LeftUpLeg"), at(&app, "LeftLeg"), at(&app, "LeftFoot"));
    let line = (ankle_now - hip).normalize();
    let off = (knee - hip) - (knee - hip).dot(line) * line;
    assert!(off.z > 0.05 && off.y > 0.0, "the knee points {off:?}");
    inside(&app);
}

#[test]
fn the_mixamo_elbow_bends_forward_and_limits_can_be_turned_off() {
    let mut app = app();
    let (root, entities) = spawn(app.world_mut());
    app.update();
    let at = |app: &App, name: &str| app.world().get::<GlobalTransform>(entities[index(name)]).unwrap().translation();
    let shoulder = at(&app, "LeftArm");
    // The hand drawn in close to the shoulder: the arm must fold at the elbow.
    let target = app.world_mut().spawn(Transform::from_translation(shoulder + Vec3::new(0.05, -0.2, 0.1))).id();
    let chain = IkChain::new("mixamorig:LeftArm", "mixamorig:LeftHand", target);
    app.world_mut().entity_mut(root).insert((IkRig::default(), IkChains(vec![chain])));
    for _ in 0..5 {
        app.update();
    }
    let status = app.world().get::<IkChainStatus>(root).unwrap().outcomes[0];
    assert!(status.converged, "{status:?}");
    // The elbow's bend: the forearm turned forward of the upper arm (+Z), as arms bend.
    let (arm, elbow, wrist) = (at(&app, "LeftArm"), at(&app, "LeftForeArm"), at(&app, "LeftHand"));
    let bend = (elbow - arm).cross(wrist - elbow);
    let hinge = (elbow - arm).cross(Vec3::Z);
    assert!(bend.dot(hinge) > 0.0, "the elbow bent backwards: {bend:?}");
    // Without humanoid limits the joints are free.
    app.world_mut().get_mut::<IkRig>(root).unwrap().humanoid_limits = false;
    app.update();
    let skeleton = app.world().get::<SpawnedSkeleton>(root).unwrap().skeleton.clone();
    assert!(skeleton.bones().iter().all(|b| b.cone.is_none()));
}
