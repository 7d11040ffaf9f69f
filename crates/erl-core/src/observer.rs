//! Mechanical observer: speed and load torque from the encoder position.
//!
//! # Design
//! The laws (25) and (41) contain f₁ = T_L/J, which a drive does not measure,
//! and the speed, which an incremental encoder gives only as counts (one count
//! per 200 µs at 10 000 counts/rev is 3.1 rad/s). A Luenberger observer on
//! the mechanics (3) with a constant-load model,
//!
//! dθ/dt = Ω,  J·dΩ/dt = T_e − T_L − f_v Ω,  dT_L/dt = 0,  T_e = K_t(ψ̂) i_sq,
//!
//! driven by the position error r = θ − θ̂, with gains l₁ = 3ω_o,
//! l₂ = 3ω_o², l₃ = Jω_o³ placing the three error poles at −ω_o, gives both a
//! smooth speed and f̂₁ = T̂_L/J.
//!
//! The position error is kept *incrementally* (r is updated with each encoder
//! increment), so the observer never subtracts two large angles and loses no
//! precision over long runs. Forward-Euler discretization; ω_o·T_s ≤ 0.5 is
//! enforced.

use crate::error::{ParamError, require};
use crate::motor::MotorModel;

/// Observer settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ObserverSettings {
    /// Error-pole bandwidth ω_o (rad/s).
    pub bandwidth: f32,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        Self { bandwidth: 400.0 }
    }
}

impl ObserverSettings {
    /// Validates and builds the observer for `motor` at the period `t_s` (s).
    pub fn try_build(&self, motor: &MotorModel, t_s: f32) -> Result<Observer, ParamError> {
        let w = require(
            "bandwidth",
            self.bandwidth,
            self.bandwidth > 0.0 && self.bandwidth * t_s <= 0.5,
            "> 0 and at most 0.5/t_s",
        )?;
        let j = motor.params.j;
        Ok(Observer {
            t_s,
            l1: 3.0 * w,
            l2_t_s: 3.0 * w * w * t_s,
            l3_t_s: j * w * w * w * t_s,
            t_s_over_j: t_s / j,
            f_v: motor.params.f_v,
            inv_j: 1.0 / j,
        })
    }
}

/// A validated observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observer {
    t_s: f32,
    l1: f32,
    l2_t_s: f32,
    l3_t_s: f32,
    t_s_over_j: f32,
    f_v: f32,
    inv_j: f32,
}

/// Observer state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObserverState {
    /// θ − θ̂ predicted for the next sample, before its encoder increment (rad).
    pub r_pred: f32,
    /// Estimated speed Ω̂ for the next sample (rad/s).
    pub omega: f32,
    /// Estimated speed at the last sample instant (rad/s): the output.
    pub omega_now: f32,
    /// Estimated load torque T̂_L (N·m).
    pub t_l: f32,
}

impl Observer {
    /// One step with the encoder increment `d_theta` (rad) since the last
    /// sample and the electromagnetic torque `t_e` (N·m) applied over the
    /// coming period. Afterwards `omega_now` is the estimate at this sample
    /// (from the samples before it), `omega` the prediction for the next.
    #[inline(always)]
    pub fn step(&self, st: &mut ObserverState, d_theta: f32, t_e: f32) {
        let r = st.r_pred + d_theta;
        let omega = st.omega;
        st.omega_now = omega;
        st.omega += self.t_s_over_j * (t_e - st.t_l - self.f_v * omega) + self.l2_t_s * r;
        st.t_l -= self.l3_t_s * r;
        st.r_pred = r - self.t_s * (omega + self.l1 * r);
    }

    /// f̂₁ = T̂_L/J (rad/s²).
    #[inline]
    pub fn f1(&self, st: &ObserverState) -> f32 {
        st.t_l * self.inv_j
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;

    #[test]
    fn converges_to_speed_and_load_from_quantized_position() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let t_s = 2e-4;
        let obs = ObserverSettings::default().try_build(&m, t_s).unwrap();
        let mut st = ObserverState::default();
        // True motion: constant speed 50 rad/s against T_L = 10 N·m with
        // T_e = T_L + f_v Ω; 10 000-count encoder.
        let count_rad = core::f64::consts::TAU / 10_000.0;
        let omega = 50.0f64;
        let t_e = 10.0 + 0.002 * omega;
        let mut last = 0i64;
        for k in 1..=10_000 {
            let theta = omega * k as f64 * t_s as f64;
            let c = (theta / count_rad).floor() as i64;
            obs.step(&mut st, ((c - last) as f64 * count_rad) as f32, t_e as f32);
            last = c;
        }
        assert!((st.omega_now - 50.0).abs() < 0.5, "omega {}", st.omega_now);
        assert!((st.t_l - 10.0).abs() < 0.2, "T_L {}", st.t_l);
    }

    #[test]
    fn bandwidth_is_bounded_by_the_sample_rate() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let e = ObserverSettings { bandwidth: 5000.0 }
            .try_build(&m, 2e-4)
            .unwrap_err();
        assert_eq!(e.name(), "bandwidth");
    }
}
