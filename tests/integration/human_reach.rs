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
    assert!(elbow <= 4.0, "the elbow lands a median {elbow} cm from the person's");
    assert!(plain_elbow > elbow, "plain IK's elbow {plain_elbow} cm, the defaults' {elbow} cm");
    // Plain IK bends the back far more than a person; the defaults take about a person's
    // share (within 0.05 of the median).
    assert!(
        (share - person).abs() < (plain_share - person).abs(),
        "spine share {share}, plain {plain_share}, person {person}"
    );
    assert!((share - person).abs() <= 0.05, "spine share {share} against the person's {person}");
}
