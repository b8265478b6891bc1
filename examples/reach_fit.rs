//! Fits the arm's swivel model ([`SwivelModel`]) on people's reaches and reports its error
//! on files it was not fitted on.
//!
//! ```text
//! cargo run --release --example reach_fit -- [--dir ../shared/bvh/bandai_more] [--test ../shared/bvh/bandai]
//! ```
//!
//! Every arm of every `.bvh` in `--dir` that reaches in place (its wrist at least 15 cm
//! from where it starts, in the hips' frame; the hips within 30 cm of theirs) is solved with
//! `human_reach`'s measure, the swivel off, twice: on the file's skeleton (ball-jointed
//! forearms: the solver iterates) and on it with hinged forearms (each forearm keeps only
//! its bend, as CMU-style files have it: the solver sets the arm in closed form). Each start
//! frame gives a sample: the IK's wrist seen from the shoulder where the solve started, and
//! the turn about the IK's own shoulder and wrist that brings its elbow nearest the
//! person's. The model is fitted on all of them (least squares with a ridge, each weighted
//! by the elbow's lever squared, each arm's starts as one) and printed with
//! [`SwivelModel::HUMAN`] beside it.
//!
//! Then each style, and each motion, is left out in turn: fitted on the rest, the model is
//! measured on the arms of the files left out that reach in place (not the walks):
//! - `swivel`: the elbow on the person's own circle (shoulder and wrist where theirs are)
//!   swung to the model's pole, against the person's; `fixed` the same for the fixed pole
//!   ([`ARM_SWIVEL`]);
//! - `ik`: `human_reach`'s measure of each such arm, solved with the model (`ik fixed`: with
//!   the fixed pole); `share` the spine's share of the turn, the IK's and the person's.
//!
//! Last, [`SwivelModel::HUMAN`] is measured so on `--test`, which the fit never sees. Each
//! measure is made on both skeletons. The last line: `reach_fit samples=N
//! held_out_style_elbow_cm=E held_out_motion_elbow_cm=M test_elbow_cm=T
//! test_fixed_elbow_cm=F`, then the same with a `hinged_` prefix (each a median over start
//! frames; the held-out figures over every start of every fold, each measured by the model
//! fitted without it).

#[path = "common/bench.rs"]
mod bench;
#[path = "common/reach_fit.rs"]
mod reach_fit;
#[path = "common/reach_measure.rs"]
mod reach_measure;

use bench::median;
use bevy_acclaim_ik::kinematics::ik::SwivelModel;
use reach_fit::{Fold, fit, fit_dirs, held_out, load_dir, measure};
use std::process::ExitCode;

fn line(name: &str, f: &Fold) -> String {
    format!(
        "{name}: {} starts ({} reached), swivel {:.2} cm (fixed {:.2}), ik elbow {:.2} cm (fixed {:.2}), spine share {:.3} (person {:.3})",
        f.starts, f.reached, f.swivel_cm, f.fixed_cm, f.elbow_cm, f.elbow_fixed_cm, f.share_ik, f.share_person
    )
}

fn run() -> Result<(), String> {
    let (dir, test) = fit_dirs()?;
    let files = load_dir(&dir)?;
    let (model, n) = fit(&files)?;
    println!("fitted on {} files, {n} samples: weights {:?}", files.len(), model.weights);
    println!("SwivelModel::HUMAN:                  weights {:?}", SwivelModel::HUMAN.weights);
    let test_files = load_dir(&test)?;
    let mut last = String::from("reach_fit");
    last += &format!(" samples={n}");
    for (hinged, form) in [(false, ""), (true, "hinged_")] {
        let skeleton = if hinged { "with hinged forearms (CMU-style)" } else { "as filmed (ball-jointed forearms)" };
        println!("the skeleton {skeleton}:");
        let mut pooled = [0.0f64; 2];
        for (k, by_style) in [(0, true), (1, false)] {
            let by = if by_style { "style" } else { "motion" };
            println!("  left out by {by}:");
            let (mut with, mut without) = (Vec::new(), Vec::new());
            for (name, fold) in held_out(&files, by_style, hinged)? {
                println!("    {}", line(&name, &fold));
                with.extend(&fold.elbows[0]);
                without.extend(&fold.elbows[1]);
            }
            pooled[k] = median(&mut with);
            println!(
                "    every start left out by {by}: ik elbow {:.2} cm (fixed {:.2})",
                pooled[k],
                median(&mut without)
            );
        }
        let t = measure(&test_files, SwivelModel::HUMAN, hinged)?;
        println!("  {}", line("test (never fitted)", &t));
        last += &format!(
            " {form}held_out_style_elbow_cm={:.2} {form}held_out_motion_elbow_cm={:.2} {form}test_elbow_cm={:.2} {form}test_fixed_elbow_cm={:.2}",
            pooled[0], pooled[1], t.elbow_cm, t.elbow_fixed_cm
        );
    }
    println!("{last}");
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("reach_fit", run())
}
