//! Indirect rotor-field orientation: the rotor-flux current model, the slip
//! and the flux angle.
//!
//! # The model
//! Under orientation (4) the rotor flux obeys the third line of (5),
//! T_r·dψ_rd/dt = L_m i_sd − ψ_rd, and the frame turns at (7)
//! ω_s = n_p Ω + ω_sl, ω_sl = (L_m/T_r)·i_sq/ψ_rd, with θ_s = ∫ω_s dt (8).
//!
//! The angle (8) is split as θ_s = n_p·θ + θ_sl, θ_sl = ∫ω_sl dt: the rotor
//! part comes straight from the encoder (an exact integer count, wrapped
//! without loss), only the slip part is integrated. Integrating n_p·Ω̂ instead
//! would turn any lag or lead of the speed estimate into an orientation error
//! (0.02 rad, a 3 % flux dip, in a 1270 rad/s² speed step with a 400 rad/s
//! observer).
//!
//! The flux equation is integrated exactly over a sample period for a constant
//! i_sd: ψ⁺ = ψ + (1 − e^(−T_s/T_r))(L_m i_sd − ψ), so the estimate does not
//! depend on the step size. The slip divides by max(ψ_rd, ψ_min): at zero flux
//! (the start of magnetizing) the slip is finite.

use crate::error::{ParamError, positive};
use crate::magnetizing::{Curve, MagnetizingCurve};
use crate::math;
use crate::motor::MotorModel;

/// Flux-model settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct FluxModelSettings {
    /// Smallest flux used in the slip division (Wb).
    pub psi_min: f32,
    /// The magnetizing curve (5) runs on ([`MagnetizingCurve::LINEAR`]:
    /// the paper's linear machine).
    pub curve: MagnetizingCurve,
}

impl Default for FluxModelSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl FluxModelSettings {
    /// ψ_min = 0.05 Wb, the linear machine.
    pub const DEFAULT: Self = Self {
        psi_min: 0.05,
        curve: MagnetizingCurve::LINEAR,
    };

    /// Validates and builds the model for `motor` at the sample period `t_s` (s).
    pub fn try_build(&self, motor: &MotorModel, t_s: f32) -> Result<FluxModel, ParamError> {
        let psi_min = positive("psi_min", self.psi_min)?;
        let p = &motor.params;
        let curve = self.curve.try_build(p.l_m, p.psi_r_ref, motor.sigma_l_s)?;
        Ok(FluxModel {
            curve,
            l_m: motor.params.l_m,
            decay: -libm::expm1f(-t_s / motor.t_r),
            lm_over_tr: motor.lm_over_tr,
            n_p: motor.n_p,
            psi_min,
            t_s,
        })
    }
}

/// A validated rotor-flux current model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluxModel {
    curve: Option<Curve>,
    l_m: f32,
    /// 1 − e^(−T_s/T_r) at the nominal T_r.
    decay: f32,
    /// L_m/T_r at the nominal T_r (H/s).
    lm_over_tr: f32,
    n_p: f32,
    psi_min: f32,
    t_s: f32,
}

/// State of the flux model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluxState {
    /// Estimated rotor flux ψ_rd (Wb).
    pub psi_rd: f32,
    /// Flux angle θ_s = n_p·θ + θ_sl at the last sample (rad, electrical),
    /// wrapped to [−π, π).
    pub theta_s: f32,
    /// Slip angle θ_sl = ∫ω_sl dt (rad, electrical), wrapped to [−π, π).
    pub theta_sl: f32,
    /// Frame speed ω_s of the last step (rad/s, electrical).
    pub omega_s: f32,
    /// Slip ω_sl of the last step (rad/s, electrical).
    pub omega_sl: f32,
    /// 1/max(ψ_rd, ψ_min) (1/Wb), computed when ψ_rd changes so that the
    /// slip of the next step is a multiplication.
    pub inv_psi: f32,
    /// 1 − e^(−T_s/T̂_r) of the rotor time constant in use: the nominal one
    /// ([`FluxModel::state`]) or the adaptation's
    /// ([`FluxModel::set_rotor_resistance`]).
    pub decay: f32,
    /// L_m/T̂_r (H/s) of the rotor time constant in use: the slip gain of (7).
    pub lm_over_tr: f32,
    /// L_m·(i_M(ψ_rd) + χ·i_sq²) (Wb): the flux the d current that holds
    /// the present estimate gives on the linear model, which (5) relaxes
    /// L_m·i_sd towards; ψ_rd itself without a curve.
    pub psi_linear: f32,
    /// The curve's cross-saturation coefficient χ(ψ_rd) (1/A) at the
    /// present estimate ([`Curve::current_and_chi`](crate::magnetizing::Curve::current_and_chi)):
    /// the flux needs χ·i_sq² more d current under the torque current
    /// i_sq; 0 without a curve and while magnetizing.
    pub chi: f32,
}

impl FluxState {
    /// A state with the flux estimate `psi_rd` (Wb) on the angle 0, and no
    /// rotor time constant (`decay` and `lm_over_tr` zero): set them with
    /// [`FluxModel::seed`], or build the state with [`FluxModel::state`].
    pub fn with_flux(psi_rd: f32, psi_min: f32) -> Self {
        Self {
            psi_rd,
            inv_psi: 1.0 / math::max(psi_rd, psi_min),
            psi_linear: psi_rd,
            ..Self::default()
        }
    }
}

impl FluxModel {
    /// Sets the flux angle θ_s = n_p·θ + θ_sl (8) from the rotor's electrical
    /// angle `theta_e` = n_p·θ (rad).
    #[inline(always)]
    pub fn update_angle(&self, st: &mut FluxState, theta_e: f32) {
        st.theta_s = math::wrap_pi(theta_e + st.theta_sl);
    }

    /// A state with the flux estimate `psi_rd` (Wb) on the angle 0 and the
    /// nominal rotor time constant.
    pub fn state(&self, psi_rd: f32) -> FluxState {
        let mut st = FluxState::with_flux(psi_rd, self.psi_min);
        self.seed(&mut st);
        st
    }

    /// Sets the state's rotor-time-constant coefficients to the nominal ones.
    pub fn seed(&self, st: &mut FluxState) {
        st.decay = self.decay;
        st.lm_over_tr = self.lm_over_tr;
    }

    /// Sets the state's coefficients from an estimate of R_r: `decay` =
    /// 1 − e^(−T_s R̂_r/L_r) and `lm_over_tr` = L_m R̂_r/L_r, as computed by
    /// [`Mras::flux_coefficients`](crate::adapt::Mras::flux_coefficients).
    #[inline(always)]
    pub fn set_rotor_resistance(&self, st: &mut FluxState, coefficients: (f32, f32)) {
        st.decay = coefficients.0;
        st.lm_over_tr = coefficients.1;
    }

    /// The smallest flux used in the slip division (Wb).
    pub fn psi_min(&self) -> f32 {
        self.psi_min
    }

    /// The magnetizing curve, if the model runs on one.
    pub fn curve(&self) -> Option<&Curve> {
        self.curve.as_ref()
    }

    /// The frame speed (7) for the present state: sets `omega_sl` and
    /// `omega_s` from i_sq (A) and the mechanical speed Ω (rad/s).
    #[inline(always)]
    pub fn update_speed(&self, st: &mut FluxState, i_sq: f32, omega_m: f32) {
        st.omega_sl = st.lm_over_tr * i_sq * st.inv_psi; // (5), (7)
        st.omega_s = self.n_p * omega_m + st.omega_sl; // (7)
    }

    /// Advances the flux (5) and the slip angle by one sample period with the
    /// d-axis current i_sd (A), the q-axis current i_sq (A) that
    /// cross-saturates the curve, and the slip set by
    /// [`update_speed`](Self::update_speed). `curved`: the next sample runs
    /// on the curve, if the model has one (not while magnetizing: in the
    /// boosted rise the machine's main flux runs L_lr·i_r above its rotor
    /// flux and saturates first, which the inverse-Γ curve does not carry;
    /// on the curve the model led a generated 783 W motor's flux by 1.2 %
    /// at the hand-over, and the flux started 3.2 % short).
    #[cfg_attr(not(feature = "size"), inline(always))]
    #[cfg_attr(feature = "size", inline(never))]
    pub fn advance(&self, st: &mut FluxState, i_sd: f32, i_sq: f32, curved: bool) {
        // With a curve, dψ/dt = R_R·(i_sd − i_M(ψ) − χ(ψ)·i_sq²): L_m·(i_M +
        // χ·i_sq²) in place of ψ (crate::magnetizing, "Cross-saturation").
        st.psi_rd += st.decay * (self.l_m * i_sd - st.psi_linear);
        (st.psi_linear, st.chi) = match (&self.curve, curved) {
            (Some(c), true) => {
                let (i_m, chi) = c.current_and_chi(st.psi_rd);
                (self.l_m * (i_m + chi * i_sq * i_sq), chi)
            }
            _ => (st.psi_rd, 0.0),
        };
        st.inv_psi = 1.0 / math::max(st.psi_rd, self.psi_min);
        st.theta_sl = math::wrap_pi(st.theta_sl + st.omega_sl * self.t_s); // (8)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;

    #[test]
    fn flux_rises_with_the_rotor_time_constant() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let t_s = 2e-4;
        let fm = FluxModelSettings::default().try_build(&m, t_s).unwrap();
        let mut st = fm.state(0.0);
        let n = (m.t_r / t_s) as usize; // one time constant
        for _ in 0..n {
            fm.update_speed(&mut st, 0.0, 0.0);
            fm.advance(&mut st, m.i_sd_ref, 0.0, true);
        }
        let t = n as f32 * t_s;
        let expect = 0.99 * (1.0 - libm::expf(-t / m.t_r));
        assert!(
            (st.psi_rd - expect).abs() < 1e-4,
            "{} vs {expect}",
            st.psi_rd
        );
    }

    #[test]
    fn angle_turns_at_the_synchronous_speed() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let t_s = 1e-4;
        let fm = FluxModelSettings::default().try_build(&m, t_s).unwrap();
        let mut st = fm.state(0.99);
        let mut turned = 0.0f64;
        let mut theta_m = 0.0f64;
        for _ in 0..10_000 {
            fm.update_angle(&mut st, ((2.0 * theta_m) % core::f64::consts::TAU) as f32);
            fm.update_speed(&mut st, 7.0, 100.0);
            turned += (st.omega_s * t_s) as f64;
            theta_m += 100.0 * t_s as f64;
            fm.advance(&mut st, m.i_sd_ref, 0.0, true);
        }
        fm.update_angle(&mut st, ((2.0 * theta_m) % core::f64::consts::TAU) as f32);
        // 1 s at 2·100 + 12.24 rad/s.
        assert!((turned - 212.245).abs() < 0.05, "{turned}");
        let wrapped = turned.rem_euclid(core::f64::consts::TAU);
        let wrapped = if wrapped >= core::f64::consts::PI {
            wrapped - core::f64::consts::TAU
        } else {
            wrapped
        };
        assert!(
            (st.theta_s as f64 - wrapped).abs() < 2e-3,
            "{} vs {wrapped}",
            st.theta_s
        );
    }
}
