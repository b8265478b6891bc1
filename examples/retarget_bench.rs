//! Retargets a motion onto a glTF rig and measures it: segment directions against the
//! source's, planted feet's slide and height, pops, and the time a frame.
//!
//! ```text
//! cargo run --release --example retarget_bench -- (--asf A.asf --amc M.amc | --bvh B.bvh) [--scale S]
//!     --gltf RIG.glb [--map MAP] [--in-place] [--no-plant] [--height-give G] --out OUT.csv
//! ```
//!
//! `--height-give` sets how far a standing foot's height may give, as a share of the leg
//! (`RetargetSettings::height_give`, 0.01 by default; 0 holds the source's height exactly).
//!
//! `OUT.csv` has a row for each frame and each skin joint of the rig:
//! `frame,joint,qx,qy,qz,qw,tx,ty,tz`, the node's local rotation and translation as the
//! retarget leaves them. The last line on stdout is
//! `retarget frames=N mapped=M unmapped=U us=X` (X the median microseconds a frame).

#[path = "common/bench.rs"]
mod bench;
#[path = "common/retarget_measure.rs"]
mod retarget_measure;

use bevy_acclaim_ik::gltf_rig::skeleton_from_gltf;
use bevy_acclaim_ik::kinematics::retarget::{
    BoneMap, Humanoid, Retarget, RetargetPose, RetargetSettings, RetargetState,
};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics, uniform_scale};
use retarget_measure::{GROUPS, RetargetMeasure, quantile};
use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

/// A rig's skin joints: each node's name, bone, rest translation and the scale above it.
struct Joint {
    name: String,
    bone: usize,
    translation: [f32; 3],
    scale_above: f64,
}

fn skin_joints(bytes: &[u8], bone_of: &[Option<usize>]) -> Result<Vec<Joint>, String> {
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| e.to_string())?;
    let mut parent = vec![None; gltf.nodes().count()];
    for n in gltf.nodes() {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    let nodes: Vec<gltf::Node> = gltf.nodes().collect();
    let mut joints: Vec<usize> = gltf.skins().flat_map(|s| s.joints().map(|j| j.index()).collect::<Vec<_>>()).collect();
    joints.sort_unstable();
    joints.dedup();
    if joints.is_empty() {
        return Err("the rig has no skin".into());
    }
    let mut out = Vec::new();
    for i in joints {
        let (t, _, _) = nodes[i].transform().decomposed();
        let (mut scale, mut p) = (1.0, parent[i]);
        while let Some(n) = p {
            let (_, _, s) = nodes[n].transform().decomposed();
            scale *= uniform_scale(s.map(f64::from)).unwrap_or(1.0);
            p = parent[n];
        }
        let bone = bone_of[i].ok_or(format!("skin joint {i} is outside the scene"))?;
        let name = nodes[i].name().map_or(format!("node{i}"), str::to_string);
        out.push(Joint { name, bone, translation: t, scale_above: scale });
    }
    Ok(out)
}

fn run() -> Result<(), String> {
    let (mut asf, mut amc, mut bvh, mut gltf, mut map, mut out) = (None, None, None, None, None, None);
    let (mut scale, mut settings) = (None, RetargetSettings::default());
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut it = raw.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--asf" => asf = Some(value()?),
            "--amc" => amc = Some(value()?),
            "--bvh" => bvh = Some(value()?),
            "--gltf" => gltf = Some(value()?),
            "--map" => map = Some(value()?),
            "--out" => out = Some(value()?),
            "--scale" => scale = Some(value()?.parse::<f64>().map_err(|_| "bad --scale")?),
            "--in-place" => settings.in_place = true,
            "--no-plant" => settings.plant_feet = false,
            "--height-give" => {
                settings.height_give = value()?.parse::<f64>().map_err(|_| "bad --height-give")?;
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    let (source, motion) = match (&asf, &amc, &bvh) {
        (Some(a), Some(m), None) => {
            bench::asf_motion(a, m, &LoadOptions { scale: scale.unwrap_or(0.056444), ..LoadOptions::default() })?
        }
        (None, None, Some(b)) => {
            bench::bvh_motion(b, &LoadOptions { scale: scale.unwrap_or(0.01), ..LoadOptions::default() })?
        }
        _ => return Err("give --asf and --amc, or --bvh".into()),
    };
    let gltf = gltf.ok_or("--gltf is required")?;
    let out_path = out.ok_or("--out is required")?;
    let bytes = std::fs::read(&gltf).map_err(|e| format!("{gltf}: {e}"))?;
    let (target, bone_of) = skeleton_from_gltf(&bytes).map_err(|e| format!("{gltf}: {e}"))?;
    let joints = skin_joints(&bytes, &bone_of).map_err(|e| format!("{gltf}: {e}"))?;
    let target_map = match &map {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
            BoneMap::parse(&text).map_err(|e| format!("{path}: {e}"))?
        }
        None => BoneMap::new(),
    };
    let source_name = asf.as_ref().or(bvh.as_ref()).cloned().unwrap_or_default();
    Humanoid::find(&source, &BoneMap::new()).map_err(|e| format!("{source_name}: {e}"))?;
    Humanoid::find(&target, &target_map).map_err(|e| format!("{gltf}: {e}"))?;
    let plan = Retarget::new(&source, &BoneMap::new(), &target, &target_map)
        .map_err(|e| format!("{gltf}: {e}"))?
        .with_motion_floor(&motion);
    let hips = plan.humanoids()[1].hips;
    for (who, f) in ["source", "target"].iter().zip(plan.frames()) {
        println!("{who}: up {:.3} left {:.3} hip height {:.3}", f.up, f.left, f.hip_height);
    }
    let file = std::fs::File::create(&out_path).map_err(|e| format!("{out_path}: {e}"))?;
    let mut csv = std::io::BufWriter::new(file);
    writeln!(csv, "frame,joint,qx,qy,qz,qw,tx,ty,tz").map_err(|e| e.to_string())?;
    let (mut state, mut pose, mut world) = (RetargetState::default(), RetargetPose::default(), Vec::new());
    let (mut measure, mut micros) = (RetargetMeasure::default(), Vec::new());
    let dt = 1.0 / motion.frame_rate;
    for f in 0..motion.frame_count() {
        let t0 = Instant::now();
        plan.retarget(motion.frame(f), if f == 0 { 0.0 } else { dt }, &settings, &mut state, &mut pose)
            .map_err(|e| e.to_string())?;
        micros.push(t0.elapsed().as_secs_f64() * 1e6);
        forward_kinematics(&source, motion.frame(f), &mut world);
        measure.add(&plan, &world, &pose, settings.in_place);
        for j in &joints {
            let q = pose.local[j.bone].as_quat();
            let t =
                if j.bone == hips { (pose.hips_offset / j.scale_above).as_vec3().to_array() } else { j.translation };
            writeln!(csv, "{f},{},{},{},{},{},{},{},{}", j.name, q.x, q.y, q.z, q.w, t[0], t[1], t[2])
                .map_err(|e| e.to_string())?;
        }
    }
    csv.flush().map_err(|e| e.to_string())?;
    measure.finish();
    for (g, name) in GROUPS.iter().enumerate() {
        let a = &measure.angles[g];
        println!("{name}: median {:.2} deg, p95 {:.2} deg ({} samples)", quantile(a, 0.5), quantile(a, 0.95), a.len());
    }
    // Slides and heights in millimetres (a glTF scene is in metres).
    let mm = |v: f64| v * 1000.0;
    println!(
        "planted: {} stances, slide max {:.2} mm, height error max {:.2} mm, median {:.2} mm",
        measure.slides.len(),
        mm(measure.slides.iter().copied().fold(0.0, f64::max)),
        mm(measure.heights.iter().copied().fold(0.0, f64::max)),
        mm(quantile(&measure.heights, 0.5)),
    );
    println!("pops: {} over 5 deg beyond the source's turn, worst {:.2} deg beyond", measure.pops, measure.worst_pop);
    let report = plan.report();
    println!(
        "retarget frames={} mapped={} unmapped={} us={:.2}",
        motion.frame_count(),
        report.mapped.len(),
        report.unmapped.len(),
        bench::median(&mut micros)
    );
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("retarget_bench", run())
}
