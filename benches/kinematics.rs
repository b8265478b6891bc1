//! Forward kinematics.

use bevy_acclaim_ik::acclaim::{parse_amc, parse_asf};
use bevy_acclaim_ik::kinematics::{LoadOptions, Motion, Skeleton, forward_kinematics};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn fk(c: &mut Criterion) {
    let asf = parse_asf(&std::fs::read("assets/acclaim/cmu/07/07-walk.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/acclaim/cmu/07/07_05-walk.amc").unwrap(), &asf).unwrap();
    let options = LoadOptions::default();
    let skeleton = Skeleton::from_asf(&asf, &options);
    let motion = Motion::from_amc(&amc, &skeleton, &options);
    let mut world = Vec::new();
    let mut f = 0;
    c.bench_function("fk_cmu_31_bones", |b| {
        b.iter(|| {
            f = (f + 1) % motion.frame_count();
            forward_kinematics(&skeleton, black_box(motion.frame(f)), &mut world);
        })
    });
}

criterion_group!(benches, fk);
criterion_main!(benches);
