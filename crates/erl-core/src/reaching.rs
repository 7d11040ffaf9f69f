//! Reaching laws: how a sliding variable S is driven to zero.
//!
//! # The laws
//! - Constant-rate law (9): dS/dt = −k·sign(S). Reaching time (10):
//!   t_r = |S₀|/k.
//! - Fallaha's exponential reaching law, ERL (11)–(13):
//!   dS/dt = −k/N(S)·sign(S) with N(S) = δ₀ + (1 − δ₀)·exp(−α·|S|^p),
//!   0 < δ₀ < 1, α > 0, p a positive integer. Far from the surface N → δ₀ and
//!   the rate rises to k/δ₀; near it N → 1 and the rate falls back to k.
//!   Reaching time (15): t'_r = (δ₀|S₀| + (1 − δ₀)∫₀^|S₀| exp(−α s^p) ds)/k ≤ t_r.
//!
//!   This is *not* the law −ε·sign(S) − k·S that many texts also call an
//!   "exponential reaching law".
//!
//! Either law can switch with `sign` or with the boundary-layer saturation
//! (36): Sat(S) = S/ε for |S| ≤ ε, sign(S) outside.
//!
//! # Units
//! The gain k is in the unit of the controller output the law drives (rad/s²
//! for the speed loop's β, A for the position loop's kθ, V for the current
//! loops' k_id and k_iq). The reaching-time functions take the rate in units of
//! S per second, i.e. k times the plant gain from that output to dS/dt.

use crate::error::{ParamError, positive, require};
use crate::math;

/// Shape of the reaching law.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Shape {
    /// Constant rate (9): N(S) = 1.
    ConstantRate,
    /// Fallaha's exponential reaching law (11)–(13).
    Exponential {
        /// δ₀ ∈ (0, 1): N(S) far from the surface (the rate rises to k/δ₀).
        delta0: f32,
        /// α > 0 (unit 1/[S]^p): how fast N(S) leaves 1 as |S| grows.
        alpha: f32,
        /// p ∈ 1..=[`MAX_P`]: exponent on |S|.
        p: u32,
    },
}

/// Largest exponent p accepted by [`Shape::Exponential`]. Larger values make
/// N(S) a step at |S| = α^(−1/p) and have no practical use.
pub const MAX_P: u32 = 16;

/// Switching function of the law.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Switching {
    /// The discontinuous signum (conventional SMC).
    Sign,
    /// The boundary-layer saturation (36) of width ε > 0 (unit of S).
    Saturation {
        /// Boundary-layer half-width ε.
        epsilon: f32,
    },
}

/// A reaching law in physical units, before validation.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ReachingLawSettings {
    /// Switching gain k > 0 (unit of the controller output).
    pub k: f32,
    /// Constant-rate or exponential.
    pub shape: Shape,
    /// Sign or saturation.
    pub switching: Switching,
}

impl ReachingLawSettings {
    /// The ERL (11)–(13) with sign switching.
    pub const fn erl(k: f32, delta0: f32, alpha: f32, p: u32) -> Self {
        Self {
            k,
            shape: Shape::Exponential { delta0, alpha, p },
            switching: Switching::Sign,
        }
    }

    /// The constant-rate law (9) with sign switching (conventional SMC).
    pub const fn constant_rate(k: f32) -> Self {
        Self {
            k,
            shape: Shape::ConstantRate,
            switching: Switching::Sign,
        }
    }

    /// The same law with the boundary layer (36) of half-width `epsilon`.
    #[must_use]
    pub const fn with_boundary_layer(mut self, epsilon: f32) -> Self {
        self.switching = Switching::Saturation { epsilon };
        self
    }

    /// Validates the settings (13) and builds the runtime law.
    ///
    /// Errors name the parameter: `k`, `delta0`, `alpha`, `p` or `epsilon`.
    pub fn try_build(&self) -> Result<ReachingLaw, ParamError> {
        let k = positive("k", self.k)?;
        let (delta0, alpha, p) = match self.shape {
            Shape::ConstantRate => (1.0, 0.0, 1),
            Shape::Exponential { delta0, alpha, p } => {
                let d = require("delta0", delta0, delta0 > 0.0 && delta0 < 1.0, "in (0, 1)")?;
                let a = positive("alpha", alpha)?;
                if p == 0 || p > MAX_P {
                    return Err(ParamError::new("p", p as f32, "an integer in 1..=16"));
                }
                (d, a, p)
            }
        };
        let inv_epsilon = match self.switching {
            Switching::Sign => 0.0,
            Switching::Saturation { epsilon } => 1.0 / positive("epsilon", epsilon)?,
        };
        let form = match (alpha > 0.0, p) {
            (false, _) => Form::Constant,
            (true, 2) => Form::Square,
            (true, _) => Form::Power,
        };
        Ok(ReachingLaw {
            k,
            delta0,
            one_minus_delta0: 1.0 - delta0,
            alpha,
            p,
            inv_epsilon,
            form,
        })
    }
}

/// A validated reaching law, ready for the control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachingLaw {
    k: f32,
    delta0: f32,
    one_minus_delta0: f32,
    /// 0 for the constant-rate law.
    alpha: f32,
    p: u32,
    /// 1/ε, or 0 for sign switching.
    inv_epsilon: f32,
    /// Which N(S) to evaluate, decided once at build time.
    form: Form,
}

/// The form of N(S): one dispatch in the step instead of a test of α and a
/// search over p.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Form {
    /// The constant-rate law: N = 1.
    Constant,
    /// The ERL with p = 2 (the paper's): α·S² needs no |S|.
    Square,
    /// The ERL with another p.
    Power,
}

impl ReachingLaw {
    /// The gain k.
    pub fn k(&self) -> f32 {
        self.k
    }

    /// True for the exponential law.
    pub fn is_exponential(&self) -> bool {
        self.alpha > 0.0
    }

    /// True for boundary-layer switching.
    pub fn is_saturated(&self) -> bool {
        self.inv_epsilon > 0.0
    }

    /// (δ₀, α, p), or `None` for the constant-rate law.
    pub fn erl_parameters(&self) -> Option<(f32, f32, u32)> {
        self.is_exponential()
            .then_some((self.delta0, self.alpha, self.p))
    }

    /// N(S) of (12); 1 for the constant-rate law. Always in [δ₀, 1].
    #[inline(always)]
    pub fn n(&self, s: f32) -> f32 {
        match self.form {
            Form::Constant => 1.0,
            // S·S = |S|², exactly.
            Form::Square => {
                self.delta0 + self.one_minus_delta0 * math::exp_neg(self.alpha * (s * s))
            }
            Form::Power => {
                let x = self.alpha * math::powi(math::abs(s), self.p);
                self.delta0 + self.one_minus_delta0 * math::exp_neg(x)
            }
        }
    }

    /// The switching function: sign(S), or Sat(S) of (36).
    #[inline(always)]
    pub fn switch(&self, s: f32) -> f32 {
        if self.inv_epsilon > 0.0 {
            math::clamp_sym(s * self.inv_epsilon, 1.0)
        } else {
            math::sign(s)
        }
    }

    /// The switching term k/N(S)·sw(S): (9) with sw = sign for the constant
    /// law, (11) for the ERL, each with (36) when saturated. Its magnitude is
    /// at most k/δ₀, and it has the sign of S (0 at S = 0).
    #[cfg_attr(not(feature = "size"), inline(always))]
    #[cfg_attr(feature = "size", inline(never))]
    pub fn term(&self, s: f32) -> f32 {
        let sw = self.switch(s);
        match self.form {
            Form::Constant => self.k * sw,
            _ => self.k * sw / self.n(s),
        }
    }

    /// dS/dt that the law prescribes: −term(S).
    #[inline]
    pub fn rate(&self, s: f32) -> f32 {
        -self.term(s)
    }

    /// Reaching time from S₀ when the law acts on S with `plant_gain` (units
    /// of S per second per unit of controller output), sign switching:
    /// (10) for the constant-rate law, (15) for the ERL.
    pub fn reaching_time(&self, s0: f64, plant_gain: f64) -> f64 {
        let k = self.k as f64 * plant_gain;
        match self.erl_parameters() {
            None => reaching_time_constant_rate(s0, k),
            Some((d, a, p)) => reaching_time_erl(s0, k, d as f64, a as f64, p),
        }
    }
}

/// Reaching time of the constant-rate law (10), t_r = |S₀|/k (s), for a rate
/// k in units of S per second.
pub fn reaching_time_constant_rate(s0: f64, k: f64) -> f64 {
    libm::fabs(s0) / k
}

/// Reaching time of the ERL (15) (s), for a rate k in units of S per second:
/// t'_r = (δ₀|S₀| + (1 − δ₀)·I)/k with I = ∫₀^|S₀| exp(−α s^p) ds.
///
/// I is in closed form for p = 1 ((1 − e^(−α|S₀|))/α) and p = 2
/// (√π/(2√α)·erf(√α|S₀|)), and by composite 8-point Gauss–Legendre quadrature
/// (relative error < 1e-12) for other p.
pub fn reaching_time_erl(s0: f64, k: f64, delta0: f64, alpha: f64, p: u32) -> f64 {
    let x = libm::fabs(s0);
    (delta0 * x + (1.0 - delta0) * erl_integral(x, alpha, p)) / k
}

/// ∫₀^x exp(−α s^p) ds for x ≥ 0.
pub fn erl_integral(x: f64, alpha: f64, p: u32) -> f64 {
    match p {
        1 => -libm::expm1(-alpha * x) / alpha,
        2 => {
            let ra = libm::sqrt(alpha);
            0.5 * libm::sqrt(core::f64::consts::PI) / ra * libm::erf(ra * x)
        }
        _ => {
            // Beyond s_max the integrand is below e^-60: ignore it.
            let s_max = libm::pow(60.0 / alpha, 1.0 / p as f64);
            let upper = if x < s_max { x } else { s_max };
            gauss_legendre(|s| libm::exp(-alpha * libm::pow(s, p as f64)), upper, 256)
        }
    }
}

/// ∫₀^b f with `n` panels of 8-point Gauss–Legendre.
fn gauss_legendre(f: impl Fn(f64) -> f64, b: f64, n: usize) -> f64 {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let h = b / n as f64;
    let mut sum = 0.0;
    for i in 0..n {
        let mid = (i as f64 + 0.5) * h;
        for (x, w) in X.iter().zip(W.iter()) {
            let dx = 0.5 * h * x;
            sum += w * (f(mid - dx) + f(mid + dx));
        }
    }
    0.5 * h * sum
}

#[cfg(test)]
mod tests {
    use super::*;

    fn erl() -> ReachingLaw {
        ReachingLawSettings::erl(5.0, 0.01, 3.0, 2)
            .try_build()
            .unwrap()
    }

    #[test]
    fn n_goes_from_one_to_delta0() {
        let law = erl();
        assert_eq!(law.n(0.0), 1.0);
        assert!((law.n(100.0) - 0.01).abs() < 1e-7);
        // N(1) = 0.01 + 0.99·e^-3 = 0.0592894...
        assert!((law.n(1.0) - 0.059_289_4).abs() < 2e-7);
        assert!((law.n(-1.0) - law.n(1.0)).abs() == 0.0);
    }

    #[test]
    fn term_rises_to_k_over_delta0() {
        let law = erl();
        assert!((law.term(50.0) - 500.0).abs() < 1e-2);
        assert!((law.term(-50.0) + 500.0).abs() < 1e-2);
        assert_eq!(law.term(0.0), 0.0);
        assert!((law.term(1e-6) - 5.0).abs() < 1e-4);
    }

    #[test]
    fn saturation_is_linear_inside_the_layer() {
        let law = ReachingLawSettings::constant_rate(2.0)
            .with_boundary_layer(0.5)
            .try_build()
            .unwrap();
        assert_eq!(law.term(0.25), 1.0);
        assert_eq!(law.term(-0.5), -2.0);
        assert_eq!(law.term(3.0), 2.0);
    }

    #[test]
    fn closed_forms_agree_with_quadrature() {
        for &(x, a) in &[(0.3, 3.0), (2.0, 3.0), (10.0, 0.5), (0.01, 100.0)] {
            for p in [1u32, 2] {
                let closed = erl_integral(x, a, p);
                let quad = gauss_legendre(|s| libm::exp(-a * libm::pow(s, p as f64)), x, 256);
                assert!(((closed - quad) / quad).abs() < 1e-12, "x={x} a={a} p={p}");
            }
        }
    }

    #[test]
    fn erl_is_never_slower_than_constant_rate_16() {
        for &s0 in &[0.01, 0.5, 3.0, 100.0] {
            for p in 1..=5 {
                let t1 = reaching_time_constant_rate(s0, 7.0);
                let t2 = reaching_time_erl(s0, 7.0, 0.01, 3.0, p);
                assert!(t2 <= t1, "s0={s0} p={p}");
            }
        }
        // Far from the surface the ERL is about 1/δ₀ times faster.
        let t1 = reaching_time_constant_rate(1000.0, 1.0);
        let t2 = reaching_time_erl(1000.0, 1.0, 0.01, 3.0, 2);
        assert!((t1 / t2 - 1.0 / (0.01 + 0.99 * 0.5117 / 1000.0)).abs() < 1.0);
    }
}
