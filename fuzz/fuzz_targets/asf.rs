#![no_main]
//! ASF reader and skeleton model on arbitrary bytes.

use bevy_acclaim_ik::acclaim::parse_asf;
use bevy_acclaim_ik::kinematics::{LoadOptions, Pose, Skeleton, forward_kinematics};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match parse_asf(data) {
        Ok(asf) => {
            let skeleton = Skeleton::from_asf(&asf, &LoadOptions::default()).unwrap();
            let mut world = Vec::new();
            forward_kinematics(&skeleton, &Pose::rest(&skeleton).values, &mut world);
        }
        Err(e) => assert!(e.line >= 1),
    }
});
