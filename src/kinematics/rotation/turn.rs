//! Turns about an axis by their cosine and sine (Rodrigues): a rotation turned about a
//! fixed axis, and the turns where its Euler angles cross their limits.

use super::entry;
use super::trig::atan2_near;
use crate::kinematics::channel::AxisOrder;
use crate::kinematics::limit::Limit;
use glam::{DMat3, DVec3};

/// A rotation `m` turned about a fixed unit `axis` by any angle, `R(axis, θ)·m`, from three
/// matrices made once (Rodrigues): `n·nᵀ·m + cos θ·(m − n·nᵀ·m) + sin θ·[n]ₓ·m`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TurnAbout {
    fixed: DMat3,
    along: DMat3,
    across: DMat3,
}

impl TurnAbout {
    /// `m` turned about the unit `axis`.
    pub(crate) fn new(axis: DVec3, m: DMat3) -> Self {
        let n = axis;
        let fixed = DMat3::from_cols(n * n.dot(m.x_axis), n * n.dot(m.y_axis), n * n.dot(m.z_axis));
        let across = DMat3::from_cols(n.cross(m.x_axis), n.cross(m.y_axis), n.cross(m.z_axis));
        Self { fixed, along: m - fixed, across }
    }

    /// Element (`row`, `col`) of `R(axis, θ)·m` as `f + a·cos θ + b·sin θ`: `[f, a, b]`.
    fn element(&self, row: usize, col: usize) -> DVec3 {
        let at = |m: &DMat3| entry(m, row, col);
        DVec3::new(at(&self.fixed), at(&self.along), at(&self.across))
    }

    /// `R(axis, θ)·m` for the turn `θ`.
    #[inline]
    pub(crate) fn at(&self, turn: UnitTurn) -> DMat3 {
        self.fixed + self.along * turn.cos + self.across * turn.sin
    }

    /// The elements of `R(axis, θ)·m` that give its Euler angles in `order`, each as
    /// `f + a·cos θ + b·sin θ`.
    pub(crate) fn euler_elements(&self, order: AxisOrder) -> EulerElements {
        let [i, j, k] = order.0;
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
        EulerElements {
            first: [s * self.element(k, j), self.element(k, k)],
            mid: -s * self.element(k, i),
            last: [s * self.element(j, i), self.element(i, i)],
        }
    }

    /// The turns `θ` where an Euler angle of `R(axis, θ)·m` in `order` (of either triple,
    /// by any whole turns) meets one of its `bounds` ([`EulerElements::crossings`]).
    pub(crate) fn euler_crossings(&self, order: AxisOrder, bounds: &EulerBounds) -> Crossings {
        self.euler_elements(order).crossings(bounds)
    }
}

/// The elements of a rotation turned about a fixed axis that give its Euler angles, each as
/// `[f, a, b]` for `f + a·cos θ + b·sin θ`: at the turn `θ` the first angle is
/// `atan2(first[0], first[1])`, the middle `asin(mid)`, the last `atan2(last[0], last[1])`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EulerElements {
    first: [DVec3; 2],
    mid: DVec3,
    last: [DVec3; 2],
}

impl EulerElements {
    /// The turns `θ` where an Euler angle (of either triple, by any whole turns) meets one of
    /// its `bounds`: where a limit starts or stops holding as the rotation turns. Each is a
    /// root of `f + a·cos θ + b·sin θ = 0`, found as its cosine and sine without a
    /// trigonometric call. (Where the middle angle is at ±90° the first and last are not
    /// tracked.)
    pub(crate) fn crossings(&self, bounds: &EulerBounds) -> Crossings {
        let mut out = Crossings::default();
        let mut push = |e: DVec3| {
            let (f, a, b) = (e.x, e.y, e.z);
            if f * f <= a * a + b * b
                && let Some(roots) = UnitTurn::roots(a, b, -f)
            {
                out.turns[out.len..out.len + 2].copy_from_slice(&roots);
                out.len += 2;
            }
        };
        // The first and the last angle: atan2(y, x) meets `l` (or `l + π`) where
        // `y·cos l − x·sin l = 0`.
        for ([y, x], n) in [self.first, self.last].into_iter().zip([0, 2]) {
            for &(sin, cos) in bounds.of(n) {
                push(y * cos - x * sin);
            }
        }
        // The middle angle, asin(mid) or its twin, meets `l` where its sine is `sin l`.
        for &(sin, _) in bounds.of(1) {
            push(self.mid - DVec3::X * sin);
        }
        out
    }

    /// Whether the rotation at `turn` may have an Euler triple inside `bounds` (either twin,
    /// any whole turns): `false` only where no triple is, by a margin, so a rotation it
    /// passes is still to be decomposed, and one it refuses need not be. Read from the five
    /// elements and the bounds' sines and cosines, without a trigonometric call.
    pub(crate) fn may_hold(&self, bounds: &EulerBounds, turn: UnitTurn) -> bool {
        let at = |e: DVec3| e.x + e.y * turn.cos + e.z * turn.sin;
        // (Near gimbal lock the first and last angles split any way: not judged here.)
        let mid_sin = at(self.mid);
        if mid_sin.abs() >= 1.0 - 1e-9 || mid_sin.is_nan() {
            return true;
        }
        let mid_cos = ((1.0 - mid_sin) * (1.0 + mid_sin)).sqrt();
        let (first, last) = ((at(self.first[0]), at(self.first[1])), (at(self.last[0]), at(self.last[1])));
        // The twin's first and last are half a turn on, its middle π less the middle.
        [1.0, -1.0].into_iter().any(|t| {
            bounds.may_contain(0, (t * first.0, t * first.1))
                && bounds.may_contain(1, (mid_sin, t * mid_cos))
                && bounds.may_contain(2, (t * last.0, t * last.1))
        })
    }
}

/// The finite bounds on the three angles of an Euler triple, each as its sine and cosine:
/// what [`TurnAbout::euler_crossings`] looks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EulerBounds {
    /// The limits they were made from.
    pub(crate) limits: [Limit; 3],
    sin_cos: [[(f64, f64); 2]; 3],
    count: [usize; 3],
}

impl EulerBounds {
    /// The finite bounds of `limits` on the three angles (none for a range of a whole turn
    /// or more, which holds any angle).
    pub(crate) fn new(limits: [Limit; 3]) -> Self {
        let mut out = Self { limits, sin_cos: [[(0.0, 1.0); 2]; 3], count: [0; 3] };
        for (n, l) in limits.iter().enumerate().filter(|(_, l)| l.max - l.min < std::f64::consts::TAU) {
            for v in [l.min, l.max].into_iter().filter(|v| v.is_finite()) {
                out.sin_cos[n][out.count[n]] = v.sin_cos();
                out.count[n] += 1;
            }
        }
        out
    }

    /// Whether angle `n` may be inside its limit at the way `(y, x)` (any length; by
    /// whole turns): `false` only where it is off by more than about 1e-9 rad.
    fn may_contain(&self, n: usize, (y, x): (f64, f64)) -> bool {
        const MARGIN: f64 = 1e-9;
        let [(lo_sin, lo_cos), (hi_sin, hi_cos)] = match self.of(n) {
            &[lo, hi] => [lo, hi],
            // (An open side, or a whole turn: any angle.)
            _ => return true,
        };
        let slack = MARGIN * (x * x + y * y).sqrt();
        // From the lower bound's way to the point, and from the point to the upper's.
        let (past_lo, before_hi) = (lo_cos * y - lo_sin * x, x * hi_sin - y * hi_cos);
        let l = &self.limits[n];
        if l.max - l.min <= std::f64::consts::PI {
            past_lo >= -slack && before_hi >= -slack
        } else {
            // (Wider than half a turn: outside only strictly inside the gap, under half.)
            !(past_lo < -slack && before_hi < -slack)
        }
    }

    fn of(&self, n: usize) -> &[(f64, f64)] {
        &self.sin_cos[n][..self.count[n]]
    }
}

/// A turn given by its cosine and sine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct UnitTurn {
    /// `cos θ`.
    pub(crate) cos: f64,
    /// `sin θ`.
    pub(crate) sin: f64,
}

impl UnitTurn {
    /// The turns `θ` with `a·cos θ + b·sin θ = k`, found without a trigonometric call; where
    /// `|k|` exceeds `hypot(a, b)`, the one nearest (twice). `None` for `a` and `b` zero, or
    /// a NaN.
    pub(crate) fn roots(a: f64, b: f64, k: f64) -> Option<[Self; 2]> {
        let r2 = a * a + b * b;
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        // (Inside, `h` does not wait for `r`.)
        let (h2, inv) = (r2 - k * k, 1.0 / r2);
        let (k, h) = if h2 > 0.0 {
            (k, h2.sqrt())
        } else if h2 <= 0.0 {
            (r2.sqrt().copysign(k), 0.0)
        } else {
            return None;
        };
        Some([1.0, -1.0].map(|sign| Self { cos: (a * k - sign * b * h) * inv, sin: (b * k + sign * a * h) * inv }))
    }

    /// The turn by `angle`.
    pub(crate) fn new(angle: f64) -> Self {
        let (sin, cos) = angle.sin_cos();
        Self { cos, sin }
    }

    /// This turn less `other`.
    pub(crate) fn less(self, other: Self) -> Self {
        Self { cos: self.cos * other.cos + self.sin * other.sin, sin: self.sin * other.cos - self.cos * other.sin }
    }

    /// This turn and a further small `angle` (to first order: for turns under 1e-6).
    pub(crate) fn nudged(self, angle: f64) -> Self {
        Self { cos: self.cos - self.sin * angle, sin: self.sin + self.cos * angle }
    }

    /// `θ`, in `[−π, π]`.
    pub(crate) fn angle(self) -> f64 {
        atan2_near(self.sin, self.cos)
    }

    /// The rotation by this turn about the unit `axis` (Rodrigues).
    pub(crate) fn about(self, axis: DVec3) -> DMat3 {
        let (c, s, n) = (self.cos, self.sin, axis);
        let t = n * (1.0 - c);
        DMat3::from_cols(
            DVec3::new(t.x * n.x + c, t.x * n.y + s * n.z, t.x * n.z - s * n.y),
            DVec3::new(t.y * n.x - s * n.z, t.y * n.y + c, t.y * n.z + s * n.x),
            DVec3::new(t.z * n.x + s * n.y, t.z * n.y - s * n.x, t.z * n.z + c),
        )
    }
}

/// The turns [`TurnAbout::euler_crossings`] finds: at most two for each of two bounds on
/// each of the three angles.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Crossings {
    turns: [UnitTurn; 12],
    len: usize,
}

impl Default for UnitTurn {
    fn default() -> Self {
        Self { cos: 1.0, sin: 0.0 }
    }
}

impl Crossings {
    /// The crossings, in no order.
    pub(crate) fn as_mut_slice(&mut self) -> &mut [UnitTurn] {
        &mut self.turns[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rotation::ALL_ORDERS;
    use crate::kinematics::rotation::euler::{euler, euler_angles, euler_twins, nearest_twin_inside};

    /// Whether any triple of `m` (either twin, by whole turns) is inside `limits`.
    fn held(order: AxisOrder, m: DMat3, limits: [Limit; 3]) -> bool {
        nearest_twin_inside(euler_angles(order, m), [0.0; 3], limits).is_some()
    }

    /// The pre-check never refuses a rotation with a triple inside the limits (in every
    /// order, narrow and wide ranges, near their bounds), and refuses most of those without.
    #[test]
    fn may_hold_refuses_only_rotations_with_no_triple_inside() {
        use crate::kinematics::rotation::euler::angles_inside;
        use crate::kinematics::test_support::Lcg;
        let mut rng = Lcg(17);
        let (mut inside, mut refused, mut outside) = (0, 0, 0);
        for n in 0..20_000 {
            let order = AxisOrder(ALL_ORDERS[n % ALL_ORDERS.len()]);
            let mut range = || {
                let lo = 6.0 * rng.next() - 3.0;
                // (Narrow, wide, or a whole turn and more.)
                let width = [0.3, 2.0, 4.5, 7.0][(rng.next() * 4.0) as usize % 4] * (0.5 + rng.next());
                Limit::between(lo, lo + width)
            };
            let limits = [range(), range(), range()];
            let axis = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize();
            let m = euler(order, [rng.next() * 6.0 - 3.0, rng.next() * 3.0 - 1.5, rng.next() * 6.0 - 3.0]);
            let about = TurnAbout::new(axis, m);
            let bounds = EulerBounds::new(limits);
            let turn = UnitTurn::new(rng.next() * 6.0 - 3.0);
            let near = [rng.next() * 4.0 - 2.0, rng.next() * 2.0 - 1.0, rng.next() * 4.0 - 2.0];
            let may = about.euler_elements(order).may_hold(&bounds, turn);
            if angles_inside(order, about.at(turn), near, limits).is_some() {
                inside += 1;
                assert!(may, "{order:?} {limits:?} {turn:?}: refused a rotation inside");
            } else {
                outside += 1;
                refused += usize::from(!may);
            }
        }
        assert!(inside > 2000 && outside > 2000, "{inside} inside, {outside} outside: too few to tell");
        assert!(refused * 10 > outside * 8, "only {refused} of {outside} refused");
    }

    #[test]
    fn euler_crossings_are_exactly_where_limits_start_or_stop_holding() {
        let wrap = |d: f64| (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let limits = [Limit::between(-0.7, 1.2), Limit::between(-0.4, 0.9), Limit::between(-2.0, 0.3)];
        let bounds = EulerBounds::new(limits);
        let orders = ALL_ORDERS;
        let axes = [DVec3::new(0.3, -0.8, 0.5), DVec3::new(-0.9, 0.1, 0.4), DVec3::Y];
        let (samples, mut changes, mut crossed) = (4000, 0, 0);
        for o in orders {
            let order = AxisOrder(o);
            for (n, axis) in axes.iter().enumerate() {
                let about = TurnAbout::new(axis.normalize(), euler(order, [0.2 * n as f64, 0.1, -0.4]));
                let mut crossings = about.euler_crossings(order, &bounds);
                let turns = crossings.as_mut_slice().to_vec();
                crossed += turns.len();
                // Each is a unit turn where an angle of one of the triples is on a bound.
                for t in &turns {
                    assert!((t.cos.hypot(t.sin) - 1.0).abs() < 1e-12, "{o:?} {n}: {t:?}");
                    let a = euler_angles(order, about.at(*t));
                    let on = euler_twins(a).iter().any(|tr| {
                        (0..3).any(|k| [limits[k].min, limits[k].max].iter().any(|&l| wrap(tr[k] - l).abs() < 1e-7))
                    });
                    assert!(on, "{o:?} {n}: {} is on no bound ({a:?})", t.angle());
                }
                // Wherever the limits start or stop holding, a crossing lies between.
                let at = |i: i32| -std::f64::consts::PI + std::f64::consts::TAU * f64::from(i) / f64::from(samples);
                let held_at = |i: i32| held(order, about.at(UnitTurn::new(at(i))), limits);
                for i in 0..samples {
                    if held_at(i) != held_at(i + 1) {
                        changes += 1;
                        let between = turns.iter().any(|t| (at(i)..=at(i + 1)).contains(&t.angle()));
                        assert!(between, "{o:?} {n}: a change between {} and {} with no crossing", at(i), at(i + 1));
                    }
                }
            }
        }
        assert!(changes > 20 && crossed > 100, "{changes} changes and {crossed} crossings: too few to tell");
    }
}
