//! Writes forward-kinematics positions of every bone and frame as CSV.
//!
//! `cargo run --release --example fk_csv -- SKELETON.asf MOTION.amc [--scale S]`, or
//! `fk_csv FILE.bvh [--scale S]`: one row per joint and End Site in file order, `start` the
//! parent's world position (the root's own for the root) and `end` the joint's.

#[path = "common/bench.rs"]
mod bench;

use bevy_acclaim_ik::kinematics::{BoneWorld, forward_kinematics};
use std::io::{BufWriter, Write};
use std::process::ExitCode;

fn run() -> Result<(), String> {
    let (files, options) = bench::files_and_scale()?;
    let ((skeleton, motion), bvh) = match files.as_slice() {
        [bvh_path] if bvh_path.to_ascii_lowercase().ends_with(".bvh") => (bench::bvh_motion(bvh_path, &options)?, true),
        [asf_path, amc_path] => (bench::asf_motion(asf_path, amc_path, &options)?, false),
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
    bench::exit_code("fk_csv", run())
}
