//! Reaches a person would make: on targets within arm's reach of the right shoulder, the
//! arm does the work and the spine barely bends. Measured on the mannequin and, where
//! `../shared` is beside the repository, on the course framework's skeleton (`IK.amc`
//! frame 0 at scale 0.2, the chain `lowerback` → `rfingers`).

use bevy_acclaim_ik::acclaim::Asf;
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{LoadOptions, Skeleton};
use glam::{DQuat, DVec3, EulerRot};

struct Case {
    asf: Asf,
    skeleton: Skeleton,
    start: Vec<f64>,
    scale: f64,
}

fn load(asf: &str, amc: &str, scale: f64) -> Case {
    let (asf, skeleton, motion) =
        crate::bench::asf_files(asf, amc, &LoadOptions { scale, ..LoadOptions::default() }).unwrap();
    Case { asf, skeleton, start: motion.frame(0).to_vec(), scale }
}

/// Each bone's end, by quaternions straight from the parsed file: independent of the
/// crate's model and FK (`W = W_parent·C·M·C⁻¹`, `M` the dofs in channel order, applied
/// first to last).
fn independent_ends(case: &Case, pose: &[f64]) -> Vec<DVec3> {
    let asf = &case.asf;
    let deg = std::f64::consts::PI / 180.0;
    let euler = |order: [usize; 3], angles: [f64; 3]| {
        let mut q = DQuat::IDENTITY;
        for (k, &axis) in order.iter().enumerate() {
            q = DQuat::from_axis_angle(DVec3::AXES[axis], angles[k] * deg) * q;
        }
        q
    };
    let n = asf.bone_count();
    let (mut rot, mut end) = (vec![DQuat::IDENTITY; n], vec![DVec3::ZERO; n]);
    let mut offset = 0;
    let mut order: Vec<usize> = vec![0];
    let mut k = 0;
    while k < order.len() {
        let b = order[k];
        order.extend((1..n).filter(|&c| asf.parents[c] == Some(b)));
        k += 1;
    }
    let mut offsets = vec![0; n];
    for (i, o) in offsets.iter_mut().enumerate() {
        *o = offset;
        offset += asf.channels(i).len();
    }
    for &i in &order {
        let mut m = DQuat::IDENTITY;
        let mut t = DVec3::ZERO;
        for (c, ch) in asf.channels(i).iter().enumerate() {
            let v = pose[offsets[i] + c];
            if let Some(a) = ch.rotation_axis() {
                m = DQuat::from_axis_angle(DVec3::AXES[a], v) * m;
            } else if let Some(a) = ch.translation_axis() {
                t[a] += v;
            }
        }
        if i == 0 {
            rot[0] = euler(asf.root.axis.0, asf.root.orientation) * m;
            end[0] = DVec3::from_array(asf.root.position) * case.scale + t;
        } else {
            let b = &asf.bones[i - 1];
            let c = euler(b.axis_order.0, b.axis);
            let p = asf.parents[i].unwrap();
            rot[i] = rot[p] * c * m * c.inverse();
            let d = DVec3::from_array(b.direction).normalize_or_zero();
            end[i] = end[p] + rot[i] * d * (b.length * case.scale);
        }
    }
    let _ = EulerRot::XYZ;
    end
}

struct Outcome {
    converged: f64,
    spine_share: f64,
    worst_limit: f64,
    worst_miss: f64,
}

/// Solves targets drawn in a ball of 0.85 arm lengths around the right shoulder.
fn measure(case: &Case, settings: &IkSettings, count: usize) -> Outcome {
    let s = &case.skeleton;
    let chain = Chain::from_names(s, "lowerback", "rfingers").unwrap();
    let ends = independent_ends(case, &case.start);
    let shoulder = ends[s.bone_index("rclavicle").unwrap()];
    let arm: f64 = ["rhumerus", "rradius", "rwrist", "rhand", "rfingers"]
        .iter()
        .map(|n| s.bones()[s.bone_index(n).unwrap()].length)
        .sum();
    let spine: Vec<usize> = ["lowerback", "upperback", "thorax"].iter().map(|n| s.bone_index(n).unwrap()).collect();
    let mut x = 7u64;
    let mut next = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut solver = IkSolver::new();
    let (mut converged, mut shares, mut worst_limit, mut worst_miss) = (0, Vec::new(), 0.0f64, 0.0f64);
    let end = s.bone_index("rfingers").unwrap();
    let mut drawn = 0;
    while drawn < count {
        let p = DVec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 2.0 - 1.0);
        if p.length() > 1.0 {
            continue;
        }
        drawn += 1;
        let target = Target::at(shoulder + p * 0.85 * arm);
        let mut pose = case.start.clone();
        let status = solver.solve(s, &chain, &target, &mut pose, &[], settings).unwrap();
        for d in &chain.dofs {
            let b = &s.bones()[d.bone];
            let l = b.limits[d.index - b.dof_offset];
            worst_limit = worst_limit.max(l.min - pose[d.index]).max(pose[d.index] - l.max);
        }
        if !status.converged {
            continue;
        }
        converged += 1;
        let miss = (independent_ends(case, &pose)[end] - target.position).length();
        worst_miss = worst_miss.max(miss / settings.tolerance);
        let (mut all, mut back) = (0.0, 0.0);
        for d in &chain.dofs {
            let change = (pose[d.index] - case.start[d.index]).abs();
            all += change;
            if spine.contains(&d.bone) {
                back += change;
            }
        }
        shares.push(if all > 0.0 { back / all } else { 0.0 });
    }
    shares.sort_by(f64::total_cmp);
    Outcome {
        converged: converged as f64 / count as f64,
        spine_share: shares.get(shares.len() / 2).copied().unwrap_or(1.0),
        worst_limit,
        worst_miss,
    }
}

fn check(case: &Case, name: &str) {
    let settings = IkSettings::default();
    let o = measure(case, &settings, 400);
    println!(
        "{name}: converged {:.2} %, spine share median {:.2} %, worst limit excess {:.1e}, worst miss {:.3} tolerances",
        o.converged * 100.0,
        o.spine_share * 100.0,
        o.worst_limit,
        o.worst_miss
    );
    assert!(o.converged >= 0.99, "{name}: converged {}", o.converged);
    // The arm does most of the work, and the trunk takes part, as people's does (their
    // share on Bandai's raises is 0.08-0.12 by `human_reach`).
    assert!((0.05..=0.20).contains(&o.spine_share), "{name}: the spine's median share {}", o.spine_share);
    assert!(o.worst_limit <= 0.0, "{name}: a dof left its limits by {}", o.worst_limit);
    assert!(o.worst_miss <= 1.0 + 1e-9, "{name}: a converged pose misses by {} tolerances", o.worst_miss);
}

#[test]
fn the_mannequin_reaches_with_its_arm() {
    check(&load("assets/mannequin/mannequin.asf", "assets/mannequin/idle.amc", 1.0), "mannequin");
}

#[test]
#[ignore = "needs ../shared (the course framework's skeleton)"]
fn the_framework_skeleton_reaches_with_its_arm() {
    check(&load("../shared/acclaim/framework/skeleton.asf", "../shared/acclaim/framework/IK.amc", 0.2), "framework");
}
