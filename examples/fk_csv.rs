//! Writes forward-kinematics positions of every bone and frame as CSV.
//!
//! `cargo run --release --example fk_csv -- SKELETON.asf MOTION.amc [--scale S]`, or
//! `fk_csv FILE.bvh [--scale S]`: one row per joint and End Site in file order, `start` the
//! parent's world position (the root's own for the root) and `end` the joint's.

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::bvh::{motion_from_bvh, parse_bvh, skeleton_from_bvh};
use bevy_acclaim_ik::kinematics::{BoneWorld, LoadOptions, forward_kinematics};
use std::io::{BufWriter, Write};
use std::process::ExitCode;

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut files = Vec::new();
    let mut options = LoadOptions::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--scale" {
            let v = it.next().ok_or("--scale needs a value")?;
            options.scale = v.parse().map_err(|_| format!("bad --scale `{v}`"))?;
        } else {
            files.push(a.clone());
        }
    }
    let read = |p: &str| std::fs::read(p).map_err(|e| format!("{p}: {e}"));
    let (skeleton, motion, bvh) = match files.as_slice() {
        [bvh_path] if bvh_path.to_ascii_lowercase().ends_with(".bvh") => {
            let bvh = parse_bvh(&read(bvh_path)?).map_err(|e| format!("{bvh_path}: {e}"))?;
            let skeleton = skeleton_from_bvh(&bvh, &options).map_err(|e| format!("{bvh_path}: {e}"))?;
            let motion = motion_from_bvh(&bvh, &options);
            (skeleton, motion, true)
        }
        [asf_path, amc_path] => {
            let asf = parse_asf(&read(asf_path)?).map_err(|e| format!("{asf_path}: {e}"))?;
            let amc = parse_amc(&read(amc_path)?, &asf).map_err(|e| format!("{amc_path}: {e}"))?;
            let skeleton = skeleton_from_asf(&asf, &options).map_err(|e| format!("{asf_path}: {e}"))?;
            let motion = motion_from_amc(&amc, &skeleton, &options);
            (skeleton, motion, false)
        }
        _ => return Err("usage: fk_csv SKELETON.asf MOTION.amc [--scale S], or fk_csv FILE.bvh [--scale S]".into()),
    };

    let mut out = BufWriter::new(std::io::stdout().lock());
    let io = |e: std::io::Error| e.to_string();
    writeln!(out, "frame,bone_index,bone_name,start_x,start_y,start_z,end_x,end_y,end_z").map_err(io)?;
    let mut world: Vec<BoneWorld> = Vec::new();
    for f in 0..motion.frame_count() {
        forward_kinematics(&skeleton, motion.frame(f), &mut world);
        for (i, (bone, w)) in skeleton.bones().iter().zip(&world).enumerate() {
            // A BVH joint is a point: its row runs from its parent's position to its own.
            let (s, e) = match (bvh, bone.parent) {
                (true, Some(p)) => (world[p].start, w.start),
                (true, None) => (w.start, w.start),
                (false, _) => (w.start, w.end),
            };
            writeln!(out, "{f},{i},{},{},{},{},{},{},{}", bone.name, s.x, s.y, s.z, e.x, e.y, e.z).map_err(io)?;
        }
    }
    out.flush().map_err(io)
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fk_csv: {e}");
            ExitCode::FAILURE
        }
    }
}
