//! Side-by-side IK run: `bevy_acclaim_ik` against the `k` crate and `rebirth-ik`, in one
//! process, on the same targets and the same chains.
//!
//! ```text
//! cargo run --release --locked --manifest-path benches/peers/Cargo.toml -- \
//!   --targets ../shared/reference/ik/targets.csv \
//!   [--asf ../shared/acclaim/framework/skeleton.asf --amc ../shared/acclaim/framework/IK.amc --scale 0.2] \
//!   [--no-k]
//! ```
//!
//! Against rebirth-ik (see [`rebirth`]): its FABRIK on the seed chain (and ours there from
//! each target's own answer, what a perfect first guess would leave), then its `two_bone`
//! and FABRIK on the right arm (`rhumerus` → `rradius`) and leg (`rfemur` → `rtibia`) of the
//! framework skeleton and of the mannequin (`assets/mannequin`), 300 targets each at the
//! wrist or ankle of random poses inside the limits; one line each, with the ratios.
//!
//! The chain is `lowerback` → `rfingers` at frame 0 of the motion. For `k` it is rebuilt as
//! serial revolute joints, one per rotation dof, base to tip, with zero at the frame-0 pose
//! and the same limits; a check at start-up compares the two forward passes. `k` gets its
//! best settings: its iteration cap is raised (and its step multiplier tried) until its
//! success stops rising. The last line is
//! `peers ours_us=A k_us=B speedup=C ours_success=D k_success=E` (medians over the reachable
//! targets of each target's median time; successes as solved of reachable).

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::ik::{Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{LoadOptions, Skeleton, forward_kinematics};
use glam::{DMat3, DVec3};
use k::nalgebra as na;
use k::prelude::InverseKinematicsSolver;
use std::process::ExitCode;
use std::time::Instant;

mod rebirth;

/// One revolute joint of the serial form, at the start pose.
struct Revolute {
    /// Pose index of the dof it stands for.
    dof: usize,
    position: DVec3,
    axis: DVec3,
    /// Limits relative to the start pose (`None` when unbounded).
    limits: Option<(f64, f64)>,
}

/// The chain's rotation dofs as serial revolute joints, base to tip, and the effector.
/// A bone's rotation is `frame·R_r⋯R_1` (channels in order), so from its parent the
/// joints are `R_r` first, each axis turned by the ones before it.
fn revolutes(s: &Skeleton, chain: &Chain, pose: &[f64]) -> (Vec<Revolute>, DVec3) {
    let mut world = Vec::new();
    forward_kinematics(s, pose, &mut world);
    let mut out = Vec::new();
    for &b in chain.bones.iter().rev() {
        let bone = &s.bones()[b];
        let mut frame = bone.parent.map_or(DMat3::IDENTITY, |p| world[p].rotation) * bone.axis;
        for (k, c) in bone.dofs.iter().enumerate().rev() {
            let Some(a) = c.rotation_axis() else { continue };
            let dof = bone.dof_offset + k;
            let e = [DVec3::X, DVec3::Y, DVec3::Z][a];
            let limit = bone.limits[k];
            let limits = (limit.min.is_finite() && limit.max.is_finite())
                .then(|| (limit.min - pose[dof], limit.max - pose[dof]));
            out.push(Revolute { dof, position: world[b].start, axis: frame * e, limits });
            frame *= DMat3::from_axis_angle(e, pose[dof]);
        }
    }
    (out, world[chain.end].end)
}

/// The serial chain for `k`, and its joints' dofs in order.
fn k_arm(joints: &[Revolute], effector: DVec3) -> (k::Chain<f64>, k::SerialChain<f64>) {
    let v = |p: DVec3| na::Vector3::new(p.x, p.y, p.z);
    let root = k::NodeBuilder::<f64>::new().name("base").into_node();
    let (mut parent, mut at) = (root.clone(), DVec3::ZERO);
    for (n, j) in joints.iter().enumerate() {
        let t = j.position - at;
        let node = k::NodeBuilder::new()
            .name(&format!("dof{n}"))
            .translation(na::Translation3::new(t.x, t.y, t.z))
            .joint_type(k::JointType::Rotational { axis: na::Unit::new_normalize(v(j.axis)) })
            .limits(j.limits.map(|(lo, hi)| k::joint::Range::new(lo, hi)))
            .into_node();
        node.set_parent(&parent);
        (parent, at) = (node, j.position);
    }
    let t = effector - at;
    let tip = k::NodeBuilder::new().name("tip").translation(na::Translation3::new(t.x, t.y, t.z)).into_node();
    tip.set_parent(&parent);
    let arm = k::SerialChain::from_end(&tip);
    (k::Chain::from_root(root), arm)
}

fn k_end(arm: &k::SerialChain<f64>) -> DVec3 {
    arm.update_transforms();
    let t = arm.end_transform().translation.vector;
    DVec3::new(t.x, t.y, t.z)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn read_targets(path: &str) -> Result<Vec<(DVec3, bool)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let xyz: Option<Vec<f64>> = cols.iter().take(3).map(|c| c.parse().ok()).collect();
        match xyz {
            Some(p) if p.len() == 3 => out.push((DVec3::new(p[0], p[1], p[2]), cols.get(3) != Some(&"unreachable"))),
            _ if n == 0 => {}
            _ => return Err(format!("{path}: line {}: expected x,y,z[,label]", n + 1)),
        }
    }
    Ok(out)
}

/// Solves every reachable target with `k` from the start pose: (successes, per-target median µs).
fn run_k(
    arm: &k::SerialChain<f64>,
    targets: &[DVec3],
    multiplier: f64,
    tries: usize,
    repeats: usize,
) -> (usize, Vec<f64>) {
    let solver = k::JacobianIkSolver::new(1e-3, 1.0, multiplier, tries);
    let constraints =
        k::Constraints { rotation_x: false, rotation_y: false, rotation_z: false, ..k::Constraints::default() };
    let zeros = vec![0.0; arm.dof()];
    let (mut solved, mut times) = (0, Vec::new());
    for p in targets {
        let goal = na::Isometry3::translation(p.x, p.y, p.z);
        let mut each = Vec::new();
        let mut ok = false;
        for _ in 0..repeats {
            arm.set_joint_positions_clamped(&zeros);
            let t0 = Instant::now();
            ok = solver.solve_with_constraints(arm, &goal, &constraints).is_ok();
            each.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        // Its own success test is the same 1e-3 on the end position; checked again here.
        solved += (ok && k_end(arm).distance(*p) <= 1e-3 * (1.0 + 1e-9)) as usize;
        times.push(median(&mut each));
    }
    (solved, times)
}

/// A skeleton and frame 0 of its motion, at `scale`.
fn load(asf: &str, amc: &str, scale: f64) -> Result<(Skeleton, Vec<f64>), String> {
    let read = |p: &str| std::fs::read(p).map_err(|e| format!("{p}: {e}"));
    let asf_file = parse_asf(&read(asf)?).map_err(|e| format!("{asf}: {e}"))?;
    let amc_file = parse_amc(&read(amc)?, &asf_file).map_err(|e| format!("{amc}: {e}"))?;
    let options = LoadOptions { scale, ..LoadOptions::default() };
    let skeleton = skeleton_from_asf(&asf_file, &options).map_err(|e| format!("{asf}: {e}"))?;
    let motion = motion_from_amc(&amc_file, &skeleton, &options);
    let start = motion.frame(0).to_vec();
    Ok((skeleton, start))
}

/// rebirth-ik beside ours: FABRIK on the seed chain's reachable targets, then `two_bone` and
/// FABRIK on four limbs.
fn rebirth_lines(skeleton: &Skeleton, chain: &Chain, start: &[f64], reachable: &[DVec3]) -> Result<(), String> {
    let mut world = Vec::new();
    forward_kinematics(skeleton, start, &mut world);
    let n = reachable.len();
    let ours = rebirth::ours(skeleton, chain, start, reachable);
    let fabrik = rebirth::fabrik(&rebirth::chain_points(&world, chain), reachable);
    println!(
        "rebirth seed chain: ours_us={:.2} fabrik_us={:.2} ratio={:.1} ours_success={}/{n} fabrik_success={}/{n}",
        ours.us,
        fabrik.us,
        ours.us / fabrik.us,
        ours.solved,
        fabrik.solved
    );
    let seeded = rebirth::ours_from_answer(skeleton, chain, start, reachable);
    println!(
        "rebirth seed chain from its own answer: ours_us={:.2} fabrik_us={:.2} ratio={:.1} ours_success={}/{n}",
        seeded.us,
        fabrik.us,
        seeded.us / fabrik.us,
        seeded.solved
    );
    let mannequin = load("assets/mannequin/mannequin.asf", "assets/mannequin/idle.amc", 1.0)?;
    for (name, (skeleton, start)) in [("framework", (skeleton, start)), ("mannequin", (&mannequin.0, &mannequin.1[..]))]
    {
        for (limb, upper, lower) in [("arm", "rhumerus", "rradius"), ("leg", "rfemur", "rtibia")] {
            let chain = Chain::from_names(skeleton, upper, lower).map_err(|e| e.to_string())?;
            let targets = rebirth::limb_targets(skeleton, &chain, start, 300, 1);
            forward_kinematics(skeleton, start, &mut world);
            let points = rebirth::chain_points(&world, &chain);
            let ours = rebirth::ours(skeleton, &chain, start, &targets);
            let closed = rebirth::closed_form(&[points[0], points[1], points[2]], &targets);
            let fabrik = rebirth::fabrik(&points, &targets);
            let m = targets.len();
            println!(
                "rebirth {name} {limb}: ours_us={:.3} two_bone_us={:.3} fabrik_us={:.3} ours/two_bone={:.1} ours/fabrik={:.2} ours_success={}/{m} two_bone_success={}/{m} fabrik_success={}/{m}",
                ours.us,
                closed.us,
                fabrik.us,
                ours.us / closed.us,
                ours.us / fabrik.us,
                ours.solved,
                closed.solved,
                fabrik.solved
            );
        }
    }
    Ok(())
}

fn run() -> Result<String, String> {
    let mut args = std::env::args().skip(1);
    let mut with_k = true;
    let (mut targets, mut asf, mut amc, mut scale) = (
        None,
        "../shared/acclaim/framework/skeleton.asf".to_string(),
        "../shared/acclaim/framework/IK.amc".to_string(),
        0.2,
    );
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--targets" => targets = Some(value()?),
            "--asf" => asf = value()?,
            "--amc" => amc = value()?,
            "--scale" => scale = value()?.parse().map_err(|_| "bad --scale")?,
            "--no-k" => with_k = false,
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    let targets = read_targets(&targets.ok_or("--targets CSV is required")?)?;
    let (skeleton, start) = load(&asf, &amc, scale)?;
    let chain = Chain::from_names(&skeleton, "lowerback", "rfingers").map_err(|e| e.to_string())?;
    // Our solver clamps the start pose into the limits; both start from that pose.
    let mut clamped = start.clone();
    for d in &chain.dofs {
        let b = &skeleton.bones()[d.bone];
        clamped[d.index] = b.limits[d.index - b.dof_offset].clamp(clamped[d.index]);
    }
    let (joints, effector) = revolutes(&skeleton, &chain, &clamped);
    let (_tree, arm) = k_arm(&joints, effector);
    // The two forward passes agree, at the start and at a bent pose.
    let mut world = Vec::new();
    for bend in [0.0, 0.3] {
        let q: Vec<f64> = (0..joints.len()).map(|n| bend * ((n * 7 + 3) as f64).sin()).collect();
        arm.set_joint_positions_unchecked(&q);
        let mut pose = clamped.clone();
        for (j, v) in joints.iter().zip(&q) {
            pose[j.dof] += v;
        }
        forward_kinematics(&skeleton, &pose, &mut world);
        let gap = k_end(&arm).distance(world[chain.end].end);
        if gap > 1e-9 {
            return Err(format!("the serial chain's end is {gap} from ours (bend {bend})"));
        }
    }
    let reachable: Vec<DVec3> = targets.iter().filter(|t| t.1).map(|t| t.0).collect();
    println!(
        "{} targets, {} reachable; chain lowerback → rfingers, {} revolute joints",
        targets.len(),
        reachable.len(),
        joints.len()
    );
    rebirth_lines(&skeleton, &chain, &start, &reachable)?;
    if !with_k {
        return Ok("peers: k skipped (--no-k)".into());
    }

    // Ours, with its defaults.
    let (mut solver, settings) = (IkSolver::new(), IkSettings::default());
    let (mut ours_solved, mut ours_times) = (0, Vec::new());
    let mut pose = start.clone();
    for p in &reachable {
        let mut each = Vec::new();
        let mut converged = false;
        for _ in 0..5 {
            pose.copy_from_slice(&start);
            let t0 = Instant::now();
            let status = solver
                .solve(&skeleton, &chain, &Target::at(*p), &mut pose, &[], &settings)
                .map_err(|e| e.to_string())?;
            each.push(t0.elapsed().as_secs_f64() * 1e6);
            converged = status.converged;
        }
        ours_solved += converged as usize;
        ours_times.push(median(&mut each));
    }

    // k: its cap raised until its success stops rising, for each step multiplier.
    let mut best = (0usize, f64::INFINITY, 0.0, 0usize);
    for multiplier in [0.1, 0.25, 0.5, 1.0] {
        let mut last = None;
        for tries in [10, 30, 100, 300, 1000, 3000, 10000] {
            let (solved, mut times) = run_k(&arm, &reachable, multiplier, tries, 1);
            let us = median(&mut times);
            println!(
                "k: multiplier {multiplier}, cap {tries}: {solved} of {} solved, median {us:.1} us",
                reachable.len()
            );
            if solved > best.0 || (solved == best.0 && us < best.1) {
                best = (solved, us, multiplier, tries);
            }
            // Stop once every target is solved, or success has stopped rising (from above 0).
            if solved == reachable.len() || (solved > 0 && last.is_some_and(|l| solved <= l)) {
                break;
            }
            last = Some(solved);
        }
    }
    let (_, _, multiplier, tries) = best;
    let (k_solved, mut k_times) = run_k(&arm, &reachable, multiplier, tries, 3);
    let (ours_us, k_us) = (median(&mut ours_times), median(&mut k_times));
    println!("k's best: multiplier {multiplier}, cap {tries}");
    let n = reachable.len();
    Ok(format!(
        "peers ours_us={ours_us:.2} k_us={k_us:.2} speedup={:.1} ours_success={ours_solved}/{n} k_success={k_solved}/{n}",
        k_us / ours_us
    ))
}

fn main() -> ExitCode {
    match run() {
        Ok(line) => {
            println!("{line}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("peers: {e}");
            ExitCode::FAILURE
        }
    }
}
