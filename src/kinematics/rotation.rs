//! Elementary rotations and Euler products.

use super::channel::AxisOrder;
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

/// `m · R_axis(θ)` from (sin θ, cos θ): only two columns change.
#[inline]
pub(crate) fn mul_axis_rotation(m: DMat3, axis: usize, (s, c): (f64, f64)) -> DMat3 {
    let (x, y, z) = (m.x_axis, m.y_axis, m.z_axis);
    match axis {
        0 => DMat3::from_cols(x, y * c + z * s, z * c - y * s),
        1 => DMat3::from_cols(x * c - z * s, y, x * s + z * c),
        _ => DMat3::from_cols(x * c + y * s, y * c - x * s, z),
    }
}

/// Euler rotation: `order` lists the axes in the order they are applied, and
/// `angles[i]` belongs to axis `order.0[i]`, as `axis a b c ORDER` is written.
/// So `XYZ` gives `Rz(c)·Ry(b)·Rx(a)` and `ZYX` gives `Rx(c)·Ry(b)·Rz(a)`.
pub fn euler(order: AxisOrder, angles: [f64; 3]) -> DMat3 {
    let [a, b, c] = order.0;
    axis_rotation(c, angles[2]) * axis_rotation(b, angles[1]) * axis_rotation(a, angles[0])
}

/// Inverse of [`euler`]: the angles, in `order`'s positions, that rebuild `m`.
///
/// The middle angle lies in [-π/2, π/2]; at gimbal lock the first angle is 0.
pub fn euler_angles(order: AxisOrder, m: DMat3) -> [f64; 3] {
    let [i, j, k] = order.0;
    // For R = Rk·Rj·Ri with (i, j, k) a permutation of sign `s`.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let e = |r: usize, c: usize| m.col(c)[r];
    let mid = (-s * e(k, i)).clamp(-1.0, 1.0).asin();
    let (first, last);
    if e(k, i).abs() < 1.0 - 1e-12 {
        first = (s * e(k, j)).atan2(e(k, k));
        last = (s * e(j, i)).atan2(e(i, i));
    } else {
        first = 0.0;
        last = (-s * e(i, j)).atan2(e(j, j));
    }
    [first, mid, last]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip_all_orders() {
        for order in ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"] {
            let o = AxisOrder::parse(order).unwrap();
            for angles in [[0.3, -0.7, 1.2], [-2.5, 1.1, 0.4], [0.0, 0.2, -3.0]] {
                let m = euler(o, angles);
                let back = euler(o, euler_angles(o, m));
                assert!((m - back).abs().to_cols_array().iter().all(|d| *d < 1e-12), "{order} {angles:?}");
            }
            // Gimbal lock: the middle angle at ±90°.
            for sign in [1.0, -1.0] {
                let mut angles = [0.4, -0.2, 0.9];
                angles[1] = sign * std::f64::consts::FRAC_PI_2;
                let m = euler(o, angles);
                let back = euler(o, euler_angles(o, m));
                assert!((m - back).abs().to_cols_array().iter().all(|d| *d < 1e-9), "{order} lock");
            }
        }
    }

    #[test]
    fn xyz_means_x_first_then_y_then_z() {
        use std::f64::consts::FRAC_PI_2 as QUARTER;
        let near = |a: DVec3, b: DVec3| (a - b).length() < 1e-15;
        // Right-handed quarter turns.
        assert!(near(axis_rotation(2, QUARTER) * DVec3::X, DVec3::Y));
        assert!(near(axis_rotation(0, QUARTER) * DVec3::Y, DVec3::Z));
        assert!(near(axis_rotation(1, QUARTER) * DVec3::Z, DVec3::X));
        // x first: y → z, then y: z → x. (y first would leave y, then x would take it to z.)
        assert!(near(euler(AxisOrder::parse("XYZ").unwrap(), [QUARTER, QUARTER, 0.0]) * DVec3::Y, DVec3::X));
        assert!(near(euler(AxisOrder::parse("YXZ").unwrap(), [QUARTER, QUARTER, 0.0]) * DVec3::Y, DVec3::Z));
        // The numbers follow the letters: in YZX the first number turns about y.
        assert!(near(euler(AxisOrder::parse("YZX").unwrap(), [QUARTER, 0.0, 0.0]) * DVec3::X, -DVec3::Z));
    }
}
