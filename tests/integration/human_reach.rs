//! The IK against people's reaches (`human_reach`'s measure, on the seven raises of
//! `../shared/bvh/bandai/`): every start frame is reached, the elbow lands within 4 cm of
//! the person's (median), the spine takes within 0.05 of the person's share, and the
//! human-like defaults beat plain IK on both.

use crate::reach_measure::{Reach, Setup, bvh_files, measure_file, medians};

fn measure(setup: &Setup) -> Vec<Reach> {
    let settings = setup.settings().unwrap();
    bvh_files("../shared/bvh/bandai").unwrap().iter().flat_map(|f| measure_file(f, setup, &settings).unwrap()).collect()
}

#[test]
#[ignore = "needs ../shared (Bandai Namco's raises of the right hand)"]
fn reaches_end_near_the_persons_elbow() {
    let defaults = measure(&Setup::default());
    let plain = measure(&Setup { plain: true, ..Setup::default() });
    let (elbow, share, person) = medians(&defaults.iter().collect::<Vec<_>>());
    let (plain_elbow, plain_share, _) = medians(&plain.iter().collect::<Vec<_>>());
    println!(
        "{} starts: elbow {elbow:.2} cm (plain {plain_elbow:.2}), spine share {share:.3} (plain {plain_share:.3}, person {person:.3})",
        defaults.len()
    );
    assert!(defaults.len() >= 100, "{} start frames", defaults.len());
    assert!(defaults.iter().all(|r| r.converged), "every start frame is reached");
    assert!(elbow <= 3.0, "the elbow lands a median {elbow} cm from the person's");
    assert!(plain_elbow > elbow, "plain IK's elbow {plain_elbow} cm, the defaults' {elbow} cm");
    // Plain IK bends the back far more than a person; the defaults take about a person's
    // share (within 0.05 of the median).
    assert!(
        (share - person).abs() < (plain_share - person).abs(),
        "spine share {share}, plain {plain_share}, person {person}"
    );
    assert!((share - person).abs() <= 0.05, "spine share {share} against the person's {person}");
}

/// On the same skeletons with hinged forearms (as CMU-style files have them), the solver
/// sets most reaches in closed form (the trunk by the model's share, the arm at the model's
/// swivel), and the elbow lands within 3 cm of the person's (median), the spine's share
/// within 0.05 of the person's, every start reached.
#[test]
#[ignore = "needs ../shared (Bandai Namco's raises of the right hand)"]
fn hinged_forearms_reach_in_closed_form_near_the_persons_elbow() {
    let hinged = measure(&Setup { hinge_elbows: true, ..Setup::default() });
    let (elbow, share, person) = medians(&hinged.iter().collect::<Vec<_>>());
    let closed = hinged.iter().filter(|r| r.iterations == 0).count();
    println!(
        "{} starts ({closed} in closed form): elbow {elbow:.2} cm, spine share {share:.3} (person {person:.3})",
        hinged.len()
    );
    assert!(hinged.len() >= 100 && hinged.iter().all(|r| r.converged), "every start frame is reached");
    assert!(closed * 5 >= hinged.len() * 4, "{closed} of {} in closed form", hinged.len());
    assert!(elbow <= 3.0, "the elbow lands a median {elbow} cm from the person's");
    assert!((share - person).abs() <= 0.05, "spine share {share} against the person's {person}");
}

/// The arm's swivel model (`reach_fit`'s measure): `SwivelModel::HUMAN` is the fit on
/// `../shared/bvh/bandai_more` as the solver stands (on the files' skeleton and on it with
/// hinged forearms), and on the files it was not fitted on (each style left out in turn,
/// each motion, and `../shared/bvh/bandai`), on either skeleton, the IK's elbow lands nearer
/// the person's than with the fixed pole, every start reached, within 3 cm (median).
#[test]
#[ignore = "needs ../shared (Bandai Namco's bandai_more and bandai)"]
fn the_swivel_model_holds_on_files_it_was_not_fitted_on() {
    use crate::reach_fit::{fit, held_out, load_dir, measure};
    use bevy_acclaim_ik::kinematics::ik::SwivelModel;
    let files = load_dir("../shared/bvh/bandai_more").unwrap();
    let (model, _) = fit(&files).unwrap();
    for (a, b) in model.weights.iter().zip(SwivelModel::HUMAN.weights) {
        assert!((a - b).abs() < 1e-6, "refit SwivelModel::HUMAN (reach_fit): {model:?}");
    }
    let test_files = load_dir("../shared/bvh/bandai").unwrap();
    for hinged in [false, true] {
        for by_style in [true, false] {
            let (mut with, mut without) = (Vec::new(), Vec::new());
            for (name, fold) in held_out(&files, by_style, hinged).unwrap() {
                assert_eq!(fold.reached, fold.starts, "{name}: every start reached");
                with.extend(fold.elbows[0].iter().copied());
                without.extend(fold.elbows[1].iter().copied());
            }
            let (m, f) = (crate::bench::median(&mut with), crate::bench::median(&mut without));
            let by = if by_style { "style" } else { "motion" };
            println!("hinged {hinged}, left out by {by}: elbow {m:.2} cm, fixed pole {f:.2} cm");
            assert!(m < f, "held out, the model's elbow {m} cm against the fixed pole's {f} cm");
            assert!(m <= 3.0, "held out, the elbow lands a median {m} cm from the person's");
        }
        let test = measure(&test_files, SwivelModel::HUMAN, hinged).unwrap();
        println!(
            "hinged {hinged}, bandai (never fitted): elbow {:.2} cm, fixed pole {:.2} cm",
            test.elbow_cm, test.elbow_fixed_cm
        );
        assert_eq!(test.reached, test.starts);
        assert!(test.elbow_cm <= 3.0 && test.elbow_cm < test.elbow_fixed_cm, "{test:?}");
    }
}

/// The trunk's share model ([`TrunkModel::HUMAN`]) is `trunk_fit`'s on `bandai_more`, and on
/// styles and motions it was not fitted on it tells each reach's share nearer the person's
/// than a constant (the rest's mean) does; on `bandai`, never fitted, within 0.08 (median).
///
/// [`TrunkModel::HUMAN`]: bevy_acclaim_ik::kinematics::ik::TrunkModel::HUMAN
#[test]
#[ignore = "needs ../shared (Bandai Namco's bandai_more and bandai)"]
fn the_trunk_model_holds_on_files_it_was_not_fitted_on() {
    use crate::reach_fit::{RIDGE, load_dir, trunk_held_out, trunk_samples};
    use bevy_acclaim_ik::kinematics::ik::TrunkModel;
    let files = load_dir("../shared/bvh/bandai_more").unwrap();
    let model = TrunkModel::fit(&trunk_samples(&files).unwrap(), RIDGE).unwrap();
    for (a, b) in model.weights.iter().zip(TrunkModel::HUMAN.weights) {
        assert!((a - b).abs() < 1e-6, "refit TrunkModel::HUMAN (trunk_fit): {model:?}");
    }
    for by_style in [true, false] {
        let [mut m, mut c] = trunk_held_out(&files, by_style).unwrap();
        let (m, c) = (crate::bench::median(&mut m), crate::bench::median(&mut c));
        println!("left out by {}: share error {m:.3}, constant {c:.3}", if by_style { "style" } else { "motion" });
        assert!(m < c, "held out, the model's share error {m} against a constant's {c}");
    }
    let test = trunk_samples(&load_dir("../shared/bvh/bandai").unwrap()).unwrap();
    let mut e: Vec<f64> = test.iter().map(|s| (TrunkModel::HUMAN.share(s.reach) - s.share).abs()).collect();
    let e = crate::bench::median(&mut e);
    println!("bandai (never fitted): share error {e:.3}");
    assert!(!test.is_empty() && e <= 0.08, "bandai: share error {e}");
}
