//! Converts an ASF/AMC pair to BVH with the same FK at every joint.
//!
//! `cargo run --release --example convert -- IN.asf IN.amc OUT.bvh [--scale S]`

#[path = "common/bench.rs"]
mod bench;

use bevy_acclaim_ik::bvh::{Bvh, write_bvh};
use std::process::ExitCode;

fn run() -> Result<(), String> {
    let (files, options) = bench::files_and_scale()?;
    let [asf_path, amc_path, out] = files.as_slice() else {
        return Err("usage: convert IN.asf IN.amc OUT.bvh [--scale S]".into());
    };
    let (skeleton, motion) = bench::asf_motion(asf_path, amc_path, &options)?;
    let bvh = Bvh::from_model(&skeleton, &motion).map_err(|e| e.to_string())?;
    std::fs::write(out, write_bvh(&bvh)).map_err(|e| format!("{out}: {e}"))?;
    println!("convert joints={} frames={} out={out}", bvh.joints.len(), bvh.frames);
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("convert", run())
}
