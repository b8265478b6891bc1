//! The mannequin as a skinned glTF binary (`mannequin.glb`): one node per bone at its
//! joint in the T-pose (the rest), a tip node below each leaf bone (`<bone>_end`), a capsule
//! mesh per bone skinned with weights blended across each joint, and the `idle` and
//! `walk` motions as animations (30 fps, rotations of every joint and the root's translation).

use bevy_acclaim_ik::acclaim::{Asf, motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, Motion, Skeleton, forward_kinematics};
use glam::{DMat4, DQuat, DVec3};
use std::fmt::Write;

/// Height of the skeleton's root above the ground in the rest pose.
pub const ROOT_HEIGHT: f64 = 0.97;
/// Frames per second of the animations (every fourth motion frame).
const ANIMATION_STEP: usize = 4;
/// Capsule resolution: segments around, rings per cap, rings along the cylinder.
const AROUND: usize = 16;
const CAP: usize = 4;
const ALONG: usize = 8;
/// Fraction of a bone's length over which its weight blends into its neighbour's.
const BLEND: f64 = 0.25;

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

/// A growing binary buffer with its accessors and buffer views.
#[derive(Default)]
struct Blob {
    bytes: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Blob {
    /// Appends `data` as a view and an accessor of `count` elements; returns the accessor.
    fn push(
        &mut self,
        data: &[u8],
        count: usize,
        kind: &str,
        component: u32,
        extra: &str,
        target: Option<u32>,
    ) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let target = target.map_or(String::new(), |t| format!(",\"target\":{t}"));
        self.views.push(format!(
            "{{\"buffer\":0,\"byteOffset\":{},\"byteLength\":{}{target}}}",
            self.bytes.len(),
            data.len()
        ));
        self.bytes.extend_from_slice(data);
        self.accessors.push(format!(
            "{{\"bufferView\":{},\"componentType\":{component},\"count\":{count},\"type\":\"{kind}\"{extra}}}",
            self.views.len() - 1
        ));
        self.accessors.len() - 1
    }

    fn floats(&mut self, values: &[f32], width: usize, kind: &str, bounds: bool, target: Option<u32>) -> usize {
        let mut extra = String::new();
        if bounds {
            let (mut lo, mut hi) = (vec![f32::INFINITY; width], vec![f32::NEG_INFINITY; width]);
            for chunk in values.chunks(width) {
                for k in 0..width {
                    lo[k] = lo[k].min(chunk[k]);
                    hi[k] = hi[k].max(chunk[k]);
                }
            }
            extra = format!(",\"min\":{lo:?},\"max\":{hi:?}");
        }
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.push(&data, values.len() / width, kind, 5126, &extra, target)
    }
}

fn f32s(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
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
    let (mut positions, mut normals, mut joints, mut weights, mut indices) =
        (Vec::<f32>::new(), Vec::<f32>::new(), Vec::<u16>::new(), Vec::<f32>::new(), Vec::<u32>::new());
    for (i, b) in bones.iter().enumerate() {
        let (a, tip) = (rest[i].start + DVec3::Y * ROOT_HEIGHT, rest[i].end + DVec3::Y * ROOT_HEIGHT);
        let length = a.distance(tip);
        let axis = if length > 1e-9 { (tip - a) / length } else { DVec3::Y };
        // (u, v, axis) right-handed, so the triangles below face outwards.
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let r = radius(&b.name);
        let only_child = (b.children.len() == 1).then(|| b.children[0]);
        // Profile: (distance along the axis, ring radius, normal's axial part).
        let mut profile = Vec::new();
        for j in 0..=CAP {
            let phi = -std::f64::consts::FRAC_PI_2 * (1.0 - j as f64 / CAP as f64);
            profile.push((r * phi.sin(), r * phi.cos(), phi));
        }
        if length > 1e-9 {
            for j in 1..ALONG {
                profile.push((length * j as f64 / ALONG as f64, r, 0.0));
            }
            for j in 0..=CAP {
                let phi = std::f64::consts::FRAC_PI_2 * j as f64 / CAP as f64;
                profile.push((length + r * phi.sin(), r * phi.cos(), phi));
            }
        } else {
            for j in 1..=CAP {
                let phi = std::f64::consts::FRAC_PI_2 * j as f64 / CAP as f64;
                profile.push((r * phi.sin(), r * phi.cos(), phi));
            }
        }
        let first = (positions.len() / 3) as u32;
        for &(along, ring, phi) in &profile {
            let t = if length > 1e-9 { (along / length).clamp(0.0, 1.0) } else { 0.5 };
            // Half and half at each joint, all this bone's a blend-length in.
            let (mut own, mut other) = (1.0, None);
            if let Some(p) = b.parent.filter(|_| t < BLEND && length > 1e-9) {
                own = 0.5 + 0.5 * t / BLEND;
                other = Some(p);
            } else if let Some(c) = only_child.filter(|_| t > 1.0 - BLEND && length > 1e-9) {
                own = 0.5 + 0.5 * (1.0 - t) / BLEND;
                other = Some(c);
            }
            for k in 0..AROUND {
                let theta = std::f64::consts::TAU * k as f64 / AROUND as f64;
                let radial = u * theta.cos() + v * theta.sin();
                positions.extend(f32s(a + axis * along + radial * ring));
                normals.extend(f32s((radial * phi.cos() + axis * phi.sin()).normalize()));
                joints.extend([i as u16, other.unwrap_or(0) as u16, 0, 0]);
                weights.extend([own as f32, (1.0 - own) as f32, 0.0, 0.0]);
            }
        }
        for ring in 0..profile.len() as u32 - 1 {
            for k in 0..AROUND as u32 {
                let (k1, n) = ((k + 1) % AROUND as u32, AROUND as u32);
                let (p, q) = (first + ring * n, first + (ring + 1) * n);
                indices.extend([p + k, p + k1, q + k1, p + k, q + k1, q + k]);
            }
        }
    }
    let vertex_count = positions.len() / 3;
    let position = blob.floats(&positions, 3, "VEC3", true, Some(34962));
    let normal = blob.floats(&normals, 3, "VEC3", false, Some(34962));
    let joint_bytes: Vec<u8> = joints.iter().flat_map(|j| j.to_le_bytes()).collect();
    let joint = blob.push(&joint_bytes, vertex_count, "VEC4", 5123, "", Some(34962));
    let weight = blob.floats(&weights, 4, "VEC4", false, Some(34962));
    assert!(vertex_count <= u16::MAX as usize, "16-bit indices");
    let index_bytes: Vec<u8> = indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect();
    let index = blob.push(&index_bytes, indices.len(), "SCALAR", 5123, "", Some(34963));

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
    while !blob.bytes.len().is_multiple_of(4) {
        blob.bytes.push(0);
    }
    let joint_nodes: Vec<usize> = (0..bones.len()).map(bone_node).collect();
    let mut json = String::new();
    write!(
        json,
        "{{\"asset\":{{\"version\":\"2.0\",\"generator\":\"bevy_acclaim_ik make_mannequin\"}},\"scene\":0,\
         \"scenes\":[{{\"name\":\"mannequin\",\"nodes\":[0]}}],\"nodes\":[{}],\
         \"meshes\":[{{\"name\":\"mannequin\",\"primitives\":[{{\"attributes\":{{\"POSITION\":{position},\"NORMAL\":{normal},\
         \"JOINTS_0\":{joint},\"WEIGHTS_0\":{weight}}},\"indices\":{index},\"material\":0}}]}}],\
         \"materials\":[{{\"name\":\"mannequin\",\"pbrMetallicRoughness\":{{\"baseColorFactor\":[0.72,0.74,0.8,1.0],\
         \"metallicFactor\":0.0,\"roughnessFactor\":0.6}}}}],\
         \"skins\":[{{\"name\":\"mannequin\",\"inverseBindMatrices\":{binds},\"skeleton\":{},\"joints\":{joint_nodes:?}}}],\
         \"animations\":[{}],\"accessors\":[{}],\"bufferViews\":[{}],\"buffers\":[{{\"byteLength\":{}}}]}}",
        nodes.join(","),
        bone_node(0),
        animations.join(","),
        blob.accessors.join(","),
        blob.views.join(","),
        blob.bytes.len()
    )
    .expect("write to a String");
    while !json.len().is_multiple_of(4) {
        json.push(' ');
    }
    let total = 12 + 8 + json.len() + 8 + blob.bytes.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json.as_bytes());
    out.extend_from_slice(&(blob.bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&blob.bytes);
    out
}
