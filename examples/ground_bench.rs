//! Feet on the ground, measured without a window: the mannequin's walk over a 15° slope and
//! over 17 cm stairs, with and without grounding, and its planted feet on flat ground.
//!
//! `cargo run --release --example ground_bench [-- --cycles N]`
//!
//! Prints a line per run, the time of the legs solved as one body (iterating) beside the
//! closed form's, then
//! `ground slope_penetration_mm=A slope_float_mm=B stairs_penetration_mm=C stairs_float_mm=D slide_mm=E raw_slide_mm=F max_pop_deg=G us=H`:
//! the worst planted-frame figures with grounding, the raw walk's slide on flat ground
//! beside, and the median time grounding adds per character and frame.

#[path = "common/bench.rs"]
mod bench;
#[path = "common/ground_measure.rs"]
mod ground_measure;

use bevy_acclaim_ik::kinematics::ground::GroundSettings;
use bevy_acclaim_ik::kinematics::ik::IkSettings;
use ground_measure::{Figures, flat, measure, slope, stairs};

fn main() {
    let mut cycles = 4usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--cycles" => cycles = args.next().and_then(|v| v.parse().ok()).expect("--cycles N"),
            other => panic!("unknown argument {other}"),
        }
    }
    let options = Default::default();
    let (skeleton, motion) = bench::asf_motion("assets/mannequin/mannequin.asf", "assets/mannequin/walk.amc", &options)
        .unwrap_or_else(|e| panic!("{e}"));
    let frames = cycles * (motion.frame_count() - 1);
    let settings = GroundSettings::default();
    let print = |name: &str, f: &Figures| println!("{name:<16} {}", f.summary());
    let mut runs = Vec::new();
    for (name, ground) in [("flat", flat()), ("slope", slope()), ("stairs", stairs())] {
        let raw = measure(&skeleton, &motion, frames, &ground, false, &settings);
        let grounded = measure(&skeleton, &motion, frames, &ground, true, &settings);
        print(&format!("{name} raw"), &raw);
        print(&format!("{name} grounded"), &grounded);
        runs.push((raw, grounded));
    }
    let mut times: Vec<f64> = runs.iter().flat_map(|(_, g)| g.times.iter().copied()).collect();
    let us = bench::median(&mut times);
    // The same grounding with the legs solved as one body, side by side in this process.
    let iterating = GroundSettings { ik: IkSettings { closed_form_limbs: false, ..settings.ik }, ..settings };
    let mut body_times: Vec<f64> = [slope(), stairs(), flat()]
        .iter()
        .flat_map(|ground| measure(&skeleton, &motion, frames, ground, true, &iterating).times)
        .collect();
    println!("legs as one body (iterating): us={:.1}; closed form: us={us:.1}", bench::median(&mut body_times));
    let pop = runs.iter().map(|(_, g)| g.pop).fold(0.0, f64::max);
    let (flat, slope, stairs) = (&runs[0], &runs[1], &runs[2]);
    println!(
        "ground slope_penetration_mm={:.2} slope_float_mm={:.2} stairs_penetration_mm={:.2} stairs_float_mm={:.2} slide_mm={:.2} raw_slide_mm={:.2} max_pop_deg={:.2} us={us:.1}",
        slope.1.penetration, slope.1.float, stairs.1.penetration, stairs.1.float, flat.1.slide, flat.0.slide, pop
    );
}
