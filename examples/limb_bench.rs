//! Limbs against targets they can reach: random poses of a chain inside its limits give
//! the targets (the tip of each), and the chain solves each from one frame.
//!
//! ```text
//! cargo run --release --example limb_bench -- --asf A.asf --amc M.amc [--frame 0] [--scale S] \
//!   [--start rhumerus] [--end rradius] [--count 300] [--seed 1] [--repeats 5] [--iterate]
//! ```
//!
//! Every target is reachable inside the limits (a pose reaches it), so each one not reached
//! is a failure of the solver. `--iterate` solves without the closed form of a limb. It prints a row for each (`id,reason,iterations,error`) and
//! last `limb reached=R of=N median_us=U`.

#[path = "common/bench.rs"]
mod bench;

use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{LoadOptions, forward_kinematics};
use std::process::ExitCode;
use std::time::Instant;

struct Args {
    asf: String,
    amc: String,
    frame: usize,
    options: LoadOptions,
    start: String,
    end: String,
    count: usize,
    seed: u64,
    repeats: usize,
    /// Iterate even where the closed form would solve the limb.
    iterate: bool,
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args {
        asf: String::new(),
        amc: String::new(),
        frame: 0,
        options: LoadOptions::default(),
        start: "rhumerus".into(),
        end: "rradius".into(),
        count: 300,
        seed: 1,
        repeats: 5,
        iterate: false,
    };
    let mut it = raw.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{flag} needs a value"));
        let number = |v: String| v.parse::<f64>().map_err(|_| format!("bad {flag}"));
        match flag.as_str() {
            "--asf" => a.asf = value()?,
            "--amc" => a.amc = value()?,
            "--frame" => a.frame = value()?.parse().map_err(|_| "bad --frame")?,
            "--scale" => a.options.scale = number(value()?)?,
            "--start" => a.start = value()?,
            "--end" => a.end = value()?,
            "--count" => a.count = value()?.parse().map_err(|_| "bad --count")?,
            "--seed" => a.seed = value()?.parse().map_err(|_| "bad --seed")?,
            "--repeats" => a.repeats = value()?.parse().map_err(|_| "bad --repeats")?,
            "--iterate" => a.iterate = true,
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    if a.asf.is_empty() || a.amc.is_empty() {
        return Err("--asf and --amc are required".into());
    }
    if a.repeats == 0 {
        return Err("--repeats must be at least 1".into());
    }
    Ok(a)
}

fn run() -> Result<(), String> {
    let a = parse_args()?;
    let (skeleton, start, _) = bench::asf_frame(&a.asf, &a.amc, a.frame, &a.options)?;
    let chain = Chain::from_names(&skeleton, &a.start, &a.end).map_err(|e| e.to_string())?;
    let settings = IkSettings { closed_form_limbs: !a.iterate, ..IkSettings::default() };
    let mut x = a.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut next = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut world = Vec::new();
    let mut solver = IkSolver::new();
    let (mut reached, mut micros) = (0, Vec::new());
    println!("id,reason,iterations,error");
    for id in 0..a.count {
        // A pose inside the limits (a full turn either way where a dof has none).
        let mut aim = start.clone();
        for d in &chain.dofs {
            let b = &skeleton.bones()[d.bone];
            let l = b.limits[d.index - b.dof_offset];
            let (lo, hi) = (l.min.max(-std::f64::consts::PI), l.max.min(std::f64::consts::PI));
            aim[d.index] = lo + (hi - lo) * next();
        }
        forward_kinematics(&skeleton, &aim, &mut world);
        let target = Target::at(world[chain.end].end);
        let mut pose = start.clone();
        let mut times = Vec::with_capacity(a.repeats);
        let mut status = None;
        for _ in 0..a.repeats {
            pose.copy_from_slice(&start);
            let t0 = Instant::now();
            let s = solver.solve(&skeleton, &chain, &target, &mut pose, &[], &settings).map_err(|e| e.to_string())?;
            times.push(t0.elapsed().as_secs_f64() * 1e6);
            status = Some(s);
        }
        let s = status.expect("repeats >= 1");
        micros.push(bench::median(&mut times));
        if s.converged {
            reached += 1;
        } else {
            println!("{id},{:?},{},{:.6e}", s.reason, s.iterations, s.error);
        }
    }
    println!("limb reached={reached} of={} median_us={:.2}", a.count, bench::median(&mut micros));
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("limb_bench", run())
}
