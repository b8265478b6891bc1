//! glTF node hierarchies as skeletons: a file written by hand against FK composed by hand,
//! bad files, and (with `../shared`) the sample fox's chains.

use bevy_acclaim_ik::gltf_rig::{GltfError, skeleton_from_gltf};
use bevy_acclaim_ik::kinematics::forward_kinematics;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use glam::{DMat4, DQuat, DVec3};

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
}

#[test]
#[ignore = "needs ../shared (the glTF sample fox)"]
fn the_fox_loads_and_its_chains_solve() {
    let (s, _) = skeleton_from_gltf(&std::fs::read("../shared/gltf/Fox.glb").unwrap()).unwrap();
    for (start, end) in
        [("b_Spine01_02", "b_Head_05"), ("b_RightLeg01_019", "b_RightFoot02_022"), ("b_Tail01_012", "b_Tail03_014")]
    {
        let chain = Chain::from_names(&s, start, end).unwrap_or_else(|e| panic!("{start} → {end}: {e}"));
        let rest = vec![0.0; s.dof_count()];
        let mut bent = rest.clone();
        for d in &chain.dofs {
            bent[d.index] = 0.25 * ((d.index * 7) as f64).sin();
        }
        let mut world = Vec::new();
        forward_kinematics(&s, &bent, &mut world);
        let mut pose = rest.clone();
        let tol = IkSettings { tolerance: 1e-2, ..IkSettings::default() };
        let status =
            IkSolver::new().solve(&s, &chain, &Target::at(world[chain.end].start), &mut pose, &[], &tol).unwrap();
        assert!(status.converged, "{start} → {end}: {status:?}");
    }
}
