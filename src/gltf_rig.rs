//! The node hierarchy of a glTF file (`.gltf` or `.glb`) as a [`Skeleton`], with no ECS.
//!
//! Conventions: a node's local transform is `T·R·S` and world = parent·local. Every node
//! becomes a ball joint ([`BoneSpec::ball`]) at its translation (scaled by its ancestors'
//! uniform scales) with its rotation as the rest, so the rest pose is the all-zero pose. Bone
//! 0 is the scene, a root with no dofs, above the scene's root nodes. A non-uniform scale
//! is refused, naming the node.

use crate::kinematics::{BoneSpec, COORDINATE_LIMIT, Skeleton, SkeletonBuilder, uniform_scale};
use glam::{DMat3, DQuat, DVec3};

/// Why a glTF file cannot be read as a skeleton.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GltfError {
    /// The bytes are not glTF (the reader's message).
    #[error("not a glTF file: {0}")]
    Parse(String),
    /// A node is listed as a child twice, or under itself.
    #[error("node `{0}`: it has two parents, or is its own ancestor")]
    Hierarchy(String),
    /// A node's scale is not uniform, or not finite and positive.
    #[error("node `{node}`: scale {scale:?} is not uniform and positive (not supported)")]
    Scale {
        /// The node.
        node: String,
        /// Its scale.
        scale: [f32; 3],
    },
    /// A node's translation or rotation is not finite, or its offset (scaled by its
    /// ancestors) is beyond [`COORDINATE_LIMIT`].
    #[error("node `{0}`: its transform is not finite")]
    Transform(String),
    /// The model could not be built.
    #[error("{0}")]
    Model(#[from] crate::kinematics::SkeletonError),
}

/// A glTF node hierarchy as a skeleton, and the bone of each node (`None` for nodes outside
/// the scene).
pub fn skeleton_from_gltf(bytes: &[u8]) -> Result<(Skeleton, Vec<Option<usize>>), GltfError> {
    // The reader subtracts the header from a GLB's length unchecked (a panic in debug builds).
    if let Some(length) = bytes.strip_prefix(b"glTF").and_then(|b| b.get(4..8)) {
        let length = u32::from_le_bytes(length.try_into().expect("four bytes"));
        if length < 12 {
            return Err(GltfError::Parse(format!("GLB length {length} is shorter than its 12-byte header")));
        }
    }
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| GltfError::Parse(e.to_string()))?;
    let count = gltf.nodes().count();
    let name_of = |n: &gltf::Node| match n.name() {
        Some(s) if !s.is_empty() => s.to_string(),
        _ => format!("node{}", n.index()),
    };
    // Parents, checked: one each, and no cycles.
    let mut parent = vec![None; count];
    for n in gltf.nodes() {
        for c in n.children() {
            if parent[c.index()].is_some() || c.index() == n.index() {
                return Err(GltfError::Hierarchy(name_of(&c)));
            }
            parent[c.index()] = Some(n.index());
        }
    }
    let roots: Vec<usize> = match gltf.default_scene().or_else(|| gltf.scenes().next()) {
        Some(scene) => scene.nodes().map(|n| n.index()).collect(),
        None => (0..count).filter(|&i| parent[i].is_none()).collect(),
    };
    let nodes: Vec<gltf::Node> = gltf.nodes().collect();
    let mut names = std::collections::HashSet::new();
    let mut builder = SkeletonBuilder::new(BoneSpec::new("(scene)"));
    names.insert("(scene)".to_string());
    let mut bone_of = vec![None; count];
    // Depth first from the roots, carrying the accumulated scale.
    let mut stack: Vec<(usize, usize, f64, usize)> = roots.iter().rev().map(|&r| (r, 0, 1.0, 0)).collect();
    while let Some((i, parent_bone, scale, depth)) = stack.pop() {
        let node = &nodes[i];
        let mut name = name_of(node);
        if bone_of[i].is_some() || depth > count {
            return Err(GltfError::Hierarchy(name));
        }
        let (t, r, s) = node.transform().decomposed();
        let Some(node_scale) = uniform_scale(s.map(f64::from)) else {
            return Err(GltfError::Scale { node: name, scale: s });
        };
        let t = DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
        let q = DQuat::from_xyzw(r[0] as f64, r[1] as f64, r[2] as f64, r[3] as f64);
        if !t.is_finite() || !q.is_finite() || q.length_squared() < 1e-12 {
            return Err(GltfError::Transform(name));
        }
        if !names.insert(name.clone()) {
            name = format!("{name}#{i}");
            names.insert(name.clone());
        }
        // Scales compound down the tree: an offset past the coordinate limit (finite, but two
        // of them add to infinity) is refused here, naming the node, before the builder would.
        let offset = t * scale;
        if !offset.is_finite() || offset.abs().max_element() > COORDINATE_LIMIT {
            return Err(GltfError::Transform(name));
        }
        let rest = DMat3::from_quat(q.normalize());
        let bone = builder.add(parent_bone, BoneSpec::ball(name, offset, rest));
        bone_of[i] = Some(bone);
        let child_scale = scale * node_scale;
        let children: Vec<usize> = node.children().map(|c| c.index()).collect();
        for &c in children.iter().rev() {
            stack.push((c, bone, child_scale, depth + 1));
        }
    }
    Ok((builder.build()?, bone_of))
}
