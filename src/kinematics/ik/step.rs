//! The four step methods, one function each: a Jacobian and an error in, joint changes out.
//!
//! The Jacobian is stored by goal block: block `b` (3 rows: a position or a rotation goal)
//! has column `k` at `cols[b * n + k]`. None of these allocate for a single goal.

// Index loops read as the formulas do (J's column k of block b).
#![allow(clippy::needless_range_loop)]

use glam::DVec3;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// A Jacobian of `blocks` 3-row goal blocks and `n` dof columns (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct Jacobian<'a> {
    /// Number of dofs (columns).
    pub n: usize,
    /// Number of 3-row goal blocks.
    pub blocks: usize,
    /// `blocks * n` columns, block-major.
    pub cols: &'a [DVec3],
}

impl Jacobian<'_> {
    /// Column `k` of block `b`.
    #[inline]
    pub fn col(&self, b: usize, k: usize) -> DVec3 {
        self.cols[b * self.n + k]
    }

    /// `Jᵀ·w` for `w` given per block, into `out`.
    #[inline]
    pub fn transpose_times(&self, w: &[DVec3], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate().take(self.n) {
            *o = (0..self.blocks).map(|b| self.col(b, k).dot(w[b])).sum();
        }
    }

    /// `J·v` per block, into `out`.
    #[inline]
    pub fn times(&self, v: &[f64], out: &mut [DVec3]) {
        for (b, o) in out.iter_mut().enumerate().take(self.blocks) {
            let cols = &self.cols[b * self.n..(b + 1) * self.n];
            *o = cols.iter().zip(&v[..self.n]).map(|(c, v)| *c * *v).sum();
        }
    }
}

/// Reusable buffers for the eigen-decomposition of `JJᵀ`.
#[derive(Debug, Clone, Default)]
pub struct StepScratch {
    /// Eigenvalues σ² of `JJᵀ`.
    values: Vec<f64>,
    /// Eigenvectors U, column-major.
    vectors: Vec<f64>,
    /// Per-block combination `w`.
    w: Vec<DVec3>,
    /// `Jᵀu_i`.
    jtu: Vec<f64>,
    /// Column norms summed over blocks (SDLS's ρ).
    col_norms: Vec<f64>,
}

impl StepScratch {
    fn fit(&mut self, j: &Jacobian) {
        let m = 3 * j.blocks;
        self.values.resize(m, 0.0);
        self.vectors.resize(m * m, 0.0);
        self.w.resize(j.blocks, DVec3::ZERO);
        self.jtu.resize(j.n, 0.0);
        self.col_norms.resize(j.n, 0.0);
    }

    /// Eigen-decomposes `JJᵀ` into `values` (σ²) and `vectors` (U).
    fn decompose(&mut self, j: &Jacobian) {
        self.fit(j);
        let m = 3 * j.blocks;
        if j.blocks == 1 {
            let mut jjt = Matrix3::zeros();
            for c in &j.cols[..j.n] {
                let v = Vector3::new(c.x, c.y, c.z);
                jjt += v * v.transpose();
            }
            let eig = jjt.symmetric_eigen();
            for i in 0..3 {
                self.values[i] = eig.eigenvalues[i].max(0.0);
                for r in 0..3 {
                    self.vectors[i * 3 + r] = eig.eigenvectors[(r, i)];
                }
            }
            return;
        }
        // Stacked goals: the general symmetric eigen (allocates its result).
        let mut jjt = DMatrix::<f64>::zeros(m, m);
        for a in 0..j.blocks {
            for b in a..j.blocks {
                let mut s = [[0.0; 3]; 3];
                for k in 0..j.n {
                    let (x, y) = (j.col(a, k).to_array(), j.col(b, k).to_array());
                    for (r, xr) in x.iter().enumerate() {
                        for (c, yc) in y.iter().enumerate() {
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
            self.values[i] = eig.eigenvalues[i].max(0.0);
            for r in 0..m {
                self.vectors[i * m + r] = eig.eigenvectors[(r, i)];
            }
        }
    }

    /// Eigenvector `i` as blocks.
    fn u(&self, blocks: usize, i: usize, b: usize) -> DVec3 {
        let u = &self.vectors[i * 3 * blocks + 3 * b..];
        DVec3::new(u[0], u[1], u[2])
    }

    /// `Σ u_i (u_iᵀe) / (σ_i² + λ²)` over σ_i above `cut`, into `w`; then `delta = Jᵀw`.
    fn filtered(&mut self, j: &Jacobian, e: &[DVec3], lambda2: f64, cut: f64, delta: &mut [f64]) {
        let largest = self.values.iter().fold(0.0f64, |a, b| a.max(*b)).sqrt();
        self.w.iter_mut().for_each(|w| *w = DVec3::ZERO);
        for i in 0..3 * j.blocks {
            let s2 = self.values[i];
            if s2.sqrt() <= cut || negligible(s2, largest) {
                continue;
            }
            let ue: f64 = (0..j.blocks).map(|b| self.u(j.blocks, i, b).dot(e[b])).sum();
            let f = ue / (s2 + lambda2);
            for b in 0..j.blocks {
                let u = self.u(j.blocks, i, b);
                self.w[b] += u * f;
            }
        }
        j.transpose_times(&self.w, delta);
    }
}

/// Whether σ² is at the rounding level of `JJᵀ` (σ below 1e-7 of the largest `largest`):
/// its direction is numerical noise, and dividing by it would amplify that noise.
#[inline]
fn negligible(s2: f64, largest: f64) -> bool {
    s2 <= 1e-14 * largest * largest || s2 <= 1e-300
}

/// Jacobian transpose: `Δθ = α·Jᵀe` with Buss's `α = ⟨e, JJᵀe⟩ / ⟨JJᵀe, JJᵀe⟩`.
pub fn transpose(j: &Jacobian, e: &[DVec3], delta: &mut [f64]) {
    j.transpose_times(e, delta);
    let (mut num, mut den) = (0.0, 0.0);
    for b in 0..j.blocks {
        let jg: DVec3 = (0..j.n).map(|k| j.col(b, k) * delta[k]).sum();
        num += e[b].dot(jg);
        den += jg.length_squared();
    }
    let alpha = if den > 0.0 { num / den } else { 0.0 };
    delta[..j.n].iter_mut().for_each(|d| *d *= alpha);
}

/// Damped least squares: `Δθ = Jᵀ(JJᵀ + λ²I)⁻¹e`. With `adaptive`, `λ²` becomes
/// `(1 − (σ_min/2λ)²)·λ²` while the smallest singular value `σ_min` is below `2λ`, and 0 above.
pub fn damped_least_squares(
    j: &Jacobian,
    e: &[DVec3],
    lambda: f64,
    adaptive: bool,
    scratch: &mut StepScratch,
    delta: &mut [f64],
) {
    if !adaptive && j.blocks == 1 {
        // One goal: a 3×3 Cholesky solve, no eigen needed.
        match damped_normal_solve(&j.cols[..j.n], lambda * lambda, e[0]) {
            Some(w) => {
                for (d, c) in delta[..j.n].iter_mut().zip(&j.cols[..j.n]) {
                    *d = c.dot(w);
                }
            }
            None => delta[..j.n].iter_mut().for_each(|d| *d = 0.0),
        }
        return;
    }
    scratch.decompose(j);
    let l2 = if adaptive {
        let smallest = scratch.values.iter().fold(f64::INFINITY, |a, b| a.min(*b)).sqrt();
        let eps = 2.0 * lambda;
        if smallest < eps { (1.0 - (smallest / eps).powi(2)) * lambda * lambda } else { 0.0 }
    } else {
        lambda * lambda
    };
    scratch.filtered(j, e, l2, 0.0, delta);
}

/// `(JJᵀ + λ²I)⁻¹e` for one 3-row goal with columns `cols`, from the symmetric matrix's
/// six entries by its adjugate over its determinant (one division, where a Cholesky
/// factorisation takes three square roots and nine divisions, one after another); `None`
/// if it is not positive definite (its leading minors, Sylvester's test).
#[inline]
fn damped_normal_solve(cols: &[DVec3], lambda2: f64, e: DVec3) -> Option<DVec3> {
    // (Three pairs of sums, each pair one lane-wise product and sum: (xx, yy), (xy, yz) and
    // (xz, zz), the same sums in the same order as six.)
    let (mut diag, mut next, mut far) = ([lambda2, lambda2], [0.0, 0.0], [0.0, lambda2]);
    for c in cols {
        let (a, b, f, g) = ([c.x, c.y], [c.y, c.z], [c.x, c.z], [c.z, c.z]);
        for k in 0..2 {
            diag[k] += a[k] * a[k];
            next[k] += a[k] * b[k];
            far[k] += f[k] * g[k];
        }
    }
    let ([xx, yy], [xy, yz], [xz, zz]) = (diag, next, far);
    // The cofactors (the adjugate is symmetric too).
    let (c00, c01, c02) = (yy * zz - yz * yz, xz * yz - xy * zz, xy * yz - xz * yy);
    let (c11, c12, c22) = (xx * zz - xz * xz, xy * xz - xx * yz, xx * yy - xy * xy);
    let det = xx * c00 + xy * c01 + xz * c02;
    if !(xx > 0.0 && c22 > 0.0 && det > 0.0 && det.is_finite()) {
        return None;
    }
    let per = 1.0 / det;
    Some(DVec3::new(
        (c00 * e.x + c01 * e.y + c02 * e.z) * per,
        (c01 * e.x + c11 * e.y + c12 * e.z) * per,
        (c02 * e.x + c12 * e.y + c22 * e.z) * per,
    ))
}

/// SVD pseudo-inverse: `Δθ = J⁺e`, dropping singular values at or below `threshold`.
pub fn pseudo_inverse(j: &Jacobian, e: &[DVec3], threshold: f64, scratch: &mut StepScratch, delta: &mut [f64]) {
    scratch.decompose(j);
    scratch.filtered(j, e, 0.0, threshold, delta);
}

/// Selectively damped least squares (Buss & Kim 2005): each singular direction's change is
/// clamped to `γ_i = γ_max·min(1, N_i/M_i)`, and the sum to `max_angle` (`γ_max`).
pub fn selectively_damped(j: &Jacobian, e: &[DVec3], max_angle: f64, scratch: &mut StepScratch, delta: &mut [f64]) {
    scratch.decompose(j);
    let (n, blocks) = (j.n, j.blocks);
    for k in 0..n {
        scratch.col_norms[k] = (0..blocks).map(|b| j.col(b, k).length()).sum();
    }
    delta[..n].iter_mut().for_each(|d| *d = 0.0);
    let largest = scratch.values.iter().fold(0.0f64, |a, b| a.max(*b)).sqrt();
    for i in 0..3 * blocks {
        let s2 = scratch.values[i];
        let sigma = s2.sqrt();
        if negligible(s2, largest) {
            continue;
        }
        let mut ue = 0.0;
        let mut big_n = 0.0;
        for b in 0..blocks {
            let u = scratch.u(blocks, i, b);
            ue += u.dot(e[b]);
            big_n += u.length();
        }
        for k in 0..n {
            scratch.jtu[k] = (0..blocks).map(|b| j.col(b, k).dot(scratch.u(blocks, i, b))).sum();
        }
        // v_i = Jᵀu_i / σ_i; M_i = σ_i⁻¹ Σ_k |v_ki| ρ_k.
        let big_m: f64 = (0..n).map(|k| (scratch.jtu[k] / sigma).abs() * scratch.col_norms[k]).sum::<f64>() / sigma;
        let gamma = max_angle * if big_m > 0.0 { (big_n / big_m).min(1.0) } else { 1.0 };
        let f = ue / s2;
        let largest_phi = (0..n).fold(0.0f64, |a, k| a.max((f * scratch.jtu[k]).abs()));
        let scale = if largest_phi > gamma { gamma / largest_phi } else { 1.0 };
        for k in 0..n {
            delta[k] += f * scale * scratch.jtu[k];
        }
    }
    limit_step(&mut delta[..n], max_angle);
}

/// Scales `delta` so no entry exceeds `max` in size.
pub fn limit_step(delta: &mut [f64], max: f64) {
    let largest = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    if largest > max {
        let s = max / largest;
        delta.iter_mut().for_each(|d| *d *= s);
    }
}

#[cfg(test)]
mod tests;
