//! Forward kinematics against independent reference outputs (read from `../shared`, so
//! those tests are ignored where it is absent), and on the project's own files.

use crate::mannequin::features;

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, Motion, Skeleton, forward_kinematics};

const CASES: &[(&str, &str, &str)] = &[
    ("../shared/acclaim/cmu/02/02.asf", "../shared/acclaim/cmu/02/02_01.amc", "cmu_02_01"),
    ("../shared/acclaim/cmu/07/07-walk.asf", "../shared/acclaim/cmu/07/07_05-walk.amc", "cmu_07_05"),
    ("../shared/acclaim/cmu/09/09-run.asf", "../shared/acclaim/cmu/09/09_06-run.amc", "cmu_09_06"),
    ("../shared/acclaim/cmu/13/13.asf", "../shared/acclaim/cmu/13/13_39.amc", "cmu_13_39"),
    ("../shared/acclaim/cmu/35/35.asf", "../shared/acclaim/cmu/35/35_01.amc", "cmu_35_01"),
    ("../shared/acclaim/cmu/misc/backflip.asf", "../shared/acclaim/cmu/misc/backflip.amc", "cmu_backflip"),
    (
        "../shared/acclaim/synthetic/09-run.rad.asf",
        "../shared/acclaim/synthetic/09_06-run.rad.amc",
        "synthetic_09_06_rad",
    ),
    ("../shared/acclaim/generated/s101.asf", "../shared/acclaim/generated/s101.amc", "generated_s101"),
    ("../shared/acclaim/generated/s102.asf", "../shared/acclaim/generated/s102.amc", "generated_s102"),
    ("../shared/acclaim/generated/s103.asf", "../shared/acclaim/generated/s103.amc", "generated_s103"),
    ("../shared/acclaim/framework/skeleton.asf", "../shared/acclaim/framework/IK.amc", "framework_IK_scale0.2"),
    (
        "../shared/acclaim/framework/skeleton.asf",
        "../shared/acclaim/framework/running.amc",
        "framework_running_scale0.2",
    ),
];

/// The scale a reference was computed at: the number after `scale` in its name, else 1.
fn reference_scale(name: &str) -> f64 {
    name.split_once("scale").map_or(1.0, |(_, s)| s.parse().unwrap())
}

fn load(asf: &str, amc: &str) -> (Skeleton, Motion) {
    load_scaled(asf, amc, 1.0)
}

fn load_scaled(asf: &str, amc: &str, scale: f64) -> (Skeleton, Motion) {
    crate::bench::asf_motion(asf, amc, &LoadOptions { scale, ..LoadOptions::default() }).unwrap()
}

#[test]
#[ignore = "needs ../shared (CMU files and reference outputs)"]
fn fk_matches_every_reference() {
    for (asf, amc, name) in CASES {
        let (skeleton, motion) = load_scaled(asf, amc, reference_scale(name));
        let csv = std::fs::read_to_string(format!("../shared/reference/fk/{name}.csv")).unwrap();
        let mut world: Vec<BoneWorld> = Vec::new();
        let mut current = usize::MAX;
        let (mut rows, mut worst) = (0, 0.0f64);
        for line in csv.lines().skip(1) {
            let cols: Vec<&str> = line.split(',').collect();
            let frame: usize = cols[0].parse().unwrap();
            let bone: usize = cols[1].parse().unwrap();
            if frame != current {
                forward_kinematics(&skeleton, motion.frame(frame), &mut world);
                current = frame;
            }
            assert_eq!(skeleton.bones()[bone].name, cols[2], "{name}: bone order");
            let got = [world[bone].start.to_array(), world[bone].end.to_array()].concat();
            for (g, want) in got.iter().zip(&cols[3..9]) {
                let want: f64 = want.parse().unwrap();
                let rel = (g - want).abs() / want.abs().max(1.0);
                worst = worst.max(rel);
                assert!(rel <= 1e-9, "{name} frame {frame} bone {}: {g} vs {want}", cols[2]);
            }
            rows += 1;
        }
        assert!(
            rows >= skeleton.bones().len() && rows % skeleton.bones().len() == 0,
            "{name}: {rows} rows, not whole frames"
        );
        println!("{name}: {rows} rows, worst relative error {worst:e}");
    }
}

#[test]
#[ignore = "needs ../shared (CMU files and reference outputs)"]
fn radians_and_degrees_files_agree() {
    let (sd, md) = load("../shared/acclaim/cmu/09/09-run.asf", "../shared/acclaim/cmu/09/09_06-run.amc");
    let (sr, mr) = load("../shared/acclaim/synthetic/09-run.rad.asf", "../shared/acclaim/synthetic/09_06-run.rad.amc");
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for f in (0..md.frame_count()).step_by(37) {
        forward_kinematics(&sd, md.frame(f), &mut a);
        forward_kinematics(&sr, mr.frame(f), &mut b);
        for (x, y) in a.iter().zip(&b) {
            assert!((x.end - y.end).length() < 1e-9, "frame {f}");
        }
    }
}

#[test]
fn scale_multiplies_lengths_and_translations() {
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let one = LoadOptions::default();
    let fifth = LoadOptions { scale: 0.2, ..one };
    let (s1, s2) = (skeleton_from_asf(&asf, &one).unwrap(), skeleton_from_asf(&asf, &fifth).unwrap());
    let (m1, m2) = (motion_from_amc(&amc, &s1, &one), motion_from_amc(&amc, &s2, &fifth));
    let (mut a, mut b) = (Vec::new(), Vec::new());
    forward_kinematics(&s1, m1.frame(3), &mut a);
    forward_kinematics(&s2, m2.frame(3), &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x.end * 0.2 - y.end).length() < 1e-12);
    }
}

#[test]
#[ignore = "needs ../shared (CMU files and reference outputs)"]
fn odd_exporters_load() {
    // Tabs, un-normalised directions, child-first hierarchy, root line not first.
    let (s, m) = load("../shared/acclaim/variants/pyasfamc/test.asf", "../shared/acclaim/variants/pyasfamc/test.amc");
    assert!(m.frame_count() > 0);
    let mut w = Vec::new();
    forward_kinematics(&s, m.frame(0), &mut w);
    // A child starts where its parent ends, whatever the file order.
    for (i, b) in s.bones().iter().enumerate().skip(1) {
        let p = b.parent.unwrap();
        assert!((w[i].start - w[p].end).length() < 1e-9, "{}", b.name);
    }
    for b in s.bones() {
        let n = b.direction.length();
        assert!(n == 0.0 || (n - 1.0).abs() < 1e-12);
    }
    // Bone lines in no ASF order, against a CMU skeleton; CRLF files.
    let (_, z) = load("../shared/acclaim/cmu/02/02.asf", "../shared/acclaim/dm_control/zeros.amc");
    assert_eq!(z.frame_count(), 7);
    assert!(z.values.iter().all(|v| *v == 0.0));
    let (_, crlf) = load("../shared/acclaim/cmu/35/35.asf", "../shared/acclaim/cmu/35/35_01.amc");
    assert!(crlf.frame_count() > 100);
    let (_, nfs) =
        load("../shared/acclaim/cmu/09/09-run.asf", "../shared/acclaim/synthetic/09_06-run.no_fully_specified.amc");
    let (_, full) = load("../shared/acclaim/cmu/09/09-run.asf", "../shared/acclaim/cmu/09/09_06-run.amc");
    assert_eq!(nfs.values, full.values);
    for skel in [
        "../shared/acclaim/cmu/11/11.asf",
        "../shared/acclaim/cmu/12/12.asf",
        "../shared/acclaim/cmu/131/131-dance.asf",
        "../shared/acclaim/cmu/135/135-martialArts.asf",
    ] {
        let asf = parse_asf(&std::fs::read(skel).unwrap()).unwrap();
        assert_eq!(asf.bone_count(), 31, "{skel}");
    }
}

#[test]
#[ignore = "needs ../shared (CMU files and reference outputs)"]
fn spec_features() {
    let asf = parse_asf(&std::fs::read("../shared/acclaim/synthetic/spec_features.asf").unwrap()).unwrap();
    let waist = &asf.bones[0];
    assert_eq!(waist.dofs.len(), 7);
    assert_eq!(waist.limits[0], (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!(waist.bodymass, Some(10.0));
    let (s, m) = load("../shared/acclaim/synthetic/spec_features.asf", "../shared/acclaim/synthetic/spec_features.amc");
    assert_eq!(m.frame_count(), 2);
    let mut w = Vec::new();
    forward_kinematics(&s, m.frame(0), &mut w);
    // Frame 1: translation (0.1, 0.2, 0.3) in the waist's axis frame, length 3 + 0.5.
    let waist = &w[1];
    assert!(((waist.end - waist.start).length() - 3.5).abs() < 1e-12);
    let offset = waist.start - w[0].end;
    assert!((offset.length() - (0.01f64 + 0.04 + 0.09).sqrt()).abs() < 1e-12);
    assert!(w.iter().all(|b| b.end.is_finite() && b.start.is_finite()));
}

/// The project's own spec-features file: radians, `tx ty tz l` dofs, infinite limits,
/// body mass, mixed line endings, bone lines in any order.
#[test]
fn own_spec_features() {
    let asf = parse_asf(features::ASF.as_bytes()).unwrap();
    let waist = &asf.bones[0];
    assert_eq!(waist.dofs.len(), 7);
    assert_eq!(waist.limits[0], (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!(waist.limits[6], (0.0, 0.2));
    assert_eq!((waist.bodymass, waist.cofmass), (Some(10.0), Some(0.15)));
    let amc = parse_amc(features::AMC.as_bytes(), &asf).unwrap();
    let o = LoadOptions::default();
    let s = skeleton_from_asf(&asf, &o).unwrap();
    let m = motion_from_amc(&amc, &s, &o);
    assert_eq!(m.frame_count(), 2);
    let mut w = Vec::new();
    forward_kinematics(&s, m.frame(0), &mut w);
    // Frame 1: translation (0.01, 0.02, 0.03) in the waist's axis frame, length 0.3 + 0.1.
    let waist = &w[1];
    assert!(((waist.end - waist.start).length() - 0.4).abs() < 1e-12);
    let offset = waist.start - w[0].end;
    assert!((offset.length() - (0.0001f64 + 0.0004 + 0.0009).sqrt()).abs() < 1e-12);
    // The root sits at its position plus the frame's translation, read in `order` (rz ry rx tx ty tz).
    assert!((w[0].end - glam::DVec3::new(0.1 + 0.1, 0.9 + 0.2, -0.2 + 0.3)).length() < 1e-12);
    // A zero direction adds nothing; the second frame lists its bones in another order.
    assert_eq!(w[2].start, w[2].end);
    forward_kinematics(&s, m.frame(1), &mut w);
    assert!(((w[1].end - w[1].start).length() - 0.35).abs() < 1e-12);
    assert!(w.iter().all(|b| b.end.is_finite() && b.start.is_finite()));
}

#[test]
fn sampling_hits_frames_and_slerps_between() {
    use bevy_acclaim_ik::kinematics::euler;
    let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc");
    let mut out = vec![0.0; m.dofs_per_frame];
    // On a frame: exactly that frame.
    m.sample(&s, 10.0, &mut out);
    assert_eq!(out, m.frame(10));
    // Halfway: each 3-dof bone's rotation is the slerp midpoint of its neighbours.
    m.sample(&s, 10.5, &mut out);
    for bone in s.bones().iter().filter(|b| b.dofs.iter().filter(|c| c.rotation_axis().is_some()).count() == 3) {
        let axes: Vec<usize> = bone.dofs.iter().filter_map(|c| c.rotation_axis()).collect();
        let order = bevy_acclaim_ik::kinematics::AxisOrder([axes[0], axes[1], axes[2]]);
        let rot_slots: Vec<usize> = (0..bone.dofs.len())
            .filter(|&k| bone.dofs[k].rotation_axis().is_some())
            .map(|k| bone.dof_offset + k)
            .collect();
        let q = |v: &[f64]| glam::DQuat::from_mat3(&euler(order, [v[rot_slots[0]], v[rot_slots[1]], v[rot_slots[2]]]));
        let (qa, qb, qm) = (q(m.frame(10)), q(m.frame(11)), q(&out));
        let want = qa.slerp(if qa.dot(qb) < 0.0 { -qb } else { qb }, 0.5);
        let diff = glam::DMat3::from_quat(qm) - glam::DMat3::from_quat(want);
        assert!(diff.abs().to_cols_array().iter().all(|d| *d < 1e-12), "{}", bone.name);
        // And the angles stay near the frames' own (no 2π jumps).
        for &i in &rot_slots {
            assert!((out[i] - 0.5 * (m.frame(10)[i] + m.frame(11)[i])).abs() < 0.1, "{}", bone.name);
        }
    }
    // Time maps to frames at the frame rate; looping wraps.
    assert_eq!(m.frame_at(1.0, false), 120.0);
    let last = (m.frame_count() - 1) as f64;
    assert_eq!(m.frame_at(1e9, false), last);
    assert!((m.frame_at(last / 120.0 + 0.5, true) - 60.0).abs() < 1e-6);
}

use crate::random_acclaim;

/// The cached pass walks each skeleton's prepared plan (bones with rotations only
/// unrolled); on random skeletons of our own (any axes, translation and length dofs, dof
/// subsets) it must still give `forward_kinematics` bit for bit.
#[test]
fn trig_cached_fk_is_identical_on_random_skeletons() {
    use bevy_acclaim_ik::kinematics::{TrigCache, forward_kinematics_cached};
    let (mut cached, mut full) = (Vec::new(), Vec::new());
    let mut frames = 0;
    for seed in 0..100 {
        let g = random_acclaim::generate(seed);
        let asf = parse_asf(g.asf.as_bytes()).unwrap();
        let amc = parse_amc(g.amc.as_bytes(), &asf).unwrap();
        let s = skeleton_from_asf(&asf, &LoadOptions::default()).unwrap();
        let m = motion_from_amc(&amc, &s, &LoadOptions::default());
        let mut cache = TrigCache::default();
        for f in 0..m.frame_count() {
            forward_kinematics_cached(&s, m.frame(f), &mut cache, &mut cached);
            forward_kinematics(&s, m.frame(f), &mut full);
            assert_eq!(cached, full, "seed {seed} frame {f}");
            frames += 1;
        }
    }
    assert!(frames >= 100, "only {frames} frames");
}

#[test]
fn trig_cached_fk_is_identical() {
    use bevy_acclaim_ik::kinematics::{TrigCache, forward_kinematics_cached};
    let (s, m) = load("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc");
    let (mut cache, mut cached, mut full) = (TrigCache::default(), Vec::new(), Vec::new());
    let mut pose = m.frame(0).to_vec();
    for f in [0, 0, 7, 7, 100] {
        pose.copy_from_slice(m.frame(f));
        pose[5] += f as f64 * 1e-3;
        forward_kinematics_cached(&s, &pose, &mut cache, &mut cached);
        forward_kinematics(&s, &pose, &mut full);
        assert_eq!(cached, full, "frame {f}");
    }
}
