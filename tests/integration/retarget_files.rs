//! Retargeting real capture onto real rigs, measured as `retarget_bench` measures it: CMU's
//! walk 02_01 and a Bandai walk onto the project's mannequin and onto the Khronos humanoids
//! (through the project's bone maps), and the sample fox refused.

use crate::bench;
use crate::retarget_measure::{RetargetMeasure, quantile};
use bevy_acclaim_ik::gltf_rig::skeleton_from_gltf;
use bevy_acclaim_ik::kinematics::retarget::{
    BoneMap, Humanoid, Retarget, RetargetError, RetargetPose, RetargetSettings, RetargetState,
};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared");
const ASSETS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets");

/// Retargets the whole motion and gathers the measures.
fn measure(source: (&str, Option<&str>, f64), rig: &str, map: Option<&str>) -> RetargetMeasure {
    let options = LoadOptions { scale: source.2, ..LoadOptions::default() };
    let (skeleton, motion) = match source.1 {
        Some(amc) => bench::asf_motion(source.0, amc, &options).unwrap(),
        None => bench::bvh_motion(source.0, &options).unwrap(),
    };
    let (target, _) = skeleton_from_gltf(&std::fs::read(rig).unwrap()).unwrap();
    let map = map.map_or(BoneMap::new(), |m| BoneMap::parse(&std::fs::read_to_string(m).unwrap()).unwrap());
    let plan = Retarget::new(&skeleton, &BoneMap::new(), &target, &map).unwrap().with_motion_floor(&motion);
    let (mut state, mut pose, mut world) = (RetargetState::default(), RetargetPose::default(), Vec::new());
    let (mut m, settings) = (RetargetMeasure::default(), RetargetSettings::default());
    for f in 0..motion.frame_count() {
        let dt = if f == 0 { 0.0 } else { 1.0 / motion.frame_rate };
        plan.retarget(motion.frame(f), dt, &settings, &mut state, &mut pose).unwrap();
        forward_kinematics(&skeleton, motion.frame(f), &mut world);
        m.add(&plan, &world, &pose, false);
    }
    m.finish();
    m
}

/// The `bandai_more` files whose names hold `part`, sorted.
fn bandai_more(part: &str) -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(format!("{SHARED}/bvh/bandai_more"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().contains(part))
        .collect();
    files.sort();
    files
}

/// The figures that hold on every pair: arms, spine and head within 2° (median) and
/// 8° (95th percentile) of the source, planted feet within 5 mm of where they landed and
/// 10 mm of the source's height, scaled.
fn holds(m: &RetargetMeasure, what: &str) {
    for g in 0..3 {
        let (median, p95) = (quantile(&m.angles[g], 0.5), quantile(&m.angles[g], 0.95));
        assert!(median <= 2.0 && p95 <= 8.0, "{what}: group {g} median {median} p95 {p95}");
    }
    let slide = m.slides.iter().copied().fold(0.0, f64::max);
    let height = m.heights.iter().copied().fold(0.0, f64::max);
    assert!(!m.slides.is_empty(), "{what}: no stance");
    assert!(slide <= 5e-3 && height <= 10e-3, "{what}: slide {slide} m, height {height} m");
}

#[test]
#[ignore = "needs ../shared"]
fn cmus_walk_plays_on_the_mannequin_with_feet_planted_and_no_pop() {
    let asf = format!("{SHARED}/acclaim/cmu/02/02.asf");
    let amc = format!("{SHARED}/acclaim/cmu/02/02_01.amc");
    let m = measure((&asf, Some(&amc), 0.056444), &format!("{ASSETS}/mannequin/mannequin.glb"), None);
    holds(&m, "02_01 on the mannequin");
    let legs = quantile(&m.angles[3], 0.5);
    assert!(legs <= 5.0, "legs median {legs}");
    assert_eq!(m.pops, 0, "worst {} beyond", m.worst_pop);
}

#[test]
#[ignore = "needs ../shared"]
fn real_walks_play_on_real_rigs_through_bone_maps() {
    let cmu = (format!("{SHARED}/acclaim/cmu/02/02.asf"), format!("{SHARED}/acclaim/cmu/02/02_01.amc"));
    let bandai = format!("{SHARED}/bvh/bandai_more/dataset-2_walk_active_001.bvh");
    let cesium = (format!("{SHARED}/gltf/CesiumMan.glb"), format!("{ASSETS}/maps/cesium_man.map"));
    let figure = (format!("{SHARED}/gltf/RiggedFigure.glb"), format!("{ASSETS}/maps/rigged_figure.map"));
    holds(&measure((&cmu.0, Some(&cmu.1), 0.056444), &cesium.0, Some(&cesium.1)), "02_01 on CesiumMan");
    holds(&measure((&bandai, None, 0.01), &figure.0, Some(&figure.1)), "Bandai on RiggedFigure");
    holds(
        &measure((&bandai, None, 0.01), &format!("{ASSETS}/mannequin/mannequin.glb"), None),
        "Bandai on the mannequin",
    );
}

#[test]
#[ignore = "needs ../shared"]
fn the_fox_and_an_unmapped_humanoid_are_refused_by_name() {
    let (fox, _) = skeleton_from_gltf(&std::fs::read(format!("{SHARED}/gltf/Fox.glb")).unwrap()).unwrap();
    let err = Humanoid::find(&fox, &BoneMap::new()).unwrap_err();
    assert!(
        matches!(&err, RetargetError::NotHumanoid { missing, .. } if missing.contains(&"left_thigh".to_string())),
        "{err}"
    );
    // CesiumMan without its map: no joint name is known.
    let (man, _) = skeleton_from_gltf(&std::fs::read(format!("{SHARED}/gltf/CesiumMan.glb")).unwrap()).unwrap();
    let err = Humanoid::find(&man, &BoneMap::new()).unwrap_err().to_string();
    assert!(err.contains("hips") && err.contains("left_upper_arm"), "{err}");
}

#[test]
#[ignore = "needs ../shared"]
fn every_bandai_walk_plays_without_a_pop_on_every_rig() {
    // Seven styles, three takes: knees that reach near straight in the swing and roll over
    // the ball in the stance, onto rigs whose legs are not the source's, scaled.
    let rigs = [
        (format!("{ASSETS}/mannequin/mannequin.glb"), None),
        (format!("{ASSETS}/second_rig/second_rig.glb"), None),
        (format!("{SHARED}/gltf/RiggedFigure.glb"), Some(format!("{ASSETS}/maps/rigged_figure.map"))),
    ];
    let walks = bandai_more("_walk_");
    assert_eq!(walks.len(), 21);
    for walk in &walks {
        for (rig, map) in &rigs {
            let m = measure((walk.to_str().unwrap(), None, 0.01), rig, map.as_deref());
            let what = format!("{} on {rig}", walk.display());
            assert_eq!(m.pops, 0, "{what}: worst {} beyond", m.worst_pop);
            let slide = m.slides.iter().copied().fold(0.0, f64::max);
            assert!(slide <= 5e-3, "{what}: slide {slide} m");
        }
    }
}

#[test]
#[ignore = "needs ../shared"]
fn a_knee_the_capture_holds_straight_does_not_flip_when_planted() {
    // CMU 07_05 holds the stance knee at exactly 0° while the pelvis passes over the foot:
    // the knee's side must come from its own bend or the toes, not the pinned goal's line.
    let asf = format!("{SHARED}/acclaim/cmu/07/07-walk.asf");
    let amc = format!("{SHARED}/acclaim/cmu/07/07_05-walk.amc");
    for rig in ["mannequin/mannequin.glb", "second_rig/second_rig.glb"] {
        let m = measure((&asf, Some(&amc), 0.056444), &format!("{ASSETS}/{rig}"), None);
        assert_eq!(m.pops, 0, "07_05 on {rig}: worst {} beyond", m.worst_pop);
    }
}

#[test]
#[ignore = "needs ../shared"]
fn standing_raises_keep_the_sources_legs_on_rigs_of_other_proportions() {
    // Both hands raised, seven styles, three takes, both feet planted throughout: the legs
    // carry over within 5° (median) though the rigs' legs are not the source's, scaled, and
    // the feet stay within 10 mm of the source's height.
    let rigs = [
        (format!("{ASSETS}/second_rig/second_rig.glb"), None),
        (format!("{SHARED}/gltf/CesiumMan.glb"), Some(format!("{ASSETS}/maps/cesium_man.map"))),
        (format!("{SHARED}/gltf/RiggedFigure.glb"), Some(format!("{ASSETS}/maps/rigged_figure.map"))),
    ];
    let raises = bandai_more("_raise-up-both-hands_");
    assert!(raises.len() >= 20, "{} files", raises.len());
    for raise in &raises {
        for (rig, map) in &rigs {
            let m = measure((raise.to_str().unwrap(), None, 0.01), rig, map.as_deref());
            let what = format!("{} on {rig}", raise.display());
            holds(&m, &what);
            let legs = quantile(&m.angles[3], 0.5);
            assert!(legs <= 5.0, "{what}: legs {legs}°");
            assert_eq!(m.pops, 0, "{what}: worst {} beyond", m.worst_pop);
        }
    }
}
