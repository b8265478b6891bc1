//! Motions: frames of dof values (a pose is one frame, a `[f64]` in the skeleton's dof
//! order: radians for rotations, scaled units for translations).

use super::channel::AxisOrder;
use super::rotation::{euler, euler_angles};
use super::skeleton::Skeleton;
use glam::DQuat;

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
    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frame_numbers.len()
    }

    /// Values of frame index `f`.
    ///
    /// # Panics
    /// If `f` is not below [`Motion::frame_count`] (an AMC may hold no frame at all);
    /// [`Motion::get`] returns `None` instead.
    pub fn frame(&self, f: usize) -> &[f64] {
        self.get(f).unwrap_or_else(|| panic!("frame {f} of a motion with {} frames", self.frame_count()))
    }

    /// Values of frame index `f`, if the motion has it.
    pub fn get(&self, f: usize) -> Option<&[f64]> {
        (f < self.frame_count()).then(|| &self.values[f * self.dofs_per_frame..(f + 1) * self.dofs_per_frame])
    }

    /// Duration in seconds (the time of the last frame).
    pub fn duration(&self) -> f64 {
        self.frame_count().saturating_sub(1) as f64 / self.frame_rate
    }

    /// Frame position (fractional index) at `time` seconds; wraps when `looping`,
    /// else holds the ends.
    pub fn frame_at(&self, time: f64, looping: bool) -> f64 {
        let last = self.frame_count().saturating_sub(1) as f64;
        if last <= 0.0 || !time.is_finite() {
            return 0.0;
        }
        let f = time * self.frame_rate;
        if looping { f.rem_euclid(last) } else { f.clamp(0.0, last) }
    }

    /// Writes the pose at fractional frame `frame` into `out`: each bone with three
    /// rotational dofs is slerped between the two frames and turned back into its
    /// own Euler order; other values are interpolated linearly.
    pub fn sample(&self, skeleton: &Skeleton, frame: f64, out: &mut [f64]) {
        let count = self.frame_count();
        if count == 0 || out.len() != self.dofs_per_frame {
            return;
        }
        let f0 = (frame.floor().max(0.0) as usize).min(count - 1);
        let f1 = (f0 + 1).min(count - 1);
        let t = (frame - f0 as f64).clamp(0.0, 1.0);
        let (a, b) = (self.frame(f0), self.frame(f1));
        for (o, (x, y)) in out.iter_mut().zip(a.iter().zip(b)) {
            *o = x + (y - x) * t;
        }
        if t == 0.0 || f0 == f1 {
            return;
        }
        for bone in skeleton.bones() {
            let mut slots = [0usize; 3];
            let mut axes = [0usize; 3];
            let mut r = 0;
            for (k, c) in bone.dofs.iter().enumerate() {
                if let Some(axis) = c.rotation_axis() {
                    if r < 3 {
                        slots[r] = bone.dof_offset + k;
                        axes[r] = axis;
                    }
                    r += 1;
                }
            }
            if r != 3 {
                continue;
            }
            let order = AxisOrder(axes);
            let qa = DQuat::from_mat3(&euler(order, slots.map(|i| a[i])));
            let mut qb = DQuat::from_mat3(&euler(order, slots.map(|i| b[i])));
            if qa.dot(qb) < 0.0 {
                qb = -qb;
            }
            let q = qa.slerp(qb, t);
            let angles = euler_angles(order, glam::DMat3::from_quat(q));
            // Both Euler solutions of the rotation, each wound to the nearest 2π
            // turn of the linear blend; keep the closer one.
            let pi = std::f64::consts::PI;
            let alt = [angles[0] + pi, pi - angles[1], angles[2] + pi];
            let wind = |cand: [f64; 3]| {
                let mut w = [0.0; 3];
                for j in 0..3 {
                    let lin = out[slots[j]];
                    w[j] = cand[j] + ((lin - cand[j]) / (2.0 * pi)).round() * 2.0 * pi;
                }
                let d: f64 = (0..3).map(|j| (w[j] - out[slots[j]]).powi(2)).sum();
                (w, d)
            };
            let (w0, d0) = wind(angles);
            let (w1, d1) = wind(alt);
            let best = if d1 < d0 { w1 } else { w0 };
            for j in 0..3 {
                out[slots[j]] = best[j];
            }
        }
    }
}
