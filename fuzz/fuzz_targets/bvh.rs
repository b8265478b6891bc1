#![no_main]
//! BVH reader, model and FK on arbitrary bytes; what parses also writes and reads back.

use bevy_acclaim_ik::bvh::{motion_from_bvh, parse_bvh, skeleton_from_bvh, write_bvh};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match parse_bvh(data) {
        Ok(bvh) => {
            let options = LoadOptions::default();
            if let Ok(skeleton) = skeleton_from_bvh(&bvh, &options) {
                let motion = motion_from_bvh(&bvh, &options);
                let mut world = Vec::new();
                for f in 0..motion.frame_count().min(4) {
                    forward_kinematics(&skeleton, motion.frame(f), &mut world);
                }
            }
            let mut again = parse_bvh(write_bvh(&bvh).as_bytes()).expect("what was read writes back readably");
            // The same file but for where its lines fall.
            for (a, b) in again.joints.iter_mut().zip(&bvh.joints) {
                a.line = b.line;
            }
            assert_eq!(again, bvh);
        }
        Err(e) => assert!(e.line >= 1),
    }
});
