//! Each step method against the same formula written on nalgebra's SVD of the dense `J`.

use super::*;
use nalgebra::{DVector, SVD};

struct Problem {
    cols: Vec<DVec3>,
    e: Vec<DVec3>,
    n: usize,
    blocks: usize,
}

impl Problem {
    /// A random Jacobian (3·`blocks` × `n`) and error, from `seed`.
    fn random(seed: u64, n: usize, blocks: usize) -> Self {
        let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = move || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut v = || DVec3::new(next(), next(), next());
        let cols = (0..blocks * n).map(|_| v()).collect();
        let e = (0..blocks).map(|_| v()).collect();
        Self { cols, e, n, blocks }
    }

    fn j(&self) -> Jacobian<'_> {
        Jacobian { n: self.n, blocks: self.blocks, cols: &self.cols }
    }

    fn dense(&self) -> (DMatrix<f64>, DVector<f64>) {
        let m = 3 * self.blocks;
        let j = DMatrix::from_fn(m, self.n, |r, k| self.cols[(r / 3) * self.n + k][r % 3]);
        let e = DVector::from_fn(m, |r, _| self.e[r / 3][r % 3]);
        (j, e)
    }

    /// `Σ_i f(σ_i)·v_i·(u_iᵀe)` from the SVD of `J`.
    fn filtered(&self, f: impl Fn(f64) -> f64) -> DVector<f64> {
        let (j, e) = self.dense();
        let svd = SVD::new(j, true, true);
        let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
        let mut out = DVector::zeros(self.n);
        for (i, &s) in svd.singular_values.iter().enumerate() {
            out += vt.row(i).transpose() * (f(s) * u.column(i).dot(&e));
        }
        out
    }

    fn ours(&self, step: impl Fn(&Jacobian, &[DVec3], &mut StepScratch, &mut [f64])) -> DVector<f64> {
        let mut delta = vec![f64::NAN; self.n];
        step(&self.j(), &self.e, &mut StepScratch::default(), &mut delta);
        DVector::from_vec(delta)
    }
}

fn close(a: &DVector<f64>, b: &DVector<f64>, what: &str) {
    let scale = b.norm().max(1e-300);
    assert!((a - b).norm() <= 1e-10 * scale, "{what}: ours {a} vs reference {b}");
}

/// Shapes: one goal (3 rows) or two (6), under- and over-determined.
const SHAPES: [(usize, usize); 5] = [(7, 1), (3, 1), (2, 1), (19, 2), (4, 2)];

#[test]
fn damped_least_squares_is_j_transpose_damped_inverse() {
    for (seed, &(n, blocks)) in SHAPES.iter().enumerate() {
        let p = Problem::random(seed as u64, n, blocks);
        let lambda = 0.3;
        let reference = p.filtered(|s| s / (s * s + lambda * lambda));
        let ours = p.ours(|j, e, s, d| damped_least_squares(j, e, lambda, false, s, d));
        close(&ours, &reference, &format!("DLS {n}x{blocks}"));
    }
}

/// One goal's DLS (solved from the 3×3 system's adjugate) against the SVD's formula where
/// the system is hard: light damping, and columns nearly in a plane or on a line (an arm
/// held straight), down to the solver's default damping of 0.01 of a reach.
#[test]
fn one_goals_damped_least_squares_holds_near_singular_poses() {
    for seed in 0..60u64 {
        let (n, lambda) = ([7, 3, 2][seed as usize % 3], [0.3, 0.05, 0.01][seed as usize / 3 % 3]);
        let mut p = Problem::random(100 + seed, n, 1);
        // Squash the columns towards a plane (or a line) by up to 1e-4.
        let squash = 10f64.powi(-((seed % 5) as i32));
        let squash_y = if seed % 2 == 0 { squash } else { 1.0 };
        for c in &mut p.cols {
            *c = DVec3::new(c.x, c.y * squash_y, c.z * squash);
        }
        let reference = p.filtered(|s| s / (s * s + lambda * lambda));
        let ours = p.ours(|j, e, s, d| damped_least_squares(j, e, lambda, false, s, d));
        let scale = reference.norm().max(1e-300);
        assert!((&ours - &reference).norm() <= 1e-11 * scale, "seed {seed}: ours {ours} vs reference {reference}");
    }
}

#[test]
fn adaptive_damped_least_squares_damps_by_the_smallest_singular_value() {
    for (seed, &(n, blocks)) in SHAPES.iter().enumerate() {
        let p = Problem::random(10 + seed as u64, n, blocks);
        let (j, _) = p.dense();
        // JJᵀ's smallest eigenvalue: σ_min of J, or 0 when J has fewer columns than rows.
        let sv = j.clone().svd(false, false).singular_values;
        let smallest = if n < 3 * blocks { 0.0 } else { sv.iter().fold(f64::INFINITY, |a, b| a.min(*b)) };
        for lambda in [0.01, 10.0] {
            let eps = 2.0 * lambda;
            let l2 = if smallest < eps { (1.0 - (smallest / eps).powi(2)) * lambda * lambda } else { 0.0 };
            let reference = p.filtered(|s| if s > 1e-7 * sv.max() { s / (s * s + l2) } else { 0.0 });
            let ours = p.ours(|j, e, s, d| damped_least_squares(j, e, lambda, true, s, d));
            close(&ours, &reference, &format!("adaptive DLS {n}x{blocks} λ {lambda}"));
        }
    }
}

#[test]
fn pseudo_inverse_drops_small_singular_values() {
    for (seed, &(n, blocks)) in SHAPES.iter().enumerate() {
        let p = Problem::random(20 + seed as u64, n, blocks);
        let (j, e) = p.dense();
        let reference =
            j.clone().pseudo_inverse(1e-7 * j.clone().svd(false, false).singular_values.max()).unwrap() * &e;
        close(&p.ours(|j, e, s, d| pseudo_inverse(j, e, 0.0, s, d)), &reference, "J⁺e");
        // A cut-off between the singular values drops the ones below it.
        let sv = j.svd(false, false).singular_values;
        let cut = (sv.max() + sv.min()) / 2.0;
        let reference = p.filtered(|s| if s > cut { 1.0 / s } else { 0.0 });
        close(&p.ours(|j, e, s, d| pseudo_inverse(j, e, cut, s, d)), &reference, "truncated J⁺e");
    }
}

#[test]
fn selectively_damped_clamps_each_direction() {
    for (seed, &(n, blocks)) in SHAPES.iter().enumerate() {
        let p = Problem::random(30 + seed as u64, n, blocks);
        let (j, e) = p.dense();
        let svd = SVD::new(j.clone(), true, true);
        let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
        // ρ_k: column norms summed over goal blocks.
        let rho: Vec<f64> = (0..n).map(|k| (0..blocks).map(|b| p.cols[b * n + k].length()).sum()).collect();
        for gamma_max in [0.05, std::f64::consts::FRAC_PI_4, 10.0] {
            let mut reference = DVector::<f64>::zeros(n);
            for (i, &s) in svd.singular_values.iter().enumerate() {
                if s <= 1e-7 * svd.singular_values.max() {
                    continue;
                }
                let (ui, vi) = (u.column(i), vt.row(i).transpose());
                let big_n: f64 = (0..blocks).map(|b| ui.rows(3 * b, 3).norm()).sum();
                let big_m: f64 = (0..n).map(|k| vi[k].abs() * rho[k]).sum::<f64>() / s;
                let gamma = gamma_max * (big_n / big_m).min(1.0);
                let mut phi = &vi * (ui.dot(&e) / s);
                let largest = phi.amax();
                if largest > gamma {
                    phi *= gamma / largest;
                }
                reference += phi;
            }
            if reference.amax() > gamma_max {
                reference *= gamma_max / reference.amax();
            }
            let ours = p.ours(|j, e, s, d| selectively_damped(j, e, gamma_max, s, d));
            close(&ours, &reference, &format!("SDLS {n}x{blocks} γ {gamma_max}"));
        }
    }
}

#[test]
fn transpose_takes_the_best_step_along_the_gradient() {
    for (seed, &(n, blocks)) in SHAPES.iter().enumerate() {
        let p = Problem::random(40 + seed as u64, n, blocks);
        let (j, e) = p.dense();
        let g = j.transpose() * &e;
        let jg = &j * &g;
        let reference = &g * (e.dot(&jg) / jg.dot(&jg));
        close(&p.ours(|j, e, _, d| transpose(j, e, d)), &reference, "α·Jᵀe");
        // The step minimises |e − αJg| over α.
        let ours = p.ours(|j, e, _, d| transpose(j, e, d));
        let residual = |a: f64| (&e - &j * (&ours * a)).norm();
        assert!(residual(1.0) <= residual(0.99) && residual(1.0) <= residual(1.01));
    }
}

#[test]
fn a_zero_jacobian_gives_no_step() {
    let p = Problem { cols: vec![DVec3::ZERO; 5], e: vec![DVec3::X], n: 5, blocks: 1 };
    for step in [
        &(|j: &Jacobian, e: &[DVec3], s: &mut StepScratch, d: &mut [f64]| damped_least_squares(j, e, 0.1, false, s, d))
            as &dyn Fn(&Jacobian, &[DVec3], &mut StepScratch, &mut [f64]),
        &|j, e, s, d| damped_least_squares(j, e, 0.1, true, s, d),
        &|j, e, s, d| pseudo_inverse(j, e, 1e-4, s, d),
        &|j, e, s, d| selectively_damped(j, e, 0.7, s, d),
        &|j, e, _, d| transpose(j, e, d),
    ] {
        assert_eq!(p.ours(step).as_slice(), &[0.0; 5]);
    }
}
