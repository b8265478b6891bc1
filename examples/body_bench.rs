//! Solves a whole-body goal for each of a set of targets and prints one CSV row per target.
//!
//! ```text
//! cargo run --release --example body_bench -- --asf A.asf --amc M.amc --frame F [--scale S] \
//!   --targets T.csv --hand BONE [--pin BONE,BONE...] [--pin-tips] [--free-root] [--poses OUT.csv] \
//!   [--look BONE,FROM] [--tolerance 1e-3] [--max-iterations N] [--repeats N] [--iterate] \
//!   [--stiffness BONE=S,...]
//! ```
//!
//! `--hand` is a position goal for BONE's tip, turning the bones from the root down; each
//! `--pin` plants a bone where frame F has it (its tip and its joint: a foot stays flat;
//! with `--pin-tips`, its tip alone, the foot free to roll on its ball); `--free-root` makes the root's
//! translation and rotation dofs (without it, the root stays put); `--look` aims BONE's +Z
//! at the target too, turning the bones from FROM down (`head,lowerneck`). Rows are
//! `id,converged,iterations,hand_error,max_pin_slip,micros`; a summary goes to stderr.
//! `--stiffness` sets bones' stiffness (`root-translation` and `root-rotation` name the
//! free root's two kinds of dof). `--iterate` turns off the closed-form start of the hand's arm (`closed_form_limbs`). The
//! project's own targets are `assets/mannequin/reach_targets.csv` (see `make_mannequin`).

#[path = "common/bench.rs"]
mod bench;

use bevy_acclaim_ik::kinematics::ik::{Body, BodySolver, FREE_ROOT_STIFFNESS, Goal, IkSettings};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use std::process::ExitCode;
use std::time::Instant;

struct Args {
    asf: String,
    amc: String,
    frame: usize,
    options: LoadOptions,
    targets: String,
    hand: String,
    pins: Vec<String>,
    free_root: bool,
    look: Option<(String, String)>,
    poses: Option<String>,
    settings: IkSettings,
    repeats: usize,
    stiffness: Vec<(String, f64)>,
    pin_tips: bool,
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args {
        asf: String::new(),
        amc: String::new(),
        frame: 0,
        options: LoadOptions::default(),
        targets: String::new(),
        hand: String::new(),
        pins: Vec::new(),
        free_root: false,
        look: None,
        poses: None,
        settings: IkSettings::default(),
        repeats: 5,
        stiffness: Vec::new(),
        pin_tips: false,
    };
    let mut i = 0;
    while i < raw.len() {
        let flag = raw[i].as_str();
        if flag == "--free-root" || flag == "--iterate" || flag == "--pin-tips" {
            match flag {
                "--free-root" => a.free_root = true,
                "--pin-tips" => a.pin_tips = true,
                _ => a.settings.closed_form_limbs = false,
            }
            i += 1;
            continue;
        }
        let value = raw.get(i + 1).ok_or(format!("{flag} needs a value"))?.clone();
        let num = |s: &str| s.parse::<f64>().map_err(|_| format!("bad number `{s}` for {flag}"));
        match flag {
            "--asf" => a.asf = value,
            "--amc" => a.amc = value,
            "--frame" => a.frame = value.parse().map_err(|_| "bad --frame")?,
            "--scale" => a.options.scale = num(&value)?,
            "--targets" => a.targets = value,
            "--hand" => a.hand = value,
            "--pin" => a.pins.extend(value.split(',').filter(|s| !s.is_empty()).map(String::from)),
            "--poses" => a.poses = Some(value),
            "--look" => {
                let (bone, from) = value.split_once(',').ok_or("--look needs BONE,FROM")?;
                a.look = Some((bone.to_string(), from.to_string()));
            }
            "--tolerance" => a.settings.tolerance = num(&value)?,
            "--max-iterations" => a.settings.max_iterations = value.parse().map_err(|_| "bad --max-iterations")?,
            "--repeats" => a.repeats = value.parse().map_err(|_| "bad --repeats")?,
            "--stiffness" => {
                for item in value.split(',') {
                    let (bone, s) = item.split_once('=').ok_or("--stiffness needs BONE=S,...")?;
                    a.stiffness.push((bone.to_string(), num(s)?));
                }
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
        i += 2;
    }
    if a.asf.is_empty() || a.amc.is_empty() || a.targets.is_empty() || a.hand.is_empty() {
        return Err("--asf, --amc, --targets and --hand are required".into());
    }
    if a.repeats == 0 {
        return Err("--repeats must be at least 1".into());
    }
    a.settings.validate().map_err(|e| e.to_string())?;
    Ok(a)
}

fn run() -> Result<(), String> {
    let a = parse_args()?;
    let (skeleton, start, angle) = bench::asf_frame(&a.asf, &a.amc, a.frame, &a.options)?;
    let bone = |name: &str| skeleton.bone_index(name).ok_or(format!("{}: no bone called `{name}`", a.asf));
    let hand = bone(&a.hand)?;
    let mut world = Vec::new();
    forward_kinematics(&skeleton, &start, &mut world);
    let mut goals = vec![Goal::position(hand, 0, world[hand].end)];
    for p in &a.pins {
        let b = bone(p)?;
        goals.push(if a.pin_tips { Goal::pin(b, world[b].end) } else { Goal::plant(b, world[b].end) });
    }
    let look = goals.len();
    if let Some((bone_name, from)) = &a.look {
        goals.push(Goal::aim(bone(bone_name)?, bone(from)?, glam::DVec3::Z, world[hand].end));
    }
    let mut body = Body::new(&skeleton, goals, a.free_root).map_err(|e| e.to_string())?;
    // (`root-translation` and `root-rotation` name the free root's two kinds of dof.)
    let (mut root, mut asked) = (FREE_ROOT_STIFFNESS, false);
    for (bone, s) in &a.stiffness {
        match bone.as_str() {
            "root-translation" => (root.0, asked) = (*s, true),
            "root-rotation" => (root.1, asked) = (*s, true),
            _ => body = body.with_stiffness(&skeleton, bone, *s).map_err(|e| e.to_string())?,
        }
    }
    if asked {
        body = body.with_root_stiffness(root.0, root.1).map_err(|e| e.to_string())?;
    }
    let targets = bench::read_targets(&a.targets)?;
    let mut poses = match &a.poses {
        Some(path) => Some(bench::PoseFile::create(path, &skeleton, angle, a.options.scale, bench::ChannelNames::Amc)?),
        None => None,
    };
    let root_height = world[0].start.y;
    // (The knees: CMU's `ltibia` and `rtibia`, whose first dof is the flexion.)
    let knees: Vec<usize> = skeleton
        .bones()
        .iter()
        .filter(|b| b.name.ends_with("tibia") && !b.dofs.is_empty())
        .map(|b| b.dof_offset)
        .collect();

    let mut solver = BodySolver::new();
    let mut pose = start.clone();
    println!("id,converged,iterations,hand_error,max_pin_slip,micros");
    let (mut reached, mut worst_slip, mut outside) = (0, 0.0f64, 0);
    let (mut iterations, mut micros, mut drops, mut looks) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut flexions = Vec::new();
    for (id, target) in targets.iter().enumerate() {
        body.set_task(0, body.goals()[0].task.with_point(*target));
        if a.look.is_some() {
            body.set_task(look, body.goals()[look].task.with_point(*target));
        }
        let mut times = Vec::with_capacity(a.repeats);
        let mut status = None;
        for _ in 0..a.repeats {
            pose.copy_from_slice(&start);
            let t0 = Instant::now();
            let s = solver
                .solve(&skeleton, &body, &mut pose, None, &[], &a.settings)
                .map_err(|e| format!("target {id}: {e}"))?;
            times.push(t0.elapsed().as_secs_f64() * 1e6);
            status = Some(s);
        }
        let s = status.expect("at least one repeat");
        let us = bench::median(&mut times);
        let hand_error = solver.goal_errors()[0];
        println!("{id},{},{},{hand_error:.6e},{:.6e},{us:.2}", s.status.converged as u8, s.status.iterations, s.slip);
        if let Some(file) = poses.as_mut() {
            file.write(id, &pose)?;
        }
        reached += (hand_error <= 1e-3) as usize;
        worst_slip = worst_slip.max(s.slip);
        outside += body
            .dofs()
            .iter()
            .filter(|d| {
                let bone = &skeleton.bones()[d.bone];
                let l = bone.limits[d.index - bone.dof_offset];
                pose[d.index] < l.min - 1e-12 || pose[d.index] > l.max + 1e-12
            })
            .count();
        if target.y < 0.3 {
            drops.push(root_height - solver.world()[0].start.y);
            if !knees.is_empty() {
                flexions.push(knees.iter().map(|&i| pose[i].to_degrees()).sum::<f64>() / knees.len() as f64);
            }
        }
        if a.look.is_some() {
            looks.push(solver.goal_errors()[look].to_degrees());
        }
        iterations.push(s.status.iterations as f64);
        micros.push(us);
    }
    if let Some(file) = poses {
        file.finish()?;
    }
    if !looks.is_empty() {
        let within = looks.iter().filter(|d| **d <= 2.0).count();
        eprintln!(
            "look: within 2° {within} of {}; median {:.3}°, largest {:.1}°",
            looks.len(),
            bench::median(&mut looks),
            looks.iter().fold(0.0f64, |m, d| m.max(*d))
        );
    }
    eprintln!(
        "{} targets: hand within 1 mm {reached} ({:.1} %); largest pin slip {:.3} mm; dofs outside limits {outside}; \
         root drop median {:.3} m over {} targets below 0.3 m (knees bent a median {:.1}°); iterations median {}; \
         solve median {:.1} us",
        targets.len(),
        100.0 * reached as f64 / targets.len().max(1) as f64,
        worst_slip * 1e3,
        bench::median(&mut drops),
        drops.len(),
        if flexions.is_empty() { f64::NAN } else { bench::median(&mut flexions) },
        bench::median(&mut iterations),
        bench::median(&mut micros),
    );
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("body_bench", run())
}
