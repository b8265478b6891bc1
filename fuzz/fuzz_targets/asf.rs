#![no_main]
//! ASF reader and skeleton model on arbitrary bytes.

use bevy_acclaim_ik::acclaim::{parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{LoadOptions, SkeletonError, forward_kinematics};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match parse_asf(data) {
        // What parses builds a model, unless a length or the root's position is past the
        // coordinate limit.
        Ok(asf) => match skeleton_from_asf(&asf, &LoadOptions::default()) {
            Ok(skeleton) => {
                let mut world = Vec::new();
                forward_kinematics(&skeleton, &vec![0.0; skeleton.dof_count()], &mut world);
                assert!(world.iter().all(|b| b.start.is_finite() && b.end.is_finite()), "a finite rest pose");
            }
            Err(e) => assert!(matches!(e, SkeletonError::BadValue { .. }), "{e}"),
        },
        Err(e) => assert!(e.line >= 1),
    }
});
