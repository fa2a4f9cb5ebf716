//! Fast arctangent, sine and cosine for the tire's hot path (and the steering linkage and the
//! wheels' camber, which use the same functions).
//!
//! The Magic Formula spends most of its time in `atan`, `sin` and `cos` (about twenty
//! arctangents and ten sines or cosines per transient tire evaluation, in chains atan → atan →
//! sin that libm evaluates one after the other). These versions are branch-free, in plain f64
//! arithmetic (no FMA, so that every x86-64 and aarch64 build gives the same bits), so that
//! [`atan_lanes`] and [`sin_cos_pi_lanes`] evaluate several independent arguments in lockstep
//! and the compiler turns them into packed SIMD (two lanes per SSE2 instruction). Accuracy is
//! within a few ulp of libm:
//!
//! - [`atan`]: reduction by the nearest multiple c of π/4 (c = 0 below tan(π/8), π/4 up to
//!   tan(3π/8), π/2 beyond), atan x = c + atan t, t = (x − 1)/(x + 1) or −1/x, |t| ≤ tan(π/8);
//!   then t + t z P(z), z = t², P of degree 9 (Remez minimax in 60-digit arithmetic: 1.4·10⁻¹⁶
//!   relative). Measured against `f64::atan` over 2·10⁶ log-spaced points in [10⁻³⁰⁰, 10³⁰⁰]
//!   of both signs, 4·10⁵ points of [−20, 20] and the ulps around the reduction boundaries:
//!   relative error at most 4.3·10⁻¹⁶, 3 ulp, next to tan(π/8) (test
//!   `atan_matches_std_over_the_whole_range`).
//! - [`sin_cos_pi`], for |θ| ≤ π: half angle h = θ/2, sin h and cos h by odd and even
//!   polynomials of degree 15 and 14 on |h| ≤ π/2 (Remez, 7·10⁻¹⁶), sin θ = 2 sin h cos h,
//!   cos θ = (cos h − sin h)(cos h + sin h). Measured absolute error against `f64::sin_cos` on a
//!   dense grid of [−π, π]: at most 1.9·10⁻¹⁵ (test `sin_cos_pi_matches_std`). The Magic
//!   Formula's angles C·atan(..) lie in this range whenever its shape factors |C| ≤ 2.
//! - [`sin_cos`], any argument: reduction by the nearest multiple of π/2 (Cody–Waite, π/2 in
//!   two parts, exact for |x| ≤ [`REDUCTION_LIMIT`]), then [`sin_cos_pi`] of the remainder and a
//!   quarter-turn rotation; `f64::sin_cos` beyond the limit and for ∞, NaN. Measured absolute
//!   error on a dense grid of [−8, 8]: at most 3.4·10⁻¹⁶ (test `sin_cos_matches_std`).
//! - [`asin`], for the wheels' camber: atan(x / √(1 − x²)); absolute error at most 2.2·10⁻¹⁶
//!   for |x| ≤ 0.5 (test `asin_matches_std`).
//!
//! NaN propagates; atan(±∞) = ±π/2; atan(−0) = −0.

use std::f64::consts::{FRAC_2_PI, FRAC_PI_4};

/// tan(π/8) and tan(3π/8): the reduction's boundaries.
const TAN_PI_8: f64 = 0.414_213_562_373_095_03;
const TAN_3PI_8: f64 = 2.414_213_562_373_095;

/// atan t = t + t z P(z), z = t², |t| ≤ tan(π/8): minimax P (Remez; absolute error of P
/// 8.1·10⁻¹⁶ on z ∈ [0, tan²(π/8)], 1.4·10⁻¹⁶ relative on atan).
const ATAN_P: [f64; 10] = [
    -0.333_333_333_333_332_54,
    0.199_999_999_999_040_64,
    -0.142_857_142_669_728_5,
    0.111_111_096_888_308_24,
    -0.090_908_541_213_890_62,
    0.076_910_814_485_911_46,
    -0.066_498_733_225_826_86,
    0.057_378_267_674_523_774,
    -0.044_879_752_003_121_22,
    0.022_810_570_781_795_23,
];

/// sin h = h + h z S(z), z = h², |h| ≤ π/2 (Remez, absolute error 7.2·10⁻¹⁶).
const SIN_S: [f64; 7] = [
    -0.166_666_666_666_666_5,
    0.008_333_333_333_325_952,
    -0.000_198_412_698_364_782_9,
    2.755_731_805_728_784e-6,
    -2.505_197_304_675_723_4e-8,
    1.605_097_675_469_892_6e-10,
    -7.408_115_822_500_734e-13,
];

/// cos h = 1 − z/2 + z² C(z), z = h², |h| ≤ π/2 (Remez, absolute error 6.3·10⁻¹⁷).
const COS_C: [f64; 7] = [
    0.041_666_666_666_666_66,
    -0.001_388_888_888_888_477_6,
    2.480_158_729_891_819_6e-5,
    -2.755_731_857_416_913_6e-7,
    2.087_668_162_162_404_6e-9,
    -1.146_625_452_043_120_6e-11,
    4.646_466_498_943_712_5e-14,
];

const SIGN_BIT: u64 = 1 << 63;

/// π/2 = PIO2_HI + PIO2_LO: the first 33 bits (so that k·PIO2_HI is exact for |k| < 2²⁰) and
/// the rest (fdlibm's pio2_1, pio2_1t).
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;

/// Largest |x| that [`sin_cos`] reduces itself; beyond, it calls `f64::sin_cos`. The two-part
/// π/2 keeps the reduced argument exact to about 10⁻²¹·|x| up to here.
pub const REDUCTION_LIMIT: f64 = 1.0e5;

/// 1.5·2⁵²: adding and subtracting it rounds an |x| < 2⁵¹ to the nearest integer (f64::round
/// is a libm call on x86-64 without SSE4.1).
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// Arctangent, relative error ≤ 5·10⁻¹⁶ (module docs). Branch-free: one division, selects.
#[inline(always)]
pub fn atan(x: f64) -> f64 {
    // t = tan(atan a − c) = (a p − q)/(p + a q) with (p, q) = (1, 0), (1, 1), (0, 1) for
    // c = 0, π/4, π/2: a, (a − 1)/(a + 1), −1/a. Selects of constants only, so that the
    // division stays unconditional and the lanes vectorise. In the numerator a is bounded
    // (where p = 0, ∞·0 would be NaN); a NaN reaches t through the denominator.
    let a = x.abs();
    let p = if a > TAN_3PI_8 { 0.0 } else { 1.0 };
    let q = if a > TAN_PI_8 { 1.0 } else { 0.0 };
    let a_num = if a < 4.0 { a } else { 4.0 };
    let t = (a_num * p - q) / (p + a * q);
    let quarters = q + (1.0 - p);
    let z = t * t;
    let z2 = z * z;
    let z4 = z2 * z2;
    let z8 = z4 * z4;
    let p01 = ATAN_P[0] + ATAN_P[1] * z;
    let p23 = ATAN_P[2] + ATAN_P[3] * z;
    let p45 = ATAN_P[4] + ATAN_P[5] * z;
    let p67 = ATAN_P[6] + ATAN_P[7] * z;
    let p89 = ATAN_P[8] + ATAN_P[9] * z;
    let poly = ((p01 + p23 * z2) + (p45 + p67 * z2) * z4) + p89 * z8;
    // The result for |x| is ≥ 0: give it the sign of x.
    let r = quarters * FRAC_PI_4 + (t + t * z * poly);
    f64::from_bits(r.to_bits() ^ (x.to_bits() & SIGN_BIT))
}

/// (sin θ, cos θ) for |θ| ≤ π (beyond, the error grows quickly): absolute error ≤ 2.5·10⁻¹⁵
/// (module docs). Branch-free.
#[inline(always)]
pub fn sin_cos_pi(theta: f64) -> (f64, f64) {
    let h = 0.5 * theta;
    let z = h * h;
    let z2 = z * z;
    let z4 = z2 * z2;
    let s = ((SIN_S[0] + SIN_S[1] * z) + (SIN_S[2] + SIN_S[3] * z) * z2)
        + ((SIN_S[4] + SIN_S[5] * z) + SIN_S[6] * z2) * z4;
    let c = ((COS_C[0] + COS_C[1] * z) + (COS_C[2] + COS_C[3] * z) * z2)
        + ((COS_C[4] + COS_C[5] * z) + COS_C[6] * z2) * z4;
    let sin_h = h + h * z * s;
    let cos_h = (1.0 - 0.5 * z) + z2 * c;
    (2.0 * sin_h * cos_h, (cos_h - sin_h) * (cos_h + sin_h))
}

/// (sin x, cos x) for any x: absolute error ≤ 10⁻¹⁵ for |x| ≤ [`REDUCTION_LIMIT`] (module
/// docs); `f64::sin_cos` beyond and for non-finite x.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // Beyond the limit, and for ∞ and NaN.
    if x.abs() > REDUCTION_LIMIT || x.is_nan() {
        return x.sin_cos();
    }
    let k = (x * FRAC_2_PI + ROUNDER) - ROUNDER;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let quadrant = k as i64;
    let (sin_r, cos_r) = sin_cos_pi(r);
    // x = k π/2 + r: rotate by the quadrant k mod 4.
    let (s, c) = if quadrant & 1 != 0 {
        (cos_r, -sin_r)
    } else {
        (sin_r, cos_r)
    };
    if quadrant & 2 != 0 {
        (-s, -c)
    } else {
        (s, c)
    }
}

/// Sine, as [`sin_cos`] (the scalar Magic Formula of the tests).
#[cfg(test)]
#[inline]
pub fn sin(x: f64) -> f64 {
    sin_cos(x).0
}

/// Cosine, as [`sin_cos`].
#[inline]
pub fn cos(x: f64) -> f64 {
    sin_cos(x).1
}

/// Tangent, sin x / cos x from [`sin_cos`]: relative error a few 10⁻¹⁶ away from the poles,
/// growing as 10⁻²⁷/|cos x| near them (about 10⁻¹¹ at the f64 closest to π/2).
#[inline]
pub fn tan(x: f64) -> f64 {
    let (s, c) = sin_cos(x);
    s / c
}

/// Arcsine for |x| ≤ 1: atan(x / √(1 − x²)) through [`atan`] (x = ±1 gives ±π/2; NaN beyond),
/// for the wheels' camber. Measured against `f64::asin` (test `asin_matches_std`, a dense grid
/// of [−1, 1] and the 1000 ulps next to ±1): absolute error at most 2.2·10⁻¹⁶ for |x| ≤ 0.5
/// (camber up to 30°), 8·10⁻¹⁵ next to ±1, where 1 − x² cancels.
#[inline]
pub fn asin(x: f64) -> f64 {
    atan(x / (1.0 - x * x).sqrt())
}

/// [`atan`] of each lane, in lockstep (the compiler vectorises it).
#[inline(always)]
pub fn atan_lanes<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = atan(x[i]);
    }
    out
}

/// [`sin_cos_pi`] of each lane (|θ| ≤ π), in lockstep: (sines, cosines).
#[inline(always)]
pub fn sin_cos_pi_lanes<const N: usize>(theta: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        (s[i], c[i]) = sin_cos_pi(theta[i]);
    }
    (s, c)
}

/// [`sin_cos`] of each lane (any argument): (sines, cosines).
#[inline]
pub fn sin_cos_lanes<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        (s[i], c[i]) = sin_cos(x[i]);
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// Relative error of `f` against `reference` (absolute below `floor`).
    fn rel(f: f64, reference: f64, floor: f64) -> f64 {
        (f - reference).abs() / reference.abs().max(floor)
    }

    #[test]
    fn asin_matches_std() {
        // Dense grid of [-1, 1] plus the ulps next to the ends, where √(1 - x²) loses digits.
        let (mut inner, mut worst): (f64, f64) = (0.0, 0.0);
        let mut check = |x: f64| {
            let e = (asin(x) - x.asin()).abs();
            worst = worst.max(e);
            if x.abs() <= 0.5 {
                inner = inner.max(e);
            }
        };
        for i in -1_000_000..=1_000_000 {
            check(i as f64 * 1e-6);
        }
        let mut x = 1.0f64;
        for _ in 0..1000 {
            check(x);
            check(-x);
            x = f64::from_bits(x.to_bits() - 1);
        }
        eprintln!("asin: largest absolute error {inner:e} for |x| <= 0.5, {worst:e} overall");
        assert!(inner < 3e-16 && worst < 1e-14, "{inner:e} {worst:e}");
        assert_eq!(asin(1.0), std::f64::consts::FRAC_PI_2);
        assert_eq!(asin(-1.0), -std::f64::consts::FRAC_PI_2);
        assert!(asin(1.5).is_nan());
    }

    #[test]
    fn atan_matches_std_over_the_whole_range() {
        let mut worst: f64 = 0.0;
        let mut at = 0.0;
        let mut check = |x: f64| {
            let e = rel(atan(x), x.atan(), f64::MIN_POSITIVE);
            if e > worst {
                worst = e;
                at = x;
            }
        };
        // Log-spaced magnitudes 1e-300 .. 1e300, both signs.
        let n = 1_000_000;
        for i in 0..=n {
            let x = 10f64.powf(-300.0 + 600.0 * i as f64 / n as f64);
            check(x);
            check(-x);
        }
        // Dense linear sweep where the MF lives, and around every reduction boundary.
        for i in -200_000..=200_000 {
            check(i as f64 * 1e-4);
        }
        for b in [TAN_PI_8, TAN_3PI_8] {
            let mut x = b;
            for _ in 0..200 {
                check(x);
                check(-x);
                x = f64::from_bits(x.to_bits() + 1);
            }
            let mut x = b;
            for _ in 0..200 {
                check(x);
                x = f64::from_bits(x.to_bits() - 1);
            }
        }
        for x in [f64::MAX, -f64::MAX, 1e300, 1e301, f64::EPSILON, 1e-308] {
            check(x);
        }
        eprintln!("atan worst {worst:e} at {at:e}");
        assert!(worst < 5e-16, "max relative error {worst:e} at {at:e}");
        // Special values.
        assert_eq!(atan(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(atan(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(atan(f64::INFINITY), FRAC_PI_2);
        assert_eq!(atan(f64::NEG_INFINITY), -FRAC_PI_2);
        assert!(atan(f64::NAN).is_nan());
        // Odd and monotone across a boundary.
        assert_eq!(atan(-0.7), -atan(0.7));
        let mut x = 1.0 - 1e-12;
        let mut last = atan(x);
        for _ in 0..100 {
            x += 2e-14;
            let v = atan(x);
            assert!(v >= last);
            last = v;
        }
    }

    #[test]
    fn sin_cos_matches_std() {
        let mut worst: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (rs, rc) = x.sin_cos();
            worst = worst.max((s - rs).abs()).max((c - rc).abs());
        };
        // The MF's arguments: C·atan(..) with C up to about 2.
        let n = 2_000_000;
        for i in -n..=n {
            check(8.0 * i as f64 / n as f64);
        }
        for x in [
            1e-300,
            -1e-300,
            1e-9,
            FRAC_PI_2,
            -FRAC_PI_2,
            std::f64::consts::PI,
        ] {
            check(x);
        }
        eprintln!("sin_cos worst {worst:e}");
        assert!(worst < 1e-15, "max absolute error {worst:e}");
        // Farther out the reduction still holds (absolute error grows as ulp(x)).
        let mut far: f64 = 0.0;
        for i in 0..100_000 {
            let x = -REDUCTION_LIMIT + 2.0 * REDUCTION_LIMIT * i as f64 / 100_000.0 + 0.123;
            let (s, c) = sin_cos(x);
            let (rs, rc) = x.sin_cos();
            far = far.max((s - rs).abs()).max((c - rc).abs());
        }
        eprintln!("far {far:e}");
        assert!(far < 1e-15, "far {far:e}");
        // Fallback and special values.
        assert_eq!(sin_cos(1e6), 1e6f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin(0.0), 0.0);
        assert_eq!(cos(0.0), 1.0);
        assert_eq!(sin(-0.3), -sin(0.3));
    }

    #[test]
    fn sin_cos_pi_matches_std() {
        let mut worst: f64 = 0.0;
        let n = 2_000_000;
        for i in -n..=n {
            let x = std::f64::consts::PI * i as f64 / n as f64;
            let (s, c) = sin_cos_pi(x);
            let (rs, rc) = x.sin_cos();
            worst = worst.max((s - rs).abs()).max((c - rc).abs());
        }
        eprintln!("sin_cos_pi worst {worst:e}");
        assert!(worst < 2.5e-15, "max absolute error {worst:e}");
        assert_eq!(sin_cos_pi(0.0), (0.0, 1.0));
        assert!(sin_cos_pi(f64::NAN).0.is_nan());
    }

    #[test]
    fn lanes_equal_the_scalar_functions_bit_for_bit() {
        let x = [0.3, -2.0, 5.0, 0.01, 1.2, -0.7, 1e6, f64::NEG_INFINITY, 0.0];
        let a = atan_lanes(x);
        let theta = [0.3, -2.0, 3.1, 0.01, 1.2, -0.7, -3.0, 1e-300, 0.0];
        let (s, c) = sin_cos_pi_lanes(theta);
        let (gs, gc) = sin_cos_lanes(x);
        for i in 0..x.len() {
            assert_eq!(a[i].to_bits(), atan(x[i]).to_bits());
            assert_eq!(s[i].to_bits(), sin_cos_pi(theta[i]).0.to_bits());
            assert_eq!(c[i].to_bits(), sin_cos_pi(theta[i]).1.to_bits());
            assert_eq!(gs[i].to_bits(), sin(x[i]).to_bits());
            assert_eq!(gc[i].to_bits(), cos(x[i]).to_bits());
        }
    }

    #[test]
    fn tan_matches_std() {
        let mut worst: f64 = 0.0;
        for i in -100_000..=100_000 {
            // Up to 89.9° of either sign.
            let x = 1.5690509975429023 * i as f64 / 100_000.0;
            worst = worst.max(rel(tan(x), x.tan(), 1e-300));
        }
        eprintln!("tan worst {worst:e}");
        assert!(worst < 1e-15, "{worst:e}");
        let x = FRAC_PI_2; // closest f64 to π/2
        assert!(
            rel(tan(x), x.tan(), 1.0) < 1e-10,
            "{} vs {}",
            tan(x),
            x.tan()
        );
    }
}
