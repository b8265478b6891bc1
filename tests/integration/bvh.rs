//! BVH in and out: random files in every variant against an independent FK, a file written
//! by hand, malformed files, and read → write → read.

use bevy_acclaim_ik::bvh::{motion_from_bvh, parse_bvh, skeleton_from_bvh, write_bvh};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use glam::DVec3;
use proptest::prelude::*;

use crate::random_bvh;
use random_bvh::generate_bvh;

/// World position of every joint and End Site, per frame, through the crate.
fn crate_positions(text: &[u8], scale: f64) -> Vec<Vec<DVec3>> {
    let bvh = parse_bvh(text).unwrap();
    let o = LoadOptions { scale, ..LoadOptions::default() };
    let s = skeleton_from_bvh(&bvh, &o).unwrap();
    let m = motion_from_bvh(&bvh, &o);
    let mut world = Vec::new();
    (0..m.frame_count())
        .map(|f| {
            forward_kinematics(&s, m.frame(f), &mut world);
            world.iter().map(|w| w.start).collect()
        })
        .collect()
}

#[test]
fn a_file_written_by_hand() {
    // The root's position channels (0, 0, 0) replace its OFFSET (1, 2, 3); it is turned 90°
    // about z. The child's Xposition 0.5 replaces its OFFSET's x (1, 0, 0) and lands on +y,
    // then its own Zrotation Xrotation Yrotation (Rz·Rx·Ry) turns the End Site's (0, 2, 0).
    let text = b"HIERARCHY\nROOT mixamorig:Hips\n{\n\tOFFSET 1 2 3\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Left Arm\n\t{\n\t\tOFFSET 1 0 0\n\t\tCHANNELS 4 Zrotation Xposition Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 2 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0 90 0 0 0 0.5 90 0\n";
    let bvh = parse_bvh(text).unwrap();
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["mixamorig:Hips", "Left Arm", "Left Arm_end"]);
    assert!((bvh.frame_time - 0.0333333).abs() < 1e-15);
    let p = &crate_positions(text, 1.0)[0];
    let close = |a: DVec3, b: DVec3| assert!((a - b).length() < 1e-12, "{a} vs {b}");
    close(p[0], DVec3::ZERO);
    // Child: root + Rz(90)·(0.5, 0, 0) = (0, 0.5, 0).
    close(p[1], DVec3::new(0.0, 0.5, 0.0));
    // End: child + Rz(90)·Rx(90)·(0, 2, 0): Rx(90) takes +y to +z, Rz keeps z.
    close(p[2], DVec3::new(0.0, 0.5, 2.0));
    let m = motion_from_bvh(&bvh, &LoadOptions::default());
    assert!((m.frame_rate - 1.0 / 0.0333333).abs() < 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_files_match_the_reference_fk(seed in any::<u64>(), scale in prop_oneof![Just(1.0), 0.01f64..10.0]) {
        let g = generate_bvh(seed);
        let ours = crate_positions(g.text.as_bytes(), scale);
        prop_assert_eq!(ours.len(), g.positions.len());
        for (f, (a, b)) in ours.iter().zip(&g.positions).enumerate() {
            for (j, (p, q)) in a.iter().zip(b).enumerate() {
                let q = *q * scale;
                prop_assert!((*p - q).length() <= 1e-9 * q.length().max(1.0), "frame {} {}: {} vs {}", f, g.names[j], p, q);
            }
        }
    }

    #[test]
    fn read_write_read_is_exact(seed in any::<u64>()) {
        let g = generate_bvh(seed);
        let first = parse_bvh(g.text.as_bytes()).unwrap();
        let text = write_bvh(&first);
        let second = parse_bvh(text.as_bytes()).unwrap();
        prop_assert_eq!(&second, &first);
        // Through the model and back.
        let o = LoadOptions { scale: 0.3, ..LoadOptions::default() };
        let back = first.with_motion(&motion_from_bvh(&first, &o), &o);
        for (a, b) in first.values.iter().zip(&back.values) {
            prop_assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0));
        }
        prop_assert!((back.frame_time - first.frame_time).abs() <= 1e-15);
    }

    #[test]
    fn mutated_files_never_panic_and_name_a_line(seed in any::<u64>(), cuts in proptest::collection::vec((any::<usize>(), any::<u8>(), 0u8..4), 1..4)) {
        let g = generate_bvh(seed);
        let mut bytes = g.text.into_bytes();
        for (at, byte, how) in cuts {
            if bytes.is_empty() {
                break;
            }
            let i = at % bytes.len();
            match how {
                0 => bytes[i] = byte,
                1 => { bytes.remove(i); }
                2 => bytes.truncate(i),
                _ => bytes.insert(i, [b'{', b'}', b'\n', b'x', b'-', b'.', b'e'][byte as usize % 7]),
            }
        }
        let lines = 1 + bytes.iter().filter(|&&b| b == b'\n').count() + bytes.iter().filter(|&&b| b == b'\r').count();
        if let Err(e) = parse_bvh(&bytes) {
            prop_assert!(e.line >= 1 && e.line <= lines, "line {} of {}: {}", e.line, lines, e);
        } else if let Ok(bvh) = parse_bvh(&bytes) {
            // What parses builds a model (or says why), and plays.
            if let Ok(s) = skeleton_from_bvh(&bvh, &LoadOptions::default()) {
                let m = motion_from_bvh(&bvh, &LoadOptions::default());
                let mut world = Vec::new();
                for f in 0..m.frame_count() {
                    forward_kinematics(&s, m.frame(f), &mut world);
                }
            }
        }
    }
}

#[test]
fn malformed_files_name_the_line() {
    let good = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n1 2 3\n";
    assert!(parse_bvh(good.as_bytes()).is_ok());
    for (bad, line, words) in [
        (good.replace("Yrotation", "Wrotation"), 5, "unknown channel"),
        (good.replace("OFFSET 0 0 0", "OFFSET 0 nan 0"), 4, "finite"),
        (good.replace("1 2 3\n", "1 2\n"), 10, "2 values"),
        (good.replace("1 2 3\n", "1 2 3\n4 5 6\n"), 11, "more values"),
        (good.replace("Frames: 1", "Frames: 2"), 11, "ends after 1 of 2"),
        (good.replace("Frame Time: 0.01", "Frame Time: 0"), 9, "above 0"),
        (good.replace("}\nMOTION", "MOTION"), 6, "expected"),
        (good.replace("ROOT Hips", "ROOT"), 2, "needs a name"),
        (good.replace("CHANNELS 3", "CHANNELS 7"), 5, "at most 6"),
        (good.replace("Xrotation Yrotation", "Xrotation Xrotation"), 5, "twice"),
        (good.replace("1 2 3", "1 2 inf"), 10, "finite"),
    ] {
        let e = parse_bvh(bad.as_bytes()).expect_err(&bad);
        assert_eq!(e.line, line, "{e} in\n{bad}");
        assert!(e.to_string().contains(words), "{e}");
    }
    let crlf = good.replace('\n', "\r\n").replace("1 2 3", "1 2 x");
    assert_eq!(parse_bvh(crlf.as_bytes()).unwrap_err().line, 10, "CRLF lines count once");
    // A lone CR ends a line too, for the file's last line as well.
    let cr = good.replace("Frames: 1", "Frames: 2").replace('\n', "\r");
    let e = parse_bvh(cr.as_bytes()).unwrap_err();
    assert!(e.line == 11 && e.to_string().contains("ends after 1 of 2"), "{e}");
    // A rate that is not a number is no frame time.
    let e = parse_bvh(good.replace("Frame Time: 0.01", "Frame Time: 1e-310").as_bytes()).unwrap_err();
    assert!(e.line == 9 && e.to_string().contains("above 0"), "{e}");
}

#[test]
fn a_frame_count_the_file_cannot_hold_is_refused_before_anything_is_made() {
    // No channels: each frame a blank line, so a trillion frames in a few lines is a lie
    // (before, the motion's frame numbers alone asked for 8 TB). With channels, a count far
    // beyond the values reserves no room for it.
    let none = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\nMOTION\nFrames: 999999999999\nFrame Time: 1\n";
    let e = parse_bvh(none.as_bytes()).unwrap_err();
    assert!(e.line == 8 && e.to_string().contains("frames of no channels"), "{e}");
    let blank = none.replace("999999999999", "3") + "\n\n";
    let bvh = parse_bvh(blank.as_bytes()).unwrap();
    assert_eq!((bvh.frames, motion_from_bvh(&bvh, &Default::default()).frame_count()), (3, 3));
    let lying =
        "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 99999999\nFrame Time: 1\n0\n";
    let e = parse_bvh(lying.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("ends after 1 of 99999999"), "{e}");
}

#[test]
fn a_bvh_whose_frames_outrun_its_values_writes_only_the_frames_it_holds() {
    let text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 5 6\n";
    let mut bvh = parse_bvh(text.as_bytes()).unwrap();
    bvh.frames = 5;
    let back = parse_bvh(write_bvh(&bvh).as_bytes()).unwrap();
    assert_eq!((back.frames, back.values), (2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]));
}

/// ASF/AMC → BVH → read back: every joint where the ASF bone starts, every End Site where
/// its leaf ends, to 1e-9.
fn converts_with_the_same_fk(asf: &[u8], amc: &[u8], scale: f64, what: &str) -> Result<(), String> {
    use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
    use bevy_acclaim_ik::bvh::Bvh;

    let a = parse_asf(asf).unwrap();
    let m = parse_amc(amc, &a).unwrap();
    let o = LoadOptions { scale, ..LoadOptions::default() };
    let s = skeleton_from_asf(&a, &o).unwrap();
    let motion = motion_from_amc(&m, &s, &o);
    let bvh = Bvh::from_model(&s, &motion).map_err(|e| e.to_string())?;
    let back = parse_bvh(write_bvh(&bvh).as_bytes()).unwrap();
    let one = LoadOptions::default();
    let (bs, bm) = (skeleton_from_bvh(&back, &one).unwrap(), motion_from_bvh(&back, &one));
    assert_eq!(bm.frame_count(), motion.frame_count());
    let (mut wa, mut wb) = (Vec::new(), Vec::new());
    for f in 0..motion.frame_count() {
        forward_kinematics(&s, motion.frame(f), &mut wa);
        forward_kinematics(&bs, bm.frame(f), &mut wb);
        for (j, joint) in bs.bones().iter().enumerate() {
            let (name, end) = match joint
                .name
                .strip_suffix("_end")
                .filter(|n| s.bone_index(n).is_some() && s.bone_index(&joint.name).is_none())
            {
                Some(n) => (n, true),
                None => (joint.name.as_str(), false),
            };
            let i = s.bone_index(name).unwrap();
            let want = if end { wa[i].end } else { wa[i].start };
            let got = wb[j].start;
            assert!(
                (got - want).length() <= 1e-9 * want.length().max(1.0),
                "{what} frame {f} {}: {got} vs {want}",
                joint.name
            );
        }
    }
    Ok(())
}

#[test]
fn the_mannequin_converts_to_bvh_with_the_same_fk() {
    let asf = std::fs::read("assets/mannequin/mannequin.asf").unwrap();
    for m in ["idle", "walk"] {
        let amc = std::fs::read(format!("assets/mannequin/{m}.amc")).unwrap();
        converts_with_the_same_fk(&asf, &amc, 1.0, m).unwrap();
    }
}

use crate::random_acclaim;

#[test]
fn random_acclaim_files_convert_to_bvh_with_the_same_fk() {
    let mut converted = 0;
    for seed in 0..200 {
        let g = random_acclaim::generate(seed);
        // (A leaf that changes length has no BVH form: that is the only refusal.)
        match converts_with_the_same_fk(g.asf.as_bytes(), g.amc.as_bytes(), 0.5, &format!("seed {seed}")) {
            Ok(()) => converted += 1,
            Err(e) => assert!(e.contains("changes length"), "seed {seed}: {e}"),
        }
    }
    assert!(converted >= 100, "only {converted} of 200 converted");
}

#[test]
#[ignore = "needs ../shared (CMU files)"]
fn cmu_files_convert_to_bvh_with_the_same_fk() {
    let dir = "../shared/acclaim/cmu/";
    for (asf, amc) in
        [("02/02.asf", "02/02_01.amc"), ("09/09-run.asf", "09/09_06-run.amc"), ("13/13.asf", "13/13_39.amc")]
    {
        let read = |p: &str| std::fs::read(format!("{dir}{p}")).unwrap();
        converts_with_the_same_fk(&read(asf), &read(amc), 1.0, amc).unwrap();
    }
}
