//! Elementary rotations and Euler products.

use super::channel::AxisOrder;
use super::skeleton::Limit;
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

/// `sin_cos_near(v)` from `entry` when it holds `v` bit for bit, else computed into it.
/// (An entry only ever holds a value with its own `sin_cos_near`, or NaN with NaNs, so
/// whichever dof or character left it, a match is exact.)
#[inline(always)]
pub(crate) fn sin_cos_near_cached(entry: &mut (f64, (f64, f64)), v: f64) -> (f64, f64) {
    if entry.0.to_bits() != v.to_bits() {
        *entry = (v, sin_cos_near(v));
    }
    entry.1
}

/// `(sin x, cos x)` within 2 ulps of [`f64::sin_cos`], inlined and without its calls: the
/// solver's passes and the ECS Forward pass (whose output is `f32`) take it, while
/// `forward_kinematics`, which the FK references check, keeps `f64::sin_cos`. fdlibm's
/// kernels on [−π/4, π/4] after a Cody–Waite reduction by π/2; outside |x| < 10⁵ (and for
/// NaN) it is `f64::sin_cos`.
#[inline]
#[allow(clippy::excessive_precision)] // the constants as fdlibm publishes them
pub(crate) fn sin_cos_near(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 1e5 {
        return x.sin_cos();
    }
    // π/2 in three parts (fdlibm's pio2_1, pio2_2, pio2_2t): q·P1 and q·P2 are exact.
    const P1: f64 = 1.570_796_326_734_125_614_17;
    const P2: f64 = 6.077_100_506_303_965_976_6e-11;
    const P3: f64 = 2.022_266_248_795_950_631_54e-21;
    // Round to nearest without a libm call: 1.5·2⁵² leaves no fraction bits.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let shifted = x * std::f64::consts::FRAC_2_PI + SHIFTER;
    let q = shifted - SHIFTER;
    let r = ((x - q * P1) - q * P2) - q * P3;
    let z = r * r;
    let sin = {
        const S: [f64; 6] = [
            -1.666_666_666_666_663_243_48e-1,
            8.333_333_333_322_489_461_24e-3,
            -1.984_126_982_985_794_931_34e-4,
            2.755_731_370_707_006_767_89e-6,
            -2.505_076_025_340_686_341_95e-8,
            1.589_690_995_211_550_102_21e-10,
        ];
        let t = S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])));
        r + z * r * (S[0] + z * t)
    };
    let cos = {
        const C: [f64; 6] = [
            4.166_666_666_666_660_190_37e-2,
            -1.388_888_888_887_410_957_49e-3,
            2.480_158_728_947_672_941_78e-5,
            -2.755_731_435_139_066_330_35e-7,
            2.087_572_321_298_174_827_90e-9,
            -1.135_964_755_778_819_482_65e-11,
        ];
        let t = z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
        let h = 0.5 * z;
        let w = 1.0 - h;
        w + (((1.0 - w) - h) + z * t)
    };
    match shifted.to_bits() & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

/// `y.atan2(x)` within 2 ulps of [`f64::atan2`], inlined and without its calls, for the
/// solver's Euler decompositions: fdlibm's `atan` kernel on `|y/x|`, its argument reduced
/// from `|y|` and `|x|` by one division, turned into the quadrant with π in two parts.
/// Where either is 0 or beyond 2¹⁰⁰⁰, not finite, or their ratio is beyond 2⁶⁰ either way,
/// it is `f64::atan2`.
#[inline]
#[allow(clippy::excessive_precision, clippy::approx_constant)] // the constants as fdlibm publishes them
pub(crate) fn atan2_near(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    // (False for a NaN, a zero or an infinity.)
    let (tiny, huge) = (1.0 / (1u64 << 60) as f64, (1u64 << 60) as f64);
    if !(ay > ax * tiny && ay < ax * huge && ax.max(ay) < 1e300) {
        return y.atan2(x);
    }
    // atan(v) for v > 0: v moved near 0 by atan(v) = atan(c) + atan((v − c)/(1 + c·v)).
    const HI: [f64; 4] = [
        4.636_476_090_008_060_935_15e-1,
        7.853_981_633_974_482_789_99e-1,
        9.827_937_232_473_290_540_82e-1,
        1.570_796_326_794_896_558_00,
    ];
    const LO: [f64; 4] = [
        2.269_877_745_296_168_709_24e-17,
        3.061_616_997_868_383_017_93e-17,
        1.390_331_103_123_099_845_16e-17,
        6.123_233_995_736_766_035_87e-17,
    ];
    const T: [f64; 11] = [
        3.333_333_333_333_293_180_27e-1,
        -1.999_999_999_987_648_324_76e-1,
        1.428_571_427_250_346_637_11e-1,
        -1.111_111_040_546_235_578_80e-1,
        9.090_887_133_436_506_561_96e-2,
        -7.691_876_205_044_829_994_95e-2,
        6.661_073_137_387_531_206_69e-2,
        -5.833_570_133_790_573_486_45e-2,
        4.976_877_994_615_932_360_17e-2,
        -3.653_157_274_421_691_552_70e-2,
        1.628_582_011_536_578_236_23e-2,
    ];
    // (v = ay/ax: each reduced argument over one division of ay and ax.)
    let (id, v) = if ay < 0.4375 * ax {
        (None, ay / ax)
    } else if ay < 0.6875 * ax {
        (Some(0), (2.0 * ay - ax) / (2.0 * ax + ay))
    } else if ay < 1.1875 * ax {
        (Some(1), (ay - ax) / (ay + ax))
    } else if ay < 2.4375 * ax {
        (Some(2), (ay - 1.5 * ax) / (ax + 1.5 * ay))
    } else {
        (Some(3), -ax / ay)
    };
    let z = v * v;
    let w = z * z;
    let s1 = z * (T[0] + w * (T[2] + w * (T[4] + w * (T[6] + w * (T[8] + w * T[10])))));
    let s2 = w * (T[1] + w * (T[3] + w * (T[5] + w * (T[7] + w * T[9]))));
    let a = match id {
        None => v - v * (s1 + s2),
        Some(i) => HI[i] - ((v * (s1 + s2) - LO[i]) - v),
    };
    // π in two parts (fdlibm's pi and pi_lo).
    const PI_LO: f64 = 1.224_646_799_147_353_177_2e-16;
    let pi = std::f64::consts::PI;
    match (x < 0.0, y < 0.0) {
        (false, false) => a,
        (false, true) => -a,
        (true, false) => pi - (a - PI_LO),
        (true, true) => (a - PI_LO) - pi,
    }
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

/// `x.asin()` for `x` in [−1, 1], within a few ulps of [`f64::asin`], inlined: the
/// arctangent of `x` over `√((1 − x)(1 + x))`, whose factors keep their digits near |x| = 1.
#[inline]
pub(crate) fn asin_near(x: f64) -> f64 {
    atan2_near(x, ((1.0 - x) * (1.0 + x)).sqrt())
}

/// Euler rotation: `order` lists the axes in the order they are applied, and
/// `angles[i]` belongs to axis `order.0[i]`, as `axis a b c ORDER` is written.
/// So `XYZ` gives `Rz(c)·Ry(b)·Rx(a)` and `ZYX` gives `Rx(c)·Ry(b)·Rz(a)`.
pub fn euler(order: AxisOrder, angles: [f64; 3]) -> DMat3 {
    let [a, b, c] = order.0;
    axis_rotation(c, angles[2]) * axis_rotation(b, angles[1]) * axis_rotation(a, angles[0])
}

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

    /// The turns `θ` where an Euler angle of `R(axis, θ)·m` in `order` (of either triple,
    /// by any whole turns) meets one of its `bounds`: where a limit starts or stops holding
    /// as the rotation turns. Each is a root of `f + a·cos θ + b·sin θ = 0`, found as its
    /// cosine and sine without a trigonometric call. (Where the middle angle is at ±90° the
    /// first and last are not tracked.)
    pub(crate) fn euler_crossings(&self, order: AxisOrder, bounds: &EulerBounds) -> Crossings {
        let [i, j, k] = order.0;
        let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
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
        let sides = [(s * self.element(k, j), self.element(k, k)), (s * self.element(j, i), self.element(i, i))];
        for ((y, x), n) in sides.into_iter().zip([0, 2]) {
            for &(sin, cos) in bounds.of(n) {
                push(y * cos - x * sin);
            }
        }
        // The middle angle, asin(−s·e(k, i)) or its twin, meets `l` where its sine is `sin l`.
        let mid = -s * self.element(k, i);
        for &(sin, _) in bounds.of(1) {
            push(mid - DVec3::X * sin);
        }
        out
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

/// Of the two Euler triples of one rotation, `t` and `(a + π, π − b, c + π)`, the one
/// nearest `near`, each angle turned by whole turns towards its own in `near`.
pub(crate) fn nearest_twin(t: [f64; 3], near: [f64; 3]) -> [f64; 3] {
    let candidates = euler_twins(t).map(|t| [0, 1, 2].map(|k| turned_towards(t[k], near[k])));
    if gap(&candidates[1], &near) < gap(&candidates[0], &near) { candidates[1] } else { candidates[0] }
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

/// Element (`row`, `col`) of `m`, read from its columns in memory (a column's `DVec3`
/// index is a branch on each coordinate).
#[inline(always)]
fn entry(m: &DMat3, row: usize, col: usize) -> f64 {
    let elements: &[f64; 9] = m.as_ref();
    elements[3 * col + row]
}

/// Whether `m` is where [`euler_angles`] in `order` takes the first angle as 0.
fn at_gimbal_lock(order: AxisOrder, m: &DMat3) -> bool {
    let [i, _, k] = order.0;
    entry(m, k, i).abs() >= 1.0 - 1e-12
}

/// A rotation's two Euler triples: `t` and `(a + π, π − b, c + π)`.
fn euler_twins([a, b, c]: [f64; 3]) -> [[f64; 3]; 2] {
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

    /// The six axis orders.
    const ALL_ORDERS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];

    /// Whether any triple of `m` (either twin, by whole turns) is inside `limits`.
    fn held(order: AxisOrder, m: DMat3, limits: [Limit; 3]) -> bool {
        nearest_twin_inside(euler_angles(order, m), [0.0; 3], limits).is_some()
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

    /// `atan2_near` is within 2 ulps of `f64::atan2` over the unit square, across scales,
    /// and at the edges it hands to it (zeros, infinities, NaN, extreme ratios).
    #[test]
    fn atan2_near_is_within_two_ulps_of_std() {
        use crate::kinematics::test_support::Lcg;
        let ulps = |a: f64, b: f64| {
            if a == b || (a.is_nan() && b.is_nan()) {
                return 0;
            }
            let key = |v: f64| {
                let i = v.to_bits() as i64;
                if i < 0 { i64::MIN - i } else { i }
            };
            (key(a) - key(b)).unsigned_abs()
        };
        let mut rng = Lcg(9);
        let mut worst = 0;
        for k in 0..400_000 {
            let scale = if k % 4 == 0 { 10f64.powf(12.0 * rng.next() - 6.0) } else { 1.0 };
            let (y, x) = ((2.0 * rng.next() - 1.0) * scale, 2.0 * rng.next() - 1.0);
            worst = worst.max(ulps(atan2_near(y, x), y.atan2(x)));
        }
        // Either side of where the reduction changes its argument.
        for ratio in [0.4375, 0.6875, 1.1875, 2.4375] {
            for k in 0..4000 {
                let x = 0.5 + rng.next();
                let y = x * ratio * (1.0 + 1e-6 * (rng.next() - 0.5)) * if k % 2 == 0 { 1.0 } else { -1.0 };
                let x = if k % 4 < 2 { x } else { -x };
                worst = worst.max(ulps(atan2_near(y, x), y.atan2(x)));
            }
        }
        assert!(worst <= 2, "{worst} ulps");
        let edges = [0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        for y in edges {
            for x in edges {
                assert!(ulps(atan2_near(y, x), y.atan2(x)) <= 2, "atan2({y}, {x})");
            }
        }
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
    fn asin_near_is_within_four_ulps_of_std() {
        use crate::kinematics::test_support::Lcg;
        let mut rng = Lcg(29);
        let ulp = |v: f64| (v.abs() * f64::EPSILON).max(f64::MIN_POSITIVE);
        let mut xs: Vec<f64> = (0..20_000).map(|_| 2.0 * rng.next() - 1.0).collect();
        // Near the ends, where the cosine's factor is small, and near 0.
        for k in 1..=52 {
            let d = 0.5f64.powi(k);
            xs.extend([1.0 - d, d - 1.0, d, -d]);
        }
        xs.extend([-1.0, 0.0, -0.0, 1.0, 0.5, -0.5]);
        for x in xs {
            let (near, std) = (asin_near(x), x.asin());
            assert!((near - std).abs() <= 4.0 * ulp(std), "asin({x:e}): {near:e} against {std:e}");
        }
        assert!(asin_near(f64::NAN).is_nan());
    }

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

    #[test]
    fn sin_cos_near_is_within_two_ulps_of_std() {
        let ulp = |v: f64| (v.abs().max(f64::MIN_POSITIVE) * f64::EPSILON).max(f64::MIN_POSITIVE);
        let mut worst: f64 = 0.0;
        let mut x = -40.0;
        while x < 40.0 {
            for v in [x, x * 1e-6, x * 2000.0] {
                let ((s, c), (rs, rc)) = (sin_cos_near(v), v.sin_cos());
                // In ulps of the larger of the pair (a value near 0 is judged against 1).
                let scale = ulp(rs.abs().max(rc.abs()));
                worst = worst.max((s - rs).abs() / scale).max((c - rc).abs() / scale);
            }
            x += 0.000_731;
        }
        assert!(worst <= 2.0, "worst {worst} ulps");
        // Quarter turns land in the right quadrant, and the fallbacks are std's.
        for k in -8..=8 {
            let v = k as f64 * std::f64::consts::FRAC_PI_2;
            let ((s, c), (rs, rc)) = (sin_cos_near(v), v.sin_cos());
            assert!((s - rs).abs() < 1e-15 && (c - rc).abs() < 1e-15, "{k}");
        }
        for v in [1e6, -3e7, f64::INFINITY] {
            let ((s, c), (rs, rc)) = (sin_cos_near(v), v.sin_cos());
            assert!(s.to_bits() == rs.to_bits() && c.to_bits() == rc.to_bits(), "{v}");
        }
        assert!(sin_cos_near(f64::NAN).0.is_nan());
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
