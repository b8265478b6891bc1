//! Solves a set of IK targets and prints one CSV row per target.
//!
//! ```text
//! cargo run --release --example ik_bench -- (--asf F.asf --amc F.amc --frame 0 --scale 0.2 | --bvh F.bvh --frame 0 --scale 0.01 | --gltf F.glb) \
//!   --start lowerback --end rfingers --targets T.csv [--solver pinv|dls|sdls|transpose] \
//!   [--tolerance 1e-3] [--max-iterations N] [--box cx cy cz hx hy hz]... [--sphere cx cy cz r]...
//!   [--no-limits] [--no-clamping-loop] [--pull P] [--no-stiffness] [--no-swivel] [--poses OUT.csv]
//!   [--max-angle-step RAD] [--target-clamp SHARE] [--from-answer]
//! ```
//!
//! `--max-angle-step` caps each step's largest dof change (radians), `--target-clamp` each
//! step's error (a share of the chain's reach). `--from-answer` times each solve started
//! from its own answer, pulled towards the start pose: what a perfect seed would leave.
//! `--pull` sets the pull towards the start pose (0 = off), `--no-stiffness` makes every
//! joint of the chain equally free, `--no-swivel` turns off the arm's default swivel, and
//! `--poses` writes each solved pose: `id`, then one column per dof named `bone:channel`,
//! values as an AMC line holds them. With `--gltf`, the
//! chain is a node tree's (`--start` an ancestor of `--end`) from the file's rest pose. With
//! `--bvh`, it starts from frame `--frame` of the file, and `--poses` names the channels as
//! the file does (`Hips:Xrotation`), in its units (degrees, and lengths before `--scale`).

#[path = "common/bench.rs"]
mod bench;

use bevy_acclaim_ik::gltf_rig::skeleton_from_gltf;
use bevy_acclaim_ik::kinematics::LoadOptions;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkMethod, IkSettings, IkSolver, Obstacle, Target};
use glam::DVec3;
use std::process::ExitCode;
use std::time::Instant;

struct Args {
    gltf: Option<String>,
    bvh: Option<String>,
    asf: String,
    amc: String,
    frame: usize,
    options: LoadOptions,
    start: String,
    end: String,
    targets: String,
    settings: IkSettings,
    obstacles: Vec<Obstacle>,
    repeats: usize,
    stiffness: bool,
    poses: Option<String>,
    from_answer: bool,
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args {
        gltf: None,
        bvh: None,
        asf: String::new(),
        amc: String::new(),
        frame: 0,
        options: LoadOptions::default(),
        start: "lowerback".into(),
        end: "rfingers".into(),
        targets: String::new(),
        settings: IkSettings::default(),
        obstacles: Vec::new(),
        repeats: 5,
        stiffness: true,
        poses: None,
        from_answer: false,
    };
    let mut i = 0;
    let take = |i: &mut usize, n: usize| -> Result<Vec<String>, String> {
        let flag = raw[*i].clone();
        let vals = raw.get(*i + 1..*i + 1 + n).ok_or(format!("{flag} needs {n} value(s)"))?.to_vec();
        *i += 1 + n;
        Ok(vals)
    };
    let num = |s: &str| s.parse::<f64>().map_err(|_| format!("bad number `{s}`"));
    while i < raw.len() {
        match raw[i].as_str() {
            "--asf" => a.asf = take(&mut i, 1)?.remove(0),
            "--gltf" => a.gltf = Some(take(&mut i, 1)?.remove(0)),
            "--bvh" => a.bvh = Some(take(&mut i, 1)?.remove(0)),
            "--amc" => a.amc = take(&mut i, 1)?.remove(0),
            "--frame" => a.frame = take(&mut i, 1)?[0].parse().map_err(|_| "bad --frame")?,
            "--scale" => a.options.scale = num(&take(&mut i, 1)?[0])?,
            "--start" => a.start = take(&mut i, 1)?.remove(0),
            "--end" => a.end = take(&mut i, 1)?.remove(0),
            "--targets" => a.targets = take(&mut i, 1)?.remove(0),
            "--solver" => {
                let s = take(&mut i, 1)?.remove(0);
                a.settings.method = IkMethod::from_name(&s).ok_or(format!("unknown solver `{s}`"))?;
            }
            "--tolerance" => a.settings.tolerance = num(&take(&mut i, 1)?[0])?,
            "--max-iterations" => {
                a.settings.max_iterations = take(&mut i, 1)?[0].parse().map_err(|_| "bad --max-iterations")?
            }
            "--repeats" => a.repeats = take(&mut i, 1)?[0].parse().map_err(|_| "bad --repeats")?,
            "--no-limits" => {
                a.settings.respect_limits = false;
                i += 1;
            }
            "--pull" => a.settings.pull = num(&take(&mut i, 1)?[0])?,
            "--max-angle-step" => a.settings.max_angle_step = num(&take(&mut i, 1)?[0])?,
            "--target-clamp" => a.settings.target_clamp = num(&take(&mut i, 1)?[0])?,
            "--from-answer" => {
                a.from_answer = true;
                i += 1;
            }
            "--poses" => a.poses = Some(take(&mut i, 1)?.remove(0)),
            "--no-stiffness" => {
                a.stiffness = false;
                i += 1;
            }
            "--no-swivel" => {
                a.settings.arm_swivel = None;
                i += 1;
            }
            "--no-clamping-loop" => {
                a.settings.clamping_loop = false;
                i += 1;
            }
            "--box" => {
                let v: Vec<f64> = take(&mut i, 6)?.iter().map(|s| num(s)).collect::<Result<_, _>>()?;
                a.obstacles.push(Obstacle::cuboid(DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5])));
            }
            "--sphere" => {
                let v: Vec<f64> = take(&mut i, 4)?.iter().map(|s| num(s)).collect::<Result<_, _>>()?;
                a.obstacles.push(Obstacle::sphere(DVec3::new(v[0], v[1], v[2]), v[3]));
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    let sources = a.gltf.is_some() as u8 + a.bvh.is_some() as u8 + !(a.asf.is_empty() && a.amc.is_empty()) as u8;
    if a.targets.is_empty()
        || sources != 1
        || (a.gltf.is_none() && a.bvh.is_none() && (a.asf.is_empty() || a.amc.is_empty()))
    {
        return Err("--targets and one of --gltf, --bvh, or --asf and --amc are required".into());
    }
    if !(a.settings.pull >= 0.0 && a.settings.pull.is_finite()) {
        return Err("--pull must be a number of at least 0".into());
    }
    if a.repeats < 5 {
        return Err("--repeats must be at least 5".into());
    }
    if a.obstacles.iter().any(|o| !o.is_valid()) {
        return Err("obstacle sizes must be finite and not negative".into());
    }
    Ok(a)
}

fn run() -> Result<(), String> {
    let a = parse_args()?;
    let read = |p: &str| std::fs::read(p).map_err(|e| format!("{p}: {e}"));
    // A glTF node tree (at its rest pose, the all-zero pose), or an ASF/AMC frame.
    let (skeleton, start_pose, angle) = match &a.gltf {
        Some(path) => {
            let (skeleton, _) = skeleton_from_gltf(&read(path)?).map_err(|e| format!("{path}: {e}"))?;
            for name in [&a.start, &a.end] {
                skeleton.bone_index(name).ok_or(format!("{path}: no node called `{name}`"))?;
            }
            let (start, end) = (skeleton.bone_index(&a.start).unwrap(), skeleton.bone_index(&a.end).unwrap());
            if !skeleton.is_ancestor_or_self(start, end) {
                return Err(format!("{path}: node `{}` is not an ancestor of `{}`", a.start, a.end));
            }
            let rest = vec![0.0; skeleton.dof_count()];
            (skeleton, rest, 1.0)
        }
        None => match &a.bvh {
            Some(path) => bench::bvh_frame(path, a.frame, &a.options)?,
            None => bench::asf_frame(&a.asf, &a.amc, a.frame, &a.options)?,
        },
    };
    let names = if a.bvh.is_some() { bench::ChannelNames::Bvh } else { bench::ChannelNames::Amc };
    let mut chain = Chain::from_names(&skeleton, &a.start, &a.end).map_err(|e| e.to_string())?;
    if !a.stiffness {
        chain.stiffness.iter_mut().for_each(|s| *s = 0.0);
    }
    // The pose file: a header of `bone:channel` names, and values in the AMC's units.
    let mut poses = match &a.poses {
        Some(path) => Some(bench::PoseFile::create(path, &skeleton, angle, a.options.scale, names)?),
        None => None,
    };
    let targets = bench::read_targets(&a.targets)?;

    let mut solver = IkSolver::new();
    let mut pose = start_pose.clone();
    println!("id,converged,iterations,final_error,micros,min_clearance");
    let (mut converged, mut iters, mut micros) = (0, Vec::new(), Vec::new());
    for (id, p) in targets.iter().enumerate() {
        let target = Target::at(*p);
        let mut times = Vec::with_capacity(a.repeats);
        let mut status = None;
        let answer = if a.from_answer {
            pose.copy_from_slice(&start_pose);
            solver
                .solve(&skeleton, &chain, &target, &mut pose, &a.obstacles, &a.settings)
                .map_err(|e| format!("target {id}: {e}"))?;
            Some(pose.clone())
        } else {
            None
        };
        for _ in 0..a.repeats {
            pose.copy_from_slice(answer.as_ref().unwrap_or(&start_pose));
            let t0 = Instant::now();
            let s = match &answer {
                Some(_) => {
                    solver.solve_towards(&skeleton, &chain, &target, &mut pose, &start_pose, &a.obstacles, &a.settings)
                }
                None => solver.solve(&skeleton, &chain, &target, &mut pose, &a.obstacles, &a.settings),
            }
            .map_err(|e| format!("target {id}: {e}"))?;
            times.push(t0.elapsed().as_secs_f64() * 1e6);
            status = Some(s);
        }
        let s = status.expect("repeats >= 5");
        let us = bench::median(&mut times);
        let clearance = if a.obstacles.is_empty() { String::new() } else { format!("{:.6e}", s.min_clearance) };
        println!("{id},{},{},{:.6e},{us:.2},{clearance}", s.converged as u8, s.iterations, s.error);
        if let Some(file) = poses.as_mut() {
            file.write(id, &pose)?;
        }
        converged += s.converged as usize;
        iters.push(s.iterations as f64);
        micros.push(us);
    }
    if let Some(file) = poses {
        file.finish()?;
    }
    eprintln!(
        "{} targets, {converged} converged; iterations median {}; solve median {:.2} us; solver {}",
        targets.len(),
        bench::median(&mut iters),
        bench::median(&mut micros),
        a.settings.method.name()
    );
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("ik_bench", run())
}
