//! Fast `f32` elementary functions for the control step.
//!
//! # Design
//! On `thumbv7em-none-eabihf`, `libm::sinf` and `libm::cosf` reduce their
//! argument in `f64`, which is soft-float on the Cortex-M4F, and `libm::sqrtf`
//! is a bit-by-bit software square root there; `core` has no `f32::sqrt`
//! either. The control step therefore uses the functions below: single
//! precision, branch-light, no tables, no `f64`.
//!
//! | function | domain | measured worst error | bound the tests assert |
//! |---|---|---|---|
//! | [`sin_cos`] | \|x\| ≤ 8π | 9.2e-8 absolute | 1.5e-7 |
//! | [`sin_cos`] | \|x\| ≤ [`SIN_COS_FAST_RANGE`] | 7.5e-7 absolute (reduction) | 1.5e-6 |
//! | [`exp`] | −87.3 ≤ x ≤ 88.7 | 1.2e-7 relative | 2e-7 |
//! | [`sqrt`] | all positive `f32` | 8.8e-8 relative | 1.5e-7 |
//!
//! Beyond [`SIN_COS_FAST_RANGE`] `sin_cos` takes a slower reduction in
//! `f64` (within 2.5e-7 up to 4·10⁸ rad): the drive never gets there.
//!
//! The polynomial coefficients are this project's own Lawson (iteratively
//! reweighted least-squares) minimax fits, rounded to `f32`; the fit script is
//! reproduced in docs/performance.md ("Fast math").

/// π.
pub const PI: f32 = core::f32::consts::PI;
/// 2π.
pub const TAU: f32 = core::f32::consts::TAU;
/// √3.
pub const SQRT_3: f32 = 1.732_050_8;
/// 1/√3.
pub const FRAC_1_SQRT_3: f32 = 0.577_350_26;

/// Beyond this magnitude (rad) [`sin_cos`] falls back to `libm` so that its
/// result stays correct; the drive keeps its angles wrapped to [−π, π) and
/// never leaves the fast path.
pub const SIN_COS_FAST_RANGE: f32 = 65_536.0;

// π/2 split in three parts (Cody–Waite) so that q·PIO2_1 and q·PIO2_2 are
// exact for |q| < 2^16: PIO2_1 has 9 significant bits.
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;
const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;

// sin r ≈ r + r³(S1 + r²(S2 + r² S3)), cos r ≈ 1 − r²/2 + r⁴(C1 + r²(C2 + r² C3))
// on |r| ≤ π/4; fit errors 3.8e-9 (sin, relative) and 1.2e-10 (cos, relative).
const S1: f32 = -1.666_665_5e-1;
const S2: f32 = 8.332_161e-3;
const S3: f32 = -1.951_528_4e-4;
const C1: f32 = 4.166_664_6e-2;
const C2: f32 = -1.388_731_6e-3;
const C3: f32 = 2.443_315_5e-5;

/// Sine and cosine of `x` (rad), computed together: `(sin x, cos x)`.
///
/// The argument is reduced to r ∈ [−π/4, π/4] and a quadrant; both results
/// come from the same reduction, which is what Park and inverse Park need.
/// NaN in, NaN out; an infinite argument gives NaN, as `libm` does.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
pub fn sin_cos(x: f32) -> (f32, f32) {
    if !(abs(x) <= SIN_COS_FAST_RANGE) {
        // Outside the fast range, or NaN (the comparison is false for NaN).
        return sin_cos_far(x);
    }
    // Round x·2/π to the nearest integer q by the 1.5·2²³ trick: the sum's
    // low mantissa bits hold q in two's complement (|q| < 2²²).
    let shifted = x * FRAC_2_PI + ROUND_MAGIC;
    let quadrant = shifted.to_bits();
    let qf = shifted - ROUND_MAGIC;
    let r = ((x - qf * PIO2_1) - qf * PIO2_2) - qf * PIO2_3;
    quadrant_kernel(r, quadrant)
}

/// sin and cos of `q·π/2 + r` for |r| ≤ π/4 (the low two bits of `quadrant`
/// are q mod 4).
#[inline(always)]
fn quadrant_kernel(r: f32, quadrant: u32) -> (f32, f32) {
    let r2 = r * r;
    let s = r + r * r2 * (S1 + r2 * (S2 + r2 * S3));
    let c = 1.0 - 0.5 * r2 + r2 * r2 * (C1 + r2 * (C2 + r2 * C3));
    let (sn, cs) = if quadrant & 1 == 0 { (s, c) } else { (c, -s) };
    if quadrant & 2 == 0 {
        (sn, cs)
    } else {
        (-sn, -cs)
    }
}

/// [`sin_cos`] beyond [`SIN_COS_FAST_RANGE`]: the same reduction in `f64`
/// (soft-float, already linked for the commissioning's fits), with π/2 in
/// two parts, the first of 25 bits so that q·π/2 is exact for |q| < 2²⁸;
/// then the kernel. Within 2.5e-7 up to 4·10⁸ rad, degrading as
/// |x|·2e-16 beyond. From 2⁵⁰ rad (where `f32` angles are 2²⁷ rad apart and
/// their sine means nothing) it gives (0, 1). Out of line and free of
/// `libm`'s sinf/cosf, whose table-driven reduction is 3.5 KiB of the
/// firmware image.
#[cold]
#[inline(never)]
fn sin_cos_far(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    if !(abs(x) < 1.125_899_9e15) {
        return (0.0, 1.0);
    }
    let xd = f64::from(x);
    // Round x·2/π to q by the 1.5·2⁵² trick (|x·2/π| < 2⁵¹ here).
    let shifted = xd * core::f64::consts::FRAC_2_PI + 6_755_399_441_055_744.0;
    let quadrant = shifted.to_bits() as u32;
    let q = shifted - 6_755_399_441_055_744.0;
    let r = (xd - q * PIO2_HI_64) - q * PIO2_LO_64;
    quadrant_kernel(r as f32, quadrant)
}

/// π/2 to 25 significant bits (exact: 26 353 589/2²⁴) and the rest.
const PIO2_HI_64: f64 = 1.570_796_310_901_641_8;
const PIO2_LO_64: f64 = 1.589_325_477_352_819_6e-8;

/// 1.5·2²³: adding it to |y| < 2²² rounds y to an integer (round to nearest
/// even) and leaves that integer in the low mantissa bits.
const ROUND_MAGIC: f32 = 12_582_912.0;

/// Sine of `x` (rad); see [`sin_cos`].
#[inline]
pub fn sin(x: f32) -> f32 {
    sin_cos(x).0
}

/// Cosine of `x` (rad); see [`sin_cos`].
#[inline]
pub fn cos(x: f32) -> f32 {
    sin_cos(x).1
}

const LOG2_E: f32 = core::f32::consts::LOG2_E;
// ln 2 = LN2_HI + LN2_LO, LN2_HI with 16 trailing zero bits so n·LN2_HI is exact.
const LN2_HI: f32 = 0.693_145_75;
const LN2_LO: f32 = 1.428_606_8e-6;
// e^r ≈ 1 + r + r²(E2 + r(E3 + r(E4 + r(E5 + r E6)))) on |r| ≤ ln2/2, fit error 3.1e-9.
const E2: f32 = 0.499_999_94;
const E3: f32 = 0.166_665_21;
const E4: f32 = 4.166_839e-2;
const E5: f32 = 8.368_71e-3;
const E6: f32 = 1.381_460_5e-3;
/// Largest argument whose exponential is finite in `f32`.
const EXP_MAX: f32 = 88.722_83;
/// Below this argument the exponential is smaller than the smallest
/// subnormal `f32` and rounds to zero.
const EXP_UNDERFLOW: f32 = -103.972_08;

/// e^x.
///
/// Overflows to +∞ above 88.72, underflows to +0 below −103.97, gradual
/// underflow (subnormals) in between; NaN in, NaN out.
#[cfg_attr(not(feature = "size"), inline)]
#[cfg_attr(feature = "size", inline(never))]
pub fn exp(x: f32) -> f32 {
    if x > EXP_MAX {
        return f32::INFINITY;
    }
    if x < EXP_UNDERFLOW {
        return 0.0;
    }
    if x.is_nan() {
        return x;
    }
    let n = (x * LOG2_E + copysign(0.5, x)) as i32;
    let nf = n as f32;
    let r = (x - nf * LN2_HI) - nf * LN2_LO;
    let p = 1.0 + r + r * r * (E2 + r * (E3 + r * (E4 + r * (E5 + r * E6))));
    scale_by_pow2(p, n)
}

/// e^(−x) for x ≥ 0, for the ERL's N(S): arguments beyond 87 are clamped
/// (e^(−87) = 1.6e-38, negligible against δ₀ ≥ 1e-38), so the result is a
/// normal number and the scaling needs no branches. NaN in, NaN out, by
/// propagation (the clamp's comparison is false for NaN, and NaN times any
/// scale is NaN), with no test of its own.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
pub fn exp_neg(x: f32) -> f32 {
    let x = if x > 87.0 { 87.0 } else { x };
    // n = round(−x·log₂e) ∈ [−126, 0] by the rounding trick (see sin_cos).
    let shifted = -x * LOG2_E + ROUND_MAGIC;
    let nf = shifted - ROUND_MAGIC;
    let r = (-x - nf * LN2_HI) - nf * LN2_LO;
    // Estrin's scheme: the same polynomial as `exp`, shorter dependency chain.
    let r2 = r * r;
    let p = (1.0 + r) + r2 * ((E2 + r * E3) + r2 * ((E4 + r * E5) + r2 * E6));
    // 2ⁿ: n + 127 into the exponent field; n is the low bits of `shifted`.
    let n = (shifted.to_bits() as i32).wrapping_sub(ROUND_MAGIC.to_bits() as i32);
    // For a NaN argument n is garbage, but p is NaN and so is the product.
    let scale = f32::from_bits((n.wrapping_add(127) as u32) << 23);
    p * scale
}

/// p·2ⁿ for n ∈ [−150, 128], without overflow in the exponent field.
#[inline]
fn scale_by_pow2(p: f32, n: i32) -> f32 {
    if n > 127 {
        p * pow2(127) * pow2(n - 127)
    } else if n < -126 {
        p * pow2(-126) * pow2(n + 126)
    } else {
        p * pow2(n)
    }
}

/// 2ⁿ for n ∈ [−126, 127] as an exact `f32`.
#[inline]
fn pow2(n: i32) -> f32 {
    // n + 127 ∈ [1, 254]: a normal biased exponent.
    f32::from_bits(((n + 127) as u32) << 23)
}

/// Square root of `x`.
///
/// √(−0) = −0, √(+∞) = +∞, negative or NaN gives NaN. Three Newton steps on the
/// reciprocal square root from the usual bit-level first guess, then one on the
/// square root itself.
#[cfg_attr(not(feature = "size"), inline)]
#[cfg_attr(feature = "size", inline(never))]
pub fn sqrt(x: f32) -> f32 {
    if !(x > 0.0) {
        // 0, −0, negative or NaN.
        return if x == 0.0 { x } else { f32::NAN };
    }
    if x == f32::INFINITY {
        return x;
    }
    if x < f32::MIN_POSITIVE {
        // Subnormal: scale by 2^24 (exact), take the root, scale back by 2^-12.
        return sqrt_normal(x * 16_777_216.0) * (1.0 / 4096.0);
    }
    sqrt_normal(x)
}

/// Square root of an `f64` `x`, for the commissioning's fits (not the
/// control step): the `f32` [`sqrt`] of the mantissa scaled to [1, 4) as
/// the first guess, one Newton step in `f64` (relative error below 1e-14,
/// against 1.1e-16 correctly rounded), and the halved exponent.
/// `libm::sqrt` would add its own tables and a software `f64` iteration to
/// the firmware image. √(±0) = ±0, √(+∞) = +∞, negative or NaN gives NaN.
pub fn sqrt_f64(x: f64) -> f64 {
    if !(x > 0.0) {
        return if x == 0.0 { x } else { f64::NAN };
    }
    if x == f64::INFINITY {
        return x;
    }
    // Subnormal: 2^54 (exact) brings it to a normal number; 2^-27 back.
    let (x, back) = if x < f64::MIN_POSITIVE {
        (x * 18_014_398_509_481_984.0, 1.0 / 134_217_728.0)
    } else {
        (x, 1.0)
    };
    let e = ((x.to_bits() >> 52) & 0x7ff) as i64 - 1023;
    let half_e = e.div_euclid(2);
    // m = x·2^(−2·half_e) ∈ [1, 4): the exponent field set to e − 2·half_e.
    let m_bits = (x.to_bits() & 0x000f_ffff_ffff_ffff) | (((e - 2 * half_e + 1023) as u64) << 52);
    let m = f64::from_bits(m_bits);
    let s0 = f64::from(sqrt(m as f32));
    let s = 0.5 * (s0 + m / s0);
    s * f64::from_bits(((half_e + 1023) as u64) << 52) * back
}

#[inline]
fn sqrt_normal(x: f32) -> f32 {
    let half = 0.5 * x;
    let mut y = f32::from_bits(0x5f37_59df - (x.to_bits() >> 1));
    y *= 1.5 - half * y * y;
    y *= 1.5 - half * y * y;
    y *= 1.5 - half * y * y;
    let s = x * y;
    // One Newton step on s² = x, with y ≈ 1/s.
    s + 0.5 * y * (x - s * s)
}

/// Wraps an angle (rad) to [−π, π).
///
/// Exact for |x| < 3π (one subtraction of 2π); larger arguments take a
/// rounding path. NaN in, NaN out.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
pub fn wrap_pi(x: f32) -> f32 {
    if x >= PI {
        let y = x - TAU;
        if y < PI { y } else { wrap_far(x) }
    } else if x < -PI {
        let y = x + TAU;
        if y >= -PI { y } else { wrap_far(x) }
    } else {
        x
    }
}

#[cold]
fn wrap_far(x: f32) -> f32 {
    if !x.is_finite() {
        return f32::NAN;
    }
    let y = libm::remainderf(x, TAU);
    // remainderf gives [−π, π]; fold the upper end.
    if y >= PI { y - TAU } else { y }
}

/// |x|.
#[inline]
pub fn abs(x: f32) -> f32 {
    x.abs()
}

/// `magnitude` with the sign of `sign`.
#[inline]
pub fn copysign(magnitude: f32, sign: f32) -> f32 {
    magnitude.copysign(sign)
}

/// The signum function of the paper: sign(0) = 0 (unlike `f32::signum`,
/// whose value at +0 is +1). NaN in, NaN out.
#[inline]
pub fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0 // 0 for ±0, NaN for NaN
    }
}

/// xⁿ for a small positive integer n, by repeated squaring.
#[inline]
pub fn powi(x: f32, n: u32) -> f32 {
    match n {
        0 => 1.0,
        1 => x,
        2 => x * x,
        _ => {
            let mut base = x;
            let mut e = n;
            let mut acc = 1.0;
            while e > 0 {
                if e & 1 == 1 {
                    acc *= base;
                }
                base *= base;
                e >>= 1;
            }
            acc
        }
    }
}

/// The larger of `a` and `b` by one comparison (NaN handling as the
/// comparison gives: `b` if either is NaN). `f32::max` implements IEEE
/// maxNum, which costs several instructions on the Cortex-M4F.
#[inline]
pub fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// The smaller of `a` and `b` by one comparison; see [`max`].
#[inline]
pub fn min(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// (sin δ, cos δ) for a small angle |δ| ≤ 0.5 rad by Taylor polynomials
/// (error < 5e-8 at 0.5 rad): the phase advance of the modulation angle,
/// without a second range reduction.
#[inline]
pub fn sin_cos_small(d: f32) -> (f32, f32) {
    let d2 = d * d;
    let s = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0))));
    let c = 1.0
        - d2 * 0.5
            * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0) * (1.0 - d2 * (1.0 / 56.0))));
    (s, c)
}

/// Clamps `x` to [−limit, limit]; NaN stays NaN. `limit` must be ≥ 0.
#[inline]
pub fn clamp_sym(x: f32, limit: f32) -> f32 {
    if x > limit {
        limit
    } else if x < -limit {
        -limit
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulp_grid(lo: f32, hi: f32, n: usize) -> impl Iterator<Item = f32> {
        (0..=n).map(move |i| lo + (hi - lo) * (i as f32) / (n as f32))
    }

    #[test]
    fn sin_cos_within_bound_on_a_dense_grid() {
        let mut worst = 0.0f64;
        for x in ulp_grid(-8.0 * PI, 8.0 * PI, 400_000) {
            let (s, c) = sin_cos(x);
            let es = (s as f64 - (x as f64).sin()).abs();
            let ec = (c as f64 - (x as f64).cos()).abs();
            worst = worst.max(es).max(ec);
        }
        assert!(worst < 1.5e-7, "worst abs error {worst:e}");
    }

    #[test]
    fn sin_cos_reduction_holds_up_to_the_fast_range() {
        let mut worst = 0.0f64;
        for x in ulp_grid(SIN_COS_FAST_RANGE - 200.0, SIN_COS_FAST_RANGE, 200_000) {
            let (s, c) = sin_cos(x);
            let es = (s as f64 - (x as f64).sin()).abs();
            let ec = (c as f64 - (x as f64).cos()).abs();
            worst = worst.max(es).max(ec);
        }
        assert!(worst < 1.5e-6, "worst abs error {worst:e}");
    }

    #[test]
    fn sin_cos_holds_beyond_the_fast_range() {
        let mut worst = 0.0f64;
        for x in ulp_grid(1.0e5, 4.0e8, 200_000)
            .chain(ulp_grid(-4.0e8, -1.0e5, 200_000))
            .chain([65_540.0f32, -65_540.0, 70_000.0, -3.3e6, 16_777_000.0])
        {
            let (s, c) = sin_cos(x);
            let es = (s as f64 - (x as f64).sin()).abs();
            let ec = (c as f64 - (x as f64).cos()).abs();
            worst = worst.max(es).max(ec);
        }
        assert!(worst < 2.5e-7, "worst abs error {worst:e}");
        // Beyond, the error grows with |x|; far beyond, (0, 1).
        let (s, _) = sin_cos(1.0e12);
        assert!((s as f64 - (1.0e12f32 as f64).sin()).abs() < 1.0e-3);
        for x in [1.0e9f32, 1.0e30, f32::MAX, -f32::MAX] {
            let (s, c) = sin_cos(x);
            assert!((s * s + c * c - 1.0).abs() < 1e-6, "{x}: {s} {c}");
        }
        assert!(sin_cos(f32::NAN).0.is_nan());
        assert!(sin_cos(f32::INFINITY).1.is_nan());
        assert!(sin_cos(f32::NEG_INFINITY).0.is_nan());
    }

    #[test]
    fn sqrt_f64_relative_error_within_bound() {
        let mut worst = 0.0f64;
        let mut x = 4.9e-324f64;
        while x < 1.0e308 {
            for y in [x, x * 1.3, x * 2.7, x * 3.99] {
                let r = sqrt_f64(y);
                let e = ((r - y.sqrt()) / y.sqrt()).abs();
                worst = worst.max(e);
            }
            x *= 5.1;
        }
        assert!(worst < 1.0e-14, "worst rel error {worst:e}");
        assert_eq!(sqrt_f64(0.0), 0.0);
        assert!(sqrt_f64(-0.0).is_sign_negative());
        assert_eq!(sqrt_f64(f64::INFINITY), f64::INFINITY);
        assert!(sqrt_f64(-1.0).is_nan() && sqrt_f64(f64::NAN).is_nan());
        assert!((sqrt_f64(f64::MAX) / f64::MAX.sqrt() - 1.0).abs() < 1.0e-14);
    }

    #[test]
    fn exp_relative_error_within_bound() {
        let mut worst = 0.0f64;
        for x in ulp_grid(-87.3, 88.7, 400_000) {
            let e = exp(x) as f64;
            let r = (x as f64).exp();
            worst = worst.max(((e - r) / r).abs());
        }
        assert!(worst < 2.0e-7, "worst rel error {worst:e}");
    }

    #[test]
    fn exp_neg_matches_exp() {
        let mut worst = 0.0f64;
        for x in ulp_grid(0.0, 87.0, 200_000) {
            let r = (-(x as f64)).exp();
            worst = worst.max(((exp_neg(x) as f64 - r) / r).abs());
        }
        assert!(worst < 2.0e-7, "worst rel error {worst:e}");
        assert_eq!(exp_neg(1000.0), exp_neg(87.0));
        assert_eq!(exp_neg(f32::INFINITY), exp_neg(87.0));
        assert!(exp_neg(f32::NAN).is_nan());
        assert_eq!(exp_neg(0.0), 1.0);
    }

    #[test]
    fn small_angle_rotation_is_accurate() {
        let mut worst = 0.0f64;
        for d in ulp_grid(-0.5, 0.5, 100_000) {
            let (s, c) = sin_cos_small(d);
            worst = worst
                .max((s as f64 - (d as f64).sin()).abs())
                .max((c as f64 - (d as f64).cos()).abs());
        }
        assert!(worst < 1.0e-7, "worst abs error {worst:e}");
    }

    #[test]
    fn cheap_max_min() {
        assert_eq!(max(1.0, 2.0), 2.0);
        assert_eq!(min(1.0, 2.0), 1.0);
        assert_eq!(max(-0.5, -1.0), -0.5);
    }

    #[test]
    fn exp_edges() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(89.0), f32::INFINITY);
        assert_eq!(exp(-104.0), 0.0);
        assert!(exp(f32::NAN).is_nan());
        assert_eq!(exp(f32::NEG_INFINITY), 0.0);
        // Subnormal range: absolute error below the smallest normal.
        for x in ulp_grid(-103.9, -87.4, 1000) {
            let r = (x as f64).exp();
            let d = (exp(x) as f64 - r).abs();
            // Relative accuracy of the normal path plus one subnormal step.
            assert!(d <= 2e-7 * r + 1.5e-45, "x={x} d={d:e}");
        }
    }

    #[test]
    fn sqrt_relative_error_within_bound() {
        let mut worst = 0.0f64;
        let mut x = 1.0e-44f32;
        while x < 3.0e38 {
            for k in 0..64 {
                let y = x * (1.0 + k as f32 / 64.0);
                let r = (y as f64).sqrt();
                worst = worst.max(((sqrt(y) as f64 - r) / r).abs());
            }
            x *= 2.0;
        }
        assert!(worst < 1.5e-7, "worst rel error {worst:e}");
        assert_eq!(sqrt(0.0), 0.0);
        assert!(sqrt(-0.0).is_sign_negative());
        assert!(sqrt(-1.0).is_nan());
        assert_eq!(sqrt(f32::INFINITY), f32::INFINITY);
    }

    #[test]
    fn wrap_pi_stays_in_range() {
        for x in ulp_grid(-100.0, 100.0, 100_000) {
            let w = wrap_pi(x);
            assert!((-PI..PI).contains(&w), "x={x} w={w}");
            let back = (w as f64 - x as f64) / core::f64::consts::TAU;
            assert!((back - back.round()).abs() < 1e-5, "x={x} w={w}");
        }
        assert!(wrap_pi(f32::INFINITY).is_nan());
    }

    #[test]
    fn sign_is_zero_at_zero() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-0.0), 0.0);
        assert_eq!(sign(3.0), 1.0);
        assert_eq!(sign(-1e-30), -1.0);
        assert!(sign(f32::NAN).is_nan());
    }

    #[test]
    fn powi_matches_repeated_multiplication() {
        for n in 0..12u32 {
            let x = 1.1f32;
            let mut r = 1.0f32;
            for _ in 0..n {
                r *= x;
            }
            assert!((powi(x, n) - r).abs() <= 1e-6 * r, "n={n}");
        }
    }
}
