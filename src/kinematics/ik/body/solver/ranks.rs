//! The ranks of one step: the scaled Jacobian laid out rank by rank, and one damped
//! least-squares step per rank in the null space of the ranks above.

use super::state::{BodySolver, LEVELS};
use crate::kinematics::ik::body::dense::{damped_solve, dot, extend_basis, project_out};
use crate::kinematics::ik::body::{Body, Task};

/// The pins' damping, as a fraction of the method's: they are held nearly exactly.
const PIN_DAMPING: f64 = 0.1;

impl BodySolver {
    /// Lays out this step's ranks for [`BodySolver::ranked_step`]: the scaled Jacobian
    /// `J̃ = J·W·S` of the goals up to rank `top`, rank by rank, three rows each, into
    /// `scaled`; their errors (position errors clamped, Buss) into `scaled_err`; where each
    /// rank starts into `ranks`; and the rank cut-off `tiny`.
    pub(super) fn lay_out_ranks(&mut self, body: &Body, clamp_len: f64, top: usize) {
        let n = body.dofs.len();
        let Self { jac, err, scale, scaled, scaled_err, ranks, tiny, .. } = self;
        scaled.clear();
        scaled_err.clear();
        ranks.clear();
        let mut largest = 0.0f64;
        for level in 0..=top.min(LEVELS - 1) {
            ranks.push(scaled_err.len());
            for (g, goal) in body.goals.iter().enumerate().filter(|(_, g)| g.task.level() == level) {
                let cols = &jac[g * n..(g + 1) * n];
                let mut e = err[g];
                if matches!(goal.task, Task::Position(_) | Task::Pin(_) | Task::Plant(_))
                    && e.length() > clamp_len * goal.weight
                {
                    e *= clamp_len * goal.weight / e.length();
                }
                let start = scaled.len();
                scaled.resize(start + 3 * n, 0.0);
                let (x, rest) = scaled[start..].split_at_mut(n);
                let (y, z) = rest.split_at_mut(n);
                for k in 0..n {
                    let v = cols[k] * (goal.weight * scale[k]);
                    largest = largest.max(v.abs().max_element());
                    (x[k], y[k], z[k]) = (v.x, v.y, v.z);
                }
                scaled_err.extend_from_slice(&e.to_array());
            }
        }
        ranks.push(scaled_err.len());
        *tiny = 1e-9 * largest.max(1e-300);
    }

    /// One ranked step for the free dofs, in coordinates scaled by `scale`: from the pull
    /// `z`, each rank adds the damped least-squares step for what is left of its error, in
    /// the directions the ranks above leave free: `δ += Aᵀ(AAᵀ + λ²I)⁻¹(e − J̃δ)` with
    /// `A = J̃·N`, `N` projecting out the rows of the ranks above. Then `Δθ = S·δ`.
    ///
    /// With `reuse_pins`, the pins' rank is as the last pass left it (no dof fixed since has a
    /// column in it): its step and its rows' basis are taken from then.
    pub(super) fn ranked_step(&mut self, n: usize, lambda: f64, reuse_pins: bool) {
        let Self {
            scaled,
            scaled_err,
            ranks,
            tiny,
            scale,
            fixed,
            fixed_delta,
            fixed_cols,
            pull,
            delta,
            rows,
            rhs,
            w,
            basis,
            gram,
            scratch,
            pin_step,
            pin_basis,
            served,
            masked,
            solve_rows,
            step,
            ..
        } = self;
        fixed_cols.clear();
        for k in 0..n {
            delta[k] = if fixed[k] { 0.0 } else { pull[k] };
            if fixed[k] {
                fixed_cols.push(k);
            }
        }
        basis.clear();
        let levels = ranks.len() - 1;
        let last = (0..levels).rev().find(|&l| ranks[l + 1] > ranks[l]).unwrap_or(0);
        let first = if reuse_pins && last > 0 && ranks[1] > ranks[0] {
            for ((d, p), f) in delta.iter_mut().zip(pin_step.iter()).zip(fixed.iter()) {
                *d += if *f { 0.0 } else { *p };
            }
            basis.extend_from_slice(pin_basis);
            1
        } else {
            0
        };
        for level in first..=last {
            let (from, to) = (ranks[level], ranks[level + 1]);
            let m = to - from;
            if m == 0 {
                continue;
            }
            rows.clear();
            rows.extend_from_slice(&scaled[from * n..to * n]);
            rhs.clear();
            rhs.extend_from_slice(&scaled_err[from..to]);
            for (row, r) in rows.chunks_exact_mut(n).zip(rhs.iter_mut()) {
                // What the fixed dofs do leaves the error; the rest is still to do.
                for &k in fixed_cols.iter() {
                    if scale[k] > 0.0 {
                        *r -= row[k] * fixed_delta[k] / scale[k];
                    }
                    row[k] = 0.0;
                }
                // (A fixed dof's `delta` is 0.)
                *r -= dot(row, delta);
                project_out(basis, n, row);
            }
            let l = if level == 0 { PIN_DAMPING * lambda } else { lambda };
            w.resize(m, 0.0);
            if masked[level] {
                // Only the dofs that serve each goal move for it: `A = J̃·N·S`, and the step
                // `N·Aᵀw` stays in what the ranks above leave free.
                solve_rows.clear();
                solve_rows.extend(rows.iter().zip(&served[from * n..to * n]).map(|(r, s)| if *s { *r } else { 0.0 }));
                if damped_solve(solve_rows, n, rhs, l * l, gram, w) {
                    step.clear();
                    step.resize(n, 0.0);
                    for (row, wi) in solve_rows.chunks_exact(n).zip(w.iter()) {
                        for (d, r) in step.iter_mut().zip(row) {
                            *d += r * wi;
                        }
                    }
                    project_out(basis, n, step);
                    for (d, st) in delta.iter_mut().zip(step.iter()) {
                        *d += st;
                    }
                }
            } else if damped_solve(rows, n, rhs, l * l, gram, w) {
                for (row, wi) in rows.chunks_exact(n).zip(w.iter()) {
                    for (d, r) in delta.iter_mut().zip(row) {
                        *d += r * wi;
                    }
                }
            }
            if level < last {
                extend_basis(basis, n, rows, *tiny, scratch);
            }
            if level == 0 && last > 0 {
                // Kept for a pass that reuses the pins' rank: its own part of the step.
                pin_step.clear();
                pin_step.extend(delta.iter().zip(pull.iter()).zip(fixed.iter()).map(
                    |((d, p), f)| {
                        if *f { *d } else { d - p }
                    },
                ));
                pin_basis.clone_from(basis);
            }
        }
        for (d, s) in delta.iter_mut().zip(scale.iter()) {
            *d *= s;
        }
    }
}
