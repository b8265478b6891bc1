//! The project's own mannequin: a 31-bone humanoid in metres with CMU-style bone names,
//! and its `idle` and `walk` motions at 120 fps. Everything here is computed, so the
//! output is the same bytes on every run (`tests/mannequin.rs` checks the committed files).
//!
//! Axes: x is the character's left, y is up, z is forward. Every bone's `axis` is zero,
//! so a dof turns about the parent's axes: `rx` bends forward or back, `ry` turns about
//! the vertical, `rz` tilts sideways. The rest pose is a T-pose.

#![allow(dead_code)]

pub mod features;
pub mod glb;
pub mod second_rig;
pub mod skinned;

use bevy_acclaim_ik::kinematics::AxisOrder;
use bevy_acclaim_ik::kinematics::{axis_rotation, euler, euler_angles};
use glam::{DMat3, DVec3};
use std::f64::consts::TAU;
use std::fmt::Write;

/// Frames per second of the motions.
pub const FRAME_RATE: f64 = 120.0;
/// Femur and tibia lengths.
const THIGH: f64 = 0.43;
const SHIN: f64 = 0.42;
/// Root to hip joint.
const HIP: [f64; 3] = [0.09, -0.07, 0.0];
/// Ankle to the ball of the foot.
const FOOT: [f64; 3] = [0.0, -0.05, 0.13];
/// Height of the ball of the foot above the ground when it is planted.
pub const BALL_HEIGHT: f64 = 0.03;

/// One bone of the mannequin: name, parent, direction, length, dofs with limits (degrees).
pub struct BoneSpec {
    pub name: &'static str,
    pub parent: &'static str,
    pub direction: [f64; 3],
    pub length: f64,
    pub dofs: &'static [(&'static str, f64, f64)],
}

const fn bone(
    name: &'static str,
    parent: &'static str,
    direction: [f64; 3],
    length: f64,
    dofs: &'static [(&'static str, f64, f64)],
) -> BoneSpec {
    BoneSpec { name, parent, direction, length, dofs }
}

/// The bones in `:bonedata` order (the root is implicit).
pub const BONES: &[BoneSpec] = &[
    bone("lhipjoint", "root", HIP, 0.0, &[]),
    bone(
        "lfemur",
        "lhipjoint",
        [0.0, -1.0, 0.0],
        THIGH,
        &[("rx", -125.0, 25.0), ("ry", -40.0, 40.0), ("rz", -30.0, 45.0)],
    ),
    bone("ltibia", "lfemur", [0.0, -1.0, 0.0], SHIN, &[("rx", 0.0, 150.0)]),
    bone("lfoot", "ltibia", FOOT, 0.0, &[("rx", -30.0, 50.0), ("rz", -25.0, 25.0)]),
    bone("ltoes", "lfoot", [0.0, 0.0, 1.0], 0.05, &[("rx", -60.0, 30.0)]),
    bone("rhipjoint", "root", [-HIP[0], HIP[1], HIP[2]], 0.0, &[]),
    bone(
        "rfemur",
        "rhipjoint",
        [0.0, -1.0, 0.0],
        THIGH,
        &[("rx", -125.0, 25.0), ("ry", -40.0, 40.0), ("rz", -45.0, 30.0)],
    ),
    bone("rtibia", "rfemur", [0.0, -1.0, 0.0], SHIN, &[("rx", 0.0, 150.0)]),
    bone("rfoot", "rtibia", FOOT, 0.0, &[("rx", -30.0, 50.0), ("rz", -25.0, 25.0)]),
    bone("rtoes", "rfoot", [0.0, 0.0, 1.0], 0.05, &[("rx", -60.0, 30.0)]),
    bone("lowerback", "root", [0.0, 1.0, 0.0], 0.12, &[("rx", -15.0, 30.0), ("ry", -15.0, 15.0), ("rz", -15.0, 15.0)]),
    bone(
        "upperback",
        "lowerback",
        [0.0, 1.0, 0.0],
        0.12,
        &[("rx", -15.0, 30.0), ("ry", -15.0, 15.0), ("rz", -15.0, 15.0)],
    ),
    bone(
        "thorax",
        "upperback",
        [0.0, 1.0, 0.0],
        0.14,
        &[("rx", -15.0, 25.0), ("ry", -20.0, 20.0), ("rz", -15.0, 15.0)],
    ),
    bone(
        "lowerneck",
        "thorax",
        [0.0, 1.0, 0.0],
        0.09,
        &[("rx", -30.0, 40.0), ("ry", -40.0, 40.0), ("rz", -30.0, 30.0)],
    ),
    bone(
        "upperneck",
        "lowerneck",
        [0.0, 1.0, 0.0],
        0.08,
        &[("rx", -30.0, 40.0), ("ry", -40.0, 40.0), ("rz", -30.0, 30.0)],
    ),
    bone("head", "upperneck", [0.0, 1.0, 0.0], 0.20, &[("rx", -30.0, 40.0), ("ry", -50.0, 50.0), ("rz", -30.0, 30.0)]),
    bone("lclavicle", "thorax", [0.96, 0.28, 0.0], 0.19, &[("ry", -20.0, 20.0), ("rz", -10.0, 30.0)]),
    bone(
        "lhumerus",
        "lclavicle",
        [1.0, 0.0, 0.0],
        0.30,
        &[("rx", -90.0, 90.0), ("ry", -130.0, 45.0), ("rz", -95.0, 100.0)],
    ),
    bone("lradius", "lhumerus", [1.0, 0.0, 0.0], 0.26, &[("ry", -150.0, 0.0)]),
    bone("lwrist", "lradius", [1.0, 0.0, 0.0], 0.03, &[("rx", -90.0, 90.0)]),
    bone("lhand", "lwrist", [1.0, 0.0, 0.0], 0.08, &[("ry", -25.0, 25.0), ("rz", -80.0, 70.0)]),
    bone("lfingers", "lhand", [1.0, 0.0, 0.0], 0.07, &[("rz", -90.0, 10.0)]),
    bone("lthumb", "lhand", [0.6, 0.0, 0.8], 0.05, &[("rx", -45.0, 45.0), ("rz", -45.0, 45.0)]),
    bone("rclavicle", "thorax", [-0.96, 0.28, 0.0], 0.19, &[("ry", -20.0, 20.0), ("rz", -30.0, 10.0)]),
    bone(
        "rhumerus",
        "rclavicle",
        [-1.0, 0.0, 0.0],
        0.30,
        &[("rx", -90.0, 90.0), ("ry", -45.0, 130.0), ("rz", -100.0, 95.0)],
    ),
    bone("rradius", "rhumerus", [-1.0, 0.0, 0.0], 0.26, &[("ry", 0.0, 150.0)]),
    bone("rwrist", "rradius", [-1.0, 0.0, 0.0], 0.03, &[("rx", -90.0, 90.0)]),
    bone("rhand", "rwrist", [-1.0, 0.0, 0.0], 0.08, &[("ry", -25.0, 25.0), ("rz", -70.0, 80.0)]),
    bone("rfingers", "rhand", [-1.0, 0.0, 0.0], 0.07, &[("rz", -10.0, 90.0)]),
    bone("rthumb", "rhand", [-0.6, 0.0, 0.8], 0.05, &[("rx", -45.0, 45.0), ("rz", -45.0, 45.0)]),
];

fn spec(name: &str) -> &'static BoneSpec {
    BONES.iter().find(|b| b.name == name).expect("a mannequin bone")
}

/// Length of a bone whose length is its direction's norm (`HIP`, `FOOT`).
fn length_of(b: &BoneSpec) -> f64 {
    if b.length > 0.0 { b.length } else { DVec3::from_array(b.direction).length() }
}

/// A number as an ASF/AMC file holds it: six decimals, no negative zero.
fn num(v: f64) -> String {
    let s = format!("{v:.6}");
    if s.trim_start_matches('-').bytes().all(|c| c == b'0' || c == b'.') { s.trim_start_matches('-').into() } else { s }
}

/// The skeleton file, `mannequin.asf`.
pub fn asf() -> String {
    let mut out = String::new();
    out.push_str("# bevy_acclaim_ik mannequin: written by `cargo run --example make_mannequin`.\n");
    out.push_str("# Metres, y up, facing +z; 1.75 m tall standing. Free to use (MIT OR Apache-2.0).\n");
    out.push_str(":version 1.10\n:name mannequin\n:units\n  mass 1.0\n  length 1.0\n  angle deg\n");
    out.push_str(":documentation\n  A humanoid made by the bevy_acclaim_ik project, with CMU-style bone names.\n");
    out.push_str(":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n");
    out.push_str(":bonedata\n");
    for (i, b) in BONES.iter().enumerate() {
        let d = DVec3::from_array(b.direction).normalize();
        let _ = writeln!(out, "  begin\n    id {}\n    name {}", i + 1, b.name);
        // Full precision, so that readers which do not normalise agree to the last digit.
        let _ = writeln!(out, "    direction {} {} {}", d.x, d.y, d.z);
        let _ = writeln!(out, "    length {}\n    axis 0 0 0 XYZ", num(length_of(b)));
        if !b.dofs.is_empty() {
            let names: Vec<&str> = b.dofs.iter().map(|d| d.0).collect();
            let _ = writeln!(out, "    dof {}", names.join(" "));
            for (k, (_, lo, hi)) in b.dofs.iter().enumerate() {
                let head = if k == 0 { "    limits" } else { "          " };
                let _ = writeln!(out, "{head} ({lo:.1} {hi:.1})");
            }
        }
        out.push_str("  end\n");
    }
    out.push_str(":hierarchy\n  begin\n");
    for parent in std::iter::once("root").chain(BONES.iter().map(|b| b.name)) {
        let children: Vec<&str> = BONES.iter().filter(|b| b.parent == parent).map(|b| b.name).collect();
        if !children.is_empty() {
            let _ = writeln!(out, "    {parent} {}", children.join(" "));
        }
    }
    out.push_str("  end\n");
    out
}

/// One frame: the root's six values, then each bone's dof values, in degrees.
#[derive(Clone)]
pub struct Frame {
    root: [f64; 6],
    dofs: Vec<Vec<f64>>,
    clamped: f64,
}

impl Frame {
    fn rest() -> Self {
        Self { root: [0.0; 6], dofs: BONES.iter().map(|b| vec![0.0; b.dofs.len()]).collect(), clamped: 0.0 }
    }

    /// Sets a bone's dofs, clamped into its limits; `clamped` keeps the largest cut.
    fn set(&mut self, name: &str, values: &[f64]) {
        let i = BONES.iter().position(|b| b.name == name).expect("a mannequin bone");
        for (k, v) in values.iter().enumerate() {
            let (_, lo, hi) = BONES[i].dofs[k];
            self.dofs[i][k] = v.clamp(lo, hi);
            self.clamped = self.clamped.max((v - self.dofs[i][k]).abs());
        }
    }

    /// The largest amount, in degrees, by which a value was cut to its limits.
    pub fn clamped(&self) -> f64 {
        self.clamped
    }

    fn root_rotation(&self) -> DMat3 {
        let r = self.root;
        euler(AxisOrder::parse("XYZ").unwrap(), [r[3].to_radians(), r[4].to_radians(), r[5].to_radians()])
    }
}

/// An AMC file of `frames`.
fn amc(frames: &[Frame], what: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# bevy_acclaim_ik mannequin, {what}: written by `cargo run --example make_mannequin`.");
    let _ = writeln!(out, "# {} frames at {FRAME_RATE} fps, skeleton mannequin.asf.", frames.len());
    out.push_str(":FULLY-SPECIFIED\n:DEGREES\n");
    for (f, frame) in frames.iter().enumerate() {
        let _ = writeln!(out, "{}", f + 1);
        let root: Vec<String> = frame.root.iter().map(|v| num(*v)).collect();
        let _ = writeln!(out, "root {}", root.join(" "));
        for (b, values) in BONES.iter().zip(&frame.dofs) {
            if !values.is_empty() {
                let v: Vec<String> = values.iter().map(|v| num(*v)).collect();
                let _ = writeln!(out, "{} {}", b.name, v.join(" "));
            }
        }
    }
    out
}

/// Degrees of an Euler `XYZ` decomposition.
fn degrees_xyz(m: DMat3) -> [f64; 3] {
    euler_angles(AxisOrder::parse("XYZ").unwrap(), m).map(f64::to_degrees)
}

/// Poses one leg so that its ankle is at `ankle` and its foot has world rotation `foot`
/// (two-bone inverse kinematics; the knee bends in the foot's sagittal plane).
fn place_leg(frame: &mut Frame, side: char, ankle: DVec3, foot: DMat3) {
    let root = frame.root_rotation();
    let hip_offset = DVec3::from_array(spec(&format!("{side}hipjoint")).direction);
    let hip = DVec3::new(frame.root[0], frame.root[1], frame.root[2]) + root * hip_offset;
    let reach = hip.distance(ankle).clamp(0.3, (THIGH + SHIN) * 0.9995);
    let cos_knee = ((reach * reach - THIGH * THIGH - SHIN * SHIN) / (2.0 * THIGH * SHIN)).clamp(-1.0, 1.0);
    let knee = cos_knee.acos();
    // Hip to ankle in the thigh's frame: the knee bends about x, the shin swings back.
    let local = DVec3::new(0.0, -THIGH - SHIN * knee.cos(), -SHIN * knee.sin()).normalize();
    let along = (ankle - hip).normalize();
    let lateral = foot * DVec3::X;
    let side_axis = (lateral - along * lateral.dot(along)).normalize();
    let world = DMat3::from_cols(side_axis, along, side_axis.cross(along));
    let thigh_frame = DMat3::from_cols(DVec3::X, local, DVec3::X.cross(local));
    let thigh = world * thigh_frame.transpose();
    let femur = degrees_xyz(root.transpose() * thigh);
    frame.set(&format!("{side}femur"), &femur);
    frame.set(&format!("{side}tibia"), &[knee.to_degrees()]);
    let shin = thigh * axis_rotation(0, knee);
    let [fx, _, fz] = degrees_xyz(shin.transpose() * foot);
    frame.set(&format!("{side}foot"), &[fx, fz]);
}

/// A foot's world rotation: turned out by `yaw` degrees, toe down by `pitch` degrees.
fn foot_rotation(side: char, yaw: f64, pitch: f64) -> DMat3 {
    let out = if side == 'l' { yaw } else { -yaw };
    axis_rotation(1, out.to_radians()) * axis_rotation(0, pitch.to_radians())
}

/// The ankle of a foot whose ball is at `ball` with world rotation `foot`.
fn ankle_from_ball(ball: DVec3, foot: DMat3) -> DVec3 {
    ball - foot * DVec3::from_array(FOOT)
}

fn smooth(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Arms hanging at the sides, `swing` degrees forward (left positive), elbows bent by `elbow`.
fn arms(frame: &mut Frame, swing_left: f64, swing_right: f64, elbow_left: f64, elbow_right: f64, lift: f64) {
    frame.set("lclavicle", &[0.0, lift]);
    frame.set("rclavicle", &[0.0, -lift]);
    frame.set("lhumerus", &[0.0, -swing_left, -80.0]);
    frame.set("rhumerus", &[0.0, swing_right, 80.0]);
    frame.set("lradius", &[-elbow_left]);
    frame.set("rradius", &[elbow_right]);
    frame.set("lwrist", &[10.0]);
    frame.set("rwrist", &[-10.0]);
    frame.set("lhand", &[0.0, -8.0]);
    frame.set("rhand", &[0.0, 8.0]);
    frame.set("lfingers", &[-20.0]);
    frame.set("rfingers", &[20.0]);
    frame.set("lthumb", &[0.0, -10.0]);
    frame.set("rthumb", &[0.0, 10.0]);
}

/// Toe-out of the feet, degrees.
const TOE_OUT: f64 = 6.0;
/// Half the distance between the feet, at the ball.
const STANCE: f64 = 0.11;

/// `idle.amc`: six seconds (721 frames) of standing, with two breaths and one shift of the weight from
/// foot to foot. The feet stay where they are.
pub fn idle_frames() -> Vec<Frame> {
    let n = (6.0 * FRAME_RATE) as usize;
    // The last frame closes the loop: it is the first one again.
    (0..=n)
        .map(|f| {
            let t = f as f64 / FRAME_RATE;
            let shift = (TAU * t / 6.0).sin();
            let breath = (TAU * t / 3.0).sin();
            let mut frame = Frame::rest();
            frame.root = [0.03 * shift, 0.985 - 0.004 * shift.abs(), 0.0, 1.0, 2.0 * shift, -1.5 * shift];
            frame.set("lowerback", &[1.0 - 0.5 * breath, -shift, 1.0 * shift]);
            frame.set("upperback", &[0.5 - 0.5 * breath, -0.5 * shift, 0.5 * shift]);
            frame.set("thorax", &[-breath, 0.0, 0.3 * shift]);
            frame.set("lowerneck", &[2.0 + 0.5 * breath, 0.0, 0.0]);
            frame.set("upperneck", &[1.0 + 0.5 * breath, 0.0, 0.0]);
            frame.set("head", &[-2.0, 3.0 * (TAU * t / 6.0).cos(), 0.0]);
            let elbow = 12.0 + 2.0 * breath;
            arms(&mut frame, 4.0 + 2.0 * shift, 4.0 - 2.0 * shift, elbow, elbow, 2.0 * breath);
            for side in ['l', 'r'] {
                let x = if side == 'l' { STANCE } else { -STANCE };
                let foot = foot_rotation(side, TOE_OUT, 0.0);
                let ball = DVec3::new(x, BALL_HEIGHT, 0.16);
                place_leg(&mut frame, side, ankle_from_ball(ball, foot), foot);
                frame.set(&format!("{side}toes"), &[0.0]);
            }
            frame
        })
        .collect()
}

/// Length of one walk cycle (two steps) and its duration.
const STRIDE: f64 = 1.1;
const CYCLE: f64 = 1.0;
/// Fractions of the cycle: the heel leaves the ground, the toe leaves the ground.
const HEEL_OFF: f64 = 0.40;
const TOE_OFF: f64 = 0.62;
const PUSH_PITCH: f64 = 35.0;

/// The ball of one foot and its pitch at time `t`, at phase `p` of its own cycle (0 = it lands).
fn foot_path(t: f64, p: f64, x: f64) -> (DVec3, f64) {
    // The ball lands a quarter stride (plus the foot) ahead of where the root was at contact.
    let contact = STRIDE * (t / CYCLE - p) + 0.25 * STRIDE + FOOT[2];
    if p < TOE_OFF {
        let pitch = PUSH_PITCH * smooth((p - HEEL_OFF) / (TOE_OFF - HEEL_OFF));
        (DVec3::new(x, BALL_HEIGHT, contact), pitch)
    } else {
        let s = (p - TOE_OFF) / (1.0 - TOE_OFF);
        let z = contact + STRIDE * smooth(s);
        let lift = 0.06 * (std::f64::consts::PI * s).sin();
        (DVec3::new(x, BALL_HEIGHT + lift, z), PUSH_PITCH * (1.0 - smooth(s / 0.7)))
    }
}

/// `walk.amc`: one walk cycle (two steps, 121 frames) along +z at 1.1 m/s, looping.
pub fn walk_frames() -> Vec<Frame> {
    let n = (CYCLE * FRAME_RATE) as usize;
    // The last frame closes the loop: the first pose again, one stride on.
    (0..=n)
        .map(|f| {
            let t = f as f64 / FRAME_RATE;
            let p = (t / CYCLE).fract();
            let w = TAU * p;
            let mut frame = Frame::rest();
            let bob = -(2.0 * (w - TAU * 0.03)).cos();
            frame.root = [
                0.02 * (w - TAU * 0.30).cos(),
                0.978 + 0.02 * bob,
                STRIDE * t / CYCLE,
                3.0,
                -5.0 * w.cos(),
                -2.0 * (w - TAU * 0.3).cos(),
            ];
            frame.set("lowerback", &[1.0, 2.0 * w.cos(), 1.0 * (w - TAU * 0.3).cos()]);
            frame.set("upperback", &[0.5, 1.5 * w.cos(), 0.5 * (w - TAU * 0.3).cos()]);
            frame.set("thorax", &[0.0, 1.5 * w.cos(), 0.0]);
            frame.set("lowerneck", &[3.0, -0.5 * w.cos(), 0.0]);
            frame.set("upperneck", &[1.0, 0.0, 0.0]);
            frame.set("head", &[-3.0, 0.0, 0.0]);
            let swing = 16.0 * w.cos();
            arms(&mut frame, -swing, swing, 20.0 - 0.5 * swing, 20.0 + 0.5 * swing, 0.0);
            for (side, phase, x) in [('l', 0.0, STANCE), ('r', 0.5, -STANCE)] {
                let p = (t / CYCLE - phase).rem_euclid(1.0);
                let (ball, pitch) = foot_path(t, p, x);
                let foot = foot_rotation(side, TOE_OUT, pitch);
                place_leg(&mut frame, side, ankle_from_ball(ball, foot), foot);
                frame.set(&format!("{side}toes"), &[-pitch]);
            }
            frame
        })
        .collect()
}

/// `idle.amc`.
pub fn idle_amc() -> String {
    amc(&idle_frames(), "idle: breathing and a weight shift")
}

/// `walk.amc`.
pub fn walk_amc() -> String {
    amc(&walk_frames(), "walk: one looping cycle along +z")
}

/// Bevy's `.meta` settings of a motion: its skeleton is `mannequin.asf`.
fn amc_meta() -> String {
    format!(
        "(\n    meta_format_version: \"1.0\",\n    asset: Load(\n        loader: \"bevy_acclaim_ik::ecs::assets::AmcLoader\",\n        settings: (\n            skeleton: \"mannequin.asf\",\n            scale: 1.0,\n            frame_rate: {FRAME_RATE:?},\n        ),\n    ),\n)\n"
    )
}

/// The header and first `n` frames of an AMC text (frames start at lines holding a number).
pub fn head_frames(amc: &str, n: usize) -> String {
    let mut seen = 0;
    let mut out = String::new();
    for line in amc.split_inclusive('\n') {
        if line.trim().parse::<u64>().is_ok() {
            seen += 1;
            if seen > n {
                break;
            }
        }
        out.push_str(line);
    }
    out
}

/// Every generated file, by path relative to the repository.
pub fn files() -> Vec<(&'static str, String)> {
    vec![
        ("assets/mannequin/mannequin.asf", asf()),
        ("assets/mannequin/idle.amc", idle_amc()),
        ("assets/mannequin/walk.amc", walk_amc()),
        ("assets/mannequin/idle.amc.meta", amc_meta()),
        ("assets/mannequin/walk.amc.meta", amc_meta()),
        ("assets/mannequin/reach_targets.csv", reach_targets_csv()),
        ("fuzz/seeds/asf/mannequin.asf", asf()),
        ("fuzz/seeds/asf/features.asf", features::ASF.into()),
        ("fuzz/seeds/amc/walk_head.amc", head_frames(&walk_amc(), 3)),
        ("fuzz/seeds/amc/idle_head.amc", head_frames(&idle_amc(), 2)),
        ("fuzz/seeds/gltf/mannequin_nodes.gltf", skinned::nodes_gltf(&asf())),
        ("fuzz/seeds/bvh/walk_head.bvh", bvh_head(&walk_amc(), 3)),
    ]
}

/// Targets of the whole-body benchmark (`body_bench`), 500 of them: heights uniform from the
/// floor (0.05 m) to overhead (2.0 m); across, uniform in a disc about the right shoulder of
/// idle frame 0, 0.75 m wide above 0.5 m and 0.5 m below it.
pub fn reach_targets() -> Vec<[f64; 3]> {
    use bevy_acclaim_ik::kinematics::forward_kinematics;
    let (asf, skeleton) = skinned::read_skeleton(&asf());
    let motion = skinned::read_motion(&asf, &skeleton, &idle_amc());
    let mut world = Vec::new();
    forward_kinematics(&skeleton, motion.frame(0), &mut world);
    let shoulder = world[skeleton.bone_index("rhumerus").expect("a mannequin bone")].start;
    // SplitMix64: the same numbers on every machine.
    let mut state = 0x005E_ED0F_B0D1_u64;
    let mut unit = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..500)
        .map(|_| {
            let y = 0.05 + 1.95 * unit();
            let radius = if y > 0.5 { 0.75 } else { 0.5 } * unit().sqrt();
            let angle = std::f64::consts::TAU * unit();
            [shoulder.x + radius * angle.cos(), y, shoulder.z + radius * angle.sin()]
        })
        .collect()
}

/// `reach_targets.csv`: [`reach_targets`] as `x,y,z` rows, six decimals.
fn reach_targets_csv() -> String {
    let mut out = String::from("x,y,z\n");
    for [x, y, z] in reach_targets() {
        out.push_str(&format!("{},{},{}\n", num(x), num(y), num(z)));
    }
    out
}

/// The mannequin with the first `n` frames of `amc` as BVH (the BVH reader's fuzz seed).
fn bvh_head(amc: &str, n: usize) -> String {
    use bevy_acclaim_ik::bvh::{Bvh, write_bvh};
    let (asf, skeleton) = skinned::read_skeleton(&asf());
    let motion = skinned::read_motion(&asf, &skeleton, &head_frames(amc, n));
    write_bvh(&Bvh::from_model(&skeleton, &motion).expect("the mannequin exports to BVH"))
}

/// Where `make_mannequin` writes [`glb`].
pub const GLB: &str = "assets/mannequin/mannequin.glb";

/// `mannequin.glb`: the skinned mannequin with its motions as animations.
pub fn glb() -> Vec<u8> {
    skinned::glb(&asf(), &[("idle", &idle_amc()), ("walk", &walk_amc())])
}
