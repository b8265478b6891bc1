//! The second rig (`assets/second_rig/second_rig.glb`): the committed file is what
//! `make_mannequin` writes, it differs from the mannequin where retargeting must cope
//! (Mixamo names, an A-pose, bone axes along the bones, centimetres under a 0.01 armature,
//! a long torso on short legs), and the mannequin's walk retargeted onto it in the plugin
//! walks it forward on its feet.

use crate::mannequin::second_rig;
use bevy::prelude::*;
use bevy_acclaim_ik::ecs::*;
use glam::DMat4;
use std::time::Duration;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets");

/// Each node's world transform at rest, by node index.
fn rest_world(doc: &gltf::Document) -> Vec<DMat4> {
    let mut placed = vec![DMat4::IDENTITY; doc.nodes().count()];
    let mut stack: Vec<(gltf::Node, DMat4)> =
        doc.default_scene().unwrap().nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let local = glam::Mat4::from_cols_array_2d(&node.transform().matrix()).as_dmat4();
        placed[node.index()] = parent * local;
        stack.extend(node.children().map(|c| (c, parent * local)));
    }
    placed
}

#[test]
fn the_second_rig_is_the_generators_output_and_unlike_the_mannequin() {
    let glb = second_rig::glb();
    assert!(std::fs::read(second_rig::GLB).unwrap() == glb, "{} is not what make_mannequin writes", second_rig::GLB);
    let file = gltf::Gltf::from_slice(&glb).expect("a valid glTF binary");
    let doc = file.document;
    let world = rest_world(&doc);
    let node = |name: &str| doc.nodes().find(|n| n.name() == Some(name)).unwrap_or_else(|| panic!("no {name}"));
    let at = |name: &str| world[node(name).index()].w_axis.truncate();
    // Mixamo's names, every skin joint with a rest rotation of its own; centimetres.
    let skin = doc.skins().next().expect("a skin");
    let joints: Vec<gltf::Node> = skin.joints().collect();
    assert_eq!(joints.len(), 22);
    assert!(joints.iter().all(|j| j.name().is_some_and(|n| n.starts_with("mixamorig:"))));
    let (_, _, scale) = node("Armature").transform().decomposed();
    assert_eq!(scale, [0.01; 3]);
    for j in &joints {
        let (t, _, _) = j.transform().decomposed();
        let name = j.name().unwrap();
        // The limbs' frames turned far from the world's (the mannequin's are the world's).
        if ["Arm", "Leg", "Foot", "Hand"].iter().any(|p| name.contains(p)) {
            let (_, rotation, _) = world[j.index()].to_scale_rotation_translation();
            assert!(rotation.angle_between(glam::DQuat::IDENTITY) > 0.5, "{name}: rest {rotation}");
        }
        if name != "mixamorig:Hips" {
            let length = glam::Vec3::from_array(t).length();
            assert!(length > 2.0, "{name} is {length} units from its parent: not centimetres");
        }
    }
    // Each joint's local +Y points along its bone.
    let fore = world[node("mixamorig:LeftArm").index()];
    let along = (at("mixamorig:LeftForeArm") - at("mixamorig:LeftArm")).normalize();
    assert!(fore.y_axis.truncate().normalize().dot(along) > 0.9999);
    // An A-pose: the arms 45° below the horizontal.
    let drop = (-along.y).asin().to_degrees();
    assert!((drop - 45.0).abs() < 0.5, "the arm drops {drop}°");
    // 1.6 m tall on short legs, standing on the ground.
    let top = at("mixamorig:Head_end").y + 0.085;
    assert!((1.55..1.65).contains(&top), "{top} m tall");
    let hips = at("mixamorig:LeftUpLeg").y;
    assert!((0.6..0.7).contains(&hips), "hips at {hips} m");
    assert!((at("mixamorig:LeftToeBase").y - 0.04).abs() < 1e-6);
    // A skinned mesh, weights summing to one over joints of the skin.
    let buffers = [file.blob.clone().expect("a binary chunk")];
    let primitive = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()][..]));
    let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
    assert!(weights.iter().all(|w| (w.iter().sum::<f32>() - 1.0).abs() < 1e-6));
    assert!(reader.read_joints(0).unwrap().into_u16().flatten().all(|j| (j as usize) < joints.len()));
    let lowest = reader.read_positions().unwrap().map(|p| p[1]).fold(f32::MAX, f32::min);
    assert!(lowest.abs() < 1e-3, "the mesh's lowest point is at {lowest}");
    // The inverse bind matrices undo the joints' rest transforms, the armature's scale too.
    let binds: Vec<[[f32; 4]; 4]> =
        skin.reader(|b| Some(&buffers[b.index()][..])).read_inverse_bind_matrices().unwrap().collect();
    for (j, bind) in joints.iter().zip(&binds) {
        let product = world[j.index()] * glam::Mat4::from_cols_array_2d(bind).as_dmat4();
        assert!(product.abs_diff_eq(DMat4::IDENTITY, 1e-4), "{:?}", j.name());
    }
}

#[test]
fn the_mannequins_walk_retargeted_walks_the_second_rig_on_its_feet() {
    let mut app = super::gltf_scene::app(ROOT);
    let assets = app.world().resource::<AssetServer>().clone();
    let scene = assets.load(GltfAssetLabel::Scene(0).from_asset("second_rig/second_rig.glb"));
    let (skeleton, motion) = (assets.load("mannequin/mannequin.asf"), assets.load("mannequin/walk.amc"));
    let rig = app.world_mut().spawn((WorldAssetRoot(scene), IkRig::default(), IkRetarget::new(skeleton, motion))).id();
    for waited in 0.. {
        if app.world().get::<IkRetarget>(rig).unwrap().report.is_some() {
            break;
        }
        assert!(waited < 10000, "the rig was not retargeted: {:?}", app.world().get::<IkRig>(rig).unwrap().problem);
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
    let report = app.world().get::<IkRetarget>(rig).unwrap().report.clone().unwrap();
    let mapped: Vec<&str> = report.mapped.iter().map(|(n, _, _)| n.as_str()).collect();
    for joint in ["mixamorig:Spine2", "mixamorig:LeftForeArm", "mixamorig:RightToeBase", "mixamorig:Head"] {
        assert!(mapped.contains(&joint), "{joint} is not mapped: {mapped:?}");
    }
    let hips = super::gltf_scene::named(&mut app, rig, "mixamorig:Hips");
    let toes = ["Left", "Right"].map(|s| super::gltf_scene::named(&mut app, rig, &format!("mixamorig:{s}ToeBase")));
    let head = super::gltf_scene::named(&mut app, rig, "mixamorig:Head_end");
    let y = |app: &App, e: Entity| app.world().get::<GlobalTransform>(e).unwrap().translation();
    app.update();
    let start = y(&app, hips);
    let mut lowest_toe = f32::MAX;
    for frame in 0..120 {
        app.update();
        assert_eq!(app.world().get::<IkRetarget>(rig).unwrap().problem, None, "frame {frame}");
        let (h, top) = (y(&app, hips), y(&app, head));
        // Upright: the hips at about their rest height, the head above them.
        assert!((0.5..0.8).contains(&h.y), "frame {frame}: the hips at {h}");
        assert!(top.y > h.y + 0.7, "frame {frame}: the head at {top}, the hips at {h}");
        let toe = toes.map(|t| y(&app, t).y).into_iter().fold(f32::MAX, f32::min);
        // One foot is always near the ground, and none goes through it.
        assert!((0.0..0.09).contains(&toe), "frame {frame}: the lower toe at {toe} m");
        lowest_toe = lowest_toe.min(toe);
    }
    let moved = y(&app, hips) - start;
    assert!(moved.z > 0.2, "the hips moved {moved}");
    assert!(lowest_toe < 0.05, "the toes never came down: {lowest_toe}");
}
