//! Random glTF node hierarchies of the project's own, with reachable and unreachable
//! targets placed by an FK of their own (4×4 matrices, `T·R·S`, straight from the nodes).
//!
//! Each has one or two nodes above the chain, a chain of 3–7 moving joints and its end,
//! side branches, and rotated, translated and uniformly scaled nodes throughout. Include
//! with `#[path = "…/support/random_gltf.rs"] mod random_gltf;`; it needs only `glam`.

#![allow(dead_code)]

use glam::{DMat4, DQuat, DVec3};

/// One generated node.
#[derive(Debug, Clone)]
pub struct Node {
    /// Its name.
    pub name: String,
    /// Parent node index.
    pub parent: Option<usize>,
    /// Local translation, rotation and (uniform) scale.
    pub translation: DVec3,
    /// Local rotation, as the file holds it (f32 values, normalised only when used).
    pub rotation: DQuat,
    /// Local uniform scale.
    pub scale: f64,
}

/// A generated hierarchy, its chain and its targets.
#[derive(Debug, Clone)]
pub struct GeneratedGltf {
    /// The `.gltf` text (no buffers).
    pub json: String,
    /// The nodes, parents before children.
    pub nodes: Vec<Node>,
    /// The chain's moving joints, from the start down.
    pub moving: Vec<usize>,
    /// The end node (its origin is the effector).
    pub end: usize,
    /// Targets the end reaches with the moving joints turned at random.
    pub reachable: Vec<DVec3>,
    /// Targets beyond the chain's reach from the start joint.
    pub unreachable: Vec<DVec3>,
}

struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }
    fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            if (1e-3..=1.0).contains(&v.length_squared()) {
                return v.normalize();
            }
        }
    }
    fn rotation(&mut self, max_angle: f64) -> DQuat {
        DQuat::from_axis_angle(self.direction(), self.range(-max_angle, max_angle))
    }
}

impl GeneratedGltf {
    /// World matrix of every node, with `extra[i]` turning node `i` after its rotation.
    pub fn world(&self, extra: &[DQuat]) -> Vec<DMat4> {
        let mut out: Vec<DMat4> = Vec::with_capacity(self.nodes.len());
        for (i, n) in self.nodes.iter().enumerate() {
            let local = DMat4::from_scale_rotation_translation(
                DVec3::splat(n.scale),
                n.rotation.normalize() * extra[i],
                n.translation,
            );
            out.push(match n.parent {
                Some(p) => out[p] * local,
                None => local,
            });
        }
        out
    }

    /// Where the effector is with `extra` turns.
    pub fn effector(&self, extra: &[DQuat]) -> DVec3 {
        self.world(extra)[self.end].w_axis.truncate()
    }

    /// The start node's name.
    pub fn start_name(&self) -> &str {
        &self.nodes[self.moving[0]].name
    }

    /// The end node's name.
    pub fn end_name(&self) -> &str {
        &self.nodes[self.end].name
    }
}

/// Hierarchy number `seed`, with `targets` reachable and `targets` unreachable goals.
pub fn generate(seed: u64, targets: usize) -> GeneratedGltf {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03);
    let mut nodes: Vec<Node> = Vec::new();
    let add = |rng: &mut Rng, nodes: &mut Vec<Node>, parent: Option<usize>, length: (f64, f64)| {
        let length = rng.range(length.0, length.1);
        let scale = if rng.unit() < 0.4 { rng.range(0.6, 1.6) } else { 1.0 };
        let name = format!("node{}", nodes.len());
        // Values a glTF reader gets back exactly (f32), rotations normalised as it does.
        let translation = (rng.direction() * length).as_vec3().as_dvec3();
        let rotation = rng.rotation(3.0).as_quat().as_dquat();
        let scale = scale as f32 as f64;
        nodes.push(Node { name, parent, translation, rotation, scale });
        nodes.len() - 1
    };
    // Above the chain: one or two rotated, translated, scaled nodes.
    let mut top = add(&mut rng, &mut nodes, None, (0.0, 2.0));
    if rng.unit() < 0.5 {
        top = add(&mut rng, &mut nodes, Some(top), (0.2, 1.0));
    }
    let joints = 3 + rng.below(5);
    let mut moving = Vec::new();
    let mut parent = top;
    for k in 0..joints {
        let length = if k == 0 { (0.0, 0.5) } else { (0.2, 1.0) };
        parent = add(&mut rng, &mut nodes, Some(parent), length);
        moving.push(parent);
    }
    let end = add(&mut rng, &mut nodes, Some(parent), (0.2, 1.0));
    // Side branches off any node, one or two nodes long.
    for _ in 0..1 + rng.below(3) {
        let mut at = rng.below(nodes.len());
        for _ in 0..1 + rng.below(2) {
            at = add(&mut rng, &mut nodes, Some(at), (0.1, 0.8));
        }
    }
    let mut g =
        GeneratedGltf { json: String::new(), nodes, moving, end, reachable: Vec::new(), unreachable: Vec::new() };
    g.json = to_json(&g.nodes);
    let rest = vec![DQuat::IDENTITY; g.nodes.len()];
    let world = g.world(&rest);
    let base = world[g.moving[0]].w_axis.truncate();
    // The reach: the distances between the moving joints and the end, in the world.
    let chain_points: Vec<DVec3> = g.moving.iter().chain([&g.end]).map(|&i| world[i].w_axis.truncate()).collect();
    let reach: f64 = chain_points.windows(2).map(|w| w[0].distance(w[1])).sum();
    for _ in 0..targets {
        let mut extra = rest.clone();
        for &m in &g.moving {
            extra[m] = rng.rotation(std::f64::consts::PI);
        }
        let p = g.effector(&extra);
        g.reachable.push(p);
        g.unreachable.push(base + rng.direction() * reach * rng.range(1.2, 2.0));
    }
    g
}

fn to_json(nodes: &[Node]) -> String {
    let v = |v: DVec3| format!("[{:?},{:?},{:?}]", v.x as f32, v.y as f32, v.z as f32);
    let mut out = String::from("{\"asset\":{\"version\":\"2.0\",\"generator\":\"random_gltf\"},\"scene\":0,");
    let roots: Vec<String> = (0..nodes.len()).filter(|&i| nodes[i].parent.is_none()).map(|i| i.to_string()).collect();
    out += &format!("\"scenes\":[{{\"nodes\":[{}]}}],\"nodes\":[", roots.join(","));
    for (i, n) in nodes.iter().enumerate() {
        let q = n.rotation.as_quat();
        let children: Vec<String> =
            (0..nodes.len()).filter(|&c| nodes[c].parent == Some(i)).map(|c| c.to_string()).collect();
        let children =
            if children.is_empty() { String::new() } else { format!(",\"children\":[{}]", children.join(",")) };
        let scale = n.scale as f32;
        out += &format!(
            "{}{{\"name\":\"{}\",\"translation\":{},\"rotation\":[{:?},{:?},{:?},{:?}],\"scale\":[{scale:?},{scale:?},{scale:?}]{children}}}",
            if i == 0 { "" } else { "," },
            n.name,
            v(n.translation),
            q.x,
            q.y,
            q.z,
            q.w,
        );
    }
    out + "]}"
}
