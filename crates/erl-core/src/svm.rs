//! Space-vector modulation of a two-level voltage-source inverter.
//!
//! # Design
//! Min–max zero-sequence injection: the three phase references from the
//! inverse Clarke transform are shifted by −(max + min)/2 so that they are
//! centred in the usable duty window. This gives the same volt-seconds as
//! classic sector-based SVM with equal zero vectors, in a few comparisons and
//! no trigonometry. The modulation is linear while max − min ≤ the usable bus
//! voltage, i.e. up to |v| = V_dc/√3 in every direction (the inscribed circle
//! of the hexagon, 90.7 % of the six-step fundamental 2V_dc/π; the paper's
//! "90.6 %").
//!
//! Beyond the hexagon the reference is scaled down along its own direction
//! until it touches the hexagon (overmodulation that keeps the voltage angle).
//! The modulator returns the realized voltage, so that the controllers can
//! advance their states with what the inverter will actually apply.
//!
//! Duties are fractions of the PWM period for which the upper switch of each
//! leg is on, in [`SvmSettings::duty_min`, `SvmSettings::duty_max`] ⊆ [0, 1];
//! a window narrower than [0, 1] reserves time for low-side shunt sampling or
//! bootstrap charging and shrinks the hexagon accordingly.

use crate::error::{ParamError, require};
use crate::math;
use crate::transforms::{AlphaBeta, inverse_clarke};

/// Below this DC-bus voltage (V) the modulator outputs 50 % duties (zero
/// voltage) instead of dividing by a vanishing bus.
pub const U_DC_MIN: f32 = 1.0e-3;

/// Modulator settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct SvmSettings {
    /// Smallest duty (0 ≤ duty_min < duty_max).
    pub duty_min: f32,
    /// Largest duty (≤ 1).
    pub duty_max: f32,
}

impl Default for SvmSettings {
    fn default() -> Self {
        Self {
            duty_min: 0.0,
            duty_max: 1.0,
        }
    }
}

impl SvmSettings {
    /// Validates the duty window.
    pub fn try_build(&self) -> Result<Svm, ParamError> {
        let lo = require(
            "duty_min",
            self.duty_min,
            (0.0..0.5).contains(&self.duty_min),
            "in [0, 0.5)",
        )?;
        let hi = require(
            "duty_max",
            self.duty_max,
            self.duty_max > 0.5 && self.duty_max <= 1.0,
            "in (0.5, 1]",
        )?;
        Ok(Svm {
            center: 0.5 * (lo + hi),
            span: hi - lo,
            duty_min: lo,
            duty_max: hi,
        })
    }
}

/// A validated modulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Svm {
    center: f32,
    span: f32,
    duty_min: f32,
    duty_max: f32,
}

impl Default for Svm {
    fn default() -> Self {
        Self {
            center: 0.5,
            span: 1.0,
            duty_min: 0.0,
            duty_max: 1.0,
        }
    }
}

/// What the modulator produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SvmOutput {
    /// Upper-switch duty of legs a, b, c.
    pub duties: [f32; 3],
    /// The voltage vector the duties realize (V), equal to the reference
    /// inside the hexagon, along the reference's direction outside it.
    pub v_realized: AlphaBeta,
    /// True when the reference was outside the hexagon and was scaled.
    pub saturated: bool,
}

impl Svm {
    /// Radius of the linear range, the inscribed circle of the hexagon (V),
    /// for a bus voltage `u_dc` (V).
    pub fn linear_limit(&self, u_dc: f32) -> f32 {
        self.span * u_dc * crate::math::FRAC_1_SQRT_3
    }

    /// Modulates the reference `v_ref` (V, αβ) on a bus of `u_dc` (V).
    ///
    /// Every output is finite for finite inputs; a NaN input gives NaN duties,
    /// which the drive's output check turns into a fault.
    #[cfg_attr(not(feature = "size"), inline(always))]
    #[cfg_attr(feature = "size", inline(never))]
    pub fn modulate(&self, v_ref: AlphaBeta, u_dc: f32) -> SvmOutput {
        if !(u_dc > U_DC_MIN) {
            return SvmOutput {
                duties: [self.center; 3],
                v_realized: AlphaBeta::default(),
                saturated: true,
            };
        }
        // Guard the phase arithmetic against overflow for absurd references
        // (|v| > 1e30 V): work on the unit vector of the same direction and
        // carry the magnitude `pre` separately.
        let m = math::max(v_ref.alpha.abs(), v_ref.beta.abs());
        let (v, pre) = if m > 1.0e30 {
            (AlphaBeta::new(v_ref.alpha / m, v_ref.beta / m), m)
        } else {
            (v_ref, 1.0)
        };
        let abc = inverse_clarke(v);
        let hi = abc.max();
        let lo = abc.min();
        let window = self.span * u_dc;
        let spread = hi - lo;
        // `scale` maps the (possibly unit) vector v to the realized voltage;
        // k maps it to duties. In the linear range k = 1/u_dc, a division that
        // does not wait for the reference.
        let inv_u_dc = 1.0 / u_dc;
        let (scale, k, saturated) = if spread * pre > window {
            let scale = window / spread;
            (scale, scale * inv_u_dc, true)
        } else {
            (pre, pre * inv_u_dc, false)
        };
        let offset = -0.5 * (hi + lo);
        let duty = |x: f32| {
            let d = self.center + (x + offset) * k;
            // Rounding can leave d an ulp outside the window.
            math::min(math::max(d, self.duty_min), self.duty_max)
        };
        SvmOutput {
            duties: [duty(abc.a), duty(abc.b), duty(abc.c)],
            v_realized: AlphaBeta::new(v.alpha * scale, v.beta * scale),
            saturated,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transforms::{Abc, clarke};

    fn realized_from_duties(d: [f32; 3], u_dc: f32) -> AlphaBeta {
        // Pole voltages d·u_dc; Clarke drops the common mode.
        clarke(Abc::from_array([d[0] * u_dc, d[1] * u_dc, d[2] * u_dc]))
    }

    #[test]
    fn linear_range_reaches_vdc_over_sqrt3_in_every_direction() {
        let svm = Svm::default();
        let u_dc = 540.0;
        let r = svm.linear_limit(u_dc);
        assert!((r - 311.769).abs() < 1e-3);
        for i in 0..360 {
            let th = (i as f32).to_radians();
            let v = AlphaBeta::new(0.9999 * r * libm::cosf(th), 0.9999 * r * libm::sinf(th));
            let out = svm.modulate(v, u_dc);
            assert!(!out.saturated, "angle {i}");
            let back = realized_from_duties(out.duties, u_dc);
            assert!((back.alpha - v.alpha).abs() < 1e-3 && (back.beta - v.beta).abs() < 1e-3);
        }
    }

    #[test]
    fn hexagon_vertex_is_two_thirds_of_vdc() {
        let svm = Svm::default();
        let out = svm.modulate(AlphaBeta::new(1000.0, 0.0), 540.0);
        assert!(out.saturated);
        assert!((out.v_realized.alpha - 360.0).abs() < 1e-3);
        assert_eq!(out.duties, [1.0, 0.0, 0.0]);
    }

    #[test]
    fn overmodulation_keeps_the_angle_and_reaches_the_hexagon() {
        let svm = Svm::default();
        // Along β (30° from a vertex): the edge's middle, u_dc/√3 away.
        let out = svm.modulate(AlphaBeta::new(0.0, 400.0), 540.0);
        assert!(out.saturated);
        assert_eq!(out.v_realized.alpha, 0.0);
        assert!(
            (out.v_realized.beta - 311.769).abs() < 1e-3,
            "{:?}",
            out.v_realized
        );
        // Between: 400 V at 10°, spread 400·√3·cos(20°) = 651.04 V against
        // the 540 V window: scaled by 0.8294 to 331.78 V, same angle.
        let th = 10f32.to_radians();
        let out = svm.modulate(AlphaBeta::new(400.0 * th.cos(), 400.0 * th.sin()), 540.0);
        let r = out.v_realized.alpha.hypot(out.v_realized.beta);
        assert!((r - 331.778).abs() < 2e-3, "{r}");
        assert!((out.v_realized.beta.atan2(out.v_realized.alpha) - th).abs() < 1e-6);
        let back = realized_from_duties(out.duties, 540.0);
        assert!((back.alpha - out.v_realized.alpha).abs() < 1e-3);
        assert!((back.beta - out.v_realized.beta).abs() < 1e-3);
    }

    #[test]
    fn an_absurd_reference_still_gives_the_vertex() {
        // |v| beyond 1e30 V is first reduced to its direction.
        let svm = Svm::default();
        for v in [AlphaBeta::new(3.0e36, 0.0), AlphaBeta::new(-3.0e36, 0.0)] {
            let out = svm.modulate(v, 540.0);
            assert!(out.saturated);
            assert!((out.v_realized.alpha - v.alpha.signum() * 360.0).abs() < 1e-3);
            assert_eq!(out.v_realized.beta, 0.0);
        }
        let out = svm.modulate(AlphaBeta::new(2.0e36, 2.0e36 * 3f32.sqrt()), 540.0);
        assert_eq!(out.duties, [1.0, 1.0, 0.0], "the vertex at 60°");
        assert!((out.v_realized.alpha - 180.0).abs() < 1e-3);
        assert!((out.v_realized.beta - 311.769).abs() < 1e-3);
    }

    #[test]
    fn narrow_window_shrinks_the_hexagon() {
        let svm = SvmSettings {
            duty_min: 0.05,
            duty_max: 0.95,
        }
        .try_build()
        .unwrap();
        let out = svm.modulate(AlphaBeta::new(1000.0, 0.0), 540.0);
        assert!((out.v_realized.alpha - 0.9 * 360.0).abs() < 1e-3);
        assert!((out.duties[0] - 0.95).abs() < 1e-6 && (out.duties[1] - 0.05).abs() < 1e-6);
    }

    #[test]
    fn the_vertex_itself_is_still_linear() {
        // 360 V along α spreads the phases over exactly the 540 V window.
        let svm = Svm::default();
        let out = svm.modulate(AlphaBeta::new(360.0, 0.0), 540.0);
        assert!(!out.saturated);
        assert_eq!(out.v_realized, AlphaBeta::new(360.0, 0.0));
        assert_eq!(out.duties, [1.0, 0.0, 0.0]);
        assert!(svm.modulate(AlphaBeta::new(360.01, 0.0), 540.0).saturated);
    }

    #[test]
    fn no_bus_no_voltage() {
        // At and below U_DC_MIN the legs sit at the centre and nothing is
        // realized.
        let svm = Svm::default();
        for u_dc in [U_DC_MIN, 0.0, -5.0, f32::NAN] {
            let out = svm.modulate(AlphaBeta::new(1e-3, 0.0), u_dc);
            assert_eq!(out.duties, [0.5; 3], "u_dc = {u_dc}");
            assert_eq!(out.v_realized, AlphaBeta::default());
            assert!(out.saturated);
        }
        assert!(
            !svm.modulate(AlphaBeta::new(1e-4, 0.0), 2.0 * U_DC_MIN)
                .saturated
        );
    }

    #[test]
    fn a_reference_near_the_f32_limit_does_not_overflow() {
        // Unscaled, the phase voltages of this vector would overflow to ∞.
        let svm = Svm::default();
        let out = svm.modulate(AlphaBeta::new(3.0e38, 3.0e38), 540.0);
        assert!(out.saturated);
        assert!(out.duties.iter().all(|d| d.is_finite()), "{:?}", out.duties);
        let v = out.v_realized;
        assert!((v.beta.atan2(v.alpha) - core::f32::consts::FRAC_PI_4).abs() < 1e-6);
        let r = v.alpha.hypot(v.beta);
        assert!(r > 311.76 && r < 360.0, "{r}");
    }

    #[test]
    fn the_window_bounds() {
        let ok = |duty_min, duty_max| SvmSettings { duty_min, duty_max }.try_build().is_ok();
        assert!(ok(0.0, 1.0));
        assert!(ok(0.4999, 0.5001));
        assert!(!ok(0.5, 0.9), "duty_min = 0.5 is refused");
        assert!(!ok(0.1, 0.5), "duty_max = 0.5 is refused");
        assert!(!ok(-1e-6, 1.0));
        assert!(!ok(0.0, 1.000001));
    }

    #[test]
    fn window_is_validated() {
        let e = SvmSettings {
            duty_min: 0.6,
            duty_max: 1.0,
        }
        .try_build()
        .unwrap_err();
        assert_eq!(e.name(), "duty_min");
        let e = SvmSettings {
            duty_min: 0.0,
            duty_max: f32::NAN,
        }
        .try_build()
        .unwrap_err();
        assert_eq!(e.name(), "duty_max");
    }
}
