//! Poses (one frame of dof values) and motions (many frames).

use super::skeleton::{LoadOptions, Skeleton};
use crate::acclaim::Amc;

/// One frame of dof values: radians for rotations, scaled units for translations.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pose {
    /// Values in the skeleton's dof order.
    pub values: Vec<f64>,
}

impl Pose {
    /// The all-zero pose of `skeleton`.
    pub fn rest(skeleton: &Skeleton) -> Self {
        Self { values: vec![0.0; skeleton.dof_count] }
    }

    /// Clamps every value into its limit.
    pub fn clamp_to_limits(&mut self, skeleton: &Skeleton) {
        for (v, l) in self.values.iter_mut().zip(skeleton.limits()) {
            *v = l.clamp(*v);
        }
    }

    /// Whether every value is inside its limit, with slack `eps`.
    pub fn within_limits(&self, skeleton: &Skeleton, eps: f64) -> bool {
        self.values.iter().zip(skeleton.limits()).all(|(v, l)| *v >= l.min - eps && *v <= l.max + eps)
    }
}

/// A motion: frames of dof values, flat and frame-major, in model units.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// All values; frame `f` is `values[f * dofs_per_frame..][..dofs_per_frame]`.
    pub values: Vec<f64>,
    /// Dofs in a frame (the skeleton's `dof_count`).
    pub dofs_per_frame: usize,
    /// Frame numbers as written in the file.
    pub frame_numbers: Vec<i64>,
    /// Frames per second.
    pub frame_rate: f64,
}

impl Motion {
    /// Converts parsed AMC values into model units for `skeleton`.
    ///
    /// `amc` must have been parsed against the ASF that built `skeleton`.
    pub fn from_amc(amc: &Amc, skeleton: &Skeleton, options: &LoadOptions) -> Self {
        let angle = amc.angle.to_radians();
        let factors: Vec<f64> = skeleton
            .bones
            .iter()
            .flat_map(|b| b.dofs.iter())
            .map(|c| if c.rotation_axis().is_some() { angle } else { options.scale })
            .collect();
        debug_assert_eq!(factors.len(), amc.channels_per_frame);
        let per = factors.len();
        let values = if per == 0 {
            Vec::new()
        } else {
            amc.values.chunks_exact(per).flat_map(|f| f.iter().zip(&factors).map(|(v, k)| v * k)).collect()
        };
        Self { values, dofs_per_frame: per, frame_numbers: amc.frame_numbers.clone(), frame_rate: options.frame_rate }
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frame_numbers.len()
    }

    /// Values of frame index `f`.
    pub fn frame(&self, f: usize) -> &[f64] {
        &self.values[f * self.dofs_per_frame..(f + 1) * self.dofs_per_frame]
    }

    /// Frame index `f` as a pose.
    pub fn pose(&self, f: usize) -> Pose {
        Pose { values: self.frame(f).to_vec() }
    }

    /// Duration in seconds (the time of the last frame).
    pub fn duration(&self) -> f64 {
        self.frame_count().saturating_sub(1) as f64 / self.frame_rate
    }
}
