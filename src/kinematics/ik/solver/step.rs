//! One iteration's step: the clamped error, the limits' clamping loop, and the method.

use super::*;
use crate::kinematics::ik::step::{self, Jacobian};

impl IkSolver {
    /// Error per block, each position error clamped to `clamp_len` (Buss's target clamping).
    pub(super) fn clamped_error(&mut self, clamp_len: f64) {
        let mut b = 0;
        for e in &self.effectors {
            let d = self.err[b];
            let max = clamp_len * e.target.weight;
            self.residual[b] = if d.length() > max { d * (max / d.length()) } else { d };
            b += 1;
            if e.target.orientation.is_some() {
                self.residual[b] = self.err[b];
                b += 1;
            }
        }
    }

    /// Step for the residual with the clamping loop: a dof that would cross its
    /// limit moves to it, leaves the Jacobian, and the rest re-solve.
    pub(super) fn step_with_limits(&mut self, pose: &[f64], settings: &IkSettings) {
        let n = self.dofs.len();
        self.pinned.iter_mut().for_each(|p| *p = false);
        self.pinned_delta.iter_mut().for_each(|p| *p = 0.0);
        let passes = if settings.respect_limits && settings.clamping_loop { n + 1 } else { 1 };
        for _ in 0..passes {
            self.compute_step(&settings.method);
            if !(settings.respect_limits && settings.clamping_loop) {
                break;
            }
            let mut pinned_any = false;
            for k in 0..n {
                if self.pinned[k] {
                    continue;
                }
                let (theta, d, l) = (pose[self.dofs[k].index], self.delta[k], self.limits[k]);
                let v = theta + d;
                if (v > l.max && d > 0.0) || (v < l.min && d < 0.0) {
                    let moved = l.clamp(v) - theta;
                    self.pinned[k] = true;
                    self.pinned_delta[k] = moved;
                    let blocks = self.err.len();
                    for b in 0..blocks {
                        self.residual[b] -= self.jac[b * n + k] * moved;
                        self.jac[b * n + k] = DVec3::ZERO;
                    }
                    pinned_any = true;
                }
            }
            if !pinned_any {
                break;
            }
        }
        for k in 0..n {
            if self.pinned[k] {
                self.delta[k] = self.pinned_delta[k];
            }
        }
    }

    /// Free-dof step for the current residual into `delta`, by the method's own function.
    pub(super) fn compute_step(&mut self, method: &IkMethod) {
        let j = Jacobian { n: self.dofs.len(), blocks: self.err.len(), cols: &self.jac };
        let (e, scratch, delta) = (&self.residual[..], &mut self.scratch, &mut self.delta[..]);
        match *method {
            IkMethod::Transpose => step::transpose(&j, e, delta),
            IkMethod::DampedLeastSquares { damping, adaptive } => {
                step::damped_least_squares(&j, e, damping * self.reach, adaptive, scratch, delta)
            }
            IkMethod::PseudoInverse { threshold } => step::pseudo_inverse(&j, e, threshold, scratch, delta),
            IkMethod::SelectivelyDamped { max_angle } => step::selectively_damped(&j, e, max_angle, scratch, delta),
        }
        if delta.iter().any(|d| !d.is_finite()) {
            delta.iter_mut().for_each(|d| *d = 0.0);
        }
    }
}
