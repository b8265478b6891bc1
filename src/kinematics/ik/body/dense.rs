//! The small dense algebra of a ranked step, over row-major rows of length `n`, with no
//! allocation once the buffers have grown.

/// `a·b`, summed in four lanes (so the sum pipelines; the rounding differs from one lane's
/// by a few ulps).
#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let ((ca, ra), (cb, rb)) = (a.as_chunks::<4>(), b[..a.len()].as_chunks::<4>());
    let mut lanes = [0.0; 4];
    for (x, y) in ca.iter().zip(cb) {
        for i in 0..4 {
            lanes[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

/// `out = (A·Aᵀ + λ²I)⁻¹·r` for the `m` rows of `a` (each of length `n`), by Cholesky;
/// `false` if the matrix is not positive definite, even with a ridge of 1e-12 of the mean
/// squared row where `lambda2` is below it (the rows are all but zero). `gram` is scratch
/// of `m²`.
pub(super) fn damped_solve(a: &[f64], n: usize, r: &[f64], lambda2: f64, gram: &mut Vec<f64>, out: &mut [f64]) -> bool {
    if damped_solve_once(a, n, r, lambda2, gram, out) {
        return true;
    }
    // Rows that are not independent (a pole's, an aim's near its target) under no damping:
    // again with a ridge of 1e-12 of the mean squared row, not no step at all.
    let m = r.len();
    let ridge =
        1e-12 * (0..m).map(|i| dot(&a[i * n..(i + 1) * n], &a[i * n..(i + 1) * n])).sum::<f64>() / m.max(1) as f64;
    lambda2 < ridge && ridge.is_finite() && damped_solve_once(a, n, r, ridge, gram, out)
}

/// [`damped_solve`] at `lambda2` alone.
fn damped_solve_once(a: &[f64], n: usize, r: &[f64], lambda2: f64, gram: &mut Vec<f64>, out: &mut [f64]) -> bool {
    let m = r.len();
    gram.clear();
    gram.resize(m * m, 0.0);
    for i in 0..m {
        for j in 0..=i {
            gram[i * m + j] = dot(&a[i * n..(i + 1) * n], &a[j * n..(j + 1) * n]) + if i == j { lambda2 } else { 0.0 };
        }
    }
    // In place: the lower triangle becomes L with A·Aᵀ + λ²I = L·Lᵀ.
    for j in 0..m {
        let mut d = gram[j * m + j];
        for k in 0..j {
            d -= gram[j * m + k] * gram[j * m + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let l = d.sqrt();
        gram[j * m + j] = l;
        for i in j + 1..m {
            let mut s = gram[i * m + j];
            for k in 0..j {
                s -= gram[i * m + k] * gram[j * m + k];
            }
            gram[i * m + j] = s / l;
        }
    }
    for i in 0..m {
        let mut s = r[i];
        for k in 0..i {
            s -= gram[i * m + k] * out[k];
        }
        out[i] = s / gram[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = out[i];
        for k in i + 1..m {
            s -= gram[k * m + i] * out[k];
        }
        out[i] = s / gram[i * m + i];
    }
    true
}

/// `v −= Q·Qᵀ·v` for the orthonormal rows of `q` (each of length `n`).
pub(super) fn project_out(q: &[f64], n: usize, v: &mut [f64]) {
    for row in q.chunks_exact(n) {
        let d = dot(row, v);
        for (x, a) in v.iter_mut().zip(row) {
            *x -= d * a;
        }
    }
}

/// Adds the directions of `rows` (each of length `n`) not yet spanned by the orthonormal
/// rows of `q` to `q` (modified Gram–Schmidt); a direction shorter than `tiny` is dropped
/// as numerical noise.
pub(super) fn extend_basis(q: &mut Vec<f64>, n: usize, rows: &[f64], tiny: f64, scratch: &mut Vec<f64>) {
    for row in rows.chunks_exact(n) {
        scratch.clear();
        scratch.extend_from_slice(row);
        project_out(q, n, scratch);
        let len = dot(scratch, scratch).sqrt();
        if len > tiny {
            q.extend(scratch.iter().map(|x| x / len));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_solve_inverts_the_gram_matrix() {
        // Rows (1, 2, 0) and (0, 1, 1): A·Aᵀ = [[5, 2], [2, 2]].
        let a = [1.0, 2.0, 0.0, 0.0, 1.0, 1.0];
        let mut gram = Vec::new();
        let mut w = [0.0; 2];
        assert!(damped_solve(&a, 3, &[1.0, 0.0], 0.0, &mut gram, &mut w));
        // [[5, 2], [2, 2]]⁻¹ = [[2, −2], [−2, 5]] / 6.
        assert!((w[0] - 2.0 / 6.0).abs() < 1e-15 && (w[1] + 2.0 / 6.0).abs() < 1e-15, "{w:?}");
        assert!(!damped_solve(&[0.0; 6], 3, &[1.0, 0.0], 0.0, &mut gram, &mut w));
    }

    #[test]
    fn extended_basis_is_orthonormal_and_drops_dependent_rows() {
        let rows = [1.0, 1.0, 0.0, 2.0, 2.0, 0.0, 0.0, 1.0, 1.0];
        let (mut q, mut s) = (Vec::new(), Vec::new());
        extend_basis(&mut q, 3, &rows, 1e-9, &mut s);
        assert_eq!(q.len(), 6, "the second row is the first doubled");
        let dot = |i: usize, j: usize| (0..3).map(|k| q[i * 3 + k] * q[j * 3 + k]).sum::<f64>();
        assert!((dot(0, 0) - 1.0).abs() < 1e-15 && (dot(1, 1) - 1.0).abs() < 1e-15 && dot(0, 1).abs() < 1e-15);
        let mut v = [0.0, 1.0, 1.0];
        project_out(&q, 3, &mut v);
        assert!(v.iter().all(|x| x.abs() < 1e-15), "{v:?}");
    }
}
