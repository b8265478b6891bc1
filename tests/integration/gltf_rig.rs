//! glTF node hierarchies as skeletons: a file written by hand against FK composed by hand,
//! bad files, and (with `../shared`) the sample fox's chains.

use bevy_acclaim_ik::gltf_rig::{GltfError, skeleton_from_gltf};
use bevy_acclaim_ik::kinematics::forward_kinematics;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use glam::{DMat4, DQuat, DVec3};

use crate::random_gltf;

const ARM: &str = r#"{
  "asset": {"version": "2.0"},
  "scene": 0,
  "scenes": [{"nodes": [0]}],
  "nodes": [
    {"name": "base", "translation": [1, 2, 3], "rotation": [0, 0, 0.70710677, 0.70710677], "scale": [2, 2, 2], "children": [1]},
    {"name": "upper", "translation": [0, 0.5, 0], "rotation": [0.258819, 0, 0, 0.9659258], "children": [2, 4]},
    {"name": "lower", "translation": [0, 0.4, 0.1], "children": [3]},
    {"name": "hand", "translation": [0, 0.3, 0]},
    {"name": "side", "translation": [0.2, 0, 0]}
  ]
}"#;

#[test]
fn a_hierarchy_written_by_hand_matches_fk_composed_by_hand() {
    let (s, bone_of) = skeleton_from_gltf(ARM.as_bytes()).unwrap();
    assert_eq!(s.dof_count(), 15, "five ball joints under the scene");
    let rest = vec![0.0; s.dof_count()];
    let mut world = Vec::new();
    forward_kinematics(&s, &rest, &mut world);
    // world = parent·T·R·S, by hand with 4×4 matrices (f32 file values, as read).
    let m = |t: [f32; 3], r: [f32; 4], sc: f32| {
        DMat4::from_scale_rotation_translation(
            DVec3::splat(sc as f64),
            DQuat::from_xyzw(r[0] as f64, r[1] as f64, r[2] as f64, r[3] as f64).normalize(),
            DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64),
        )
    };
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let base = m([1.0, 2.0, 3.0], [0.0, 0.0, h, h], 2.0);
    let upper = base * m([0.0, 0.5, 0.0], [0.258819, 0.0, 0.0, 0.9659258], 1.0);
    let lower = upper * m([0.0, 0.4, 0.1], [0.0, 0.0, 0.0, 1.0], 1.0);
    let hand = lower * m([0.0, 0.3, 0.0], [0.0, 0.0, 0.0, 1.0], 1.0);
    let side = upper * m([0.2, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], 1.0);
    for (node, want) in [(0, base), (1, upper), (2, lower), (3, hand), (4, side)] {
        let b = bone_of[node].unwrap();
        let p = want.w_axis.truncate();
        assert!((world[b].start - p).length() < 1e-12, "node {node}: {} vs {p}", world[b].start);
    }
    // A chain on it reaches a target another pose puts the hand at.
    let chain = Chain::from_names(&s, "upper", "hand").unwrap();
    let mut bent = rest.clone();
    for d in &chain.dofs {
        bent[d.index] = 0.3 * (d.index as f64).sin();
    }
    forward_kinematics(&s, &bent, &mut world);
    let goal = world[bone_of[3].unwrap()].start;
    let mut pose = rest.clone();
    let status = IkSolver::new().solve(&s, &chain, &Target::at(goal), &mut pose, &[], &IkSettings::default()).unwrap();
    assert!(status.converged, "{status:?}");
}

/// An exporter's rounding of a scale of 1 (a Mixamo finger's) is a uniform scale; a scale
/// that is really not uniform is refused.
#[test]
fn exporter_rounding_of_a_scale_counts_as_uniform() {
    let rounded = ARM.replace(
        r#""name": "lower", "translation": [0, 0.4, 0.1]"#,
        r#""name": "lower", "translation": [0, 0.4, 0.1], "scale": [0.99999946, 1.0000005, 0.99999934]"#,
    );
    let (s, bone_of) = skeleton_from_gltf(rounded.as_bytes()).expect("a rounded scale of 1 is uniform");
    let (plain, _) = skeleton_from_gltf(ARM.as_bytes()).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    forward_kinematics(&s, &vec![0.0; s.dof_count()], &mut a);
    forward_kinematics(&plain, &vec![0.0; plain.dof_count()], &mut b);
    let hand = bone_of[3].unwrap();
    assert!((a[hand].start - b[hand].start).length() < 1e-6, "{} vs {}", a[hand].start, b[hand].start);
    let skewed = ARM.replace(
        r#""name": "lower", "translation": [0, 0.4, 0.1]"#,
        r#""name": "lower", "translation": [0, 0.4, 0.1], "scale": [0.9999, 1.0, 1.0]"#,
    );
    assert!(matches!(skeleton_from_gltf(skewed.as_bytes()), Err(GltfError::Scale { node, .. }) if node == "lower"));
}

#[test]
fn bad_files_name_the_node() {
    let sheared = ARM.replace(r#""scale": [2, 2, 2]"#, r#""scale": [2, 1, 2]"#);
    assert!(matches!(skeleton_from_gltf(sheared.as_bytes()), Err(GltfError::Scale { node, .. }) if node == "base"));
    let cycle = ARM.replace(
        r#""name": "hand", "translation": [0, 0.3, 0]"#,
        r#""name": "hand", "translation": [0, 0.3, 0], "children": [1]"#,
    );
    let e = skeleton_from_gltf(cycle.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("upper"), "{e}");
    assert!(matches!(skeleton_from_gltf(b"not json"), Err(GltfError::Parse(_))));
    // A GLB whose length field is shorter than its own header (found by the fuzzer: the
    // glTF reader panicked in debug builds), and the shortest such files.
    let short = [b"glTF".as_slice(), &2u32.to_le_bytes(), &5u32.to_le_bytes(), b"{}"].concat();
    let e = skeleton_from_gltf(&short).unwrap_err();
    assert!(matches!(e, GltfError::Parse(_)) && e.to_string().contains("GLB length 5"), "{e}");
    let head = [b"glTF".as_slice(), &2u32.to_le_bytes(), &0u32.to_le_bytes()].concat();
    for n in 0..=12 {
        let e = skeleton_from_gltf(&head[..n]).unwrap_err();
        assert!(matches!(e, GltfError::Parse(_)), "{n} bytes: {e}");
        // (Shorter ones end inside the reader's own header check.)
        assert!(n < 12 || e.to_string().contains("GLB length 0"), "{e}");
    }
    // Scales that compound to an offset beyond 1e100 (finite, but two such add to infinity):
    // n3 is offset by 3e38³.
    let mut huge = String::from(r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":["#);
    for k in 0..10 {
        let child = if k < 9 { format!(r#","children":[{}]"#, k + 1) } else { String::new() };
        let scale = if k < 8 { r#","scale":[3e38,3e38,3e38]"# } else { "" };
        huge += &format!(r#"{}{{"name":"n{k}","translation":[1,0,0]{scale}{child}}}"#, if k > 0 { "," } else { "" });
    }
    huge += "]}";
    let e = skeleton_from_gltf(huge.as_bytes()).unwrap_err();
    assert!(matches!(&e, GltfError::Transform(node) if node == "n3"), "{e}");
}

/// Random hierarchies of our own: the reader and forward pass match the generator's own
/// matrices at random poses, and the solver reaches what the chain can reach, and never
/// calls an unreachable target converged. (Speed: `examples/gltf_bench.rs`.)
#[test]
fn random_hierarchies_match_their_matrices_and_solve() {
    let (mut reachable, mut solved) = (0, 0);
    let mut solver = IkSolver::new();
    for seed in 0..60 {
        let g = random_gltf::generate(seed, 12);
        let (s, bone_of) = skeleton_from_gltf(g.json.as_bytes()).unwrap();
        let chain = Chain::from_names(&s, g.start_name(), g.end_name()).unwrap();
        // The moving joints and the end's own (which turns only the end's frame).
        assert_eq!(chain.dofs.len(), 3 * (g.moving.len() + 1), "hierarchy {seed}");
        // FK at a random pose against the generator's matrices: local = rest·Rz·Ry·Rx.
        let mut pose = vec![0.0; s.dof_count()];
        for (k, v) in pose.iter_mut().enumerate() {
            *v = (((seed as usize * 31 + k * 17) % 97) as f64 / 97.0 - 0.5) * 2.5;
        }
        let extra: Vec<DQuat> = bone_of
            .iter()
            .map(|b| {
                let b = &s.bones()[b.unwrap()];
                let v = &pose[b.dof_offset..b.dof_offset + 3];
                DQuat::from_euler(glam::EulerRot::ZYX, v[2], v[1], v[0])
            })
            .collect();
        let mut world = Vec::new();
        forward_kinematics(&s, &pose, &mut world);
        for (node, m) in g.world(&extra).iter().enumerate() {
            let bone = bone_of[node].unwrap();
            let scale = m.x_axis.truncate().length();
            assert!((world[bone].start - m.w_axis.truncate()).length() < 1e-9, "hierarchy {seed} node {node}");
            let r = glam::DMat3::from_mat4(*m) * (1.0 / scale);
            assert!(
                (world[bone].rotation - r).abs().to_cols_array().iter().all(|d| *d < 1e-9),
                "hierarchy {seed} node {node}: {} vs {r} scale {scale}",
                world[bone].rotation
            );
        }
        let rest = vec![0.0; s.dof_count()];
        let settings = IkSettings::default();
        for (goals, can_reach) in [(&g.reachable, true), (&g.unreachable, false)] {
            for &p in goals {
                let mut pose = rest.clone();
                let status = solver.solve(&s, &chain, &Target::at(p), &mut pose, &[], &settings).unwrap();
                assert!(status.error.is_finite(), "hierarchy {seed}: {status:?}");
                if !can_reach {
                    assert!(!status.converged, "hierarchy {seed}: unreachable {p} reported converged");
                    continue;
                }
                reachable += 1;
                if status.converged {
                    solved += 1;
                    forward_kinematics(&s, &pose, &mut world);
                    let reached = world[chain.end].start.distance(p);
                    assert!(reached <= settings.tolerance * (1.0 + 1e-9), "hierarchy {seed}: {reached}");
                }
            }
        }
    }
    println!("random hierarchies: {solved} of {reachable} reachable targets");
    assert!(solved as f64 >= 0.995 * reachable as f64, "{solved} of {reachable}");
}

/// The generator of the random poses below (Knuth's MMIX LCG): uniform in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Reachable targets for `chain`: where its end is with the chain's joints turned at random.
fn bent_targets(s: &bevy_acclaim_ik::kinematics::Skeleton, chain: &Chain, count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = Lcg(seed);
    let mut world = Vec::new();
    (0..count)
        .map(|_| {
            let mut pose = vec![0.0; s.dof_count()];
            for d in &chain.dofs {
                pose[d.index] = (rng.unit() - 0.5) * 2.0;
            }
            forward_kinematics(s, &pose, &mut world);
            world[chain.end].start
        })
        .collect()
}

/// Random poses of `chain`, each with the end's position: every joint of the chain turned by
/// a uniformly random rotation (Shoemake's), as its Euler triple nearest zero, so that many
/// poses lie near `ry = ±90°`, where the triple is singular.
fn rotated_poses(
    s: &bevy_acclaim_ik::kinematics::Skeleton,
    chain: &Chain,
    count: usize,
    seed: u64,
) -> Vec<(Vec<f64>, DVec3)> {
    let mut rng = Lcg(seed);
    let tau = std::f64::consts::TAU;
    let mut world = Vec::new();
    (0..count)
        .map(|_| {
            let mut pose = vec![0.0; s.dof_count()];
            for d in chain.dofs.iter().step_by(3) {
                let (u1, u2, u3) = (rng.unit(), rng.unit(), rng.unit());
                let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
                let q = DQuat::from_xyzw(
                    a * (tau * u2).sin(),
                    a * (tau * u2).cos(),
                    b * (tau * u3).sin(),
                    b * (tau * u3).cos(),
                );
                let angles = bevy_acclaim_ik::kinematics::euler_zyx_near(q, [0.0; 3]);
                pose[d.index..d.index + 3].copy_from_slice(&angles);
            }
            forward_kinematics(s, &pose, &mut world);
            let end = world[chain.end].start;
            (pose, end)
        })
        .collect()
}

/// The fox's chains (`start`, `end`), as the sample's bone names go.
const FOX_CHAINS: [(&str, &str); 5] = [
    ("b_Spine01_02", "b_Head_05"),
    ("b_RightLeg01_019", "b_RightFoot02_022"),
    ("b_LeftUpperArm_09", "b_LeftHand_011"),
    ("b_Tail01_012", "b_Tail03_014"),
    ("b_Hip_01", "b_RightHand_08"),
];

/// Over each of the fox's chains: targets of small random bends, solved from the rest pose,
/// at least 99 % reached on every chain; and whole random rotations of every joint (a ball
/// joint's triple near gimbal lock included), at least 99.5 % reached over all the chains.
#[test]
#[ignore = "needs ../shared (the glTF sample fox)"]
fn the_fox_chains_reach_random_bends_and_whole_rotations() {
    let (s, _) = skeleton_from_gltf(&std::fs::read("../shared/gltf/Fox.glb").unwrap()).unwrap();
    let mut solver = IkSolver::new();
    let settings = IkSettings::default();
    let (mut solved, mut total) = (0, 0);
    for (k, (start, end)) in FOX_CHAINS.into_iter().enumerate() {
        let chain = Chain::from_names(&s, start, end).unwrap_or_else(|e| panic!("{start} → {end}: {e}"));
        // (Each chain dof triple is a ball joint's rx ry rz.)
        assert!(chain.dofs.chunks(3).all(|d| d[1].index == d[0].index + 1 && d[2].index == d[0].index + 2));
        let mut solve = |mut pose: Vec<f64>, p: DVec3| {
            let status = solver.solve(&s, &chain, &Target::at(p), &mut pose, &[], &settings).unwrap();
            assert!(status.error.is_finite(), "{start} → {end}: {status:?}");
            status.converged as usize
        };
        // Small bends, each solved from the rest pose.
        let bent = bent_targets(&s, &chain, 300, k as u64 + 1);
        let reached: usize = bent.iter().map(|&p| solve(vec![0.0; s.dof_count()], p)).sum();
        println!("fox {start} → {end}: {reached} of {} bends", bent.len());
        assert!(reached * 100 >= 99 * bent.len(), "{start} → {end}: {reached} of {}", bent.len());
        // Whole rotations, each solved from the rest pose and from another random pose (a
        // pose near the singularity, as an animation may hold).
        let targets = rotated_poses(&s, &chain, 400, 100 + k as u64);
        let starts = rotated_poses(&s, &chain, 400, 200 + k as u64);
        let mut reached = 0;
        for ((_, p), (from_pose, _)) in targets.iter().zip(&starts) {
            reached += solve(vec![0.0; s.dof_count()], *p) + solve(from_pose.clone(), *p);
        }
        let solves = 2 * targets.len();
        println!("fox {start} → {end}: {reached} of {solves} whole random rotations");
        solved += reached;
        total += solves;
    }
    println!("fox, whole random rotations: {solved} of {total}");
    assert!(solved as f64 >= 0.995 * total as f64, "{solved} of {total}");
}
