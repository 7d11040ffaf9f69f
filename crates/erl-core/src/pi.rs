//! A PI cascade, the reference against which the sliding-mode controllers
//! are compared (docs/design.md §5, `compare-smc`).
//!
//! # Speed PI
//! i_sq* = k_p e + x + f₁/b with e = Ω* − Ω; the integral x advances by
//! k_i·e·T only while the output is not limited, or when e pulls it back out
//! of the limit (conditional integration). For the plant dΩ/dt = b·i_sq the
//! gains k_p = 2ζω_n/b, k_i = ω_n²/b place the closed-loop poles.
//!
//! # Current PI
//! v* = k_p e + x + v_ff with e = i* − i and the same decoupling feed-forward
//! as the equivalent control (32)–(33) without its di*/dt and resistive terms:
//! v_ff,d = −σL_s ω_s i_q − (R_r L_m/L_r²)ψ_rd, v_ff,q = σL_s ω_s i_d +
//! (L_m/L_r)ω ψ_rd. Internal-model tuning for the bandwidth α_c:
//! k_p = α_c σL_s, k_i = α_c R_eq. Anti-windup by back-calculation on the
//! *realized* voltage the modulator returns: x advances by
//! T·k_i·(e + (v_realized − v*)/k_p).

use crate::control::Controller;
use crate::current::{CurrentInput, CurrentOutput, CurrentRealized};
use crate::error::{ParamError, positive, require};
use crate::math;
use crate::motor::MotorModel;
use crate::speed::{SpeedInput, SpeedOutput};
use crate::transforms::Dq;

/// Speed-PI settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct SpeedPiSettings {
    /// Closed-loop natural frequency ω_n (rad/s).
    pub omega_n: f32,
    /// Damping ζ.
    pub zeta: f32,
    /// Limit of |i_sq*| (A).
    pub i_sq_max: f32,
}

impl Default for SpeedPiSettings {
    /// ω_n = 60 rad/s, ζ = 1, 7 A.
    fn default() -> Self {
        Self {
            omega_n: 60.0,
            zeta: 1.0,
            i_sq_max: 7.0,
        }
    }
}

impl SpeedPiSettings {
    /// Validates and builds for `motor`, run every `t_s` seconds.
    pub fn try_build(&self, motor: &MotorModel, t_s: f32) -> Result<SpeedPi, ParamError> {
        let w = require(
            "omega_n",
            self.omega_n,
            self.omega_n > 0.0 && self.omega_n * t_s <= 0.2,
            "> 0 and at most 0.2/t_s",
        )?;
        let z = positive("zeta", self.zeta)?;
        let i_sq_max = positive("i_sq_max", self.i_sq_max)?;
        Ok(SpeedPi {
            k_p: 2.0 * z * w / motor.b,
            k_i_t: w * w / motor.b * t_s,
            inv_b: 1.0 / motor.b,
            i_sq_max,
        })
    }
}

/// A validated speed PI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedPi {
    k_p: f32,
    k_i_t: f32,
    inv_b: f32,
    i_sq_max: f32,
}

/// State of the speed PI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedPiState {
    /// The integral part (A).
    pub x: f32,
    /// True when the last output was limited.
    pub limited: bool,
}

impl Controller for SpeedPi {
    type State = SpeedPiState;
    type Input = SpeedInput;
    type Output = SpeedOutput;
    /// The PI's own limited output: it does not hold on voltage saturation.
    type Realized = SpeedOutput;

    /// The limited i_sq* (A) for the speed error Ω* − Ω and the load
    /// estimate f₁ (rad/s²); `omega_ref_dot` is not used. `s` is 0.
    #[inline(always)]
    fn output(&self, st: &SpeedPiState, x: &SpeedInput) -> SpeedOutput {
        let e = x.omega_ref - x.omega;
        let raw = self.k_p * e + st.x + x.f1 * self.inv_b;
        let i_sq_ref = math::clamp_sym(raw, self.i_sq_max);
        SpeedOutput {
            i_sq_ref,
            s: 0.0,
            limited: i_sq_ref != raw,
        }
    }

    /// Integrates unless that drives the output further into the limit. A
    /// limited output has the sign of the unlimited one, so the realized
    /// output tells the direction.
    #[inline(always)]
    fn update(&self, st: &mut SpeedPiState, x: &SpeedInput, r: &SpeedOutput) {
        let e = x.omega_ref - x.omega;
        st.limited = r.limited;
        if !r.limited || (r.i_sq_ref > 0.0) != (e > 0.0) {
            st.x += self.k_i_t * e;
        }
    }
}

/// Current-PI settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct CurrentPiSettings {
    /// Closed-loop bandwidth α_c (rad/s).
    pub bandwidth: f32,
}

impl Default for CurrentPiSettings {
    /// α_c = 2π·200 Hz, a quarter of the 5 kHz sampling rate in rad/s.
    fn default() -> Self {
        Self { bandwidth: 1250.0 }
    }
}

impl CurrentPiSettings {
    /// Validates and builds for `motor` at the period `t_s`.
    pub fn try_build(&self, motor: &MotorModel, t_s: f32) -> Result<CurrentPi, ParamError> {
        let a = require(
            "bandwidth",
            self.bandwidth,
            self.bandwidth > 0.0 && self.bandwidth * t_s <= 0.5,
            "> 0 and at most 0.5/t_s",
        )?;
        let k_p = a * motor.sigma_l_s;
        Ok(CurrentPi {
            k_p,
            k_i_t: a * motor.r_eq * t_s,
            inv_k_p: 1.0 / k_p,
            sigma_l_s: motor.sigma_l_s,
            rr_lm_over_lr2: motor.rr_lm_over_lr2,
            lm_over_lr: motor.lm_over_lr,
        })
    }
}

/// A validated pair of current PIs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurrentPi {
    k_p: f32,
    k_i_t: f32,
    inv_k_p: f32,
    sigma_l_s: f32,
    rr_lm_over_lr2: f32,
    lm_over_lr: f32,
}

/// State of the current PIs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentPiState {
    /// Integral parts (V).
    pub x: Dq,
}

impl Controller for CurrentPi {
    type State = CurrentPiState;
    type Input = CurrentInput;
    type Output = CurrentOutput;
    type Realized = CurrentRealized;

    /// The voltage reference (V) for the current `i`, the reference `i_ref`,
    /// the frame speed `omega_s`, the rotor speed `omega_e` (rad/s,
    /// electrical) and the flux estimate `psi_rd` (Wb); `i_ref_dot` is not
    /// used. `s` is the error i* − i (A).
    #[inline(always)]
    fn output(&self, st: &CurrentPiState, x: &CurrentInput) -> CurrentOutput {
        let (i, i_ref) = (x.i, x.i_ref);
        let e = Dq::new(i_ref.d - i.d, i_ref.q - i.q);
        let ff_d = -self.sigma_l_s * x.omega_s * i.q - self.rr_lm_over_lr2 * x.psi_rd;
        let ff_q = self.sigma_l_s * x.omega_s * i.d + self.lm_over_lr * x.omega_e * x.psi_rd;
        let v_eq = Dq::new(st.x.d + ff_d, st.x.q + ff_q);
        CurrentOutput {
            v_ref: Dq::new(self.k_p * e.d + v_eq.d, self.k_p * e.q + v_eq.q),
            v_eq,
            s: e,
        }
    }

    /// Advances the integrals by back-calculation on the voltage the
    /// modulator realized.
    #[inline(always)]
    fn update(&self, st: &mut CurrentPiState, x: &CurrentInput, r: &CurrentRealized) {
        let e = Dq::new(x.i_ref.d - x.i.d, x.i_ref.q - x.i.q);
        st.x.d += self.k_i_t * (e.d + (r.v_realized.d - r.v_ref.d) * self.inv_k_p);
        st.x.q += self.k_i_t * (e.q + (r.v_realized.q - r.v_ref.q) * self.inv_k_p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;

    fn speed_step(pi: &SpeedPi, st: &mut SpeedPiState, omega: f32, omega_ref: f32) -> f32 {
        let x = SpeedInput {
            omega,
            omega_ref,
            ..Default::default()
        };
        let out = pi.output(st, &x);
        pi.update(st, &x, &out);
        out.i_sq_ref
    }

    #[test]
    fn speed_pi_holds_the_integral_in_the_limit() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let pi = SpeedPiSettings::default().try_build(&m, 2e-4).unwrap();
        let mut st = SpeedPiState::default();
        assert_eq!(speed_step(&pi, &mut st, 0.0, 100.0), 7.0);
        assert_eq!(st.x, 0.0);
        // Overshoot: the error reverses, the integral unwinds.
        speed_step(&pi, &mut st, 100.5, 100.0);
        assert!(st.x < 0.0);
    }

    fn close(a: f32, b: f32, rel: f32) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn speed_pi_gains_place_the_poles() {
        // b = K_t/J = 2.79529/0.0154 = 181.513 (rad/s²)/A; ω_n = 60 rad/s,
        // ζ = 1: k_p = 2ζω_n/b = 0.661111 A·s/rad, k_i·T = ω_n²/b·T =
        // 3.96667e-3 A/(rad/s) per step at 200 µs.
        let m = MotorParams::PAPER.try_build().unwrap();
        let pi = SpeedPiSettings::default().try_build(&m, 2e-4).unwrap();
        let mut st = SpeedPiState::default();
        let i = speed_step(&pi, &mut st, 99.0, 100.0);
        assert!(close(i, 0.661111, 1e-5), "{i}");
        assert!(close(st.x, 3.96667e-3, 1e-5), "{}", st.x);
        let i = speed_step(&pi, &mut st, 101.0, 100.0);
        assert!(close(i, -0.661111 + 3.96667e-3, 1e-5), "{i}");
        assert!(st.x.abs() < 1e-9, "{}", st.x);
        // f₁ = b (rad/s²) is 1 A of feed-forward.
        let x = SpeedInput {
            omega: 100.0,
            omega_ref: 100.0,
            omega_ref_dot: 0.0,
            f1: 181.5126,
            inv_psi: 1.0 / 0.99,
        };
        assert!(close(
            pi.output(&SpeedPiState::default(), &x).i_sq_ref,
            1.0,
            1e-5
        ));
        // ζ = 0.5 halves k_p (0.330556) and leaves k_i.
        let s = SpeedPiSettings {
            zeta: 0.5,
            ..Default::default()
        };
        let pi = s.try_build(&m, 2e-4).unwrap();
        let mut st = SpeedPiState::default();
        assert!(close(speed_step(&pi, &mut st, 99.0, 100.0), 0.330556, 1e-5));
        assert!(close(st.x, 3.96667e-3, 1e-5), "{}", st.x);
    }

    #[test]
    fn speed_pi_unwinds_only_out_of_the_limit() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let pi = SpeedPiSettings::default().try_build(&m, 2e-4).unwrap();
        // At the +7 A limit with the error still positive: hold.
        let mut st = SpeedPiState {
            x: 8.0,
            limited: false,
        };
        assert_eq!(speed_step(&pi, &mut st, 99.0, 100.0), 7.0);
        assert!(st.limited);
        assert_eq!(st.x, 8.0);
        // At the limit with the error reversed: integrate back.
        assert_eq!(speed_step(&pi, &mut st, 100.5, 100.0), 7.0);
        assert!(close(st.x, 8.0 - 0.5 * 3.96667e-3, 1e-6), "{}", st.x);
        // The same at −7 A.
        let mut st = SpeedPiState {
            x: -8.0,
            limited: false,
        };
        assert_eq!(speed_step(&pi, &mut st, 101.0, 100.0), -7.0);
        assert_eq!(st.x, -8.0);
        speed_step(&pi, &mut st, 99.5, 100.0);
        assert!(close(st.x, -8.0 + 0.5 * 3.96667e-3, 1e-6), "{}", st.x);
    }

    #[test]
    fn current_pi_output_and_update_by_hand() {
        // k_p = α_c σL_s = 1250·0.0194118 = 24.2647 V/A, k_i·T = α_c R_eq T
        // = 1250·3.46990·2e-4 = 0.867474 V/A. At i = (6, 3) A, i* = (7, 1) A,
        // ω_s = 210, ω = 200 rad/s, ψ = 0.98 Wb: feed-forward (−22.2125,
        // 208.9294) V, output (2.05218, 160.4) V.
        let m = MotorParams::PAPER.try_build().unwrap();
        let pi = CurrentPiSettings::default().try_build(&m, 2e-4).unwrap();
        let x = CurrentInput {
            i: Dq::new(6.0, 3.0),
            i_ref: Dq::new(7.0, 1.0),
            i_ref_dot: Dq::new(1e3, 1e3),
            omega_s: 210.0,
            omega_e: 200.0,
            psi_rd: 0.98,
            rotor: None,
        };
        let mut st = CurrentPiState::default();
        let out = pi.output(&st, &x);
        assert!(close(out.v_ref.d, 2.05218, 1e-4), "{}", out.v_ref.d);
        assert!(close(out.v_ref.q, 160.4, 1e-5), "{}", out.v_ref.q);
        assert_eq!(out.s, Dq::new(1.0, -2.0));
        // Realized 10 V less in d and 5 V more in q: back-calculation.
        let v_realized = Dq::new(out.v_ref.d - 10.0, out.v_ref.q + 5.0);
        pi.update(
            &mut st,
            &x,
            &CurrentRealized {
                v_ref: out.v_ref,
                v_realized,
            },
        );
        assert!(close(st.x.d, 0.509970, 1e-4), "{}", st.x.d);
        assert!(close(st.x.q, -1.556196, 1e-5), "{}", st.x.q);
        // The integral adds to the next output one for one.
        let next = pi.output(&st, &x);
        assert!(close(next.v_ref.d, 2.05218 + 0.509970, 1e-4));
        assert!(close(next.v_ref.q, 160.4 - 1.556196, 1e-5));
    }

    #[test]
    fn the_bandwidth_bounds_are_inclusive() {
        let m = MotorParams::PAPER.try_build().unwrap();
        // 2⁻¹² s: the products below are exact.
        let t_s = 1.0 / 4096.0;
        let s = SpeedPiSettings {
            omega_n: 0.2 * 4096.0,
            ..Default::default()
        };
        assert!(s.try_build(&m, t_s).is_ok());
        let s = SpeedPiSettings {
            omega_n: 0.2001 * 4096.0,
            ..Default::default()
        };
        assert_eq!(s.try_build(&m, t_s).unwrap_err().name(), "omega_n");
        let s = SpeedPiSettings {
            omega_n: 0.0,
            ..Default::default()
        };
        assert_eq!(s.try_build(&m, t_s).unwrap_err().name(), "omega_n");
        assert!(
            CurrentPiSettings { bandwidth: 2048.0 }
                .try_build(&m, t_s)
                .is_ok()
        );
        let e = CurrentPiSettings { bandwidth: 2048.5 }.try_build(&m, t_s);
        assert_eq!(e.unwrap_err().name(), "bandwidth");
        let e = CurrentPiSettings { bandwidth: 0.0 }.try_build(&m, t_s);
        assert_eq!(e.unwrap_err().name(), "bandwidth");
    }

    #[test]
    fn current_pi_back_calculation_stops_windup() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let pi = CurrentPiSettings::default().try_build(&m, 2e-4).unwrap();
        let mut st = CurrentPiState::default();
        let x = CurrentInput {
            i_ref: Dq::new(0.0, 5.0),
            ..Default::default()
        };
        // The modulator realizes nothing of the q request: without
        // anti-windup x would grow by k_i·e·T every step (0.9 V per step
        // here); with it, x settles at the fixed point x = 0.
        for _ in 0..10_000 {
            let out = pi.output(&st, &x);
            pi.update(
                &mut st,
                &x,
                &CurrentRealized {
                    v_ref: out.v_ref,
                    v_realized: Dq::new(0.0, 0.0),
                },
            );
        }
        assert!(st.x.q.abs() < 1e-3, "wound up to {}", st.x.q);
    }
}
