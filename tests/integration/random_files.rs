//! Random valid skeletons and motions of our own making (`support/random_acclaim.rs`): every
//! variant of the format the reader takes, read without a warning, with forward kinematics
//! equal to a reference computed by hand from the README's conventions.

use crate::random_acclaim;

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use proptest::prelude::*;
use random_acclaim::{Generated, acclaim_files, generate, reference_fk};

/// The worst relative difference between our FK and the reference, over every frame and bone.
fn worst_fk_error(g: &Generated) -> f64 {
    let asf = parse_asf(g.asf.as_bytes()).unwrap_or_else(|e| panic!("asf: {e}\n{}", g.asf));
    assert!(asf.warnings.is_empty(), "asf warnings: {:?}", asf.warnings);
    let amc = parse_amc(g.amc.as_bytes(), &asf).unwrap_or_else(|e| panic!("amc: {e}\n{}", g.amc));
    assert!(amc.warnings.is_empty(), "amc warnings: {:?}", amc.warnings);
    let options = LoadOptions::default();
    let skeleton = skeleton_from_asf(&asf, &options).unwrap();
    let motion = motion_from_amc(&amc, &skeleton, &options);
    assert_eq!(skeleton.bones().len(), g.bones + 1);
    assert_eq!(motion.frame_count(), g.frames);
    let reference = reference_fk(g);
    assert_eq!(reference.len(), g.frames);
    let mut world = Vec::new();
    let mut worst = 0.0f64;
    for (f, want) in reference.iter().enumerate() {
        forward_kinematics(&skeleton, motion.frame(f), &mut world);
        assert_eq!(want.len(), world.len());
        for (b, (start, end)) in want.iter().enumerate() {
            let got = [world[b].start.to_array(), world[b].end.to_array()];
            for (g, w) in got.iter().flatten().zip(start.iter().chain(end)) {
                worst = worst.max((g - w).abs() / w.abs().max(1.0));
            }
        }
    }
    worst
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_files_read_and_match_the_reference_fk(g in acclaim_files()) {
        let worst = worst_fk_error(&g);
        prop_assert!(worst <= 1e-9, "worst relative FK error {worst:e}");
    }
}

#[test]
fn fixed_seeds_cover_large_skeletons() {
    let mut worst = 0.0f64;
    let mut bones = 0;
    for seed in 0..64 {
        let g = generate(seed);
        bones = bones.max(g.bones);
        worst = worst.max(worst_fk_error(&g));
    }
    println!("64 seeds, up to {bones} bones: worst relative FK error {worst:e}");
    assert!(bones >= 20, "the seeds never made a large skeleton");
    assert!(worst <= 1e-9);
}

#[test]
fn the_reference_is_not_the_reader() {
    // A changed number in the text must show as an FK difference: the reference is computed
    // from the generator's own data, not from what the reader makes of the file.
    let g = generate(7);
    let mut moved = g.clone();
    let lines: Vec<String> = g
        .asf
        .split_inclusive('\n')
        .map(|l| if l.trim_start().starts_with("position") { "  position 100 100 100\n".into() } else { l.into() })
        .collect();
    moved.asf = lines.concat();
    assert_ne!(moved.asf, g.asf, "no root position line");
    assert!(worst_fk_error(&moved) > 1.0);
}
