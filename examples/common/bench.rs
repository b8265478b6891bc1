//! What the bench examples share: the targets file, the frame to start from, the poses
//! file and the median.

#![allow(dead_code)]

use bevy_acclaim_ik::acclaim::{motion_from_amc, parse_amc, parse_asf, skeleton_from_asf};
use bevy_acclaim_ik::kinematics::{LoadOptions, Skeleton};
use glam::DVec3;
use std::io::Write;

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

/// An ASF skeleton and frame `frame` of its AMC motion, with the factor from the AMC's
/// angle unit to radians.
pub fn asf_frame(
    asf: &str,
    amc: &str,
    frame: usize,
    options: &LoadOptions,
) -> Result<(Skeleton, Vec<f64>, f64), String> {
    let read = |p: &str| std::fs::read(p).map_err(|e| format!("{p}: {e}"));
    let parsed = parse_asf(&read(asf)?).map_err(|e| format!("{asf}: {e}"))?;
    let motion = parse_amc(&read(amc)?, &parsed).map_err(|e| format!("{amc}: {e}"))?;
    let skeleton = skeleton_from_asf(&parsed, options).map_err(|e| format!("{asf}: {e}"))?;
    let motion = motion_from_amc(&motion, &skeleton, options);
    if frame >= motion.frame_count() {
        return Err(format!("--frame {frame} but the motion has {} frames", motion.frame_count()));
    }
    Ok((skeleton, motion.frame(frame).to_vec(), parsed.units.angle.to_radians()))
}

/// A poses file: `id`, then a `bone:channel` column per dof, values as an AMC line holds
/// them (angles in the file's unit, lengths unscaled).
pub struct PoseFile {
    out: std::io::BufWriter<std::fs::File>,
    path: String,
    to_file: Vec<f64>,
}

impl PoseFile {
    /// Creates `path` with its header, for `skeleton` with angles in units of `angle`
    /// radians and lengths scaled by `scale`.
    pub fn create(path: &str, skeleton: &Skeleton, angle: f64, scale: f64) -> Result<Self, String> {
        let file = std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?;
        let mut out = std::io::BufWriter::new(file);
        let names: Vec<String> = skeleton
            .bones()
            .iter()
            .flat_map(|b| b.dofs.iter().map(move |c| format!("{}:{}", b.name, c.name())))
            .collect();
        writeln!(out, "id,{}", names.join(",")).map_err(|e| format!("{path}: {e}"))?;
        let to_file = skeleton
            .bones()
            .iter()
            .flat_map(|b| b.dofs.iter().map(|c| if c.rotation_axis().is_some() { 1.0 / angle } else { 1.0 / scale }))
            .collect();
        Ok(Self { out, path: path.into(), to_file })
    }

    /// Writes pose `pose` as row `id`.
    pub fn write(&mut self, id: usize, pose: &[f64]) -> Result<(), String> {
        let values: Vec<String> = pose.iter().zip(&self.to_file).map(|(v, k)| format!("{}", v * k)).collect();
        writeln!(self.out, "{id},{}", values.join(",")).map_err(|e| format!("{}: {e}", self.path))
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<(), String> {
        self.out.flush().map_err(|e| format!("{}: {e}", self.path))
    }
}
