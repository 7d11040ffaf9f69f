//! Online rotor-resistance adaptation: a reactive-power model-reference
//! adaptive system (MRAS) that does not depend on R_s.
//!
//! # The two models
//! In the controller's frame (speed ω_s, flux on d), (1) gives
//! v_s = R_s i_s + σL_s(di_s/dt + jω_s i_s) + (L_m/L_r)(dψ_r/dt + jω_s ψ_r).
//! The reactive power Q = v_sq i_sd − v_sd i_sq = Im(ī_s v_s) removes R_s:
//!
//! - reference model, from the *realized* voltage and the measured current
//!   of the same period: Q = v_sq i_sd − v_sd i_sq;
//! - adjustable model, from the flux model (5) with ψ̂_rq = 0 (4):
//!   Q̂ = σL_s(i_sd di_sq/dt − i_sq di_sd/dt) + ω_s(σL_s|i_s|² +
//!   (L_m/L_r)ψ̂_rd i_sd) − (L_m/L_r) i_sq dψ̂_rd/dt,
//!   dψ̂_rd/dt = (R̂_r/L_r)(L_m i_sd − ψ̂_rd).
//!
//! Both are low-passed by the same first-order filter. This is the reactive
//! power MRAS of Garces (IEEE Trans. Ind. Appl. IA-16(2), 1980) in the
//! rotor-flux frame, as in Vas, *Sensorless Vector and Direct Torque Control*
//! (1998), §4.5.3.4: the stator resistance and the stator voltage's
//! resistive part (dead-time error included, which is in phase with the
//! current) drop out of the cross product.
//!
//! # The sign
//! The drive imposes the current and the frame speed ω_s = n_pΩ + ω̂_sl with
//! ω̂_sl = i_sq/(T̂_r i_sd). In steady state the plant's flux settles where
//! its own slip relation holds, i_q/i_d = ω̂_sl T_r along its real flux, so
//! with ρ = i_sq/i_sd and k = R_r/R̂_r = T̂_r/T_r the current along the real
//! flux is i_d² = |i_s|²/(1 + ρ²/k²), and
//! Q − Q̂ = ω_s (L_m²/L_r) i_sd² ((1 + ρ²)/(1 + ρ²/k²) − 1).
//! The bracket has the sign of k − 1 whatever the sign of i_sq (motoring or
//! generating), and the factor ω_s carries the direction of the field. The
//! error is therefore normalised by Q̂ (sign ω_s, guarded away from zero):
//! e = (Q − Q̂)/Q̂ > 0 means R_r > R̂_r, in all four quadrants. Its
//! sensitivity at k = 1 is ∂e/∂ln k = 2ρ²/(1 + ρ²) · (L_m²/L_r)i_sd² /
//! (σL_s|i_s|² + (L_m²/L_r)i_sd²): zero at no load (ρ = 0), 0.43 at the
//! paper's 10 N·m, 0.87 at 7 A.
//!
//! # The update
//! The real flux answers a change of R̂_r with the rotor's time constant, so
//! the error reaches the estimate through a lag T_r. A relative PI law puts
//! its zero on that lag (k_p = k_i·T_r at the nominal T_r):
//! R_i ← R_i(1 + k_i T_s e), R̂_r → R_i(1 + k_p e), the output rate-limited
//! and bounded to [r_min, r_max]·R_r,nominal.
//!
//! # When it runs
//! Only in speed or position control, with the voltage unsaturated, and with
//! |ω_s| ≥ ω_s,min and |i_sq| ≥ i_sq,min (see [`MrasSettings`]) held for
//! `settle` seconds (the filters then hold data of a valid stretch only).
//! Otherwise the estimate is frozen: at no load the sensitivity is zero and
//! the error is noise; at standstill Q is the product of small voltages and
//! is dominated by the inverter's voltage error. Each period says which
//! condition holds it ([`MrasGate`], in the drive's telemetry), so a frozen
//! estimate is never silent: a motor run where the method cannot see R_r
//! (below its frequency or current floor) reads `LowFrequency` or
//! `LowCurrent` for as long as it stays there, and the estimate moves again
//! as soon as every condition holds for `settle` seconds.

use crate::current::RotorTerms;
use crate::error::{ParamError, positive, require};
use crate::math;
use crate::motor::{MotorModel, MotorParams};
use crate::transforms::Dq;

/// Rotor-resistance adaptation.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum RotorAdaptation {
    /// R̂_r stays the nominal `motor.r_r`.
    Off,
    /// The reactive-power MRAS.
    Mras(MrasSettings),
}

/// The MRAS's gains, filter and freeze thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct MrasSettings {
    /// Integral gain k_i (1/s): relative change of R̂_r per second per unit
    /// of the normalised error e.
    pub k_i: f32,
    /// Proportional gain k_p (s·k_i, dimensionless); the default puts the
    /// PI's zero on the nominal T_r.
    pub k_p: f32,
    /// Time constant of the low-pass on both Q and Q̂ (s).
    pub tau: f32,
    /// Smallest |ω_s| at which it runs (rad/s, electrical).
    pub omega_s_min: f32,
    /// Smallest |i_sq| at which it runs (A).
    pub i_sq_min: f32,
    /// Largest |dω_s/dt| at which it runs (rad/s², electrical), measured
    /// as |ω_s − ω̄_s|/τ against the same low-pass (see `filtered_gate`).
    pub omega_s_dot_max: f32,
    /// How long the conditions must hold before it runs (s).
    pub settle: f32,
    /// Lower bound of R̂_r as a fraction of the nominal R_r.
    pub r_min: f32,
    /// Upper bound of R̂_r as a fraction of the nominal R_r.
    pub r_max: f32,
    /// Largest rate of R̂_r, as a fraction of the nominal R_r per second.
    pub rate_max: f32,
    /// The transient gate on the lag ω_s − ω̄_s low-passed once more (τ)
    /// instead of the lag itself: a ramp gives the same ω̇_s·τ, the
    /// per-sample noise of ω_s (the measured i_sq's ripple in the slip) is
    /// averaged. Off by default; the designed drive sets it (on a 37 kW
    /// motor the noise alone kept the gate closed).
    pub filtered_gate: bool,
}

impl MrasSettings {
    /// The shipped tuning for the paper's motor (docs/adaptation.md):
    /// k_i = 40 1/s, k_p = k_i·T_r = 3.7, τ = 5 ms. It runs from |i_sq| ≥
    /// 1.5 A (ρ = 0.24: the error's sensitivity is 0.09, below that the
    /// error is noise) and |ω_s| ≥ 5 rad/s: at a standstill under load the
    /// frame still turns at the slip (6.3 rad/s at 10 N·m, nominal R_r) and
    /// the reactive power is still a cross product free of R_s and of the
    /// in-phase voltage errors, so a held position under load adapts; a
    /// standstill without load (ω_s = 0, i_sq = 0) is frozen by both. It
    /// stops while |dω_s/dt| > 300 rad/s² (speed transients, where the
    /// sampled models disagree by more than the detuning to be measured:
    /// a nominal plant's estimate then wanders by up to 8 %). It
    /// waits 20 ms (4τ) after the conditions are met; R̂_r stays in
    /// [0.5, 2.5]·R_r and moves at most 5 R_r/s.
    pub const DEFAULT: Self = Self {
        k_i: 40.0,
        k_p: 3.7,
        tau: 5.0e-3,
        omega_s_min: 5.0,
        i_sq_min: 1.5,
        omega_s_dot_max: 300.0,
        settle: 0.02,
        r_min: 0.5,
        r_max: 2.5,
        rate_max: 5.0,
        filtered_gate: false,
    };

    /// These settings for an inverter whose uncompensated voltage error is
    /// `v_error` (V, e.g. the dead time's t_d/T_s·U_dc): |ω_s|,min raised
    /// to where the rated back-EMF ω_s(L_m/L_r)ψ_r* is ten times the error,
    /// ω_s,min = 10·v_error·L_r/(L_m ψ_r*). A 1 µs dead time at 5 kHz and
    /// 400 V gives 21.5 rad/s for the paper's motor: a held position is then
    /// frozen (the error is no longer small against the slip's reactive
    /// power).
    pub fn with_voltage_error(self, motor: &MotorParams, v_error: f32) -> Self {
        let w = 10.0 * v_error * motor.l_r / (motor.l_m * motor.psi_r_ref);
        Self {
            omega_s_min: math::max(self.omega_s_min, w),
            ..self
        }
    }

    /// Validates and builds the MRAS for `motor` at the sample period `t_s`
    /// (s) with `delay_periods` (0 or 1) of computation delay.
    pub fn try_build(
        &self,
        motor: &MotorModel,
        t_s: f32,
        delay_periods: u8,
    ) -> Result<Mras, ParamError> {
        let k_i = positive("k_i", self.k_i)?;
        let k_p = require("k_p", self.k_p, self.k_p >= 0.0, "finite and >= 0")?;
        let tau = require("tau", self.tau, self.tau >= t_s, "finite and >= t_s")?;
        let omega_s_min = positive("omega_s_min", self.omega_s_min)?;
        let i_sq_min = positive("i_sq_min", self.i_sq_min)?;
        let omega_s_dot_max = positive("omega_s_dot_max", self.omega_s_dot_max)?;
        let settle = require(
            "settle",
            self.settle,
            self.settle >= 0.0 && self.settle <= 10.0,
            "in [0, 10] s",
        )?;
        let r_min = require(
            "r_min",
            self.r_min,
            self.r_min > 0.0 && self.r_min <= 1.0,
            "in (0, 1]",
        )?;
        let r_max = require(
            "r_max",
            self.r_max,
            self.r_max >= 1.0 && self.r_max <= 10.0,
            "in [1, 10]",
        )?;
        let rate_max = positive("rate_max", self.rate_max)?;
        let p = &motor.params;
        let ts_over_lr = t_s / p.l_r;
        // The flux model's decay 1 − e^(−x), x = T_s R̂_r/L_r, is the series
        // x − x²/2 + x³/6; its relative error is below x³/24: keep x ≤ 0.05.
        require(
            "r_max",
            self.r_max,
            r_max * p.r_r * ts_over_lr <= 0.05,
            "such that t_s * r_max * r_r / l_r <= 0.05 (the flux model's series)",
        )?;
        // k_i·T_s·|e| per step must stay small for the relative update.
        require("k_i", k_i, k_i * t_s <= 0.05, "such that k_i * t_s <= 0.05")?;
        let lm2_over_lr = p.l_m * p.l_m / p.l_r;
        Ok(Mras {
            alpha: t_s / (tau + t_s),
            k_i_ts: k_i * t_s,
            k_p,
            omega_s_min,
            i_sq_min,
            d_omega_max: omega_s_dot_max * tau,
            d_omega_brake: math::min(omega_s_dot_max, BRAKING_OMEGA_S_DOT_MAX) * tau,
            filtered_gate: self.filtered_gate,
            settle_steps: (settle / t_s) as u32,
            r_lo: r_min * p.r_r,
            r_hi: r_max * p.r_r,
            step_max: rate_max * p.r_r * t_s,
            r_nominal: p.r_r,
            sigma_l_s: motor.sigma_l_s,
            lm_over_lr: motor.lm_over_lr,
            l_m: p.l_m,
            inv_l_r: 1.0 / p.l_r,
            inv_t_s: 1.0 / t_s,
            ts_over_lr,
            // Q̂ at ω_s,min with the rated flux only: |Q̂| below half of it
            // is not used as a divisor.
            r_s: p.r_s,
            lm2_over_lr2: p.l_m * p.l_m / (p.l_r * p.l_r),
            lm_over_lr2: p.l_m / (p.l_r * p.l_r),
            q_floor: 0.5 * omega_s_min * lm2_over_lr * motor.i_sd_ref * motor.i_sd_ref,
            delay_periods,
        })
    }
}

impl Default for MrasSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A validated MRAS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mras {
    alpha: f32,
    k_i_ts: f32,
    k_p: f32,
    omega_s_min: f32,
    i_sq_min: f32,
    d_omega_max: f32,
    d_omega_brake: f32,
    filtered_gate: bool,
    settle_steps: u32,
    r_lo: f32,
    r_hi: f32,
    step_max: f32,
    r_nominal: f32,
    sigma_l_s: f32,
    lm_over_lr: f32,
    l_m: f32,
    inv_l_r: f32,
    inv_t_s: f32,
    ts_over_lr: f32,
    r_s: f32,
    lm2_over_lr2: f32,
    lm_over_lr2: f32,
    q_floor: f32,
    delay_periods: u8,
}

/// What the MRAS did this period, or the first condition that froze it,
/// in the order they are checked (the drive's `Telemetry::r_r_gate` is the
/// code).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(u8)]
pub enum MrasGate {
    /// The estimate moved (every condition held, the filters settled).
    Adapting = 0,
    /// Not running: adaptation off, or not in speed or position control.
    #[default]
    Off = 1,
    /// The voltage is at the modulator's limit, or the field is weakened
    /// (the drive then runs on its voltage limit by design).
    VoltageLimit = 2,
    /// The position loop is at its current limit (a torque-limited move).
    CurrentLimit = 3,
    /// The frame speed moves faster than `d_omega_max` (a transient).
    Transient = 4,
    /// |ω_s| below `omega_s_min`·max(1, |i_sq|/(2·i_sd)): the inverter's voltage
    /// error hides R_r.
    LowFrequency = 5,
    /// |i_sq| below `i_sq_min`: without load Q does not depend on R_r.
    LowCurrent = 6,
    /// |Q̂| below its floor.
    LowReactive = 7,
    /// Every condition holds; the filters are settling (`settle`).
    Settling = 8,
}

impl MrasGate {
    /// The gate's name in reports.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Adapting => "adapting",
            Self::Off => "off",
            Self::VoltageLimit => "voltage-limit",
            Self::CurrentLimit => "current-limit",
            Self::Transient => "transient",
            Self::LowFrequency => "low-frequency",
            Self::LowCurrent => "low-current",
            Self::LowReactive => "low-reactive",
            Self::Settling => "settling",
        }
    }

    /// The gate of a telemetry code (`None` for an unknown one).
    pub const fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0 => Self::Adapting,
            1 => Self::Off,
            2 => Self::VoltageLimit,
            3 => Self::CurrentLimit,
            4 => Self::Transient,
            5 => Self::LowFrequency,
            6 => Self::LowCurrent,
            7 => Self::LowReactive,
            8 => Self::Settling,
            _ => return None,
        })
    }
}

/// The MRAS's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MrasState {
    /// This period's gate: adapting, or why not.
    pub gate: MrasGate,
    /// The estimate R̂_r (Ω).
    pub r_r: f32,
    /// The integral part R_i (Ω).
    pub r_int: f32,
    /// Filtered reference-model reactive power Q (V·A).
    pub q: f32,
    /// Filtered adjustable-model reactive power Q̂ (V·A).
    pub q_hat: f32,
    /// Filtered frame speed ω̄_s (rad/s).
    pub omega_s: f32,
    /// The lag ω_s − ω̄_s through the same low-pass (rad/s): what the
    /// transient gate compares with `MrasSettings::filtered_gate`.
    pub d_omega: f32,
    /// Steps in a row with the run conditions met.
    pub valid_steps: u32,
    /// The current sample of the last step (A).
    pub i_prev: Dq,
    /// The realized voltages computed one and two steps ago (V).
    pub v_prev: [Dq; 2],
}

/// What one period gives the MRAS.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MrasInput {
    /// The current sampled this period (A, controller frame).
    pub i: Dq,
    /// The realized voltage this step computed (V, controller frame).
    pub v_new: Dq,
    /// Frame speed ω_s (rad/s, electrical).
    pub omega_s: f32,
    /// Flux estimate ψ̂_rd (Wb).
    pub psi_rd: f32,
    /// L_m·i_M(ψ̂_rd) (Wb), the flux model's `FluxState::psi_linear`:
    /// ψ̂_rd on a linear machine.
    pub psi_linear: f32,
    /// In speed or position control.
    pub enabled: bool,
    /// The modulator limited the voltage, or the field is weakened: the
    /// flux is forced and runs where the magnetizing inductance departs from
    /// the rated point's, and the voltage sits on its limit, where the
    /// reactive power read R_r 20 % low in a generated 20 kW motor's braking
    /// from 1.8 × rated speed.
    pub v_saturated: bool,
    /// The position loop is at its current limit (the drive passes it in
    /// position control only).
    pub outer_limited: bool,
    /// In position control: the frequency floor rises with the current
    /// ratio beyond [`RHO_REF`] (a move's braking and a held position under
    /// load run at a low frame speed with a high ratio).
    pub position: bool,
    /// The torque acts against the speed (braking): the transient gate is
    /// then at most [`BRAKING_OMEGA_S_DOT_MAX`].
    pub braking: bool,
}

/// The largest |dω_s/dt| at which the estimate runs while braking (rad/s²,
/// electrical), whatever `omega_s_dot_max` allows a ramp that drives: a
/// braking ramp runs the frame speed down towards the frequency floor at
/// full current, where the sampled models' disagreement and the voltage
/// errors weigh most. On a generated 4 kW, 230 V, two-pole motor the
/// estimate read during a full-torque reversal rose 10 % in 20 ms (the
/// gate widened by the design for its acceleration, 3,700 rad/s²), and
/// the flux fell 5 % below its reference; with braking ramps gated at the
/// shipped 300 rad/s² it stayed within 1.7 %. A driving ramp keeps the
/// design's gate: a large machine's slow, full-torque acceleration is
/// where a cold rotor's estimate must run.
pub const BRAKING_OMEGA_S_DOT_MAX: f32 = 300.0;

/// The torque-to-flux current ratio |i_sq|/i_sd above which the frequency
/// floor rises in proportion, in position control: a voltage error δv in
/// the reference model moves Q by up to δv·|i|, against Q ≈ E·i_sd (E the
/// back-EMF), while the error's sensitivity to R_r, 2ρ²/(1 + ρ²)·(…),
/// stops growing; so beyond ρ ≈ 2 the same voltage error reads as an R_r
/// error growing with ρ, and the floor is |ω_s| ≥ ω_s,min·max(1, ρ/2).
/// Without it a 1.6 MW machine's estimate rose 15 % during the braking of
/// a 240° move at ρ ≈ 5 (its flux 18 % low after the move). In speed
/// control a full-torque ramp passes the low frame speeds quickly, and
/// there the estimate's early start is what a cold rotor needs (with the
/// rule in speed control too, one more of 200 generated motors' cold
/// starts failed its ±3 % and two ran further off, 5.2 % and 8.5 %).
pub const RHO_REF: f32 = 2.0;

#[inline(always)]
fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    math::min(math::max(x, lo), hi)
}

/// The flux model's decay 1 − e^(−x) for small x: x − x²/2 + x³/6.
#[inline(always)]
pub fn decay_series(x: f32) -> f32 {
    x * (1.0 - x * (0.5 - x * (1.0 / 6.0)))
}

impl Mras {
    /// The state at the nominal R_r.
    pub fn initial(&self) -> MrasState {
        MrasState {
            r_r: self.r_nominal,
            r_int: self.r_nominal,
            ..MrasState::default()
        }
    }

    /// The flux-model coefficients (1 − e^(−T_s R̂_r/L_r), L_m R̂_r/L_r) for
    /// the estimate `r_r` (Ω).
    #[inline(always)]
    pub fn flux_coefficients(&self, r_r: f32) -> (f32, f32) {
        (decay_series(r_r * self.ts_over_lr), r_r * self.lm_over_lr)
    }

    /// The current controllers' R_r terms of (32)–(33) for the estimate
    /// `r_r` (Ω).
    #[inline(always)]
    pub fn rotor_terms(&self, r_r: f32) -> RotorTerms {
        RotorTerms {
            r_eq: self.r_s + r_r * self.lm2_over_lr2,
            rr_lm_over_lr2: r_r * self.lm_over_lr2,
        }
    }

    /// One period: filters both models and, when the conditions hold,
    /// updates the estimate. Returns true when the estimate changed.
    #[inline(always)]
    pub fn step(&self, st: &mut MrasState, x: &MrasInput) -> bool {
        // The voltage that acted over the period ending at this sample, and
        // the mean current over it.
        let v = if self.delay_periods == 0 {
            st.v_prev[0]
        } else {
            st.v_prev[1]
        };
        let ip = st.i_prev;
        let i = x.i;
        let i_m = Dq::new(0.5 * (ip.d + i.d), 0.5 * (ip.q + i.q));
        st.v_prev = [x.v_new, st.v_prev[0]];
        st.i_prev = i;
        let q = v.q * i_m.d - v.d * i_m.q;
        let psi_dot = st.r_r * self.inv_l_r * (self.l_m * i_m.d - x.psi_linear);
        let i2 = i_m.d * i_m.d + i_m.q * i_m.q;
        let q_hat = self.sigma_l_s * (ip.d * i.q - ip.q * i.d) * self.inv_t_s
            + x.omega_s * (self.sigma_l_s * i2 + self.lm_over_lr * x.psi_rd * i_m.d)
            - self.lm_over_lr * i_m.q * psi_dot;
        st.q += self.alpha * (q - st.q);
        st.q_hat += self.alpha * (q_hat - st.q_hat);
        let d_omega = x.omega_s - st.omega_s;
        st.omega_s += self.alpha * d_omega;
        st.d_omega += self.alpha * (d_omega - st.d_omega);
        let lag = if self.filtered_gate {
            st.d_omega
        } else {
            d_omega
        };
        let gate = if !x.enabled {
            MrasGate::Off
        } else if x.v_saturated {
            MrasGate::VoltageLimit
        } else if x.outer_limited {
            MrasGate::CurrentLimit
        } else if !(math::abs(lag)
            <= if x.braking {
                self.d_omega_brake
            } else {
                self.d_omega_max
            })
        {
            MrasGate::Transient
        } else if !(math::abs(x.omega_s) >= self.omega_s_min)
            || (x.position
                && !(math::abs(x.omega_s) * RHO_REF * math::abs(i_m.d)
                    >= self.omega_s_min * math::abs(i_m.q)))
        {
            MrasGate::LowFrequency
        } else if !(math::abs(i_m.q) >= self.i_sq_min) {
            MrasGate::LowCurrent
        } else if !(math::abs(st.q_hat) >= self.q_floor) {
            MrasGate::LowReactive
        } else if st.valid_steps < self.settle_steps {
            MrasGate::Settling
        } else {
            MrasGate::Adapting
        };
        st.gate = gate;
        match gate {
            MrasGate::Adapting => {}
            MrasGate::Settling => {
                st.valid_steps += 1;
                return false;
            }
            _ => {
                st.valid_steps = 0;
                return false;
            }
        }
        let e = (st.q - st.q_hat) / st.q_hat;
        let e = math::clamp_sym(e, 1.0);
        st.r_int = clamp(st.r_int * (1.0 + self.k_i_ts * e), self.r_lo, self.r_hi);
        let target = clamp(st.r_int * (1.0 + self.k_p * e), self.r_lo, self.r_hi);
        st.r_r += math::clamp_sym(target - st.r_r, self.step_max);
        true
    }
}

#[cfg(test)]
mod tests;
