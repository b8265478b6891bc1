//! Fits the trunk's share of a reach ([`TrunkModel`]) on people's reaches and reports its
//! error on files it was not fitted on.
//!
//! ```text
//! cargo run --release --example trunk_fit -- [--dir ../shared/bvh/bandai_more] [--test ../shared/bvh/bandai]
//! ```
//!
//! Each start frame of `human_reach`'s measure, on every arm of `--dir` that reaches in
//! place, gives a sample: the target seen from the shoulder where the reach starts, and the
//! share the person's trunk took (its top spine bone's turn over the turn about the chain's
//! start joint that would carry the hand onto the target). The model is fitted on them all
//! (least squares, ridge 1e-2, each arm's starts as one) and printed with
//! [`TrunkModel::HUMAN`] beside it. Then each style, and each motion, is left out in turn
//! and the error of the share is reported, against a constant (the rest's mean); last,
//! [`TrunkModel::HUMAN`] on `--test`, never fitted. The last line: `trunk_fit samples=N
//! held_out_style=E held_out_motion=M test=T test_constant=C` (median absolute errors).

#[path = "common/bench.rs"]
mod bench;
#[path = "common/reach_fit.rs"]
mod reach_fit;
#[path = "common/reach_measure.rs"]
mod reach_measure;

use bench::median;
use bevy_acclaim_ik::kinematics::ik::TrunkModel;
use reach_fit::{RIDGE, fit_dirs, load_dir, trunk_held_out, trunk_samples};
use std::process::ExitCode;

fn run() -> Result<(), String> {
    let (dir, test) = fit_dirs()?;
    let files = load_dir(&dir)?;
    let samples = trunk_samples(&files)?;
    let model = TrunkModel::fit(&samples, RIDGE).ok_or("no model")?;
    let mut shares: Vec<f64> = samples.iter().map(|s| s.share).collect();
    println!(
        "fitted on {} samples (median share {:.3}): weights {:?}",
        samples.len(),
        median(&mut shares),
        model.weights
    );
    println!("TrunkModel::HUMAN:              weights {:?}", TrunkModel::HUMAN.weights);
    let mut held = [0.0; 2];
    for (k, by_style) in [(0, true), (1, false)] {
        let [mut m, mut c] = trunk_held_out(&files, by_style)?;
        held[k] = median(&mut m);
        println!(
            "left out by {}: model {:.3}, constant {:.3}",
            if by_style { "style" } else { "motion" },
            held[k],
            median(&mut c)
        );
    }
    let test_samples = trunk_samples(&load_dir(&test)?)?;
    let mean = samples.iter().map(|s| s.share * s.weight).sum::<f64>() / samples.iter().map(|s| s.weight).sum::<f64>();
    let mut e: Vec<f64> = test_samples.iter().map(|s| (TrunkModel::HUMAN.share(s.reach) - s.share).abs()).collect();
    let mut c: Vec<f64> = test_samples.iter().map(|s| (mean - s.share).abs()).collect();
    let mut people: Vec<f64> = test_samples.iter().map(|s| s.share).collect();
    let mut predicted: Vec<f64> = test_samples.iter().map(|s| TrunkModel::HUMAN.share(s.reach)).collect();
    println!(
        "test (never fitted): {} samples, share people {:.3}, model {:.3}",
        test_samples.len(),
        median(&mut people),
        median(&mut predicted)
    );
    println!(
        "trunk_fit samples={} held_out_style={:.3} held_out_motion={:.3} test={:.3} test_constant={:.3}",
        samples.len(),
        held[0],
        held[1],
        median(&mut e),
        median(&mut c)
    );
    Ok(())
}

fn main() -> ExitCode {
    bench::exit_code("trunk_fit", run())
}
