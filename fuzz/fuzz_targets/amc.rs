#![no_main]
//! AMC reader, motion model and FK on arbitrary bytes, against the mannequin skeleton.

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static ASF: &[u8] = include_bytes!("../../assets/mannequin/mannequin.asf");

fuzz_target!(|data: &[u8]| {
    static PARSED: OnceLock<bevy_acclaim_ik::acclaim::Asf> = OnceLock::new();
    let asf = PARSED.get_or_init(|| parse_asf(ASF).expect("the mannequin parses"));
    match parse_amc(data, asf) {
        Ok(amc) => {
            let options = LoadOptions::default();
            let skeleton = skeleton_from_asf(asf, &options).unwrap();
            let motion = motion_from_amc(&amc, &skeleton, &options);
            let mut world = Vec::new();
            for f in 0..motion.frame_count().min(4) {
                forward_kinematics(&skeleton, motion.frame(f), &mut world);
            }
        }
        Err(e) => assert!(e.line >= 1),
    }
});
