//! Speed sliding-mode controller with an integral surface, (17)–(25).
//!
//! # The law
//! Speed error (20): e_Ω = Ω − Ω*. Mechanics (18): dΩ/dt = −aΩ − f₁ + b·i_sq
//! with a = f_v/J, f₁ = T_L/J, b = K_t/J. Integral surface (17):
//!
//! S_Ω = e_Ω − z,  z = ∫₀ᵗ (k_Ω − a)·e_Ω dτ,  k_Ω < 0.
//!
//! With u = k_Ω e_Ω − β·sw(S_Ω)/N(S_Ω) (24 with the ERL) the current reference
//! is (25):
//!
//! i_sq* = [k_Ω e_Ω − β·sw(S_Ω)/N(S_Ω) + aΩ* + dΩ*/dt + f₁]/b.
//!
//! Then dS_Ω/dt = d − β·sw/N with d the model mismatch (23), so S·dS/dt < 0
//! whenever β > |d|: (17) and (24) are consistent as printed. On S_Ω = 0 the
//! error obeys de/dt = (k_Ω − a)e, a first-order decay at |k_Ω| + a.
//!
//! # Limit and anti-windup
//! i_sq* is limited to ±i_sq_max (7 A in the paper). Integrating on while the
//! limit is active (or the drive reports that the voltage is saturated), z
//! would wind up during every saturated speed step and S_Ω keep the
//! wound-up sign long after e_Ω has vanished. [`AntiWindup`] chooses the
//! remedy:
//! - `Hold` (`DriveSettings::paper` and `digital`): z is held. S_Ω = e_Ω − z
//!   is then as far from the surface at the release as the error is, and the
//!   reaching law brings it back: the paper's reaching phase, whose ERL the
//!   comparison with conventional SMC measures.
//! - `Track` (the designed drive): while i_sq* is limited z tracks the
//!   error, z = e_Ω − S_f, S_f the sliding variable of the last unlimited
//!   period, so that the limit is left on the surface where it was entered.
//!   Held, the ERL's far-field rate β/δ₀ decelerated on past the reference
//!   after the release: a 2.3 % overshoot on 1/6-rated steps under load,
//!   0.7–1.1 % with tracking. Under voltage saturation alone z is held: at the
//!   voltage limit saturation can come and go every other period, and
//!   tracking in those periods undid the integral's work in between (a
//!   6 kW motor settled 0.8 rad/s off its reference).
//!
//! The paper does not limit (25); the limit and both remedies are
//! departures from it. The drive lowers the limit further while
//! the field is weakened (crate::weakening) and reports it as `limited`.
//!
//! # b follows the flux
//! b = K_t/J with K_t = n_p(3/2)(L_m/L_r)ψ_rd: the paper's constant K_t of
//! (6) holds at rated flux only. The controller takes 1/max(ψ̂_rd, ψ_min)
//! from the flux model and computes 1/b = (J/(n_p(3/2)L_m/L_r))·(1/ψ̂_rd), so
//! the torque it asks for is the torque the reduced flux gives.

use crate::control::Controller;
use crate::error::{ParamError, Within, negative, positive};
use crate::math;
use crate::motor::MotorModel;
use crate::reaching::{ReachingLaw, ReachingLawSettings};

/// Speed-controller settings in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SpeedSmcSettings {
    /// k_Ω < 0 (1/s): the error-feedback gain of (24).
    pub k_omega: f32,
    /// The reaching law; its gain is β (rad/s²), which must exceed the
    /// disturbance bound |d| of (23).
    pub reaching: ReachingLawSettings,
    /// Limit of the torque-current reference |i_sq*| (A).
    pub i_sq_max: f32,
    /// What the integral of (17) does while the output is limited.
    pub anti_windup: AntiWindup,
}

/// What the integral z of (17) does while i_sq* is limited or the voltage
/// saturated (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum AntiWindup {
    /// z is held: the paper's reaching phase follows the release.
    Hold,
    /// z = e_Ω − S_f: the release is on the surface it left.
    Track,
}

impl SpeedSmcSettings {
    /// The paper's section 4.1: k_Ω = −5000, β = 5, ERL δ₀ = 0.01, α = 3, p = 2,
    /// |i_sq*| ≤ 7 A.
    pub const PAPER: Self = Self {
        k_omega: -5000.0,
        reaching: ReachingLawSettings::erl(5.0, 0.01, 3.0, 2),
        i_sq_max: 7.0,
        anti_windup: AntiWindup::Hold,
    };

    /// Validates and builds the controller for the motor model `motor`, run
    /// every `t_s` seconds.
    pub fn try_build(&self, motor: &MotorModel, t_s: f32) -> Result<SpeedSmc, ParamError> {
        let k_omega = negative("k_omega", self.k_omega)?;
        let reaching = self.reaching.try_build().within("reaching")?;
        let i_sq_max = positive("i_sq_max", self.i_sq_max)?;
        Ok(SpeedSmc {
            k_omega,
            reaching,
            i_sq_max,
            a: motor.a,
            inv_b_psi: motor.params.j / motor.torque_factor,
            k_int_t_s: (k_omega - motor.a) * t_s,
            track: self.anti_windup == AntiWindup::Track,
        })
    }
}

/// A validated speed controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedSmc {
    k_omega: f32,
    reaching: ReachingLaw,
    i_sq_max: f32,
    a: f32,
    /// J/(n_p(3/2)L_m/L_r) (A·Wb·s²/rad): 1/b = inv_b_psi/ψ_rd.
    inv_b_psi: f32,
    /// (k_Ω − a)·T_s.
    k_int_t_s: f32,
    /// [`AntiWindup::Track`].
    track: bool,
}

/// State of the speed controller.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedSmcState {
    /// The integral z = ∫(k_Ω − a)e_Ω dτ of (17) (rad/s).
    pub z: f32,
    /// The last sliding variable S_Ω (rad/s).
    pub s: f32,
    /// S_f: the sliding variable of the last period that was neither
    /// limited nor voltage-saturated (rad/s), which z keeps while the
    /// output is.
    pub s_free: f32,
    /// True when the last output was limited.
    pub limited: bool,
}

/// Inputs of one speed-controller step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedInput {
    /// Measured or estimated speed Ω (rad/s).
    pub omega: f32,
    /// Reference Ω* (rad/s).
    pub omega_ref: f32,
    /// dΩ*/dt (rad/s²).
    pub omega_ref_dot: f32,
    /// f₁ = T_L/J (rad/s²): known or estimated load, 0 if neither.
    pub f1: f32,
    /// 1/ψ_r* (1/Wb): the flux the torque constant uses (the drive passes its
    /// flux reference L_m·i_sd*, the weakened one above base speed).
    pub inv_psi: f32,
}

impl SpeedSmc {
    /// The gain k_Ω (1/s).
    pub fn k_omega(&self) -> f32 {
        self.k_omega
    }

    /// The reaching law.
    pub fn reaching(&self) -> &ReachingLaw {
        &self.reaching
    }

    /// The current limit (A).
    pub fn i_sq_max(&self) -> f32 {
        self.i_sq_max
    }

    /// The unlimited reference (25) and the sliding variable (17) for the
    /// present state.
    #[inline(always)]
    pub fn law(&self, st: &SpeedSmcState, x: &SpeedInput) -> (f32, f32) {
        let e = x.omega - x.omega_ref; // (20)
        let s = e - st.z; // (17)
        let u = self.k_omega * e - self.reaching.term(s); // (24) with the ERL (11)
        let inv_b = self.inv_b_psi * x.inv_psi;
        let i_sq_ref = (u + self.a * x.omega_ref + x.omega_ref_dot + x.f1) * inv_b; // (25)
        (i_sq_ref, s)
    }
}

/// Output of one speed-controller period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedOutput {
    /// The limited reference i_sq* (A).
    pub i_sq_ref: f32,
    /// The sliding variable S_Ω (rad/s), 0 for the PI.
    pub s: f32,
    /// True when the limit ±i_sq_max was active.
    pub limited: bool,
}

/// What became of a speed-loop output: the output itself, and whether the
/// current loop could realize it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedRealized {
    /// The output as the controller produced it.
    pub out: SpeedOutput,
    /// The stator voltage was limited (by the d-priority circle or the
    /// modulator) in the last period the drive knows of, so the torque asked
    /// for was not realized.
    pub voltage_saturated: bool,
}

impl Controller for SpeedSmc {
    type State = SpeedSmcState;
    type Input = SpeedInput;
    type Output = SpeedOutput;
    type Realized = SpeedRealized;

    /// The limited i_sq* (A) of (25) and S_Ω of (17).
    #[inline(always)]
    fn output(&self, st: &SpeedSmcState, x: &SpeedInput) -> SpeedOutput {
        let (raw, s) = self.law(st, x);
        let i_sq_ref = math::clamp_sym(raw, self.i_sq_max);
        SpeedOutput {
            i_sq_ref,
            s,
            limited: i_sq_ref != raw,
        }
    }

    /// Records S_Ω and advances the integral of (17); while the output is
    /// limited, z is held or tracks the error (z = e_Ω − S_f), as
    /// [`AntiWindup`] says, and while the voltage saturates it is held.
    #[inline(always)]
    fn update(&self, st: &mut SpeedSmcState, x: &SpeedInput, r: &SpeedRealized) {
        st.s = r.out.s;
        st.limited = r.out.limited;
        let e = x.omega - x.omega_ref;
        if r.out.limited && self.track {
            st.z = e - st.s_free;
        } else if r.out.limited || r.voltage_saturated {
            // Held. Under voltage saturation always: it comes and goes from
            // one period to the next at the voltage limit, and tracking in
            // every other period undid the integral's work in between.
        } else {
            st.s_free = r.out.s;
            st.z += self.k_int_t_s * e;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;
    use std::string::ToString;

    /// One period as the drive runs it: output, then update.
    fn step(c: &SpeedSmc, st: &mut SpeedSmcState, x: &SpeedInput, saturated: bool) -> f32 {
        let out = c.output(st, x);
        c.update(
            st,
            x,
            &SpeedRealized {
                out,
                voltage_saturated: saturated,
            },
        );
        out.i_sq_ref
    }

    /// At rest with 100 rad/s asked: far outside the limit.
    fn far_below() -> SpeedInput {
        SpeedInput {
            omega: 0.0,
            omega_ref: 100.0,
            inv_psi: 1.0 / 0.99,
            ..Default::default()
        }
    }

    fn smc() -> SpeedSmc {
        let m = MotorParams::PAPER.try_build().unwrap();
        SpeedSmcSettings::PAPER.try_build(&m, 2e-4).unwrap()
    }

    #[test]
    fn a_large_error_saturates_and_holds_the_integral() {
        let c = smc();
        let mut st = SpeedSmcState::default();
        let x = far_below();
        let i = step(&c, &mut st, &x, false);
        assert_eq!(i, 7.0);
        assert_eq!(c.i_sq_max(), 7.0);
        assert!(st.limited);
        assert_eq!(st.z, 0.0);
    }

    #[test]
    fn tracking_leaves_the_limit_on_the_surface_it_left() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let c = SpeedSmcSettings {
            anti_windup: AntiWindup::Track,
            ..SpeedSmcSettings::PAPER
        }
        .try_build(&m, 2e-4)
        .unwrap();
        let mut st = SpeedSmcState::default();
        let x = far_below();
        assert_eq!(step(&c, &mut st, &x, false), 7.0);
        // z tracks the error: at the same error S is the last unlimited one
        // (0), and it moves only by what the error moves in a period.
        assert_eq!(st.z, -100.0);
        assert_eq!(c.law(&st, &x).1, 0.0);
        let x = SpeedInput { omega: 0.25, ..x };
        assert_eq!(c.law(&st, &x).1, 0.25);
        step(&c, &mut st, &x, false);
        assert_eq!((st.z, c.law(&st, &x).1), (-99.75, 0.0));
        // Voltage saturation alone holds it.
        let mut st = SpeedSmcState {
            z: 0.5,
            s_free: 0.3,
            ..Default::default()
        };
        let x = SpeedInput { omega: 99.999, ..x };
        step(&c, &mut st, &x, true);
        assert!(!st.limited);
        assert_eq!(st.z, 0.5);
    }

    #[test]
    fn steady_state_matches_the_equivalent_current() {
        // At e = 0 and S = 0 the reference is (aΩ* + f₁)/b.
        let c = smc();
        let m = MotorParams::PAPER.try_build().unwrap();
        let mut st = SpeedSmcState::default();
        let f1 = 10.0 / 0.0154;
        let x = SpeedInput {
            omega: 50.0,
            omega_ref: 50.0,
            omega_ref_dot: 0.0,
            f1,
            inv_psi: 1.0 / 0.99,
        };
        let i = step(&c, &mut st, &x, false);
        let expect = (m.a * 50.0 + f1) / m.b;
        assert!((i - expect).abs() < 1e-5, "{i} vs {expect}");
        // T_L/K_t + f_v Ω/K_t = 3.5774 + 0.0358 A.
        assert!((expect - 3.6132).abs() < 1e-3, "{expect}");
        // At half the flux b halves: the same torque needs twice the current.
        let half = SpeedInput {
            inv_psi: 2.0 / 0.99,
            ..x
        };
        let (i_half, _) = c.law(&SpeedSmcState::default(), &half);
        assert!((i_half - 2.0 * expect).abs() < 1e-4, "{i_half}");
    }

    #[test]
    fn the_integral_follows_17_and_holds_at_the_limit() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let t_s = 2e-4;
        let c = SpeedSmcSettings::PAPER.try_build(&m, t_s).unwrap();
        let mut st = SpeedSmcState::default();
        // Small error: not limited, z advances by (k_Ω − a)·e·T_s.
        let x = SpeedInput {
            omega: 10.001,
            omega_ref: 10.0,
            inv_psi: 1.0 / 0.99,
            ..Default::default()
        };
        step(&c, &mut st, &x, false);
        assert!(!st.limited);
        let e = 10.001f32 - 10.0;
        let expect = (-5000.0 - m.a) * e * t_s;
        assert!(
            (st.z - expect).abs() < 1e-6 * expect.abs(),
            "{} vs {expect}",
            st.z
        );
        // The next surface is e − z.
        let z = st.z;
        step(&c, &mut st, &x, false);
        assert!((st.s - (e - z)).abs() < 1e-6);
        // Voltage saturation holds the integral too.
        let z = st.z;
        step(&c, &mut st, &x, true);
        assert_eq!(st.z, z);
    }

    #[test]
    fn parameters_are_named() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let mut s = SpeedSmcSettings::PAPER;
        s.k_omega = 10.0;
        assert_eq!(s.try_build(&m, 1e-4).unwrap_err().name(), "k_omega");
        let mut s = SpeedSmcSettings::PAPER;
        s.reaching.k = 0.0;
        let e = s.try_build(&m, 1e-4).unwrap_err();
        assert_eq!(e.path.to_string(), "reaching.k");
    }
}
