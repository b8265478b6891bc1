//! The mannequin as a skinned glTF binary (`mannequin.glb`): one node per bone at its
//! joint in the T-pose (the rest), a tip node below each leaf bone (`<bone>_end`), a capsule
//! mesh per bone skinned with weights blended across each joint, and the `idle` and
//! `walk` motions as animations (30 fps, rotations of every joint and the root's translation).

use super::glb::{self, Blob, Capsules, Document, f32s};
use bevy_acclaim_ik::acclaim::{Asf, motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, Motion, Skeleton, forward_kinematics};
use glam::{DMat4, DQuat, DVec3};

/// Height of the skeleton's root above the ground in the rest pose.
pub const ROOT_HEIGHT: f64 = 0.97;
/// Frames per second of the animations (every fourth motion frame).
const ANIMATION_STEP: usize = 4;

/// Capsule radius of a bone (metres), by name.
fn radius(name: &str) -> f64 {
    let part = name.trim_start_matches(['l', 'r']);
    match (name, part) {
        ("root", _) => 0.13,
        ("lowerback", _) | ("upperback", _) => 0.12,
        ("thorax", _) => 0.13,
        ("lowerneck", _) | ("upperneck", _) => 0.05,
        ("head", _) => 0.10,
        (_, "hipjoint") => 0.09,
        (_, "femur") => 0.075,
        (_, "tibia") => 0.055,
        (_, "foot") => 0.045,
        (_, "toes") => 0.035,
        (_, "clavicle") => 0.05,
        (_, "humerus") => 0.05,
        (_, "radius") => 0.042,
        (_, "wrist") => 0.035,
        (_, "hand") => 0.035,
        (_, "fingers") => 0.025,
        (_, "thumb") => 0.018,
        _ => 0.04,
    }
}

/// Each bone's local translation and rotation (relative to its parent bone) in `world`,
/// with the root raised by `lift`.
fn locals(skeleton: &Skeleton, world: &[BoneWorld], lift: f64) -> Vec<(DVec3, DQuat)> {
    skeleton
        .bones()
        .iter()
        .enumerate()
        .map(|(i, b)| match b.parent {
            None => (world[i].start + DVec3::Y * lift, DQuat::from_mat3(&world[i].rotation)),
            Some(p) => {
                let inv = world[p].rotation.transpose();
                (inv * (world[i].start - world[p].start), DQuat::from_mat3(&(inv * world[i].rotation)).normalize())
            }
        })
        .collect()
}

/// The glTF nodes of the skeleton's bones (the first at index `first`, then one per bone),
/// then of the tips of its leaf bones, standing on the ground.
fn bone_nodes(skeleton: &Skeleton, rest: &[BoneWorld], first: usize) -> Vec<String> {
    let bones = skeleton.bones();
    // The rest pose stands on the ground; the motions hold the root's height themselves.
    let rest_locals = locals(skeleton, rest, ROOT_HEIGHT);
    let leaves: Vec<usize> =
        (0..bones.len()).filter(|&i| bones[i].children.is_empty() && bones[i].length > 0.0).collect();
    let mut nodes = Vec::new();
    for (i, b) in bones.iter().enumerate() {
        let (t, q) = rest_locals[i];
        let mut children: Vec<usize> = b.children.iter().map(|&c| first + c).collect();
        if let Some(k) = leaves.iter().position(|&l| l == i) {
            children.push(first + bones.len() + k);
        }
        let children = if children.is_empty() { String::new() } else { format!(",\"children\":{children:?}") };
        nodes.push(format!(
            "{{\"name\":\"{}\",\"translation\":{:?},\"rotation\":{:?}{children}}}",
            b.name,
            f32s(t),
            [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
        ));
    }
    for &l in &leaves {
        // The tip in the bone's own frame: W⁻¹·(end − start).
        let local = rest[l].rotation.transpose() * (rest[l].end - rest[l].start);
        nodes.push(format!("{{\"name\":\"{}_end\",\"translation\":{:?}}}", bones[l].name, f32s(local)));
    }
    nodes
}

/// The mannequin's ASF text read, with its skeleton (default options).
pub fn read_skeleton(asf: &str) -> (Asf, Skeleton) {
    let asf = parse_asf(asf.as_bytes()).expect("the mannequin's ASF");
    let skeleton = skeleton_from_asf(&asf, &LoadOptions::default()).expect("the mannequin's skeleton");
    (asf, skeleton)
}

/// A mannequin motion's AMC text read as a motion of `skeleton` (default options).
pub fn read_motion(asf: &Asf, skeleton: &Skeleton, amc: &str) -> Motion {
    let amc = parse_amc(amc.as_bytes(), asf).expect("a mannequin motion");
    motion_from_amc(&amc, skeleton, &LoadOptions::default())
}

/// A `.gltf` (JSON, no buffers) of the mannequin's bare node hierarchy in its rest pose: a
/// small seed for the glTF fuzzer.
pub fn nodes_gltf(asf: &str) -> String {
    let (_, skeleton) = read_skeleton(asf);
    let mut rest = Vec::new();
    forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut rest);
    format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[0]}}],\"nodes\":[{}]}}\n",
        bone_nodes(&skeleton, &rest, 0).join(",")
    )
}

/// The `mannequin.glb` bytes, from the mannequin's ASF and motions.
pub fn glb(asf: &str, motions: &[(&str, &str)]) -> Vec<u8> {
    let (asf, skeleton) = read_skeleton(asf);
    let mut rest = Vec::new();
    forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut rest);
    let bones = skeleton.bones();
    let mut blob = Blob::default();

    // The mesh: a capsule per bone in the rest pose.
    let mut capsules = Capsules::default();
    for (i, b) in bones.iter().enumerate() {
        let (a, tip) = (rest[i].start + DVec3::Y * ROOT_HEIGHT, rest[i].end + DVec3::Y * ROOT_HEIGHT);
        let only_child = (b.children.len() == 1).then(|| b.children[0]);
        capsules.add(i, a, tip, radius(&b.name), b.parent, only_child);
    }
    let mesh = capsules.write(&mut blob);

    // Nodes: 0 the character, 1 the mesh, then one per bone, then the tips.
    let bone_node = |i: usize| 2 + i;
    let mut nodes = vec![
        format!("{{\"name\":\"mannequin\",\"children\":[1,{}]}}", bone_node(0)),
        "{\"name\":\"mannequin_mesh\",\"mesh\":0,\"skin\":0}".to_string(),
    ];
    nodes.extend(bone_nodes(&skeleton, &rest, 2));
    // Inverse bind matrices: the inverse of each joint's rest world transform.
    let inverse_binds: Vec<f32> = (0..bones.len())
        .flat_map(|i| {
            let world = DMat4::from_rotation_translation(
                DQuat::from_mat3(&rest[i].rotation),
                rest[i].start + DVec3::Y * ROOT_HEIGHT,
            );
            world.inverse().to_cols_array().map(|v| v as f32)
        })
        .collect();
    let binds = blob.floats(&inverse_binds, 16, "MAT4", false, None);

    // Animations.
    let mut animations = Vec::new();
    for (name, amc) in motions {
        let motion = read_motion(&asf, &skeleton, amc);
        let frames: Vec<usize> = (0..motion.frame_count()).step_by(ANIMATION_STEP).collect();
        let times: Vec<f32> = frames.iter().map(|&f| (f as f64 / motion.frame_rate) as f32).collect();
        let input = blob.floats(&times, 1, "SCALAR", true, None);
        let mut world = Vec::new();
        let mut rotations = vec![Vec::new(); bones.len()];
        let mut root_path = Vec::new();
        for &f in &frames {
            forward_kinematics(&skeleton, motion.frame(f), &mut world);
            for (i, (t, q)) in locals(&skeleton, &world, 0.0).into_iter().enumerate() {
                // Keep each track on one side of the quaternion sphere, for linear blending.
                let q = match rotations[i].last() {
                    Some(&last) if q.dot(last) < 0.0 => -q,
                    _ => q,
                };
                rotations[i].push(q);
                if i == 0 {
                    root_path.push(t);
                }
            }
        }
        let (mut samplers, mut channels) = (Vec::new(), Vec::new());
        for (i, track) in rotations.iter().enumerate() {
            let values: Vec<f32> = track.iter().flat_map(|q| [q.x, q.y, q.z, q.w].map(|v| v as f32)).collect();
            let output = blob.floats(&values, 4, "VEC4", false, None);
            samplers.push(format!("{{\"input\":{input},\"output\":{output},\"interpolation\":\"LINEAR\"}}"));
            channels.push(format!(
                "{{\"sampler\":{},\"target\":{{\"node\":{},\"path\":\"rotation\"}}}}",
                samplers.len() - 1,
                bone_node(i)
            ));
        }
        let values: Vec<f32> = root_path.iter().flat_map(|t| f32s(*t)).collect();
        let output = blob.floats(&values, 3, "VEC3", false, None);
        samplers.push(format!("{{\"input\":{input},\"output\":{output},\"interpolation\":\"LINEAR\"}}"));
        channels.push(format!(
            "{{\"sampler\":{},\"target\":{{\"node\":{},\"path\":\"translation\"}}}}",
            samplers.len() - 1,
            bone_node(0)
        ));
        animations.push(format!(
            "{{\"name\":\"{name}\",\"samplers\":[{}],\"channels\":[{}]}}",
            samplers.join(","),
            channels.join(",")
        ));
    }
    let joint_nodes: Vec<usize> = (0..bones.len()).map(bone_node).collect();
    let doc = Document {
        name: "mannequin",
        color: "[0.72,0.74,0.8,1.0]",
        nodes: &nodes,
        mesh,
        binds,
        skeleton: bone_node(0),
        joints: &joint_nodes,
        animations: &animations,
    };
    glb::glb(&doc, blob)
}
