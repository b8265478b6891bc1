//! Converts an ASF/AMC pair to BVH with the same FK at every joint.
//!
//! `cargo run --release --example convert -- IN.asf IN.amc OUT.bvh [--scale S]`

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::bvh::{Bvh, write_bvh};
use bevy_acclaim_ik::kinematics::LoadOptions;
use std::process::ExitCode;

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut files = Vec::new();
    let mut options = LoadOptions::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--scale" {
            let v = it.next().ok_or("--scale needs a value")?;
            options.scale =
                v.parse().ok().filter(|s: &f64| *s > 0.0 && s.is_finite()).ok_or(format!("bad --scale `{v}`"))?;
        } else {
            files.push(a.clone());
        }
    }
    let [asf_path, amc_path, out] = files.as_slice() else {
        return Err("usage: convert IN.asf IN.amc OUT.bvh [--scale S]".into());
    };
    let read = |p: &str| std::fs::read(p).map_err(|e| format!("{p}: {e}"));
    let asf = parse_asf(&read(asf_path)?).map_err(|e| format!("{asf_path}: {e}"))?;
    let amc = parse_amc(&read(amc_path)?, &asf).map_err(|e| format!("{amc_path}: {e}"))?;
    let skeleton = skeleton_from_asf(&asf, &options).map_err(|e| format!("{asf_path}: {e}"))?;
    let motion = motion_from_amc(&amc, &skeleton, &options);
    let bvh = Bvh::from_model(&skeleton, &motion).map_err(|e| e.to_string())?;
    std::fs::write(out, write_bvh(&bvh)).map_err(|e| format!("{out}: {e}"))?;
    println!("convert joints={} frames={} out={out}", bvh.joints.len(), bvh.frames);
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("convert: {e}");
            ExitCode::FAILURE
        }
    }
}
