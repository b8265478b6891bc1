//! AMC out: read → write → read gives the same values, on our files, random ones and,
//! where `../shared` is beside the repository, CMU's.

use bevy_acclaim_ik::acclaim::{Amc, motion_from_amc, parse_amc, parse_asf, skeleton_from_asf, write_amc};
use bevy_acclaim_ik::kinematics::LoadOptions;
use proptest::prelude::*;

use crate::random_acclaim;

/// Parses, writes and parses again; the values match to 1e-12 (relative for large ones).
fn round_trip(asf: &[u8], amc: &[u8], what: &str) {
    let asf = parse_asf(asf).unwrap();
    let first = parse_amc(amc, &asf).unwrap();
    let text = write_amc(&first, &asf);
    let second = parse_amc(text.as_bytes(), &asf).unwrap_or_else(|e| panic!("{what}: the written file: {e}"));
    assert_eq!(second.frame_numbers, first.frame_numbers, "{what}");
    assert_eq!(second.angle, first.angle, "{what}");
    assert_eq!(second.values.len(), first.values.len(), "{what}");
    for (a, b) in first.values.iter().zip(&second.values) {
        assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{what}: {a} wrote as {b}");
    }
    // Through the model: file → motion → file.
    for scale in [1.0, 0.2] {
        let o = LoadOptions { scale, ..LoadOptions::default() };
        let s = skeleton_from_asf(&asf, &o).unwrap();
        let motion = motion_from_amc(&first, &s, &o);
        let back = Amc::from_motion(&motion, &asf, &o);
        assert_eq!(back.frame_numbers, first.frame_numbers);
        for (a, b) in first.values.iter().zip(&back.values) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{what} at scale {scale}: {a} came back as {b}");
        }
        let third = parse_amc(write_amc(&back, &asf).as_bytes(), &asf).unwrap();
        assert_eq!(motion_from_amc(&third, &s, &o).frame_count(), motion.frame_count());
    }
}

#[test]
fn the_mannequin_motions_round_trip() {
    let asf = std::fs::read("assets/mannequin/mannequin.asf").unwrap();
    for m in ["idle", "walk"] {
        round_trip(&asf, &std::fs::read(format!("assets/mannequin/{m}.amc")).unwrap(), m);
    }
}

#[test]
fn values_of_every_size_read_back_exactly() {
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let mut amc = parse_amc(&std::fs::read("assets/mannequin/idle.amc").unwrap(), &asf).unwrap();
    let odd = [0.1 + 0.2, -1e-300, 1e300, 123456789.12345679, -0.0, 5e-324, 1.0 / 3.0, -2.5e-7, 9.999999999999999e14];
    for (v, o) in amc.values.iter_mut().zip(odd.iter().cycle()) {
        *v = *o;
    }
    let back = parse_amc(write_amc(&amc, &asf).as_bytes(), &asf).unwrap();
    assert_eq!(back.values, amc.values, "bit for bit");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_files_round_trip(g in random_acclaim::acclaim_files()) {
        round_trip(g.asf.as_bytes(), g.amc.as_bytes(), "random");
    }
}

#[test]
#[ignore = "needs ../shared (CMU files)"]
fn cmu_motions_round_trip() {
    for (asf, amc) in
        [("02/02.asf", "02/02_01.amc"), ("09/09-run.asf", "09/09_06-run.amc"), ("35/35.asf", "35/35_01.amc")]
    {
        let dir = "../shared/acclaim/cmu/";
        round_trip(&std::fs::read(format!("{dir}{asf}")).unwrap(), &std::fs::read(format!("{dir}{amc}")).unwrap(), amc);
    }
}
