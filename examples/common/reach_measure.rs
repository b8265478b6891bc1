//! The measure of `human_reach`: the IK against a person's own reach, from motion capture
//! (see the example's documentation). Shared with the tests that check its figures; it
//! needs `bench.rs` beside it as the crate's `bench` module.

#![allow(dead_code)]

use crate::bench::{bvh_motion, bvh_motion_hinged, median};
use bevy_acclaim_ik::kinematics::ik::{ArmPlace, ArmReach, ArmSwivel, BodyRegion, Chain, IkSettings, IkSolver, Target};
use bevy_acclaim_ik::kinematics::{BoneWorld, HumanJoint, LoadOptions, Side, Skeleton, forward_kinematics};
use glam::DVec3;

/// Frames the start must lead the top of the reach by.
pub const LEAD_FRAMES: usize = 5;
/// The least distance, in metres, the hand must still have to travel from a start frame.
pub const MIN_TRAVEL: f64 = 0.15;

/// Which chain of which files, and how the IK is set.
pub struct Setup {
    /// Units and scale of the files.
    pub options: LoadOptions,
    /// The chain's start (its parent is the hips).
    pub start: String,
    /// The hand, the chain's end.
    pub hand: String,
    /// The forearm, whose joint is the elbow.
    pub elbow: String,
    /// No stiffness, pull, swivel or trunk model.
    pub plain: bool,
    /// The spine's stiffness in place of the default.
    pub spine_stiffness: Option<f64>,
    /// The IK solves the skeleton with hinged forearms ([`bvh_motion_hinged`], as CMU-style
    /// files have them), from the start frames' other angles; the person stays as filmed.
    pub hinge_elbows: bool,
    /// The arm's swivel in place of the default (`Some(None)`: off).
    pub swivel: Option<Option<ArmSwivel>>,
    /// Print a row per start frame.
    pub rows: bool,
}

impl Default for Setup {
    /// Bandai Namco's joint names, in centimetres, with the defaults.
    fn default() -> Self {
        Self {
            options: LoadOptions { scale: 0.01, ..LoadOptions::default() },
            start: "Spine".into(),
            hand: "Hand_R".into(),
            elbow: "LowerArm_R".into(),
            plain: false,
            spine_stiffness: None,
            hinge_elbows: false,
            swivel: None,
            rows: false,
        }
    }
}

impl Setup {
    /// The solve's settings: the defaults, or plain, with the swivel asked for.
    pub fn settings(&self) -> Result<IkSettings, String> {
        let mut settings = IkSettings::default();
        if self.plain {
            settings.pull = 0.0;
            settings.arm_swivel = None;
            settings.trunk_share = None;
        }
        if let Some(swivel) = self.swivel {
            settings.arm_swivel = swivel;
        }
        settings.validate().map_err(|e| e.to_string())?;
        Ok(settings)
    }
}

/// The `.bvh` files of `dir`, sorted.
pub fn bvh_files(dir: &str) -> Result<Vec<String>, String> {
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| format!("{dir}: {e}"))?
        .filter_map(|e| e.ok().map(|e| e.path().to_string_lossy().into_owned()))
        .filter(|p| p.ends_with(".bvh"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("{dir}: no .bvh files"));
    }
    Ok(files)
}

/// The measure on one start frame.
pub struct Reach {
    /// Whether the IK reached the target.
    pub converged: bool,
    /// The solve's iterations (0 where it was set in closed form).
    pub iterations: u32,
    /// The IK's elbow's distance from the person's, in metres.
    pub elbow: f64,
    /// The IK's shoulder's distance from the person's (the upper arm's joint), in metres.
    pub shoulder: f64,
    /// The spine's share of the IK's change.
    pub share_ik: f64,
    /// The spine's share of the person's.
    pub share_person: f64,
    /// The IK's clavicle (the upper arm's parent), shoulder, elbow and wrist.
    pub ik_arm: [DVec3; 4],
    /// The person's elbow.
    pub person_elbow: DVec3,
    /// The clavicle and shoulder where the solve starts (the animation's).
    pub start_arm: [DVec3; 2],
    /// The target seen from the shoulder where the solve starts.
    pub reach: Option<ArmReach>,
    /// The turn, about the chain's start joint, that would carry the hand onto the target,
    /// radians.
    pub aim: f64,
    /// The person's trunk's turn (its top spine bone's), radians.
    pub person_trunk: f64,
}

/// The spine's part of the total |change| from `from` to `to` over `dofs` (angles the
/// short way round).
fn spine_share(skeleton: &Skeleton, dofs: &[(usize, usize)], from: &[f64], to: &[f64]) -> f64 {
    let (mut all, mut spine) = (0.0, 0.0);
    for &(i, bone) in dofs {
        let d = (to[i] - from[i] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        all += d.abs();
        if BodyRegion::of(&skeleton.bones()[bone].name) == BodyRegion::Spine {
            spine += d.abs();
        }
    }
    if all > 0.0 { spine / all } else { 0.0 }
}

/// The measure on every start frame of the file at `path`.
pub fn measure_file(path: &str, a: &Setup, settings: &IkSettings) -> Result<Vec<Reach>, String> {
    let (skeleton, motion) = bvh_motion(path, &a.options)?;
    let hinged = if a.hinge_elbows { Some(bvh_motion_hinged(path, &a.options)?) } else { None };
    let (ik_skeleton, ik_motion) = hinged.as_ref().map_or((&skeleton, &motion), |(s, m)| (s, m));
    let find = |n: &str| skeleton.bone_index(n).ok_or(format!("{path}: no joint `{n}`"));
    let (hand, elbow, start) = (find(&a.hand)?, find(&a.elbow)?, find(&a.start)?);
    let hips = skeleton.bones()[start].parent.ok_or(format!("{path}: `{}` has no parent", a.start))?;
    let person_chain = Chain::from_names(&skeleton, &a.start, &a.hand).map_err(|e| e.to_string())?;
    let mut chain = Chain::from_names(ik_skeleton, &a.start, &a.hand).map_err(|e| e.to_string())?;
    if a.plain {
        chain.stiffness.iter_mut().for_each(|s| *s = 0.0);
    }
    if let Some(stiffness) = a.spine_stiffness {
        for (d, s) in chain.dofs.iter().zip(&mut chain.stiffness) {
            if BodyRegion::of(&skeleton.bones()[d.bone].name) == BodyRegion::Spine {
                *s = stiffness;
            }
        }
    }
    // The dofs that move the hand: the hand's own turn moves only what is beyond it.
    let moving = |c: &Chain| -> Vec<(usize, usize)> {
        c.dofs.iter().filter(|d| d.bone != hand).map(|d| (d.index, d.bone)).collect()
    };
    let (dofs, person_dofs) = (moving(&chain), moving(&person_chain));
    let frames = motion.frame_count();
    let mut world: Vec<Vec<BoneWorld>> = Vec::with_capacity(frames);
    for f in 0..frames {
        let mut w = Vec::new();
        forward_kinematics(&skeleton, motion.frame(f), &mut w);
        world.push(w);
    }
    let top = (0..frames)
        .max_by(|&x, &y| {
            let d = |f: usize| (world[f][hand].start - world[0][hand].start).length();
            d(x).total_cmp(&d(y))
        })
        .ok_or(format!("{path}: no frames"))?;
    let on_hips = |f: usize, p: DVec3| world[f][hips].rotation * p + world[f][hips].start;
    let off_hips = |f: usize, p: DVec3| world[f][hips].rotation.transpose() * (p - world[f][hips].start);
    let reach = off_hips(top, world[top][hand].start);
    let mut solver = IkSolver::new();
    let mut out = Vec::new();
    let mut scratch = Vec::new();
    // (The chain's bones run from the hand: the first spine bone is the top one.)
    let top_spine = chain
        .bones
        .iter()
        .copied()
        .find(|&b| BodyRegion::of(&skeleton.bones()[b].name) == BodyRegion::Spine)
        .unwrap_or(start);
    // (Start frames lead the top by at least `LEAD_FRAMES`.)
    for (from, placed) in world.iter().enumerate().take(top.saturating_sub(LEAD_FRAMES - 1)) {
        let target = on_hips(from, reach);
        let start_pose = motion.frame(from);
        if (target - placed[hand].start).length() < MIN_TRAVEL {
            continue;
        }
        // The person: frame `from` with the chain's bones as at the top.
        let mut person = start_pose.to_vec();
        for &b in &person_chain.bones {
            let bone = &skeleton.bones()[b];
            let r = bone.dof_offset..bone.dof_offset + bone.dofs.len();
            person[r.clone()].copy_from_slice(&motion.frame(top)[r]);
        }
        forward_kinematics(&skeleton, &person, &mut scratch);
        let person_elbow = scratch[elbow].start;
        let person_top = scratch[top_spine].rotation;
        let upper = skeleton.bones()[elbow].parent.unwrap_or(elbow);
        let person_shoulder = scratch[upper].start;
        let miss = (scratch[hand].start - target).length();
        if miss > 1e-9 {
            return Err(format!("{path}: the person's own pose misses its target by {miss:e} (frame {from})"));
        }
        let mut pose = ik_motion.frame(from).to_vec();
        let status = solver.solve(ik_skeleton, &chain, &Target::at(target), &mut pose, &[], settings);
        let status = status.map_err(|e| format!("{path}: frame {from}: {e}"))?;
        forward_kinematics(ik_skeleton, &pose, &mut scratch);
        let clavicle = skeleton.bones()[upper].parent.unwrap_or(upper);
        // The trunk: the chain's top spine bone's turn, against the turn about the chain's
        // start joint that would carry the hand onto the target.
        let turn = |a: glam::DMat3, b: glam::DMat3| {
            glam::DQuat::from_mat3(&(b * a.transpose())).normalize().angle_between(glam::DQuat::IDENTITY)
        };
        let base = placed[start].start;
        let aim = (placed[hand].start - base).angle_between(target - base);
        let arm_length =
            (placed[elbow].start - placed[upper].start).length() + (placed[hand].start - placed[elbow].start).length();
        // (The hand's name tells the side, as `Chain::arm` tells it.)
        let side = match HumanJoint::from_name(&a.hand) {
            Some(HumanJoint::Hand(side)) => side,
            _ => Side::Right,
        };
        let seen = ArmPlace {
            clavicle: placed[clavicle].start,
            shoulder: placed[upper].start,
            elbow: placed[elbow].start,
            wrist: target,
            side,
        };
        let r = Reach {
            reach: seen.reach_seen_from(placed[clavicle].start, placed[upper].start, arm_length),
            aim,
            person_trunk: turn(placed[top_spine].rotation, person_top),
            ik_arm: [scratch[clavicle].start, scratch[upper].start, scratch[elbow].start, scratch[hand].start],
            person_elbow,
            start_arm: [placed[clavicle].start, placed[upper].start],
            converged: status.converged,
            iterations: status.iterations,
            elbow: (scratch[elbow].start - person_elbow).length(),
            shoulder: (scratch[upper].start - person_shoulder).length(),
            share_ik: spine_share(ik_skeleton, &dofs, ik_motion.frame(from), &pose),
            share_person: spine_share(&skeleton, &person_dofs, start_pose, &person),
        };
        if a.rows {
            let arm = chain.arm.map_or(f64::NAN, |arm| {
                let w = placed;
                let (s, e) = (w[arm.upper].start, w[arm.lower].start);
                (target - s).length() / ((e - s).length() + (w[hand].start - e).length())
            });
            println!(
                "{path},{from},{top},{},{:.4},{:.4},{:.3},{:.3},{arm:.3}",
                r.converged as u8,
                r.elbow * 100.0,
                r.shoulder * 100.0,
                r.share_ik,
                r.share_person
            );
        }
        out.push(r);
    }
    Ok(out)
}

/// Medians of the elbow error (cm) and the shares, IK and person (NaN for none).
pub fn medians(reaches: &[&Reach]) -> (f64, f64, f64) {
    let pick = |f: fn(&Reach) -> f64| median(&mut reaches.iter().map(|r| f(r)).collect::<Vec<_>>());
    (pick(|r| r.elbow * 100.0), pick(|r| r.share_ik), pick(|r| r.share_person))
}
