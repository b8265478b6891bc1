//! Random glTF node hierarchies (rotated, translated and uniformly scaled parents, side
//! branches, chains of 3–7 ball joints), each read with `skeleton_from_gltf` and solved from
//! its rest pose for reachable and unreachable targets.
//!
//! ```text
//! cargo run --release --example gltf_bench -- [--hierarchies 200] [--targets 20] [--solver dls]
//! ```
//!
//! The last line: `gltf_bench hierarchies=H reachable=R solved=S rate=P median_us=M p95_us=Q
//! unreachable=U reported_converged=C nonfinite=N`.

#[path = "common/bench.rs"]
mod bench;
#[path = "../tests/support/random_gltf.rs"]
mod random_gltf;

use bevy_acclaim_ik::gltf_rig::skeleton_from_gltf;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkMethod, IkSettings, IkSolver, Target};
use std::process::ExitCode;
use std::time::Instant;

fn run() -> Result<String, String> {
    let (mut hierarchies, mut per, mut settings) = (200usize, 20usize, IkSettings::default());
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut it = raw.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--hierarchies" => hierarchies = value()?.parse().map_err(|_| "bad --hierarchies")?,
            "--targets" => per = value()?.parse().map_err(|_| "bad --targets")?,
            "--solver" => {
                let s = value()?;
                settings.method = IkMethod::from_name(s).ok_or(format!("unknown solver `{s}`"))?;
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    let mut solver = IkSolver::new();
    let (mut reachable, mut solved, mut unreachable, mut false_converged, mut nonfinite) = (0, 0, 0, 0, 0);
    let (mut micros, mut iterations) = (Vec::new(), Vec::new());
    for seed in 0..hierarchies as u64 {
        let g = random_gltf::generate(seed, per);
        let (skeleton, _) = skeleton_from_gltf(g.json.as_bytes()).map_err(|e| format!("hierarchy {seed}: {e}"))?;
        let chain = Chain::from_names(&skeleton, g.start_name(), g.end_name()).map_err(|e| e.to_string())?;
        let rest = vec![0.0; skeleton.dof_count()];
        let mut pose = rest.clone();
        for (goals, can_reach) in [(&g.reachable, true), (&g.unreachable, false)] {
            for &p in goals {
                let mut times = [0.0; 5];
                let mut status = None;
                for t in &mut times {
                    pose.copy_from_slice(&rest);
                    let t0 = Instant::now();
                    status = Some(solver.solve(&skeleton, &chain, &Target::at(p), &mut pose, &[], &settings));
                    *t = t0.elapsed().as_secs_f64() * 1e6;
                }
                let s = status.expect("five runs").map_err(|e| format!("hierarchy {seed}: {e}"))?;
                times.sort_by(f64::total_cmp);
                nonfinite += !s.error.is_finite() as usize;
                if can_reach {
                    reachable += 1;
                    solved += s.converged as usize;
                    micros.push(times[2]);
                    iterations.push(s.iterations);
                } else {
                    unreachable += 1;
                    false_converged += s.converged as usize;
                }
            }
        }
    }
    micros.sort_by(f64::total_cmp);
    iterations.sort_unstable();
    let pick = |q: f64| micros.get(((micros.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN);
    Ok(format!(
        "gltf_bench hierarchies={hierarchies} reachable={reachable} solved={solved} rate={:.2}% median_us={:.2} \
         p95_us={:.2} iterations_median={} unreachable={unreachable} reported_converged={false_converged} \
         nonfinite={nonfinite}",
        100.0 * solved as f64 / reachable.max(1) as f64,
        pick(0.5),
        pick(0.95),
        iterations.get(iterations.len() / 2).copied().unwrap_or(0),
    ))
}

fn main() -> ExitCode {
    bench::exit_code("gltf_bench", run().map(|line| println!("{line}")))
}
