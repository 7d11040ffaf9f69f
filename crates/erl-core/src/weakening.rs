//! Field weakening: the flux reference above base speed and on a low or
//! changing bus, and the torque-current limits that go with it
//! (docs/field-weakening.md).
//!
//! # The law
//! The current controllers ask for v_dq*; the drive can realize a circle of
//! radius r = k·u_dc (the circle of the voltage limit, k·u_dc =
//! u_dc/√3 at fraction 1). The weakener keeps the realized voltage at the
//! fraction m ("reserve") of that radius, with two parts:
//!
//! - a feed-forward from the steady-state stator equations without the
//!   resistances, v_d = −ω_s σL_s i_sq, v_q = ω_s L_s i_sd (so ψ_rd = L_m
//!   i_sd), which puts |v| on m·r:
//!
//!   i_sd,ff = √((m·r/|ω_s|)² − (σL_s i_sq*)²)/L_s,
//!
//!   i.e. ψ* ∝ u_dc/ω_s above base speed, following the bus at every sample;
//! - an integrator on the voltage reserve e = m·r − |v_dq,f| (the realized
//!   voltage, low-pass filtered over `filter_tau` by component, so a
//!   switching term's chattering averages out before the magnitude; the
//!   realized voltage because the limit cuts a switching term's excursions
//!   beyond the circle, so the reference's average overstates the need;
//!   when the limit acts, |v_dq| = r > m·r and the integral falls), Δi = g·e·T_s/(|ω_s| L_s), which
//!   takes up what the feed-forward leaves out (the resistive drops and the
//!   current loop's error, which make it conservative, and the flux lag,
//!   which makes it optimistic while the flux falls). The gain g/(|ω_s| L_s) divides out the plant's gain ω_s L_s from
//!   i_sd to v_q, so the loop crosses over at g (rad/s) at every speed; g
//!   stays within a few 1/T_r so the rotor-flux lag costs little phase. The integral
//!   moves by at most `rate`·T_s per sample and is clamped so that the sum
//!   stays in [i_sd,min, i_sd,rated] (anti-windup: it turns back the sample
//!   the reserve does).
//!
//! i_sd,t = clamp(min(i_sd,rated, i_sd,ff) + integral, i_sd,min, i_sd,rated),
//! and i_sd* = i_sd,t but where a lagging flux is forced down (below).
//! Below base speed with reserve the feed-forward is above rated, so base =
//! rated, the integral's upper bound is 0 and it rises to 0 and stays there:
//! i_sd* = i_sd,rated exactly.
//!
//! # The torque current
//! While the field is weakened (i_sd* < rated), |i_sq*| is limited by
//! - the current circle √(I_max² − i_sd*²), I_max² = i_sd,rated² + i_sq,max²
//!   (so the limit is i_sq,max at rated flux and grows as the flux falls);
//! - maximum torque per volt: T ∝ i_sd·i_sq on the steady-state voltage
//!   ellipse ω_s²[(L_s i_sd)² + (σL_s i_sq)²] = V² is largest at
//!   L_s i_sd = σL_s i_sq, so beyond it more i_sq gives less torque:
//!   |i_sq*| ≤ i_sd*·L_s/(σL_s) = i_sd*/σ.
//!
//! At the voltage limit the torque current is also cut to the currents
//! whose steady voltage fits at the present flux
//! ([`FieldWeakener::i_sq_voltage_bounds`]) and the flux is forced down while
//! it lags its target (docs/field-weakening.md); the speed SMC's integral
//! holds while the voltage is saturated or a limit acts.

use crate::error::{ParamError, require};
use crate::magnetizing::Curve;
use crate::math;
use crate::motor::MotorModel;
use crate::transforms::Dq;

/// Field-weakening settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FieldWeakeningSettings {
    /// The flux reference stays at rated: the speed is limited by the bus.
    Off,
    /// Voltage feedback on the modulation reserve, with the bus and speed
    /// feed-forward.
    VoltageFeedback {
        /// m: the fraction of the voltage limit's radius the demand is kept
        /// at, in [0.5, 1).
        reserve: f32,
        /// g: the integrator's crossover (rad/s), in (0, 100].
        bandwidth: f32,
        /// Time constant of the |v_dq*| filter (s), in [0, 0.05].
        filter_tau: f32,
        /// Largest change of the integral (A/s), > 0.
        rate: f32,
        /// Lower bound of i_sd* as a fraction of rated, in [0.05, 1).
        i_sd_min: f32,
    },
}

impl FieldWeakeningSettings {
    /// The drive's default: the demand at 92 % of the circle (8 % for the
    /// current loops' switching terms and a load step), crossover 20 rad/s
    /// (about 2/T_r of the paper's motor: at 10 rad/s the flux that a
    /// reversal leaves too low takes 0.4 s to recover), a 10 ms filter (a
    /// current step's voltage peak and the switching terms' chattering do
    /// not weaken the field below base speed), 200 A/s, i_sd* ≥ 0.2 × rated
    /// (0.2 Wb for the paper's motor, where the MTPV limit i_sd/σ = 10.8 A
    /// still exceeds the current limit).
    pub const DEFAULT: Self = Self::VoltageFeedback {
        reserve: 0.92,
        bandwidth: 20.0,
        filter_tau: 0.01,
        rate: 200.0,
        i_sd_min: 0.2,
    };

    /// Validates and builds the weakener for `motor` at the sample period
    /// `t_s` (s); `i_sq_max` (A) is the torque-current limit of the speed and
    /// position controllers (they set the current circle), `v_max_per_u_dc`
    /// the voltage limit's radius per volt of bus. `None` when off.
    pub fn try_build(
        &self,
        motor: &MotorModel,
        t_s: f32,
        i_sq_max: [f32; 2],
        v_max_per_u_dc: f32,
    ) -> Result<Option<FieldWeakener>, ParamError> {
        let Self::VoltageFeedback {
            reserve,
            bandwidth,
            filter_tau,
            rate,
            i_sd_min,
        } = *self
        else {
            return Ok(None);
        };
        let reserve = require(
            "reserve",
            reserve,
            (0.5..1.0).contains(&reserve),
            "in [0.5, 1)",
        )?;
        let g = require(
            "bandwidth",
            bandwidth,
            bandwidth > 0.0 && bandwidth <= 100.0,
            "in (0, 100] rad/s",
        )?;
        let tau = require(
            "filter_tau",
            filter_tau,
            (0.0..=0.05).contains(&filter_tau),
            "in [0, 0.05] s",
        )?;
        let rate = require("rate", rate, rate > 0.0 && rate.is_finite(), "> 0 A/s")?;
        let min = require(
            "i_sd_min",
            i_sd_min,
            (0.05..1.0).contains(&i_sd_min),
            "in [0.05, 1) of rated",
        )?;
        let rated = motor.i_sd_ref;
        let l_s = motor.params.l_s;
        Ok(Some(FieldWeakener {
            v_max_per_u_dc,
            reserve,
            sigma_l_s: motor.sigma_l_s,
            inv_l_s: 1.0 / l_s,
            g_t_s_over_l_s: g * t_s / l_s,
            alpha: t_s / (tau + t_s),
            step_max: rate * t_s,
            i_sd_rated: rated,
            i_sd_min: min * rated,
            i_max2: [
                rated * rated + i_sq_max[0] * i_sq_max[0],
                rated * rated + i_sq_max[1] * i_sq_max[1],
            ],
            inv_sigma: 1.0 / motor.sigma,
            inv_l_m: 1.0 / motor.params.l_m,
            bound_fraction: 0.5 * (1.0 + reserve),
            lm_over_lr: motor.lm_over_lr,
            r_eq: motor.r_eq,
            rr_lm_over_lr2: motor.rr_lm_over_lr2,
        }))
    }
}

/// The smallest |ω_s| (rad/s, electrical) the feed-forward and the gain
/// divide by: at standstill the feed-forward is then far above rated.
const OMEGA_S_MIN: f32 = 1.0;

/// K of the flux forcing: the weakened flux follows its target with
/// τ_r/(1 + K) where i_sd* stays within its bounds (a first-order lag
/// made faster, so without overshoot).
const FORCING: f32 = 3.0;

/// How far (a fraction of i_sd,rated) the flux's magnetizing current may lag
/// the target i_sd,t before the integral stops rising: within it the loop
/// runs as designed, beyond it the rising flux's reserve is not the steady
/// one.
const RISE_LAG: f32 = 0.05;

/// A validated field weakener.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldWeakener {
    v_max_per_u_dc: f32,
    reserve: f32,
    sigma_l_s: f32,
    inv_l_s: f32,
    /// g·T_s/L_s (A·rad/(V·s)): the integrator gain times |ω_s|.
    g_t_s_over_l_s: f32,
    /// The filter's T_s/(τ + T_s).
    alpha: f32,
    step_max: f32,
    i_sd_rated: f32,
    i_sd_min: f32,
    /// I_max² (A²) in speed and in position mode.
    i_max2: [f32; 2],
    inv_sigma: f32,
    inv_l_m: f32,
    /// The voltage bound's radius as a fraction of the limit's, ½(1 + m).
    bound_fraction: f32,
    /// L_m/L_r.
    lm_over_lr: f32,
    /// R_eq (Ω) and R_r L_m/L_r² (Ω/H) at the nominal R_r: the bound is a
    /// margin, not a model the adaptation needs to move.
    r_eq: f32,
    rr_lm_over_lr2: f32,
}

/// What the voltage bound on the torque current sees, once per outer
/// period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VoltageBoundInput {
    /// Radius of the voltage limit at this sample's bus (V).
    pub v_max: f32,
    /// Frame speed ω_s (rad/s, electrical).
    pub omega_s: f32,
    /// Rotor speed ω = n_p Ω (rad/s, electrical).
    pub omega_e: f32,
    /// The flux-current reference i_sd* (A).
    pub i_sd: f32,
    /// The rotor-flux estimate ψ̂_rd (Wb).
    pub psi_rd: f32,
}

/// State of the weakener.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WeakeningState {
    /// The flux-current reference i_sd* for the next sample (A): the
    /// target, forced while the flux lags it.
    pub i_sd_ref: f32,
    /// The flux's target as a current (A): ψ* = L_m·i_sd,t on the linear
    /// model.
    pub i_sd_target: f32,
    /// The feed-forward is below rated: the speed needs a weakened field.
    pub weakened: bool,
    /// The integral (A), in [i_sd,min − base, i_sd,rated − base] with base
    /// = min(feed-forward, rated).
    pub integral: f32,
    /// The filtered v_dq* (V).
    pub v_filtered: Dq,
}

impl WeakeningState {
    /// At rated flux: i_sd* = `i_sd_rated` (A), nothing integrated.
    pub fn rated(i_sd_rated: f32) -> Self {
        Self {
            i_sd_ref: i_sd_rated,
            i_sd_target: i_sd_rated,
            weakened: false,
            integral: 0.0,
            v_filtered: Dq::new(0.0, 0.0),
        }
    }
}

/// What one weakener step sees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WeakeningInput {
    /// The voltage realized this sample (V, in the frame): the current
    /// controllers' v_dq* after the voltage limit and the modulator.
    pub v: Dq,
    /// Radius of the voltage limit at this sample's bus (V).
    pub v_max: f32,
    /// Frame speed ω_s (rad/s, electrical).
    pub omega_s: f32,
    /// The torque-current reference i_sq* (A).
    pub i_sq_ref: f32,
    /// L_m·i_M(ψ̂_rd) (Wb): the flux model's present flux as the linear
    /// flux of its magnetizing current (ψ̂_rd without a curve).
    pub psi_linear: f32,
}

impl FieldWeakener {
    /// The rated flux current (A).
    pub fn i_sd_rated(&self) -> f32 {
        self.i_sd_rated
    }

    /// The voltage limit's radius per volt of bus.
    pub fn v_max_per_u_dc(&self) -> f32 {
        self.v_max_per_u_dc
    }

    /// The lower bound of i_sd* (A).
    pub fn i_sd_min(&self) -> f32 {
        self.i_sd_min
    }

    /// One sample: the filter, the feed-forward, the integral, i_sd*.
    /// `curve`: the flux model's magnetizing curve, on which the
    /// feed-forward's stator flux is read (`None`: L_s).
    #[cfg_attr(not(feature = "size"), inline(always))]
    #[cfg_attr(feature = "size", inline(never))]
    pub fn step(&self, st: &mut WeakeningState, x: &WeakeningInput, curve: Option<&Curve>) {
        let v = &mut st.v_filtered;
        v.d += self.alpha * (x.v.d - v.d);
        v.q += self.alpha * (x.v.q - v.q);
        let v_demand = math::sqrt(v.d * v.d + v.q * v.q);
        let inv_w = 1.0 / math::max(math::abs(x.omega_s), OMEGA_S_MIN);
        let v_avail = self.reserve * x.v_max;
        let a = v_avail * inv_w;
        let b = self.sigma_l_s * x.i_sq_ref;
        let lambda = math::sqrt(math::max(a * a - b * b, 0.0));
        let ff = match curve {
            None => lambda * self.inv_l_s,
            Some(c) => c.current_for_stator_flux(lambda),
        };
        let base = math::min(ff, self.i_sd_rated);
        let e = v_avail - v_demand;
        let d = math::clamp_sym(self.g_t_s_over_l_s * inv_w * e, self.step_max);
        // Not up while the flux lags the target it was given: the reserve
        // of a flux still rising towards i_sd* overstates the reserve it
        // will leave (the rotor's lag, τ_r, is the loop's), and integrating
        // it raised i_sd* past the steady need after a deceleration, the
        // flux overshooting onto the voltage limit.
        let i_flux = math::min(x.psi_linear * self.inv_l_m, self.i_sd_rated);
        let d = if d > 0.0 && i_flux < st.i_sd_target - RISE_LAG * self.i_sd_rated {
            0.0
        } else {
            d
        };
        // Anti-windup: the sum stays in [i_sd,min, i_sd,rated], so the
        // integral turns the sample the reserve does.
        st.integral = math::max(
            math::min(st.integral + d, self.i_sd_rated - base),
            self.i_sd_min - base,
        );
        let target = math::max(
            math::min(base + st.integral, self.i_sd_rated),
            self.i_sd_min,
        );
        st.i_sd_target = target;
        // Forcing down: i_sd* = i_t − K·max(0, min(i_M(ψ̂), rated) −
        // max(i_t, base)), so that a flux above the feed-forward's weakened
        // field falls to it with τ_r/(1 + K) until i_sd* reaches 0
        // (dψ/dt = R_R·(i_sd − i_M(ψ))). Continuous: nothing while the
        // feed-forward is at rated (below base speed, where a voltage
        // transient the integral answers is not forced), so no step where
        // the field starts to weaken. Not up: a flux below its target (a
        // deceleration) rises with τ_r, and forcing it would raise the
        // voltage the falling speed has not yet freed.
        st.weakened = base < self.i_sd_rated;
        let lag = math::max(i_flux - math::max(target, base), 0.0);
        // The forced part moves by at most the integral's step per sample
        // (a rotor time constant is hundreds of samples): the feed-forward's
        // sample-to-sample noise, times 1 + K, would otherwise reach the d
        // loop, whose di*/dt feed-forward turns it into voltage spikes.
        // Forced, i_sd* may go below i_sd,min (the target's bound) down to 0:
        // the fastest fall that does not reverse the field.
        let forced = math::max(target - FORCING * lag, st.i_sd_ref - self.step_max);
        st.i_sd_ref = math::max(math::min(forced, target), 0.0);
    }

    /// The torque-current limit (A) while the field is weakened (`None` at
    /// rated flux: the controllers' own limit holds): the current circle at
    /// i_sd* and maximum torque per volt at the flux's target. `position`
    /// selects the position controller's circle.
    #[inline(always)]
    pub fn i_sq_limit(&self, st: &WeakeningState, position: bool) -> Option<f32> {
        let i_sd_ref = st.i_sd_ref;
        if i_sd_ref >= self.i_sd_rated {
            return None;
        }
        let i_max2 = self.i_max2[position as usize];
        let circle = math::sqrt(math::max(i_max2 - i_sd_ref * i_sd_ref, 0.0));
        Some(math::min(circle, st.i_sd_target * self.inv_sigma))
    }

    /// The torque currents [lo, hi] (A) whose steady-state stator voltage at
    /// the present flux estimate fits in the bound ½(1 + m)·r: the current
    /// controllers' equivalent control (32)–(33) without the reference
    /// derivatives, v_d = R_eq i_sd − (R_r L_m/L_r²)ψ̂_rd − ω_s σL_s i_sq,
    /// v_q = ω_s σL_s i_sd + (L_m/L_r)ω ψ̂_rd + R_eq i_sq, |v| = ½(1 + m)·r
    /// solved for i_sq (nominal R_r). On the flux the rotor actually carries, not on ψ*:
    /// while the flux lags a falling reference (τ_r of seconds on large
    /// machines) the back-EMF of an acceleration would otherwise outrun the
    /// bus, the q loop lose its voltage and the current run away backwards.
    /// Where no torque current fits (the flux too high for the speed), both
    /// are the current of the least voltage, which brakes. The bound lies
    /// between the weakener's target m·r and the limit r, so in the weakened
    /// steady state the weakener, not this bound, sets the operating point.
    #[inline(always)]
    pub fn i_sq_voltage_bounds(&self, x: &VoltageBoundInput) -> (f32, f32) {
        let v = self.bound_fraction * x.v_max;
        let xs = x.omega_s * self.sigma_l_s;
        let r = self.r_eq;
        let d0 = r * x.i_sd - self.rr_lm_over_lr2 * x.psi_rd;
        let q0 = xs * x.i_sd + self.lm_over_lr * x.omega_e * x.psi_rd;
        // |v|² = a·i² + 2b·i + c on the line (d0 − xs·i, q0 + R_eq·i).
        let a = xs * xs + r * r;
        let b = q0 * r - d0 * xs;
        let c = d0 * d0 + q0 * q0 - v * v;
        let inv_a = 1.0 / a;
        let mid = -b * inv_a;
        let half = math::sqrt(math::max(b * b - a * c, 0.0)) * inv_a;
        (mid - half, mid + half)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;

    fn weakener() -> (MotorModel, FieldWeakener) {
        let m = MotorParams::PAPER.try_build().unwrap();
        let w = FieldWeakeningSettings::DEFAULT
            .try_build(&m, 2e-4, [7.0, 7.0], 1.0 / 3f32.sqrt())
            .unwrap()
            .unwrap();
        (m, w)
    }

    /// Runs the weakener on a static "plant" v = ω_s·√((L_s i_sd)² +
    /// (σL_s i_sq)²) until it settles.
    fn settle(w: &FieldWeakener, m: &MotorModel, omega_s: f32, v_max: f32, i_sq: f32) -> f32 {
        let mut st = WeakeningState::rated(m.i_sd_ref);
        for _ in 0..50_000 {
            let vd = omega_s * m.sigma_l_s * i_sq;
            let vq = omega_s * m.params.l_s * st.i_sd_ref + 5.0;
            let x = WeakeningInput {
                v: Dq::new(-vd, vq),
                v_max,
                omega_s,
                i_sq_ref: i_sq,
                // The flux at its steady state for the reference.
                psi_linear: m.params.l_m * st.i_sd_ref,
            };
            w.step(&mut st, &x, None);
        }
        st.i_sd_ref
    }

    #[test]
    fn below_base_speed_the_reference_stays_exactly_rated() {
        let (m, w) = weakener();
        // 100 rad/s on 540 V: |v| ≈ 236 V against 0.92·311.8 = 286.8 V.
        assert_eq!(settle(&w, &m, 212.0, 311.77, 7.0), m.i_sd_ref);
        assert_eq!(
            w.i_sq_limit(&WeakeningState::rated(m.i_sd_ref), false),
            None
        );
    }

    #[test]
    fn above_base_speed_the_demand_settles_on_the_reserve() {
        let (m, w) = weakener();
        // 150 rad/s on 325 V, 3 A of torque current.
        let (omega_s, v_max) = (310.0, 325.0 / 3f32.sqrt());
        let i_sd = settle(&w, &m, omega_s, v_max, 3.0);
        let vd = omega_s * m.sigma_l_s * 3.0;
        let vq = omega_s * m.params.l_s * i_sd + 5.0;
        let v = (vd * vd + vq * vq).sqrt();
        assert!((v - 0.92 * v_max).abs() < 0.05, "|v| = {v} V");
        assert!(i_sd < 0.6 * m.i_sd_ref && i_sd > w.i_sd_min(), "{i_sd}");
    }

    #[test]
    fn the_reference_stops_at_its_lower_bound() {
        let (m, w) = weakener();
        let i_sd = settle(&w, &m, 3000.0, 100.0, 0.0);
        assert_eq!(i_sd, w.i_sd_min());
        assert!((w.i_sd_min() - 0.2 * m.i_sd_ref).abs() < 1e-6);
    }

    #[test]
    fn the_voltage_bounds_put_the_steady_voltage_on_the_bound() {
        let (m, w) = weakener();
        // 150 rad/s on 325 V, the flux lagging at 0.45 Wb while i_sd* is 3 A.
        let x = VoltageBoundInput {
            v_max: 325.0 / 3f32.sqrt(),
            omega_s: 310.0,
            omega_e: 300.0,
            i_sd: 3.0,
            psi_rd: 0.45,
        };
        let v_psi = |psi: f32, i_q: f32| {
            let d = m.r_eq * x.i_sd - m.rr_lm_over_lr2 * psi - x.omega_s * m.sigma_l_s * i_q;
            let q =
                x.omega_s * m.sigma_l_s * x.i_sd + m.lm_over_lr * x.omega_e * psi + m.r_eq * i_q;
            d.hypot(q)
        };
        let v_at = |i_q: f32| v_psi(x.psi_rd, i_q);
        let (lo, hi) = w.i_sq_voltage_bounds(&x);
        let bound = 0.5 * (1.0 + 0.92) * x.v_max;
        assert!(lo < 0.0 && hi > 0.0 && hi < 30.0, "{lo} {hi}");
        assert!((v_at(hi) - bound).abs() < 0.05 && (v_at(lo) - bound).abs() < 0.05);
        assert!(v_at(0.5 * (lo + hi)) < bound);
        // A flux too high for the speed: no torque current fits, both bounds
        // are the current of the least voltage.
        let (lo, hi) = w.i_sq_voltage_bounds(&VoltageBoundInput { psi_rd: 0.7, ..x });
        // (0.7 Wb: a back-EMF of 196 V against the 180 V bound.)
        assert_eq!(lo, hi);
        let v_hot = |i_q: f32| v_psi(0.7, i_q);
        assert!(v_hot(lo) > bound, "{}", v_hot(lo));
        assert!(v_hot(lo) < v_hot(lo + 1.0) && v_hot(lo) < v_hot(lo - 1.0));
        // At standstill the bounds are far beyond any current limit.
        let (lo, hi) = w.i_sq_voltage_bounds(&VoltageBoundInput {
            omega_s: 0.0,
            omega_e: 0.0,
            ..x
        });
        assert!(lo < -50.0 && hi > 50.0, "{lo} {hi}");
    }

    #[test]
    fn a_lagging_flux_is_forced_down_and_never_up() {
        let (m, w) = weakener();
        let x = |psi_linear: f32| WeakeningInput {
            v: Dq::new(-40.0, 160.0),
            v_max: 325.0 / 3f32.sqrt(),
            omega_s: 310.0,
            i_sq_ref: 3.0,
            psi_linear,
        };
        // The feed-forward at 310 rad/s: √((0.92·187.6/310)² − (σL_s·3)²)/L_s.
        let a = 0.92 * 325.0 / 3f32.sqrt() / 310.0;
        let base = (a * a - (m.sigma_l_s * 3.0).powi(2)).sqrt() / m.params.l_s;
        assert!(base < m.i_sd_ref, "weakened at 310 rad/s: {base}");
        let mut st = WeakeningState::rated(m.i_sd_ref);
        for _ in 0..2000 {
            w.step(&mut st, &x(1.2), None);
        }
        // The flux above the feed-forward's field: i_sd* = i_t − 3·(min(ψ/L_m,
        // rated) − max(i_t, base)), reached at the integral's rate.
        let t = st.i_sd_target;
        let lag = (1.2 / m.params.l_m).min(m.i_sd_ref) - t.max(base);
        assert!(lag > 0.0 && st.weakened);
        let forced = (t - 3.0 * lag).max(0.0);
        assert!(
            (st.i_sd_ref - forced).abs() < 1e-4,
            "{} {forced}",
            st.i_sd_ref
        );
        assert!(st.i_sd_ref < t);
        // One sample does not move it by more than the integral's step.
        let before = st.i_sd_ref;
        w.step(&mut st, &x(1.2), None);
        assert!((st.i_sd_ref - before).abs() <= 200.0 * 2e-4 + 1e-6);
        // Below its target: the target itself, at once.
        w.step(&mut st, &x(0.2), None);
        assert_eq!(st.i_sd_ref, st.i_sd_target);
    }

    #[test]
    fn the_target_does_not_rise_while_the_flux_lags_it() {
        let (m, w) = weakener();
        // Weakened at 310 rad/s, then a reserve (a deceleration): the
        // voltage far below the limit.
        let x = |psi_linear: f32| WeakeningInput {
            v: Dq::new(-20.0, 60.0),
            v_max: 325.0 / 3f32.sqrt(),
            omega_s: 310.0,
            i_sq_ref: 3.0,
            psi_linear,
        };
        let mut st = WeakeningState::rated(m.i_sd_ref);
        st.integral = -2.0;
        w.step(&mut st, &x(m.params.l_m * 2.0), None);
        let held = st.i_sd_target;
        // The flux's magnetizing current 0.5 A below the target: held.
        let lagging = m.params.l_m * (held - 0.5);
        for _ in 0..500 {
            w.step(&mut st, &x(lagging), None);
        }
        assert_eq!(st.i_sd_target, held);
        // The flux caught up (within 5 % of rated): the target rises.
        for _ in 0..500 {
            let caught_up = x(m.params.l_m * st.i_sd_target);
            w.step(&mut st, &caught_up, None);
        }
        assert!(st.i_sd_target > held + 0.1, "{} {held}", st.i_sd_target);
    }

    #[test]
    fn the_torque_current_is_limited_by_the_circle_and_by_mtpv() {
        let (m, w) = weakener();
        // The circle: √(6.1875² + 7² − 3²) = 8.8479 A.
        let at = |i: f32| WeakeningState {
            i_sd_ref: i,
            i_sd_target: i,
            ..WeakeningState::rated(m.i_sd_ref)
        };
        let l = w.i_sq_limit(&at(3.0), false).unwrap();
        assert!((l - 8.8479).abs() < 1e-3, "{l}");
        // Deep: i_sd = 0.5 A, i_sd/σ = 4.379 A < the circle's 9.33 A.
        let l = w.i_sq_limit(&at(0.5), true).unwrap();
        assert!((l - 0.5 / m.sigma).abs() < 1e-4, "{l}");
    }

    #[test]
    fn settings_are_validated_by_name() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let base = FieldWeakeningSettings::DEFAULT;
        let FieldWeakeningSettings::VoltageFeedback {
            reserve,
            bandwidth,
            filter_tau,
            rate,
            i_sd_min,
        } = base
        else {
            unreachable!()
        };
        let cases = [
            ("reserve", 1.0, bandwidth, filter_tau, rate, i_sd_min),
            ("bandwidth", reserve, 0.0, filter_tau, rate, i_sd_min),
            ("filter_tau", reserve, bandwidth, -1.0, rate, i_sd_min),
            ("rate", reserve, bandwidth, filter_tau, f32::NAN, i_sd_min),
            ("i_sd_min", reserve, bandwidth, filter_tau, rate, 1.0),
        ];
        for (name, reserve, bandwidth, filter_tau, rate, i_sd_min) in cases {
            let s = FieldWeakeningSettings::VoltageFeedback {
                reserve,
                bandwidth,
                filter_tau,
                rate,
                i_sd_min,
            };
            let e = s
                .try_build(&m, 2e-4, [7.0, 7.0], 1.0 / 3f32.sqrt())
                .unwrap_err();
            assert_eq!(e.name(), name);
        }
        assert_eq!(
            FieldWeakeningSettings::Off.try_build(&m, 2e-4, [7.0, 7.0], 1.0 / 3f32.sqrt()),
            Ok(None)
        );
    }
}
