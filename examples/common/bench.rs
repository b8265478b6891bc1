//! What the command-line examples share: loading the files, the targets file, the frame to
//! start from, the poses file, the median and the exit status.

#![allow(dead_code)]

use bevy_acclaim_ik::acclaim::{Asf, motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::bvh::{motion_from_bvh, parse_bvh, skeleton_from_bvh};
use bevy_acclaim_ik::kinematics::{Channel, LoadOptions, Motion, Skeleton};
use glam::DVec3;
use std::io::Write;
use std::process::ExitCode;

/// The exit status of an example's `run`: on an error, the example's `name` and the error go
/// to stderr.
pub fn exit_code(name: &str, result: Result<(), String>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The `x,y,z` of each row of a targets file (a header row, and further columns, allowed).
pub fn read_targets(path: &str) -> Result<Vec<DVec3>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Option<Vec<f64>> = cols.iter().take(3).map(|c| c.parse().ok()).collect();
        match parsed {
            Some(v) if v.len() == 3 => out.push(DVec3::new(v[0], v[1], v[2])),
            _ if n == 0 => continue, // header
            _ => return Err(format!("{path}: line {}: expected x,y,z", n + 1)),
        }
    }
    Ok(out)
}

/// The median (sorting `v`); NaN for none.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// The command line of an example that takes files and `--scale S`: the files, in order,
/// and the load options.
pub fn files_and_scale() -> Result<(Vec<String>, LoadOptions), String> {
    let (mut files, mut options) = (Vec::new(), LoadOptions::default());
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--scale" {
            let v = args.next().ok_or("--scale needs a value")?;
            options.scale =
                v.parse().ok().filter(|s: &f64| *s > 0.0 && s.is_finite()).ok_or(format!("bad --scale `{v}`"))?;
        } else {
            files.push(a);
        }
    }
    Ok((files, options))
}

/// An ASF file as parsed, its skeleton and its AMC motion, in model units.
pub fn asf_files(asf: &str, amc: &str, options: &LoadOptions) -> Result<(Asf, Skeleton, Motion), String> {
    let read = |p: &str| std::fs::read(p).map_err(|e| format!("{p}: {e}"));
    let parsed = parse_asf(&read(asf)?).map_err(|e| format!("{asf}: {e}"))?;
    let motion = parse_amc(&read(amc)?, &parsed).map_err(|e| format!("{amc}: {e}"))?;
    let skeleton = skeleton_from_asf(&parsed, options).map_err(|e| format!("{asf}: {e}"))?;
    let motion = motion_from_amc(&motion, &skeleton, options);
    Ok((parsed, skeleton, motion))
}

/// An ASF skeleton and its AMC motion, in model units, with the factor from the AMC's
/// angle unit to radians.
pub fn asf_motion_units(asf: &str, amc: &str, options: &LoadOptions) -> Result<(Skeleton, Motion, f64), String> {
    let (parsed, skeleton, motion) = asf_files(asf, amc, options)?;
    Ok((skeleton, motion, parsed.units.angle.to_radians()))
}

/// An ASF skeleton and its AMC motion, in model units.
pub fn asf_motion(asf: &str, amc: &str, options: &LoadOptions) -> Result<(Skeleton, Motion), String> {
    asf_motion_units(asf, amc, options).map(|(s, m, _)| (s, m))
}

/// An ASF skeleton and frame `frame` of its AMC motion, with the factor from the AMC's
/// angle unit to radians.
pub fn asf_frame(
    asf: &str,
    amc: &str,
    frame: usize,
    options: &LoadOptions,
) -> Result<(Skeleton, Vec<f64>, f64), String> {
    let (skeleton, motion, unit) = asf_motion_units(asf, amc, options)?;
    if frame >= motion.frame_count() {
        return Err(format!("--frame {frame} but the motion has {} frames", motion.frame_count()));
    }
    Ok((skeleton, motion.frame(frame).to_vec(), unit))
}

/// A BVH file's skeleton and motion, in model units (radians, lengths times the scale).
pub fn bvh_motion(path: &str, options: &LoadOptions) -> Result<(Skeleton, Motion), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let bvh = parse_bvh(&bytes).map_err(|e| format!("{path}: {e}"))?;
    let skeleton = skeleton_from_bvh(&bvh, options).map_err(|e| format!("{path}: {e}"))?;
    Ok((skeleton, motion_from_bvh(&bvh, options)))
}

/// [`bvh_motion`] with the position channels that always read their joint's offset
/// dropped and each forearm a hinge: of its rotations, only the one that moves
/// most over the file (the elbow's bend), as an ASF's `radius` has. The skeleton a reach
/// on CMU-style files solves, from a BVH.
pub fn bvh_motion_hinged(path: &str, options: &LoadOptions) -> Result<(Skeleton, Motion), String> {
    use bevy_acclaim_ik::kinematics::HumanJoint;
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let mut bvh = parse_bvh(&bytes).map_err(|e| format!("{path}: {e}"))?;
    let per = bvh.channels_per_frame;
    let frames = bvh.values.len().checked_div(per).unwrap_or(0);
    let mut keep = vec![true; per];
    let mut column = 0;
    for joint in bvh.joints.iter_mut() {
        let n = joint.channels.len();
        let range = |k: usize| {
            let v = (0..frames).map(|f| bvh.values[f * per + column + k]);
            v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min)
        };
        let rotation = |k: usize| joint.channels[k].channel().translation_axis().is_none();
        // (A position channel that always reads its offset moves nothing.)
        let moves = |k: usize| match joint.channels[k].channel().translation_axis() {
            Some(axis) => (0..frames).any(|f| (bvh.values[f * per + column + k] - joint.offset[axis]).abs() > 1e-6),
            None => true,
        };
        let hinge = matches!(HumanJoint::from_name(&joint.name), Some(HumanJoint::Forearm(_)))
            .then(|| (0..n).filter(|&k| rotation(k)).max_by(|&a, &b| range(a).total_cmp(&range(b))))
            .flatten();
        let kept: Vec<bool> = (0..n).map(|k| hinge.map_or(moves(k), |h| k == h)).collect();
        keep[column..column + n].copy_from_slice(&kept);
        let mut k = 0;
        joint.channels.retain(|_| {
            k += 1;
            kept[k - 1]
        });
        column += n;
    }
    bvh.values = bvh.values.iter().enumerate().filter(|(i, _)| keep[i % per.max(1)]).map(|(_, &v)| v).collect();
    bvh.channels_per_frame = keep.iter().filter(|&&k| k).count();
    let skeleton = skeleton_from_bvh(&bvh, options).map_err(|e| format!("{path}: {e}"))?;
    Ok((skeleton, motion_from_bvh(&bvh, options)))
}

/// A BVH skeleton and frame `frame` of its motion, with the factor from its angle unit
/// (degrees) to radians.
pub fn bvh_frame(path: &str, frame: usize, options: &LoadOptions) -> Result<(Skeleton, Vec<f64>, f64), String> {
    let (skeleton, motion) = bvh_motion(path, options)?;
    if frame >= motion.frame_count() {
        return Err(format!("--frame {frame} but the motion has {} frames", motion.frame_count()));
    }
    Ok((skeleton, motion.frame(frame).to_vec(), 1f64.to_radians()))
}

/// How a poses file names channels: as an AMC does (`rx`) or as a BVH does (`Xrotation`).
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum ChannelNames {
    /// `tx` … `rz`, `l`.
    Amc,
    /// `Xposition` … `Zrotation`.
    Bvh,
}

impl ChannelNames {
    fn name(self, c: Channel) -> &'static str {
        match (self, c) {
            (Self::Amc, c) => c.name(),
            (Self::Bvh, Channel::Tx) => "Xposition",
            (Self::Bvh, Channel::Ty) => "Yposition",
            (Self::Bvh, Channel::Tz) => "Zposition",
            (Self::Bvh, Channel::Rx) => "Xrotation",
            (Self::Bvh, Channel::Ry) => "Yrotation",
            (Self::Bvh, Channel::Rz) => "Zrotation",
            (Self::Bvh, c) => c.name(),
        }
    }
}

/// A poses file: `id`, then a `bone:channel` column per dof, values as the file holds them
/// (an AMC line's angle unit and unscaled lengths; for a BVH, degrees, and a position
/// channel's whole value, its `OFFSET` with it).
pub struct PoseFile {
    out: std::io::BufWriter<std::fs::File>,
    path: String,
    to_file: Vec<f64>,
    rest: Vec<f64>,
}

impl PoseFile {
    /// Creates `path` with its header, for `skeleton` with angles in units of `angle`
    /// radians and lengths scaled by `scale`, channels named as `names` says.
    pub fn create(
        path: &str,
        skeleton: &Skeleton,
        angle: f64,
        scale: f64,
        names: ChannelNames,
    ) -> Result<Self, String> {
        let file = std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?;
        let mut out = std::io::BufWriter::new(file);
        let header: Vec<String> = skeleton
            .bones()
            .iter()
            .flat_map(|b| b.dofs.iter().map(move |c| format!("{}:{}", b.name, names.name(*c))))
            .collect();
        writeln!(out, "id,{}", header.join(",")).map_err(|e| format!("{path}: {e}"))?;
        let dofs = || skeleton.bones().iter().flat_map(|b| b.dofs.iter().map(move |c| (b, *c)));
        let to_file =
            dofs().map(|(_, c)| if c.rotation_axis().is_some() { 1.0 / angle } else { 1.0 / scale }).collect();
        let rest = dofs()
            .map(|(b, c)| match (names, c.translation_axis()) {
                (ChannelNames::Bvh, Some(axis)) => b.offset[axis] / scale,
                _ => 0.0,
            })
            .collect();
        Ok(Self { out, path: path.into(), to_file, rest })
    }

    /// Writes pose `pose` as row `id`.
    pub fn write(&mut self, id: usize, pose: &[f64]) -> Result<(), String> {
        let values: Vec<String> =
            pose.iter().zip(&self.to_file).zip(&self.rest).map(|((v, k), r)| format!("{}", v * k + r)).collect();
        writeln!(self.out, "{id},{}", values.join(",")).map_err(|e| format!("{}: {e}", self.path))
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<(), String> {
        self.out.flush().map_err(|e| format!("{}: {e}", self.path))
    }
}
