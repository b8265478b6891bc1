//! What `ground_bench`, `walk_terrain` and the grounding tests share: the terrains, a walk
//! played over one of them (looped, placed on the ground under its root), and its figures
//! with and without grounding. No Bevy.

#![allow(dead_code)]

use bevy_acclaim_ik::kinematics::ground::{GroundQuery, GroundSettings, Grounder, Profile, Stance};
use bevy_acclaim_ik::kinematics::{BoneWorld, Motion, Skeleton, forward_kinematics};
use glam::DVec3;
use std::time::Instant;

/// The slope's angle and the stairs' rise and run.
pub const SLOPE_DEG: f64 = 15.0;
pub const STAIR_RISE: f64 = 0.17;
pub const STAIR_RUN: f64 = 0.30;

/// Flat ground at height 0.
pub fn flat() -> Profile {
    Profile::level(0.0)
}

/// Flat for 0.6 m along +z, then a 15° slope up for 8 m, then flat.
pub fn slope() -> Profile {
    Profile::new(DVec3::ZERO, DVec3::Z).flat(0.6).slope(SLOPE_DEG.to_radians(), 8.0).flat(4.0)
}

/// Flat for 0.6 m along +z, then 20 steps up, 17 cm high and 30 cm deep, then flat.
pub fn stairs() -> Profile {
    Profile::new(DVec3::ZERO, DVec3::Z).flat(0.6).stairs(STAIR_RISE, STAIR_RUN, 20).flat(4.0)
}

/// The example's course: flat, the slope up, a landing, the stairs down, flat.
pub fn course() -> Profile {
    let top = SLOPE_DEG.to_radians().tan() * 2.5;
    let steps = (top / STAIR_RISE).round() as usize;
    Profile::new(DVec3::new(0.0, 0.0, -1.5), DVec3::Z)
        .flat(2.0)
        .slope(SLOPE_DEG.to_radians(), 2.5)
        .flat(1.2)
        .stairs(-top / steps as f64, STAIR_RUN, steps)
        .flat(6.0)
}

/// Frame `f` of `motion` played in a loop: its root moved on by one cycle's travel (last
/// frame minus first, across the ground) per lap. The last frame repeats the first.
pub fn looped_frame(motion: &Motion, f: usize, out: &mut [f64]) {
    assert!(motion.frame_count() >= 2, "a looped walk needs two frames or more");
    let n = motion.frame_count() - 1;
    let (lap, k) = (f / n, f % n);
    out.copy_from_slice(motion.frame(k));
    let (first, last) = (motion.frame(0), motion.frame(n));
    for axis in [0, 2] {
        out[axis] += lap as f64 * (last[axis] - first[axis]);
    }
}

/// The walk placed on `ground` as a character controller would: the root raised by the
/// ground's height under it. Returns the floor height the animation now stands on.
pub fn place(pose: &mut [f64], ground: &impl GroundQuery) -> f64 {
    let root = DVec3::new(pose[0], pose[1], pose[2]);
    let floor = ground.ground(root).map_or(0.0, |h| h.height);
    pose[1] += floor;
    floor
}

/// The worst figures of one run over planted frames, in millimetres and degrees.
#[derive(Debug, Clone, Default)]
pub struct Figures {
    /// Deepest sole point below the ground (nearer it than the animation has it above its floor).
    pub penetration: f64,
    /// Largest gap under a planted foot's lowest point beyond the animation's.
    pub float: f64,
    /// Farthest a planted ball moved across the ground from where it landed.
    pub slide: f64,
    /// Largest change of a rotation dof from one frame to the next beyond the animation's.
    pub pop: f64,
    /// Planted foot-frames seen.
    pub planted: usize,
    /// Microseconds each frame's grounding took.
    pub times: Vec<f64>,
}

impl Figures {
    /// The figures on one line.
    pub fn summary(&self) -> String {
        format!(
            "planted={} penetration_mm={:.2} float_mm={:.2} slide_mm={:.2} pop_deg={:.2}",
            self.planted, self.penetration, self.float, self.slide, self.pop
        )
    }
}

/// Plays `frames` frames of `motion` (looped) over `ground`, grounded or as it is (placed
/// only), and measures the planted feet. Stance comes from the animation in both cases.
pub fn measure(
    skeleton: &Skeleton,
    motion: &Motion,
    frames: usize,
    ground: &impl GroundQuery,
    grounding: bool,
    settings: &GroundSettings,
) -> Figures {
    let mut grounder = Grounder::humanoid(skeleton).expect("a humanoid's legs");
    let legs = grounder.legs().to_vec();
    let dt = 1.0 / motion.frame_rate;
    let rotations: Vec<usize> = skeleton.bones().iter().flat_map(|b| b.rotation_dofs().map(|(i, _)| i)).collect();
    let mut fig = Figures::default();
    let (mut anim, mut pose) = (vec![0.0; skeleton.dof_count()], vec![0.0; skeleton.dof_count()]);
    let mut last: Option<Vec<f64>> = None;
    let (mut world, mut raw_world) = (Vec::<BoneWorld>::new(), Vec::<BoneWorld>::new());
    let mut stances = vec![Stance::default(); legs.len()];
    let mut landed: Vec<Option<DVec3>> = vec![None; legs.len()];
    let lengths = grounder.leg_lengths().to_vec();
    for f in 0..frames {
        looped_frame(motion, f, &mut anim);
        let floor = place(&mut anim, ground);
        pose.copy_from_slice(&anim);
        if grounding {
            let t0 = Instant::now();
            grounder.ground(skeleton, &mut pose, floor, dt, ground, settings).expect("a valid frame");
            fig.times.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        forward_kinematics(skeleton, &anim, &mut raw_world);
        forward_kinematics(skeleton, &pose, &mut world);
        let change: Vec<f64> = rotations.iter().map(|&d| pose[d] - anim[d]).collect();
        if let Some(prev) = &last {
            for (c, p) in change.iter().zip(prev) {
                fig.pop = fig.pop.max((c - p).abs().to_degrees());
            }
        }
        last = Some(change);
        for (i, leg) in legs.iter().enumerate() {
            let raw = leg.sole(&raw_world);
            // The same stance the grounder sees (from the animation, over its floor).
            let planted = stances[i].update(raw[1], raw[1].y - floor, dt, lengths[i], settings);
            if !planted {
                landed[i] = None;
                continue;
            }
            fig.planted += 1;
            let sole = leg.sole(&world);
            let mut lowest = f64::INFINITY;
            for (p, r) in sole.iter().zip(raw) {
                let Some(hit) = ground.ground(*p) else { continue };
                lowest = lowest.min(hit.clearance(*p) - (r.y - floor).max(0.0));
            }
            if lowest.is_finite() {
                fig.penetration = fig.penetration.max(-lowest * 1e3);
                fig.float = fig.float.max(lowest * 1e3);
            }
            let ball = sole[1];
            let at = *landed[i].get_or_insert(ball);
            fig.slide = fig.slide.max(DVec3::new(ball.x - at.x, 0.0, ball.z - at.z).length() * 1e3);
        }
    }
    fig
}
