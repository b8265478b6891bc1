//! One iteration's step: the clamped error, the limits' clamping loop, and the method.

use super::state::{IkSolver, ball_rotation};
use crate::kinematics::ik::settings::{IkMethod, IkSettings};
use glam::DVec3;

use crate::kinematics::ik::PULL_STEP;
use crate::kinematics::ik::step::{self, Jacobian};

impl IkSolver {
    /// Error per block, each position error clamped to `clamp_len` (Buss's target clamping).
    pub(super) fn clamped_error(&mut self, clamp_len: f64) {
        let mut b = 0;
        for e in &self.plan.effectors {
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
    pub(super) fn step_with_limits(&mut self, settings: &IkSettings) {
        let n = self.plan.dofs.len();
        self.pinned.fill(false);
        self.pinned_delta.fill(0.0);
        // `J̃ = J·S` once per step: a pinned dof's column leaves both.
        for (cols, scaled) in self.jac.chunks_exact(n).zip(self.jac_scaled.chunks_exact_mut(n)) {
            for ((c, t), s) in cols.iter().zip(scaled.iter_mut()).zip(&self.scale) {
                *t = *c * *s;
            }
        }
        let clamping = settings.respect_limits && settings.clamping_loop;
        let passes = if clamping { n + 1 } else { 1 };
        for _ in 0..passes {
            self.compute_step(&settings.method);
            if !clamping || !self.pin_crossing() {
                break;
            }
        }
        for ((d, p), moved) in self.delta.iter_mut().zip(&self.pinned).zip(&self.pinned_delta) {
            if *p {
                *d = *moved;
            }
        }
    }

    /// Pins each free dof whose step would cross its limit: it moves to the limit, its
    /// columns leave the Jacobian (and its pull the step), and the residual takes what its
    /// move does. Whether any was pinned.
    fn pin_crossing(&mut self) -> bool {
        let n = self.plan.dofs.len();
        // (`saved` holds the pose's chain values while the step is made.)
        let Self { saved, plan, delta, pinned, pinned_delta, pull, jac, jac_scaled, residual, .. } = self;
        let limits = &plan.limits;
        let mut pinned_any = false;
        let free =
            pinned[..n].iter_mut().zip(&mut pinned_delta[..n]).zip(&saved[..n]).zip(&delta[..n]).zip(&limits[..n]);
        for (k, ((((pinned, pinned_delta), &theta), &d), l)) in free.enumerate() {
            if *pinned {
                continue;
            }
            let v = theta + d;
            if (v > l.max && d > 0.0) || (v < l.min && d < 0.0) {
                let moved = l.clamp(v) - theta;
                *pinned = true;
                *pinned_delta = moved;
                pull[k] = 0.0;
                for (b, r) in residual.iter_mut().enumerate() {
                    *r -= jac[b * n + k] * moved;
                    jac[b * n + k] = DVec3::ZERO;
                    jac_scaled[b * n + k] = DVec3::ZERO;
                }
                pinned_any = true;
            }
        }
        pinned_any
    }

    /// Free-dof step for the current residual into `delta`, by the method's own function,
    /// in coordinates scaled by `1 − stiffness` (so `J̃ = J·S` and `Δθ = S·Δφ`).
    ///
    /// With a pull `z` towards the preferred pose (see [`IkSolver::set_pull`]), the method
    /// solves for what `z` leaves of the task: `Δφ = z + step(J̃, e − J̃z)`, which for the
    /// pseudo-inverse is `J̃⁺e + (I − J̃⁺J̃)z`, and for DLS the damped form of it.
    /// `jac_scaled` holds `J̃` (see [`IkSolver::step_with_limits`]).
    fn compute_step(&mut self, method: &IkMethod) {
        let n = self.plan.dofs.len();
        let j = Jacobian { n, blocks: self.err.len(), cols: &self.jac_scaled };
        // (A pinned dof's pull is already 0.)
        let pulling = self.pulling;
        if pulling {
            j.times(&self.pull, &mut self.pull_task);
            for (t, r) in self.pull_task.iter_mut().zip(&self.residual) {
                *t = *r - *t;
            }
        }
        let e = if pulling { &self.pull_task[..] } else { &self.residual[..] };
        let (scratch, delta) = (&mut self.scratch, &mut self.delta[..]);
        match *method {
            IkMethod::Transpose => step::transpose(&j, e, delta),
            IkMethod::DampedLeastSquares { damping, adaptive } => {
                step::damped_least_squares(&j, e, damping * self.reach * self.damping_boost, adaptive, scratch, delta)
            }
            IkMethod::PseudoInverse { threshold } => step::pseudo_inverse(&j, e, threshold, scratch, delta),
            IkMethod::SelectivelyDamped { max_angle } => step::selectively_damped(&j, e, max_angle, scratch, delta),
        }
        let mut finite = true;
        for ((d, z), s) in delta.iter_mut().zip(&self.pull).zip(&self.scale) {
            let z = if pulling { *z } else { 0.0 };
            *d = (*d + z) * s;
            finite &= d.is_finite();
        }
        if !finite {
            delta.fill(0.0);
        }
    }

    /// Sets the pull `z = pull·S⁻¹·(preferred − θ)` for this iteration, its length at most
    /// [`PULL_STEP`]; with `each_dof` (a polish, at the goal), what it asks of each dof,
    /// `S·z`, is capped at [`PULL_STEP`] instead, so a dof far from its preferred value (an
    /// arm the reach needs) does not hold back the others. (The task's part of the step may
    /// move the dofs that keep the goal further.)
    pub(super) fn set_pull(&mut self, pose: &[f64], pull: f64, each_dof: bool) {
        self.pulling = pull > 0.0;
        if !self.pulling {
            return;
        }
        self.preference_offsets(pose);
        for k in 0..self.plan.dofs.len() {
            let s = self.scale[k];
            let gap = pull * self.offsets[k];
            let gap = if each_dof { gap.clamp(-PULL_STEP, PULL_STEP) } else { gap };
            self.pull[k] = if s > 0.0 { gap / s } else { 0.0 };
        }
        self.leave_swivel();
        let norm = self.pull.iter().map(|z| z * z).sum::<f64>().sqrt();
        if norm > PULL_STEP && !each_dof {
            self.pull.iter_mut().for_each(|z| *z *= PULL_STEP / norm);
        }
        if !norm.is_finite() {
            self.pulling = false;
        }
    }

    /// With the arm's swivel on, takes out of the pull its part along the arm's turn about
    /// its shoulder–tip line (in the scaled coordinates the pull lives in): the reach leaves
    /// that turn free, the swivel sets it, and the animation's elbow would turn it back.
    fn leave_swivel(&mut self) {
        let Some(arm) = self.swivel_arm else { return };
        let mut cols = [0; 3];
        for (c, i) in cols.iter_mut().zip(arm.dofs) {
            let Some(k) = self.plan.dofs.iter().position(|d| d.index == i) else { return };
            *c = k;
        }
        // (A ball joint turned as one rotation pulls by a rotation vector, not by its angles.)
        if self.plan.balls.iter().any(|b| b.turning && cols.contains(&b.first)) {
            return;
        }
        let tip = self.world[self.plan.effectors[0].bone].end;
        let Some(rates) = arm.turn_rates(&self.world, cols.map(|c| self.axes[c]), tip) else { return };
        // The turn in scaled coordinates: `Δθ = S·z`, so `z = S⁻¹·rates`.
        let mut dir = [0.0; 3];
        for ((d, &c), r) in dir.iter_mut().zip(&cols).zip(rates) {
            if self.scale[c] > 0.0 {
                *d = r / self.scale[c];
            }
        }
        let length2: f64 = dir.iter().map(|d| d * d).sum();
        if !(length2 > 1e-24 && length2.is_finite()) {
            return;
        }
        let along: f64 = dir.iter().zip(&cols).map(|(d, &c)| d * self.pull[c]).sum();
        for (d, &c) in dir.iter().zip(&cols) {
            self.pull[c] -= along / length2 * d;
        }
    }

    /// `preferred − θ` of each dof into `offsets`; a ball joint turned as one rotation this
    /// iteration has the rotation vector from its pose to its preferred one, in its own frame
    /// (`log(M⁻¹·M_preferred)`, the short way round), the coordinates its steps are taken in.
    fn preference_offsets(&mut self, pose: &[f64]) {
        self.offsets.clear();
        self.offsets.extend(self.plan.dofs.iter().zip(&self.preferred).map(|(d, p)| p - pose[d.index]));
        for b in self.plan.balls.iter().filter(|b| b.turning) {
            let (k, i) = (b.first, self.plan.dofs[b.first].index);
            let current = ball_rotation([pose[i], pose[i + 1], pose[i + 2]]);
            let preferred = ball_rotation([self.preferred[k], self.preferred[k + 1], self.preferred[k + 2]]);
            let mut turn = current.inverse() * preferred;
            if turn.w < 0.0 {
                turn = -turn;
            }
            let v = turn.to_scaled_axis();
            self.offsets[k..k + 3].copy_from_slice(&v.to_array());
        }
    }

    /// `Σ ((θ − preferred)/s)²` over the dofs that can move: how far the pose is from the
    /// preferred one, stiff dofs counting more.
    pub(super) fn preference_gap(&mut self, pose: &[f64]) -> f64 {
        self.preference_offsets(pose);
        let mut g = 0.0;
        for (o, s) in self.offsets.iter().zip(&self.scale) {
            if *s > 0.0 {
                g += (o / s).powi(2);
            }
        }
        g
    }
}
