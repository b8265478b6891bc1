//! Elementary rotations: the matrix steps every pass shares, with fast trigonometry
//! (`trig`), Euler angles (`euler`) and turns about an axis (`turn`) in its submodules.

mod euler;
mod trig;
mod turn;

pub(crate) use euler::{angles_inside, euler_angles_near, nearest_twin};
pub use euler::{euler, euler_angles, euler_zyx_near};
pub(crate) use trig::{atan2_near, sin_cos_near, sin_cos_near_cached};
pub(crate) use turn::{EulerBounds, TurnAbout, UnitTurn};

use glam::{DMat3, DVec3};

/// Rotation by `angle` radians about axis `axis` (0 = x, 1 = y, 2 = z).
#[inline]
pub fn axis_rotation(axis: usize, angle: f64) -> DMat3 {
    let (s, c) = angle.sin_cos();
    match axis {
        0 => DMat3::from_cols(DVec3::X, DVec3::new(0.0, c, s), DVec3::new(0.0, -s, c)),
        1 => DMat3::from_cols(DVec3::new(c, 0.0, -s), DVec3::Y, DVec3::new(s, 0.0, c)),
        _ => DMat3::from_cols(DVec3::new(c, s, 0.0), DVec3::new(-s, c, 0.0), DVec3::Z),
    }
}

/// `m · R_axis(θ)` for a glam matrix type `$mat` (`DMat3`, `Mat3A`) from `θ`'s sine and
/// cosine: only two columns change. One body for the `f64` and the `f32` passes.
macro_rules! axis_turned {
    ($mat:ident, $m:expr, $axis:expr, $s:expr, $c:expr) => {{
        let (m, s, c) = ($m, $s, $c);
        let (x, y, z) = (m.x_axis, m.y_axis, m.z_axis);
        match $axis {
            0 => $mat::from_cols(x, y * c + z * s, z * c - y * s),
            1 => $mat::from_cols(x * c - z * s, y, x * s + z * c),
            _ => $mat::from_cols(x * c + y * s, y * c - x * s, z),
        }
    }};
}
pub(crate) use axis_turned;

/// `m · R_axis(θ)` from (sin θ, cos θ): only two columns change.
#[inline]
pub(crate) fn mul_axis_rotation(m: DMat3, axis: usize, (s, c): (f64, f64)) -> DMat3 {
    axis_turned!(DMat3, m, axis, s, c)
}

/// `a·b`, column by column, always inlined (glam's product is `#[inline]`, and left a call
/// in the larger functions).
#[inline(always)]
pub(crate) fn mat_mul(a: &DMat3, b: &DMat3) -> DMat3 {
    DMat3::from_cols(a.mul_vec3(b.x_axis), a.mul_vec3(b.y_axis), a.mul_vec3(b.z_axis))
}

/// The least rotation that turns the unit `from` onto the unit `to`, as a matrix: by
/// Rodrigues' formula `cI + [v]× + v·vᵀ/(1 + c)` (`v = from × to`, `c = from · to`), or
/// [`DQuat::from_rotation_arc`] where the two are near opposite (there `1 + c` loses its
/// digits).
#[inline]
pub(crate) fn rotation_arc(from: DVec3, to: DVec3) -> DMat3 {
    let c = from.dot(to);
    if c.is_nan() || c <= -0.5 {
        return DMat3::from_quat(glam::DQuat::from_rotation_arc(from, to));
    }
    let v = from.cross(to);
    let w = v * (1.0 / (1.0 + c));
    DMat3::from_cols(
        DVec3::new(c + w.x * v.x, w.x * v.y + v.z, w.x * v.z - v.y),
        DVec3::new(w.y * v.x - v.z, c + w.y * v.y, w.y * v.z + v.x),
        DVec3::new(w.z * v.x + v.y, w.z * v.y - v.x, c + w.z * v.z),
    )
}

/// Element (`row`, `col`) of `m`, read from its columns in memory (a column's `DVec3`
/// index is a branch on each coordinate).
#[inline(always)]
fn entry(m: &DMat3, row: usize, col: usize) -> f64 {
    let elements: &[f64; 9] = m.as_ref();
    elements[3 * col + row]
}

/// The six axis orders.
#[cfg(test)]
const ALL_ORDERS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_arc_turns_one_way_onto_the_other_the_least_way() {
        use crate::kinematics::test_support::Lcg;
        let mut rng = Lcg(31);
        let mut unit =
            || DVec3::new(2.0 * rng.next() - 1.0, 2.0 * rng.next() - 1.0, 2.0 * rng.next() - 1.0).normalize();
        for case in 0..4000 {
            let from = unit();
            // Some near the same way, some near the opposite, and either side of the switch.
            let to = match case % 4 {
                0 => unit(),
                1 => (from + 1e-6 * unit()).normalize(),
                2 => (-from + 1e-3 * unit()).normalize(),
                _ => (-0.5 * from + (1.0 - 0.25f64).sqrt() * from.any_orthonormal_vector()).normalize(),
            };
            let (r, q) = (rotation_arc(from, to), DMat3::from_quat(glam::DQuat::from_rotation_arc(from, to)));
            // (Near opposite both are the quaternion's, which keeps fewer digits there.)
            let tolerance = if case % 4 == 2 { 1e-9 } else { 1e-14 };
            assert!((r * from - to).length() < tolerance, "case {case}: {from} onto {to}");
            for c in 0..3 {
                assert!((r.col(c) - q.col(c)).length() < 1e-14, "case {case}: not the least turn");
                assert!((r.col(c).length() - 1.0).abs() < 1e-14 && (r.col(c).dot(r.col((c + 1) % 3))).abs() < 1e-14);
            }
        }
    }
}
