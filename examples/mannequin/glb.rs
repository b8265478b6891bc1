//! Writing a skinned glTF binary, shared by the mannequin (`skinned.rs`) and the second rig
//! (`second_rig.rs`): the binary buffer with its views and accessors, a capsule mesh skinned
//! with weights blended across each joint, and the JSON document in its `.glb` container.

use glam::DVec3;
use std::fmt::Write;

/// Capsule resolution: segments around, rings per cap, rings along the cylinder.
const AROUND: usize = 16;
const CAP: usize = 4;
const ALONG: usize = 8;
/// Fraction of a bone's length over which its weight blends into its neighbour's.
const BLEND: f64 = 0.25;

/// A growing binary buffer with its accessors and buffer views.
#[derive(Default)]
pub struct Blob {
    pub bytes: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Blob {
    /// Appends `data` as a view and an accessor of `count` elements; returns the accessor.
    pub fn push(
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

    pub fn floats(&mut self, values: &[f32], width: usize, kind: &str, bounds: bool, target: Option<u32>) -> usize {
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

pub fn f32s(v: DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A skinned mesh being built: capsules, each on one joint, blending into its neighbours.
#[derive(Default)]
pub struct Capsules {
    positions: Vec<f32>,
    normals: Vec<f32>,
    joints: Vec<u16>,
    weights: Vec<f32>,
    indices: Vec<u32>,
}

/// The accessors of a mesh written into a [`Blob`].
pub struct MeshAccessors {
    position: usize,
    normal: usize,
    joint: usize,
    weight: usize,
    index: usize,
}

impl Capsules {
    /// A capsule of radius `r` on skin joint `joint` from `a` to `tip` (a sphere when they
    /// meet); its first quarter blends half into `parent`, its last into `child`.
    pub fn add(&mut self, joint: usize, a: DVec3, tip: DVec3, r: f64, parent: Option<usize>, child: Option<usize>) {
        let length = a.distance(tip);
        let axis = if length > 1e-9 { (tip - a) / length } else { DVec3::Y };
        // (u, v, axis) right-handed, so the triangles below face outwards.
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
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
        let first = (self.positions.len() / 3) as u32;
        for &(along, ring, phi) in &profile {
            let t = if length > 1e-9 { (along / length).clamp(0.0, 1.0) } else { 0.5 };
            // Half and half at each joint, all this bone's a blend-length in.
            let (mut own, mut other) = (1.0, None);
            if let Some(p) = parent.filter(|_| t < BLEND && length > 1e-9) {
                own = 0.5 + 0.5 * t / BLEND;
                other = Some(p);
            } else if let Some(c) = child.filter(|_| t > 1.0 - BLEND && length > 1e-9) {
                own = 0.5 + 0.5 * (1.0 - t) / BLEND;
                other = Some(c);
            }
            for k in 0..AROUND {
                let theta = std::f64::consts::TAU * k as f64 / AROUND as f64;
                let radial = u * theta.cos() + v * theta.sin();
                self.positions.extend(f32s(a + axis * along + radial * ring));
                self.normals.extend(f32s((radial * phi.cos() + axis * phi.sin()).normalize()));
                self.joints.extend([joint as u16, other.unwrap_or(0) as u16, 0, 0]);
                self.weights.extend([own as f32, (1.0 - own) as f32, 0.0, 0.0]);
            }
        }
        for ring in 0..profile.len() as u32 - 1 {
            for k in 0..AROUND as u32 {
                let (k1, n) = ((k + 1) % AROUND as u32, AROUND as u32);
                let (p, q) = (first + ring * n, first + (ring + 1) * n);
                self.indices.extend([p + k, p + k1, q + k1, p + k, q + k1, q + k]);
            }
        }
    }

    /// Writes the mesh's attributes and indices (16-bit) into `blob`.
    pub fn write(&self, blob: &mut Blob) -> MeshAccessors {
        let vertex_count = self.positions.len() / 3;
        let position = blob.floats(&self.positions, 3, "VEC3", true, Some(34962));
        let normal = blob.floats(&self.normals, 3, "VEC3", false, Some(34962));
        let joint_bytes: Vec<u8> = self.joints.iter().flat_map(|j| j.to_le_bytes()).collect();
        let joint = blob.push(&joint_bytes, vertex_count, "VEC4", 5123, "", Some(34962));
        let weight = blob.floats(&self.weights, 4, "VEC4", false, Some(34962));
        assert!(vertex_count <= u16::MAX as usize, "16-bit indices");
        let index_bytes: Vec<u8> = self.indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect();
        let index = blob.push(&index_bytes, self.indices.len(), "SCALAR", 5123, "", Some(34963));
        MeshAccessors { position, normal, joint, weight, index }
    }
}

/// What goes into a skinned character's document besides its buffer.
pub struct Document<'a> {
    /// The scene's, mesh's, material's and skin's name.
    pub name: &'a str,
    /// The material's base colour, as JSON (`[r,g,b,a]`).
    pub color: &'a str,
    /// Every node, as JSON; node 0 is the scene's one root.
    pub nodes: &'a [String],
    pub mesh: MeshAccessors,
    /// The accessor of the inverse bind matrices.
    pub binds: usize,
    /// The skin's skeleton root node and its joint nodes.
    pub skeleton: usize,
    pub joints: &'a [usize],
    /// Animations, as JSON (none leaves the property out).
    pub animations: &'a [String],
}

/// The `.glb` bytes of `doc` with the buffer `blob`.
pub fn glb(doc: &Document, mut blob: Blob) -> Vec<u8> {
    while !blob.bytes.len().is_multiple_of(4) {
        blob.bytes.push(0);
    }
    let MeshAccessors { position, normal, joint, weight, index } = doc.mesh;
    let name = doc.name;
    let animations = if doc.animations.is_empty() {
        String::new()
    } else {
        format!("\"animations\":[{}],", doc.animations.join(","))
    };
    let mut json = String::new();
    write!(
        json,
        "{{\"asset\":{{\"version\":\"2.0\",\"generator\":\"bevy_acclaim_ik make_mannequin\"}},\"scene\":0,\
         \"scenes\":[{{\"name\":\"{name}\",\"nodes\":[0]}}],\"nodes\":[{}],\
         \"meshes\":[{{\"name\":\"{name}\",\"primitives\":[{{\"attributes\":{{\"POSITION\":{position},\"NORMAL\":{normal},\
         \"JOINTS_0\":{joint},\"WEIGHTS_0\":{weight}}},\"indices\":{index},\"material\":0}}]}}],\
         \"materials\":[{{\"name\":\"{name}\",\"pbrMetallicRoughness\":{{\"baseColorFactor\":{},\
         \"metallicFactor\":0.0,\"roughnessFactor\":0.6}}}}],\
         \"skins\":[{{\"name\":\"{name}\",\"inverseBindMatrices\":{},\"skeleton\":{},\"joints\":{:?}}}],\
         {animations}\"accessors\":[{}],\"bufferViews\":[{}],\"buffers\":[{{\"byteLength\":{}}}]}}",
        doc.nodes.join(","),
        doc.color,
        doc.binds,
        doc.skeleton,
        doc.joints,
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
