//! Forward kinematics and IK: one FK pass, one IK iteration, one IK solve.
//!
//! The IK benches use the course-framework skeleton and its 301 targets from
//! `../shared` when present (scale 0.2, `IK.amc` frame 0, lowerback → rfingers),
//! else the mannequin (31 bones, 62 dofs, as a CMU subject) with targets from its walk.

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{LoadOptions, Skeleton, forward_kinematics};
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;

fn fk(c: &mut Criterion) {
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let options = LoadOptions::default();
    let skeleton = skeleton_from_asf(&asf, &options).unwrap();
    let motion = motion_from_amc(&amc, &skeleton, &options);
    let mut world = Vec::new();
    let mut f = 0;
    c.bench_function("fk_mannequin_31_bones", |b| {
        b.iter(|| {
            f = (f + 1) % motion.frame_count();
            forward_kinematics(&skeleton, black_box(motion.frame(f)), &mut world);
        })
    });
}

fn ik_setup() -> (Skeleton, Vec<f64>, Chain, Vec<Target>) {
    let shared = std::path::Path::new("../shared/acclaim/framework/skeleton.asf");
    if shared.exists() {
        let options = LoadOptions { scale: 0.2, ..LoadOptions::default() };
        let asf = parse_asf(&std::fs::read(shared).unwrap()).unwrap();
        let amc = parse_amc(&std::fs::read("../shared/acclaim/framework/IK.amc").unwrap(), &asf).unwrap();
        let skeleton = skeleton_from_asf(&asf, &options).unwrap();
        let pose = motion_from_amc(&amc, &skeleton, &options).frame(0).to_vec();
        let chain = Chain::from_names(&skeleton, "lowerback", "rfingers").unwrap();
        let csv = std::fs::read_to_string("../shared/reference/ik/targets.csv").unwrap();
        let targets = csv
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap()).collect();
                Target::at(DVec3::new(v[0], v[1], v[2]))
            })
            .collect();
        return (skeleton, pose, chain, targets);
    }
    let asf = parse_asf(&std::fs::read("assets/mannequin/mannequin.asf").unwrap()).unwrap();
    let amc = parse_amc(&std::fs::read("assets/mannequin/walk.amc").unwrap(), &asf).unwrap();
    let options = LoadOptions::default();
    let skeleton = skeleton_from_asf(&asf, &options).unwrap();
    let motion = motion_from_amc(&amc, &skeleton, &options);
    let chain = Chain::from_names(&skeleton, "lowerback", "rfingers").unwrap();
    let mut world = Vec::new();
    let targets = (0..100)
        .map(|f| {
            // The arm and spine of walk frame f, the root where frame 0 has it (TX TY TZ first).
            let mut pose = motion.frame(f).to_vec();
            pose[..3].copy_from_slice(&motion.frame(0)[..3]);
            forward_kinematics(&skeleton, &pose, &mut world);
            Target::at(world[chain.end].end)
        })
        .collect();
    (skeleton, motion.frame(0).to_vec(), chain, targets)
}

fn ik(c: &mut Criterion) {
    let (skeleton, start, chain, targets) = ik_setup();
    let mut solver = IkSolver::new();
    let mut pose = start.clone();
    let settings = IkSettings::default();
    let one = IkSettings { max_iterations: 1, ..settings };
    let mut i = 0;
    c.bench_function("ik_one_iteration", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            pose.copy_from_slice(&start);
            solver.solve(&skeleton, &chain, &targets[i], &mut pose, &[], &one).unwrap()
        })
    });
    c.bench_function("ik_solve_target_set", |b| {
        b.iter(|| {
            i = (i + 1) % targets.len();
            pose.copy_from_slice(&start);
            solver.solve(&skeleton, &chain, black_box(&targets[i]), &mut pose, &[], &settings).unwrap()
        })
    });
}

criterion_group!(benches, fk, ik);
criterion_main!(benches);
