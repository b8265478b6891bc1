//! One iteration's step: the error, the limits' clamping loop, the four step methods,
//! and the push away from obstacles.

use super::*;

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

    /// Eigen-decomposes JJᵀ into `eig_values` (σ²) and `eig_vectors` (U, column-major).
    pub(super) fn decompose(&mut self) {
        let n = self.dofs.len();
        let blocks = self.err.len();
        let m = 3 * blocks;
        if blocks == 1 {
            let mut jjt = Matrix3::zeros();
            for j in &self.jac[..n] {
                let v = nalgebra::Vector3::new(j.x, j.y, j.z);
                jjt += v * v.transpose();
            }
            let eig = jjt.symmetric_eigen();
            for i in 0..3 {
                self.eig_values[i] = eig.eigenvalues[i].max(0.0);
                for r in 0..3 {
                    self.eig_vectors[i * 3 + r] = eig.eigenvectors[(r, i)];
                }
            }
            return;
        }
        // Stacked goals: the general symmetric eigen (allocates its result).
        let mut jjt = DMatrix::<f64>::zeros(m, m);
        for a in 0..blocks {
            for b in a..blocks {
                let mut s = [[0.0; 3]; 3];
                for k in 0..n {
                    let (x, y) = (self.jac[a * n + k], self.jac[b * n + k]);
                    for (r, xr) in x.to_array().iter().enumerate() {
                        for (c, yc) in y.to_array().iter().enumerate() {
                            s[r][c] += xr * yc;
                        }
                    }
                }
                for r in 0..3 {
                    for c in 0..3 {
                        jjt[(3 * a + r, 3 * b + c)] = s[r][c];
                        jjt[(3 * b + c, 3 * a + r)] = s[r][c];
                    }
                }
            }
        }
        let eig = jjt.symmetric_eigen();
        for i in 0..m {
            self.eig_values[i] = eig.eigenvalues[i].max(0.0);
            for r in 0..m {
                self.eig_vectors[i * m + r] = eig.eigenvectors[(r, i)];
            }
        }
    }

    /// `jtu = Jᵀ·u_i`; returns `u_iᵀ·residual`.
    pub(super) fn project(&mut self, i: usize) -> f64 {
        let n = self.dofs.len();
        let blocks = self.err.len();
        let m = 3 * blocks;
        let u = &self.eig_vectors[i * m..(i + 1) * m];
        let mut ue = 0.0;
        for b in 0..blocks {
            let ub = DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]);
            ue += ub.dot(self.residual[b]);
        }
        for k in 0..n {
            let mut s = 0.0;
            for b in 0..blocks {
                let j = self.jac[b * n + k];
                s += j.x * u[3 * b] + j.y * u[3 * b + 1] + j.z * u[3 * b + 2];
            }
            self.jtu[k] = s;
        }
        ue
    }

    /// Free-dof step for the current residual into `delta`.
    pub(super) fn compute_step(&mut self, method: &IkMethod) {
        let n = self.dofs.len();
        let blocks = self.err.len();
        let m = 3 * blocks;
        self.delta.iter_mut().for_each(|d| *d = 0.0);
        if let IkMethod::Transpose = method {
            // g = Jᵀe, then α = ⟨e, Jg⟩ / ⟨Jg, Jg⟩.
            for k in 0..n {
                self.delta[k] = (0..blocks).map(|b| self.jac[b * n + k].dot(self.residual[b])).sum();
            }
            let (mut num, mut den) = (0.0, 0.0);
            for b in 0..blocks {
                let jg: DVec3 = (0..n).map(|k| self.jac[b * n + k] * self.delta[k]).sum();
                num += self.residual[b].dot(jg);
                den += jg.length_squared();
            }
            let alpha = if den > 0.0 { num / den } else { 0.0 };
            self.delta.iter_mut().for_each(|d| *d *= alpha);
            return;
        }
        if let IkMethod::DampedLeastSquares { damping, adaptive: false } = *method
            && blocks == 1
        {
            // w = (JJᵀ + λ²I)⁻¹ e by Cholesky: no eigen needed.
            let l = damping * self.reach;
            let mut a = Matrix3::identity() * (l * l);
            for j in &self.jac[..n] {
                let v = nalgebra::Vector3::new(j.x, j.y, j.z);
                a += v * v.transpose();
            }
            let e = self.residual[0];
            let w = a.cholesky().map(|c| c.solve(&nalgebra::Vector3::new(e.x, e.y, e.z)));
            if let Some(w) = w {
                let w = DVec3::new(w.x, w.y, w.z);
                for k in 0..n {
                    self.delta[k] = self.jac[k].dot(w);
                }
            }
            return;
        }
        self.decompose();
        let largest = self.eig_values[..m].iter().fold(0.0f64, |a, b| a.max(*b)).sqrt();
        let smallest = self.eig_values[..m].iter().fold(f64::INFINITY, |a, b| a.min(*b)).sqrt();
        // Column norms per goal block, for SDLS.
        if let IkMethod::SelectivelyDamped { .. } = method {
            for k in 0..n {
                self.col_norms[k] = (0..blocks).map(|b| self.jac[b * n + k].length()).sum();
            }
        }
        if let IkMethod::SelectivelyDamped { max_angle } = *method {
            for i in 0..m {
                let s2 = self.eig_values[i];
                let sigma = s2.sqrt();
                if sigma <= 1e-12 * largest.max(1e-300) {
                    continue;
                }
                let ue = self.project(i);
                // v_i = Jᵀu_i / σ_i.
                let u = &self.eig_vectors[i * m..(i + 1) * m];
                let big_n: f64 = (0..blocks).map(|b| DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]).length()).sum();
                let big_m: f64 = (0..n).map(|k| (self.jtu[k] / sigma).abs() * self.col_norms[k]).sum::<f64>() / sigma;
                let gamma = max_angle * if big_m > 0.0 { (big_n / big_m).min(1.0) } else { 1.0 };
                let f = ue / s2;
                let largest_phi = (0..n).fold(0.0f64, |a, k| a.max((f * self.jtu[k]).abs()));
                let scale = if largest_phi > gamma { gamma / largest_phi } else { 1.0 };
                for k in 0..n {
                    self.delta[k] += f * scale * self.jtu[k];
                }
            }
        } else {
            // Δθ = Jᵀ·w with w = Σ u_i (u_iᵀe) / f(σ_i²): one pass over J.
            let l2 = match *method {
                IkMethod::DampedLeastSquares { damping, adaptive } => {
                    let l = damping * self.reach;
                    let eps = 2.0 * l;
                    if !adaptive {
                        l * l
                    } else if smallest < eps {
                        (1.0 - (smallest / eps).powi(2)) * l * l
                    } else {
                        0.0
                    }
                }
                _ => 0.0,
            };
            let threshold = match *method {
                IkMethod::PseudoInverse { threshold } => threshold,
                _ => 0.0,
            };
            self.w[..m].iter_mut().for_each(|x| *x = 0.0);
            for i in 0..m {
                let s2 = self.eig_values[i];
                let sigma = s2.sqrt();
                if sigma <= threshold || sigma <= 1e-12 * largest.max(1e-300) {
                    continue;
                }
                let u = &self.eig_vectors[i * m..(i + 1) * m];
                let ue: f64 =
                    (0..blocks).map(|b| DVec3::new(u[3 * b], u[3 * b + 1], u[3 * b + 2]).dot(self.residual[b])).sum();
                let f = ue / (s2 + l2);
                for (w, u) in self.w[..m].iter_mut().zip(u) {
                    *w += f * u;
                }
            }
            for k in 0..n {
                let mut s = 0.0;
                for b in 0..blocks {
                    s += self.jac[b * n + k].dot(DVec3::new(self.w[3 * b], self.w[3 * b + 1], self.w[3 * b + 2]));
                }
                self.delta[k] = s;
            }
        }
        if let IkMethod::SelectivelyDamped { max_angle } = method {
            limit_step(&mut self.delta, *max_angle);
        }
        if self.delta.iter().any(|d| !d.is_finite()) {
            self.delta.iter_mut().for_each(|d| *d = 0.0);
        }
    }

    /// Smallest signed clearance between moved bones and obstacles; with
    /// `collect`, also records every contact closer than `margin`.
    pub(super) fn clearance(&mut self, obstacles: &[Obstacle], margin: f64, collect: bool) -> f64 {
        if collect {
            self.near.clear();
        }
        let mut min = f64::INFINITY;
        for o in obstacles {
            let r = o.bounding_radius();
            for &q in &self.moved {
                let (a, b) = (self.world[q].start, self.world[q].end);
                // Cheap cull: the segment's distance to the bounding sphere.
                let d = b - a;
                let t = ((o.center - a).dot(d) / d.length_squared().max(1e-300)).clamp(0.0, 1.0);
                let far = (a + d * t - o.center).length() - r;
                if far > margin {
                    min = min.min(far);
                    continue;
                }
                let contact = o.segment_contact(a, b);
                min = min.min(contact.distance);
                if collect && contact.distance < margin {
                    self.near.push(Near { bone: q, contact });
                }
            }
        }
        min
    }

    /// Deflects `delta` so no near contact closes more than half its gap
    /// (an inequality task above the goal), then re-applies the limits.
    pub(super) fn avoid(&mut self, skeleton: &Skeleton, pose: &[f64], settings: &IkSettings) {
        let n = self.dofs.len();
        if self.near.is_empty() {
            return;
        }
        self.rows.clear();
        self.rhs.clear();
        for c in &self.near {
            for k in 0..n {
                let moves = Chain::moves(skeleton, &self.dofs[k], c.bone);
                let v = if moves {
                    c.contact.normal.dot(self.axes[k].cross(c.contact.point - self.joints[k]))
                } else {
                    0.0
                };
                self.rows.push(v);
            }
            self.rhs.push(-0.5 * c.contact.distance);
        }
        for _ in 0..10 {
            let mut worst = 0.0f64;
            for (row, rhs) in self.rows.chunks_exact(n).zip(&self.rhs) {
                let dot: f64 = row.iter().zip(&self.delta).map(|(a, d)| a * d).sum();
                let norm2: f64 = row.iter().map(|a| a * a).sum();
                if dot < *rhs && norm2 > 1e-300 {
                    worst = worst.max(rhs - dot);
                    let f = (rhs - dot) / norm2;
                    self.delta.iter_mut().zip(row).for_each(|(d, a)| *d += f * a);
                }
            }
            if settings.respect_limits {
                for k in 0..n {
                    let theta = pose[self.dofs[k].index];
                    self.delta[k] = self.limits[k].clamp(theta + self.delta[k]) - theta;
                }
            }
            if worst < 1e-12 {
                break;
            }
        }
    }
}

/// Scales `delta` so no entry exceeds `max` in size.
pub(super) fn limit_step(delta: &mut [f64], max: f64) {
    let largest = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    if largest > max {
        let s = max / largest;
        delta.iter_mut().for_each(|d| *d *= s);
    }
}
