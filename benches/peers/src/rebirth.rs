//! Side by side with `rebirth-ik` 0.1: its FABRIK (`solve_chain`, positions only, no limits,
//! f32) on the seed chain, and its closed-form `two_bone` and FABRIK on arm and leg limbs,
//! against our solver with its defaults (limits, stiffness, pull, closed-form limbs).

use crate::median;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{BoneWorld, Skeleton, forward_kinematics};
use glam::DVec3;
use rebirth_ik::{Vec3, segment_lengths, solve_chain, two_bone};
use std::hint::black_box;
use std::time::Instant;

/// Solves timed together for one figure (one `Instant` per solve would weigh as much as a
/// closed-form solve).
const BATCH: usize = 20;

/// FABRIK's sweeps at most.
const FABRIK_SWEEPS: u32 = 100;

/// The tolerance of every solver here, as in our defaults and the benchmark set.
const TOLERANCE: f64 = 1e-3;

fn v3(p: DVec3) -> Vec3 {
    Vec3::new(p.x as f32, p.y as f32, p.z as f32)
}

fn d3(p: Vec3) -> DVec3 {
    DVec3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
}

/// The chain's joints base to tip, then the end bone's tip: FABRIK's points.
pub fn chain_points(world: &[BoneWorld], chain: &Chain) -> Vec<DVec3> {
    let mut points: Vec<DVec3> = chain.bones.iter().rev().map(|&b| world[b].start).collect();
    points.push(world[chain.end].end);
    points
}

/// Successes and the median time per solve (µs) of one solver over the targets.
#[derive(Debug, Clone, Copy)]
pub struct Run {
    pub solved: usize,
    pub us: f64,
}

/// Times `solve` (which returns the tip's distance from the target) on each target, in
/// batches of [`BATCH`]; a solve succeeds within [`TOLERANCE`].
fn run<T: Copy>(targets: &[T], mut solve: impl FnMut(T) -> f64) -> Run {
    let (mut solved, mut times) = (0, Vec::with_capacity(targets.len()));
    for &t in targets {
        let t0 = Instant::now();
        let mut error = 0.0;
        for _ in 0..BATCH {
            error = black_box(solve(black_box(t)));
        }
        times.push(t0.elapsed().as_secs_f64() * 1e6 / BATCH as f64);
        solved += (error <= TOLERANCE * (1.0 + 1e-6)) as usize;
    }
    Run { solved, us: median(&mut times) }
}

/// Ours, with its defaults, from `start` each time.
pub fn ours(skeleton: &Skeleton, chain: &Chain, start: &[f64], targets: &[DVec3]) -> Run {
    let (mut solver, settings) = (IkSolver::new(), IkSettings::default());
    let mut pose = start.to_vec();
    run(targets, |t| {
        pose.copy_from_slice(start);
        match solver.solve(skeleton, chain, &Target::at(t), &mut pose, &[], &settings) {
            Ok(s) if s.converged => s.error,
            _ => f64::INFINITY,
        }
    })
}

/// Ours from each target's own answer (solved once from `start` beforehand), pulled
/// towards `start`: what a perfect first guess would leave of a solve.
pub fn ours_from_answer(skeleton: &Skeleton, chain: &Chain, start: &[f64], targets: &[DVec3]) -> Run {
    let (mut solver, settings) = (IkSolver::new(), IkSettings::default());
    let mut pose = start.to_vec();
    let answers: Vec<Vec<f64>> = targets
        .iter()
        .map(|&t| {
            pose.copy_from_slice(start);
            // (A failed solve leaves a pose all the same: the timed run reports it.)
            let _ = solver.solve(skeleton, chain, &Target::at(t), &mut pose, &[], &settings);
            pose.clone()
        })
        .collect();
    let problems: Vec<(DVec3, &[f64])> = targets.iter().copied().zip(answers.iter().map(|a| &a[..])).collect();
    run(&problems, |(t, answer)| {
        pose.copy_from_slice(answer);
        match solver.solve_towards(skeleton, chain, &Target::at(t), &mut pose, start, &[], &settings) {
            Ok(s) if s.converged => s.error,
            _ => f64::INFINITY,
        }
    })
}

/// rebirth-ik's FABRIK from the chain's points at `start` each time.
pub fn fabrik(points: &[DVec3], targets: &[DVec3]) -> Run {
    let start: Vec<Vec3> = points.iter().map(|&p| v3(p)).collect();
    let mut lengths = vec![0.0f32; start.len() - 1];
    segment_lengths(&start, &mut lengths);
    let mut positions = start.clone();
    run(targets, |t| {
        positions.copy_from_slice(&start);
        solve_chain(&mut positions, &lengths, v3(t), FABRIK_SWEEPS, TOLERANCE as f32);
        d3(positions[positions.len() - 1]).distance(t)
    })
}

/// rebirth-ik's closed-form two-bone solve from a limb's three points (no pole).
pub fn closed_form(points: &[DVec3; 3], targets: &[DVec3]) -> Run {
    let [base, mid, tip] = points.map(v3);
    run(targets, |t| d3(two_bone(base, mid, tip, v3(t), None).1).distance(t))
}

/// Targets at the tip of `chain` in `count` random poses inside its limits (a full turn
/// either way where a dof has none), from `start`'s other dofs.
/// The generator and seed are `limb_bench`'s, so its targets are these.
pub fn limb_targets(skeleton: &Skeleton, chain: &Chain, start: &[f64], count: usize, seed: u64) -> Vec<DVec3> {
    let mut x = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut next = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut world = Vec::new();
    let mut aim = start.to_vec();
    (0..count)
        .map(|_| {
            for d in &chain.dofs {
                let b = &skeleton.bones()[d.bone];
                let l = b.limits[d.index - b.dof_offset];
                let (lo, hi) = (l.min.max(-std::f64::consts::PI), l.max.min(std::f64::consts::PI));
                aim[d.index] = lo + (hi - lo) * next();
            }
            forward_kinematics(skeleton, &aim, &mut world);
            world[chain.end].end
        })
        .collect()
}
