#![no_main]
//! glTF node hierarchies as skeletons on arbitrary bytes: an error or a skeleton whose
//! rest pose has finite FK, and a chain of it that solves to a finite end.

use bevy_acclaim_ik::gltf_rig::skeleton_from_gltf;
use bevy_acclaim_ik::kinematics::forward_kinematics;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use glam::DVec3;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok((skeleton, nodes)) = skeleton_from_gltf(data) else { return };
    assert!(nodes.iter().flatten().all(|&b| b < skeleton.bones().len()));
    let mut pose = vec![0.0; skeleton.dof_count()];
    let mut world = Vec::new();
    forward_kinematics(&skeleton, &pose, &mut world);
    assert!(world.iter().all(|w| w.start.is_finite() && w.end.is_finite()));
    // A chain from the last bone to its nearest ancestor below the scene, towards a point
    // near it.
    let n = skeleton.bones().len();
    let end = n - 1;
    let Some(start) = (1..end).rev().find(|&b| skeleton.is_ancestor_or_self(b, end)) else { return };
    let Ok(chain) = Chain::new(&skeleton, start, end) else { return };
    let goal = world[end].end + DVec3::new(0.1, -0.2, 0.3) * (1.0 + chain.reach);
    let mut solver = IkSolver::new();
    if let Ok(status) = solver.solve(&skeleton, &chain, &Target::at(goal), &mut pose, &[], &IkSettings::default()) {
        assert!(status.error.is_finite());
        assert!(pose.iter().all(|v| v.is_finite()));
    }
});
