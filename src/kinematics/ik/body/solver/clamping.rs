//! Limits and cones: the clamping loop around each ranked step, which holds a dof whose
//! step crosses its limit (or a ball joint leaving its cone) there, and the pose's clamp.

use super::state::BodySolver;
use crate::kinematics::ik::body::Body;
use crate::kinematics::ik::settings::IkSettings;
use glam::DQuat;

/// Halvings that find where a step leaves a ball joint's cone.
const CONE_BISECTIONS: u32 = 8;

impl BodySolver {
    /// Clamps the body's dofs into their limits and cones.
    pub(super) fn clamp(&self, body: &Body, pose: &mut [f64]) {
        for (d, l) in body.dofs.iter().zip(&body.limits) {
            pose[d.index] = l.clamp(pose[d.index]);
        }
        for &(rx, cone) in &body.cones {
            cone.clamp_angles(&mut pose[rx..rx + 3]);
        }
    }

    /// The ranked step into `delta`, with the clamping loop: a dof whose step would cross
    /// its limit moves to it, leaves every rank's Jacobian, and the step is solved again.
    pub(super) fn step(&mut self, body: &Body, settings: &IkSettings, lambda: f64, clamp_len: f64, top: usize) {
        let n = body.dofs.len();
        self.fixed.fill(false);
        self.fixed_delta.fill(0.0);
        self.lay_out_ranks(body, clamp_len, top);
        let clamping = settings.respect_limits && settings.clamping_loop;
        let mut reuse_pins = false;
        for _ in 0..if clamping { n + 1 } else { 1 } {
            self.ranked_step(n, lambda, reuse_pins);
            if !clamping {
                break;
            }
            let Some(pins_touched) = self.fix_crossing(body) else { break };
            // Dofs the pins do not use leave the pins' rank as it was.
            reuse_pins = !pins_touched;
        }
        for k in 0..n {
            if self.fixed[k] {
                self.delta[k] = self.fixed_delta[k];
            }
        }
        // The largest step: `max_angle_step` radians, or that many reaches of translation.
        let largest = (0..n)
            .map(|k| self.delta[k].abs() / if body.dofs[k].translation.is_some() { body.reach } else { 1.0 })
            .fold(0.0f64, f64::max);
        if largest > settings.max_angle_step {
            let s = settings.max_angle_step / largest;
            self.delta.iter_mut().for_each(|d| *d *= s);
        }
        if self.delta.iter().any(|d| !d.is_finite()) {
            self.delta.fill(0.0);
        }
    }

    /// Fixes each free dof whose step crosses its limit at the limit, and each ball joint
    /// whose step leaves its cone at the cone's edge. `None` if none did, else whether any of
    /// them has a column in the pins' rank.
    fn fix_crossing(&mut self, body: &Body) -> Option<bool> {
        let n = body.dofs.len();
        let pin_rows = &self.scaled[..self.ranks[1].min(self.ranks[self.ranks.len() - 1]) * n];
        let mut any = None;
        for (k, l) in body.limits.iter().enumerate() {
            let (theta, d) = (self.saved[k], self.delta[k]);
            let v = theta + d;
            if !self.fixed[k] && ((v > l.max && d > 0.0) || (v < l.min && d < 0.0)) {
                self.fixed[k] = true;
                self.fixed_delta[k] = l.clamp(v) - theta;
                let touched = pin_rows.chunks_exact(n).any(|row| row[k] != 0.0);
                any = Some(any.unwrap_or(false) || touched);
            }
        }
        // A ball joint whose step leaves its cone moves along the step to the cone's edge and
        // is held there, its three dofs out of the Jacobian, as a dof at its limit.
        for &(rx, cone) in &body.cones {
            let k = self.column[rx] as usize;
            if self.fixed[k..k + 3].iter().any(|f| *f) {
                continue;
            }
            let inside = |t: f64| {
                let [x, y, z]: [f64; 3] = std::array::from_fn(|i| self.saved[k + i] + t * self.delta[k + i]);
                cone.contains(DQuat::from_euler(glam::EulerRot::ZYX, z, y, x))
            };
            if !inside(1.0) {
                // The last fraction of the step inside (bisection; 0 for a joint at the edge).
                let (mut lo, mut hi) = (0.0, 1.0);
                if inside(0.0) {
                    for _ in 0..CONE_BISECTIONS {
                        let mid = 0.5 * (lo + hi);
                        if inside(mid) { lo = mid } else { hi = mid }
                    }
                }
                for i in 0..3 {
                    self.fixed[k + i] = true;
                    self.fixed_delta[k + i] = lo * self.delta[k + i];
                }
                let touched = pin_rows.chunks_exact(n).any(|row| row[k..k + 3].iter().any(|c| *c != 0.0));
                any = Some(any.unwrap_or(false) || touched);
            }
        }
        any
    }
}
