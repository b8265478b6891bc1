//! Euler angles: the product of a triple, its decomposition, and of a rotation's triples
//! the one nearest given angles (by whole turns, either twin, any split at gimbal lock).

use super::trig::{asin_near, atan2_near};
use super::{axis_rotation, entry};
use crate::kinematics::channel::AxisOrder;
use crate::kinematics::limit::Limit;
use glam::{DMat3, DQuat, EulerRot};

/// Euler rotation: `order` lists the axes in the order they are applied, and
/// `angles[i]` belongs to axis `order.0[i]`, as `axis a b c ORDER` is written.
/// So `XYZ` gives `Rz(c)·Ry(b)·Rx(a)` and `ZYX` gives `Rx(c)·Ry(b)·Rz(a)`.
pub fn euler(order: AxisOrder, angles: [f64; 3]) -> DMat3 {
    let [a, b, c] = order.0;
    axis_rotation(c, angles[2]) * axis_rotation(b, angles[1]) * axis_rotation(a, angles[0])
}

/// Of the two Euler triples of one rotation, `t` and `(a + π, π − b, c + π)`, the one
/// nearest `near`, each angle turned by whole turns towards its own in `near`.
pub(crate) fn nearest_twin(t: [f64; 3], near: [f64; 3]) -> [f64; 3] {
    let candidates = euler_twins(t).map(|t| [0, 1, 2].map(|k| turned_towards(t[k], near[k])));
    if gap(&candidates[1], &near) < gap(&candidates[0], &near) { candidates[1] } else { candidates[0] }
}

/// The angles `[x, y, z]` of `q = Rz(z)·Ry(y)·Rx(x)` nearest `near`: of the two triples
/// of a rotation, each angle turned by whole turns towards its own in `near`.
pub fn euler_zyx_near(q: DQuat, near: [f64; 3]) -> [f64; 3] {
    let (z, y, x) = q.to_euler(EulerRot::ZYX);
    nearest_twin([x, y, z], near)
}

/// Of the triples that rebuild the rotation of the Euler triple `t` (either of its twins,
/// each angle within a turn and a half of its own in `near`), the one nearest `near` whose
/// angles are inside `limits`; `None` where none is.
pub(crate) fn nearest_twin_inside(t: [f64; 3], near: [f64; 3], limits: [Limit; 3]) -> Option<[f64; 3]> {
    let tau = std::f64::consts::TAU;
    let inside = |t: [f64; 3]| {
        let mut out = [0.0; 3];
        for k in 0..3 {
            let v = turned_towards(t[k], near[k]);
            let within = |v: f64| limits[k].contains(v);
            out[k] = if within(v) {
                v
            } else if within(v - tau) {
                v - tau
            } else if within(v + tau) {
                v + tau
            } else {
                return None;
            };
        }
        Some(out)
    };
    let [first, second] = euler_twins(t);
    let first = inside(first);
    // (Within a quarter turn of `near` in every angle, the twin, half a turn off in two of
    // them, lies further: it need not be looked at.)
    if let Some(a) = first
        && gap(&a, &near) < 0.25 * std::f64::consts::PI * std::f64::consts::PI
    {
        return Some(a);
    }
    let second = inside(second);
    match (first, second) {
        (Some(a), Some(b)) => Some(if gap(&b, &near) < gap(&a, &near) { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The angles in `order` that rebuild `m` inside `limits`, nearest `near`: of either Euler
/// triple, each angle by whole turns ([`nearest_twin_inside`]), and at gimbal lock (where
/// [`euler_angles`] takes the first angle as 0) of every split of the first and last
/// angles that rebuilds `m`. `None` where none is inside.
pub(crate) fn angles_inside(order: AxisOrder, m: DMat3, near: [f64; 3], limits: [Limit; 3]) -> Option<[f64; 3]> {
    let t = euler_angles_near(order, m);
    if !at_gimbal_lock(order, &m) {
        return nearest_twin_inside(t, near, limits);
    }
    let tau = std::f64::consts::TAU;
    let within = |k: usize, v: f64| limits[k].contains(v);
    let mut best: Option<[f64; 3]> = None;
    // There `m` fixes only `first − σ·last`: every split `(first + x, mid, last + σx)`
    // rebuilds it. Both twins (whose middle angles differ there by up to about 1e-6 rad).
    for twin in euler_twins(t) {
        let sigma = {
            let moved = |s: f64| euler(order, [twin[0] + 0.5, twin[1], twin[2] + 0.5 * s]);
            let off = |r: DMat3| (0..3).map(|c| (r.col(c) - m.col(c)).length_squared()).sum::<f64>();
            if off(moved(1.0)) < off(moved(-1.0)) { 1.0 } else { -1.0 }
        };
        let mid = turned_towards(twin[1], near[1]);
        let Some(mid) = [mid, mid - tau, mid + tau].into_iter().find(|&v| within(1, v)) else { continue };
        let (a, c) = (turned_towards(twin[0], near[0]), turned_towards(twin[2], near[2]));
        // Each whole-turn placing of the first and last angles about `near`: the x inside
        // both ranges nearest the least-squares split towards it.
        for p in -2..=2 {
            for q in -2..=2 {
                let (a0, c0) = (a + tau * f64::from(p), c + tau * f64::from(q));
                let (lo_a, hi_a) = (limits[0].min - a0, limits[0].max - a0);
                let (c_lo, c_hi) = (sigma * (limits[2].min - c0), sigma * (limits[2].max - c0));
                let (lo, hi) = (lo_a.max(c_lo.min(c_hi)), hi_a.min(c_lo.max(c_hi)));
                if lo > hi {
                    continue;
                }
                let x = (0.5 * ((near[0] - a0) + sigma * (near[2] - c0))).clamp(lo, hi);
                // (On a bound that binds, the sum may round an ulp past it: held at it.)
                let triple = [limits[0].clamp(a0 + x), mid, limits[2].clamp(c0 + sigma * x)];
                if best.is_none_or(|b| gap(&triple, &near) < gap(&b, &near)) {
                    best = Some(triple);
                }
            }
        }
    }
    best
}

/// Whether `m` is where [`euler_angles`] in `order` takes the first angle as 0.
fn at_gimbal_lock(order: AxisOrder, m: &DMat3) -> bool {
    let [i, _, k] = order.0;
    entry(m, k, i).abs() >= 1.0 - 1e-12
}

/// A rotation's two Euler triples: `t` and `(a + π, π − b, c + π)`.
pub(super) fn euler_twins([a, b, c]: [f64; 3]) -> [[f64; 3]; 2] {
    let pi = std::f64::consts::PI;
    [[a, b, c], [a + pi, pi - b, c + pi]]
}

/// `v` turned by whole turns to within half a turn of `to`.
#[inline]
fn turned_towards(v: f64, to: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    // (Mostly it is there already: no rounding call.)
    if (to - v).abs() < std::f64::consts::PI { v } else { v + tau * ((to - v) / tau).round() }
}

/// The squared distance between two triples.
fn gap(t: &[f64; 3], near: &[f64; 3]) -> f64 {
    (0..3).map(|k| (t[k] - near[k]).powi(2)).sum::<f64>()
}

/// Inverse of [`euler`]: the angles, in `order`'s positions, that rebuild `m`.
///
/// The middle angle lies in [-π/2, π/2]; at gimbal lock the first angle is 0.
pub fn euler_angles(order: AxisOrder, m: DMat3) -> [f64; 3] {
    euler_angles_by(order, m, false)
}

/// [`euler_angles`] with its arctangents by [`atan2_near`] (each angle within a few ulps of
/// it), for the solver's decompositions.
#[inline]
pub(crate) fn euler_angles_near(order: AxisOrder, m: DMat3) -> [f64; 3] {
    euler_angles_by(order, m, true)
}

/// [`euler_angles`], its arctangents by [`atan2_near`] where `near`.
#[inline(always)]
fn euler_angles_by(order: AxisOrder, m: DMat3, near: bool) -> [f64; 3] {
    let atan2: fn(f64, f64) -> f64 = if near { atan2_near } else { f64::atan2 };
    let [i, j, k] = order.0;
    // For R = Rk·Rj·Ri with (i, j, k) a permutation of sign `s`.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let e = |r: usize, c: usize| entry(&m, r, c);
    let asin: fn(f64) -> f64 = if near { asin_near } else { f64::asin };
    let mid = asin((-s * e(k, i)).clamp(-1.0, 1.0));
    let (first, last);
    if e(k, i).abs() < 1.0 - 1e-12 {
        first = atan2(s * e(k, j), e(k, k));
        last = atan2(s * e(j, i), e(i, i));
    } else {
        first = 0.0;
        last = atan2(-s * e(i, j), e(j, j));
    }
    [first, mid, last]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rotation::ALL_ORDERS;
    use glam::DVec3;

    /// Whatever `near` is, the nearest triple of a rotation's angles rebuilds it, in every
    /// order, and a rotation's own angles are their nearest.
    #[test]
    fn both_triples_rebuild_the_rotation_in_every_order() {
        let orders = ALL_ORDERS;
        for o in orders {
            let order = AxisOrder(o);
            let angles = [0.3, -1.1, 2.4];
            let m = euler(order, angles);
            for near in [angles, [0.3 + 3.0, 1.1 + 3.0, 2.4 - 3.0], [7.0, -7.0, 7.0]] {
                let got = nearest_twin(euler_angles(order, m), near);
                let back = euler(order, got);
                assert!((back - m).abs().to_cols_array().iter().all(|d| *d < 1e-12), "{o:?} {near:?}: {got:?}");
            }
            let got = nearest_twin(euler_angles(order, m), angles);
            assert!((0..3).all(|k| (got[k] - angles[k]).abs() < 1e-12), "{o:?}: the nearest triple is the same one");
        }
    }

    #[test]
    fn a_triple_inside_is_found_in_either_twin_and_any_whole_turn() {
        let limits = [Limit::between(2.0, 4.0), Limit::between(2.0, 3.0), Limit::between(-1.0, 1.0)];
        let (pi, tau) = (std::f64::consts::PI, std::f64::consts::TAU);
        // (3, 2.5, 0.5) is the twin of (3 − π, π − 2.5, 0.5 − π), whose angles are all outside.
        let t = [3.0 - pi, pi - 2.5, 0.5 - pi];
        let got = nearest_twin_inside(t, [0.0; 3], limits).unwrap();
        assert!((0..3).all(|k| (got[k] - [3.0, 2.5, 0.5][k]).abs() < 1e-12), "{got:?}");
        // By whole turns, and none where neither twin fits.
        let got = nearest_twin_inside([3.0 - tau, 2.5, 0.5 + tau], [0.0; 3], limits).unwrap();
        assert!((0..3).all(|k| (got[k] - [3.0, 2.5, 0.5][k]).abs() < 1e-12), "{got:?}");
        assert_eq!(nearest_twin_inside([0.0, 0.0, 0.0], [0.0; 3], limits), None);
    }

    /// At gimbal lock the first and last angles split their sum (or difference) any way:
    /// the split inside the limits nearest the wanted angles is found, where taking the
    /// first angle as 0 finds none.
    #[test]
    fn at_gimbal_lock_the_split_inside_the_limits_is_found() {
        let half = std::f64::consts::FRAC_PI_2;
        let limits = [Limit::between(0.3, 1.0), Limit::between(-half - 0.1, half + 0.1), Limit::between(-1.0, 1.0)];
        let orders = ALL_ORDERS;
        let mut checked = 0;
        for o in orders {
            let order = AxisOrder(o);
            for (mid, near) in [(half, [0.0; 3]), (-half, [0.9, 0.0, -0.6]), (half, [0.2, 0.1, 0.9])] {
                let m = euler(order, [0.5, mid, 0.2]);
                let rebuilds = |t: [f64; 3]| (0..3).all(|c| (euler(order, t).col(c) - m.col(c)).length() < 1e-9);
                let inside = |t: [f64; 3]| (0..3).all(|k| limits[k].clamp(t[k]) == t[k]);
                assert_eq!(nearest_twin_inside(euler_angles(order, m), near, limits), None, "{o:?}");
                let got = angles_inside(order, m, near, limits).unwrap_or_else(|| panic!("{o:?} {mid}: none"));
                assert!(rebuilds(got) && inside(got), "{o:?} {mid}: {got:?}");
                // No split on a fine grid of the first angle is inside and nearer.
                let e = euler_angles(order, m);
                let sigma = if rebuilds([e[0] + 0.3, e[1], e[2] + 0.3]) { 1.0 } else { -1.0 };
                assert!(rebuilds([e[0] + 0.3, e[1], e[2] + 0.3 * sigma]), "{o:?}: no split family");
                for i in 0..=2000 {
                    let x = -std::f64::consts::PI + std::f64::consts::TAU * f64::from(i) / 2000.0;
                    let t = [e[0] + x, got[1], e[2] + sigma * x];
                    if inside(t) {
                        assert!(gap(&t, &near) >= gap(&got, &near) - 1e-12, "{o:?} {mid}: {t:?} nearer than {got:?}");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 100, "only {checked} splits inside: too few to tell");
    }

    /// At gimbal lock, for random limits and wanted angles in every order: the split found
    /// rebuilds the rotation inside the limits, and wherever a fine grid of splits finds one
    /// inside, it finds one at least as near.
    #[test]
    fn at_gimbal_lock_random_limits_give_the_nearest_split() {
        use crate::kinematics::test_support::Lcg;
        let (pi, tau, half) = (std::f64::consts::PI, std::f64::consts::TAU, std::f64::consts::FRAC_PI_2);
        let orders = ALL_ORDERS;
        let mut rng = Lcg(5);
        let angle = |rng: &mut Lcg| pi * (2.0 * rng.next() - 1.0);
        let mut found = 0;
        for case in 0..600 {
            let order = AxisOrder(orders[case % 6]);
            let mid = if rng.next() < 0.5 { half } else { -half };
            let m = euler(order, [angle(&mut rng), mid, angle(&mut rng)]);
            let range = |rng: &mut Lcg| {
                let from = angle(rng);
                Limit::between(from, from + 0.05 + 2.5 * rng.next())
            };
            let limits = [range(&mut rng), Limit::between(-half - 0.1, half + 0.1), range(&mut rng)];
            let near = [angle(&mut rng), 0.0, angle(&mut rng)];
            let rebuilds = |t: [f64; 3]| (0..3).all(|c| (euler(order, t).col(c) - m.col(c)).length() < 1e-9);
            let inside = |t: [f64; 3]| (0..3).all(|k| limits[k].clamp(t[k]) == t[k]);
            let got = angles_inside(order, m, near, limits);
            if let Some(g) = got {
                assert!(rebuilds(g) && inside(g), "case {case}: {g:?}");
            }
            let e = euler_angles(order, m);
            let sigma = if rebuilds([e[0] + 0.3, e[1], e[2] + 0.3]) { 1.0 } else { -1.0 };
            let mut nearest = f64::INFINITY;
            for i in 0..1000 {
                let x = -pi + tau * f64::from(i) / 1000.0;
                for p in -2..=2 {
                    for q in -2..=2 {
                        let t = [e[0] + x + tau * f64::from(p), e[1], e[2] + sigma * x + tau * f64::from(q)];
                        if inside(t) {
                            nearest = nearest.min(gap(&t, &near));
                        }
                    }
                }
            }
            if nearest.is_finite() {
                let g = got.unwrap_or_else(|| panic!("case {case}: none, where a split is inside"));
                assert!(gap(&g, &near) <= nearest + 1e-9, "case {case}: {g:?} farther than {nearest}");
                found += 1;
            }
        }
        assert!(found > 100, "only {found} cases with a split inside: too few to tell");
    }

    /// The solver's decomposition rebuilds the rotation as libm's does, and its angles
    /// agree with libm's to rounding, in every order.
    #[test]
    fn near_euler_angles_agree_with_libms() {
        use crate::kinematics::test_support::Lcg;
        let mut rng = Lcg(13);
        let orders = ALL_ORDERS;
        for case in 0..6000 {
            let order = AxisOrder(orders[case % 6]);
            let pi = std::f64::consts::PI;
            let a = [pi * (2.0 * rng.next() - 1.0), 0.5 * pi * (2.0 * rng.next() - 1.0), pi * (2.0 * rng.next() - 1.0)];
            let m = euler(order, a);
            let (near, libm) = (euler_angles_near(order, m), euler_angles(order, m));
            let back = euler(order, near);
            // (The middle angle by `asin`, as libm's path takes it, loses digits near the lock.)
            for c in 0..3 {
                assert!((back.col(c) - m.col(c)).length() < 1e-12, "case {case}: {near:?} rebuilds no {a:?}");
            }
            if (a[1].abs() - 0.5 * pi).abs() > 1e-3 {
                for k in 0..3 {
                    assert!((near[k] - libm[k]).abs() < 1e-13, "case {case}: {near:?} against {libm:?}");
                }
            }
        }
    }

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
