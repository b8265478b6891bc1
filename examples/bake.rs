//! Bakes an IK reach into a motion: plays it, solves a chain at every frame towards a fixed
//! target, and writes the whole motion.
//!
//! ```text
//! cargo run --release --example bake -- --asf A.asf --amc M.amc [--scale S] \
//!   --start lowerback --end rfingers --target X Y Z [--in-place] [--weight W] [--verbose] --out OUT.amc|OUT.bvh
//! ```
//!
//! The target is in model space (after `--scale`). `--in-place` holds the root's horizontal
//! translation (x and z) at its frame-0 value. The last line printed sums up the frames the
//! hand is on the target and the largest change of a chain dof from one frame to the next
//! beyond the animation's own (the animation held to the dof's limits, and as written); `--verbose` prints `frame,converged,iterations,error,jump_deg`
//! for every frame first.

#[path = "common/bench.rs"]
mod bench;

use bevy_acclaim_ik::acclaim::{Amc, write_amc};
use bevy_acclaim_ik::bvh::{Bvh, write_bvh};
use bevy_acclaim_ik::kinematics::ik::{Chain, ChainTracker, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{Channel, LoadOptions, forward_kinematics};
use glam::DVec3;
use std::process::ExitCode;

struct Args {
    asf: String,
    amc: String,
    options: LoadOptions,
    start: String,
    end: String,
    target: Option<DVec3>,
    in_place: bool,
    weight: f64,
    out: String,
    verbose: bool,
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args {
        asf: String::new(),
        amc: String::new(),
        options: LoadOptions::default(),
        start: "lowerback".into(),
        end: "rfingers".into(),
        target: None,
        in_place: false,
        weight: 1.0,
        out: String::new(),
        verbose: false,
    };
    let mut i = 0;
    let value = |i: usize, n: usize| -> Result<&[String], String> {
        raw.get(i + 1..i + 1 + n).ok_or(format!("{} needs {n} value(s)", raw[i]))
    };
    let num = |s: &String| s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or(format!("bad number `{s}`"));
    while i < raw.len() {
        let flag = raw[i].as_str();
        let n = match flag {
            "--asf" => {
                a.asf = value(i, 1)?[0].clone();
                1
            }
            "--amc" => {
                a.amc = value(i, 1)?[0].clone();
                1
            }
            "--scale" => {
                a.options.scale = num(&value(i, 1)?[0])?;
                1
            }
            "--start" => {
                a.start = value(i, 1)?[0].clone();
                1
            }
            "--end" => {
                a.end = value(i, 1)?[0].clone();
                1
            }
            "--target" => {
                let v = value(i, 3)?;
                a.target = Some(DVec3::new(num(&v[0])?, num(&v[1])?, num(&v[2])?));
                3
            }
            "--weight" => {
                a.weight = num(&value(i, 1)?[0])?;
                1
            }
            "--out" => {
                a.out = value(i, 1)?[0].clone();
                1
            }
            "--in-place" => {
                a.in_place = true;
                0
            }
            "--verbose" => {
                a.verbose = true;
                0
            }
            other => return Err(format!("unknown argument `{other}`")),
        };
        i += 1 + n;
    }
    if a.asf.is_empty() || a.amc.is_empty() || a.out.is_empty() || a.target.is_none() {
        return Err("--asf, --amc, --target and --out are required".into());
    }
    if a.options.scale.is_nan() || a.options.scale <= 0.0 {
        return Err("--scale must be above 0".into());
    }
    if !(0.0..=1.0).contains(&a.weight) {
        return Err("--weight must be in [0, 1]".into());
    }
    Ok(a)
}

fn run() -> Result<(), String> {
    let a = parse_args()?;
    let (asf, skeleton, mut motion) = bench::asf_files(&a.asf, &a.amc, &a.options)?;
    let chain = Chain::from_names(&skeleton, &a.start, &a.end).map_err(|e| e.to_string())?;
    let target = Target::at(a.target.expect("checked"));
    let settings = IkSettings::default();
    let root = &skeleton.bones()[0];
    let held: Vec<usize> = root
        .dofs
        .iter()
        .enumerate()
        .filter(|(_, c)| a.in_place && matches!(c, Channel::Tx | Channel::Tz))
        .map(|(k, _)| root.dof_offset + k)
        .collect();
    let first = motion.get(0).ok_or("the motion has no frames")?.to_vec();
    let (mut tracker, mut solver, mut world) = (ChainTracker::new(), IkSolver::new(), Vec::new());
    let (mut on_target, mut worst, mut worst_at, mut last) = (0, 0.0f64, 0, None::<Vec<f64>>);
    let (mut worst_raw, mut last_raw) = (0.0f64, None::<Vec<f64>>);
    let per = motion.dofs_per_frame;
    for f in 0..motion.frame_count() {
        let frame = &mut motion.values[f * per..(f + 1) * per];
        for &i in &held {
            frame[i] = first[i];
        }
        let animated = frame.to_vec();
        let status = tracker
            .solve(&mut solver, &skeleton, &chain, &target, frame, &[], &settings, a.weight)
            .map_err(|e| format!("frame {f}: {e}"))?;
        forward_kinematics(&skeleton, frame, &mut world);
        if status.converged && (world[chain.end].end - target.position).length() <= settings.tolerance {
            on_target += 1;
        }
        // Beyond the animation held to the limits: where the file's own values leave a dof's
        // limits (CMU's wrists do), the solve holds the dof at its limit, which is not a jump.
        // Also reported against the file's values as they are.
        let (mut offset, mut raw) = (Vec::with_capacity(chain.dofs.len()), Vec::with_capacity(chain.dofs.len()));
        for d in &chain.dofs {
            let bone = &skeleton.bones()[d.bone];
            offset.push(frame[d.index] - bone.limits[d.index - bone.dof_offset].clamp(animated[d.index]));
            raw.push(frame[d.index] - animated[d.index]);
        }
        let jump = |now: &[f64], before: &Option<Vec<f64>>| {
            before.as_ref().map_or(0.0, |b| now.iter().zip(b).fold(0.0f64, |w, (x, y)| w.max((x - y).abs())))
        };
        let (j, j_raw) = (jump(&offset, &last), jump(&raw, &last_raw));
        if j > worst {
            (worst, worst_at) = (j, f);
        }
        worst_raw = worst_raw.max(j_raw);
        (last, last_raw) = (Some(offset), Some(raw));
        if a.verbose {
            println!("{f},{},{},{:.3e},{:.3}", status.converged as u8, status.iterations, status.error, j.to_degrees());
        }
    }
    // BVH when the name says so (in model units, after --scale), else AMC in the file's units.
    let text = if a.out.to_ascii_lowercase().ends_with(".bvh") {
        write_bvh(&Bvh::from_model(&skeleton, &motion).map_err(|e| e.to_string())?)
    } else {
        write_amc(&Amc::from_motion(&motion, &asf, &a.options), &asf)
    };
    std::fs::write(&a.out, text).map_err(|e| format!("{}: {e}", a.out))?;
    let n = motion.frame_count();
    println!(
        "bake frames={n} on_target={on_target} ({:.2} %) largest_jump_beyond_animation_deg={:.3} at_frame={worst_at} \
         beyond_raw_animation_deg={:.3} out={}",
        100.0 * on_target as f64 / n.max(1) as f64,
        worst.to_degrees(),
        worst_raw.to_degrees(),
        a.out
    );
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("bake", run())
}
