//! Reaches against people's: how far the IK's elbow lands from a person's, and how much of
//! the turn the spine takes, on motion capture of real reaches.
//!
//! ```text
//! cargo run --release --example human_reach -- [--dir ../shared/bvh/bandai] [--scale 0.01] \
//!   [--start Spine] [--hand Hand_R] [--elbow LowerArm_R] [--plain] [--spine-stiffness S] [--swivel DEG | --model W0,W1,W2,W3,W4 | --no-swivel] [--rows]
//! ```
//!
//! For each `.bvh` in `--dir`: `g` is the frame where the hand is farthest from where it
//! starts (the top of a raise, the bottom of a reach down). For each earlier frame `a` at
//! least 5 frames before `g` where the hand has at least 15 cm to go, the target is the hand
//! of frame `g` relative to the hips (the start bone's parent), placed on the hips of frame
//! `a`. The person's own chain at `g` on frame `a`'s hips reaches it exactly; the IK solves
//! the chain `--start` → `--hand` from frame `a` with the default settings (`--plain`: no
//! stiffness, no pull) and is compared with it:
//! - the elbow error: the distance between the IK's `--elbow` and the person's;
//! - the spine share: the spine's part (bones the crate calls spine, such as `Spine` and
//!   `Chest`) of the total |dof change| from frame `a`, over the chain's dofs that move the
//!   hand, for the IK and for the person.
//!
//! `--plain` also turns off the arm's default swivel and the trunk's model. `--spine-stiffness` sets the spine's
//! stiffness, `--swivel` a fixed swivel and `--model` a swivel model's weights
//! ([`SwivelModel`]) in place of the defaults, to compare; `--rows`
//! prints a row per start frame (`file,from,top,converged,elbow_cm,shoulder_cm,share_ik,share_person,reach`, `reach` the target's
//! distance from the shoulder in arm lengths).
//!
//! Per file, it prints the start frames' medians; the last line holds the medians over every
//! start frame of every file:
//! `human_reach starts=N converged=C elbow_cm=E spine_share_ik=S spine_share_person=P`.

#[path = "common/bench.rs"]
mod bench;
#[path = "common/reach_measure.rs"]
mod reach_measure;

use bevy_acclaim_ik::kinematics::ik::{ArmSwivel, SwivelModel};
use reach_measure::{Setup, bvh_files, measure_file, medians};
use std::process::ExitCode;

struct Args {
    dir: String,
    setup: Setup,
}

fn parse_args() -> Result<Args, String> {
    let raw: Vec<String> = std::env::args().skip(1).collect();
    let mut a = Args { dir: "../shared/bvh/bandai".into(), setup: Setup::default() };
    let mut it = raw.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--dir" => a.dir = value()?,
            "--scale" => a.setup.options.scale = value()?.parse().map_err(|_| "bad --scale")?,
            "--start" => a.setup.start = value()?,
            "--hand" => a.setup.hand = value()?,
            "--elbow" => a.setup.elbow = value()?,
            "--plain" => a.setup.plain = true,
            "--spine-stiffness" => {
                let s: f64 = value()?.parse().map_err(|_| "bad --spine-stiffness")?;
                if !(0.0..=1.0).contains(&s) {
                    return Err("--spine-stiffness must be in [0, 1]".into());
                }
                a.setup.spine_stiffness = Some(s);
            }
            "--rows" => a.setup.rows = true,
            "--no-swivel" => a.setup.swivel = Some(None),
            "--model" => {
                let w: Vec<f64> = value()?
                    .split(',')
                    .map(|v| v.trim().parse())
                    .collect::<Result<_, _>>()
                    .map_err(|_| "bad --model")?;
                let weights: [f64; 5] = w.try_into().map_err(|_| "--model needs five weights")?;
                a.setup.swivel = Some(Some(ArmSwivel::Human(SwivelModel { weights })));
            }
            "--swivel" => {
                let deg: f64 = value()?.parse().map_err(|_| "bad --swivel")?;
                a.setup.swivel = Some(Some(ArmSwivel::Fixed(deg.to_radians())));
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(a)
}

fn run() -> Result<(), String> {
    let a = parse_args()?;
    let files = bvh_files(&a.dir)?;
    let settings = a.setup.settings()?;
    let mut all = Vec::new();
    for path in &files {
        let reaches = measure_file(path, &a.setup, &settings)?;
        let (elbow, ik, person) = medians(&reaches.iter().collect::<Vec<_>>());
        let name = std::path::Path::new(path).file_name().map_or(path.clone(), |n| n.to_string_lossy().into_owned());
        println!("{name}: {} starts, elbow {elbow:.1} cm, spine share IK {ik:.3} person {person:.3}", reaches.len());
        all.extend(reaches);
    }
    let (elbow, ik, person) = medians(&all.iter().collect::<Vec<_>>());
    let converged = all.iter().filter(|r| r.converged).count();
    println!(
        "human_reach starts={} converged={converged} elbow_cm={elbow:.2} spine_share_ik={ik:.3} spine_share_person={person:.3}",
        all.len()
    );
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("human_reach", run())
}
