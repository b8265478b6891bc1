//! Sines, cosines and arctangents within a few ulps of libm's, inlined and without its
//! calls, for the solver's passes (fdlibm's kernels).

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

/// `x.asin()` for `x` in [−1, 1], within a few ulps of [`f64::asin`], inlined: the
/// arctangent of `x` over `√((1 − x)(1 + x))`, whose factors keep their digits near |x| = 1.
#[inline]
pub(crate) fn asin_near(x: f64) -> f64 {
    atan2_near(x, ((1.0 - x) * (1.0 + x)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
