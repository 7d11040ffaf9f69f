//! What the controller believes about the motor.
//!
//! These are the controller's *estimates* (the `_est` of motulator): the plant
//! in im-plant carries its own parameters, so that the two can disagree, as in
//! the paper's robustness tests.

use crate::error::{ParamError, non_negative, positive, require};

/// Motor parameters of the T-equivalent circuit, referred to the stator, and
/// the mechanics, as the controller knows them.
///
/// As data (feature `serde`), unknown fields are refused and missing ones
/// take the paper's values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct MotorParams {
    /// Stator resistance R_s (Ω).
    pub r_s: f32,
    /// Rotor resistance R_r referred to the stator (Ω).
    pub r_r: f32,
    /// Stator self-inductance L_s (H).
    pub l_s: f32,
    /// Rotor self-inductance L_r (H).
    pub l_r: f32,
    /// Magnetizing (mutual) inductance L_m (H); L_m² < L_s·L_r.
    pub l_m: f32,
    /// Pole pairs n_p (the paper's p).
    pub n_p: u32,
    /// Rotor and load inertia J (kg·m²).
    pub j: f32,
    /// Viscous friction f_v (N·m·s/rad).
    pub f_v: f32,
    /// Rotor-flux reference ψ_r* (Wb).
    pub psi_r_ref: f32,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self::PAPER
    }
}

impl MotorParams {
    /// The paper's motor (section 4, docs/design.md §2): 3 kW, 4 poles, 1415 rpm,
    /// with this project's default f_v = 0.002 N·m·s/rad and ψ_r* = 0.99 Wb.
    pub const PAPER: Self = Self {
        r_s: 1.84,
        r_r: 1.84,
        l_s: 0.17,
        l_r: 0.17,
        l_m: 0.16,
        n_p: 2,
        j: 0.0154,
        f_v: 0.002,
        psi_r_ref: 0.99,
    };

    /// Validates the parameters and derives the model constants.
    pub fn try_build(&self) -> Result<MotorModel, ParamError> {
        let r_s = positive("r_s", self.r_s)?;
        let r_r = positive("r_r", self.r_r)?;
        let l_s = positive("l_s", self.l_s)?;
        let l_r = positive("l_r", self.l_r)?;
        let l_m = positive("l_m", self.l_m)?;
        // σ > 0 needs L_m² < L_s L_r; keep σ ≥ 1e-4 so σL_s is usable.
        require(
            "l_m",
            l_m,
            l_m * l_m < 0.9999 * l_s * l_r,
            "below sqrt(l_s * l_r) (leakage factor sigma > 0)",
        )?;
        if self.n_p == 0 || self.n_p > 64 {
            return Err(ParamError::new(
                "n_p",
                self.n_p as f32,
                "an integer in 1..=64",
            ));
        }
        let j = positive("j", self.j)?;
        let f_v = non_negative("f_v", self.f_v)?;
        let psi_r_ref = positive("psi_r_ref", self.psi_r_ref)?;

        let sigma = 1.0 - l_m * l_m / (l_s * l_r);
        let t_r = l_r / r_r;
        let n_p = self.n_p as f32;
        let k_t = n_p * 1.5 * (l_m / l_r) * psi_r_ref;
        Ok(MotorModel {
            params: *self,
            sigma,
            sigma_l_s: sigma * l_s,
            t_r,
            r_eq: r_s + r_r * l_m * l_m / (l_r * l_r),
            rr_lm_over_lr2: r_r * l_m / (l_r * l_r),
            lm_over_lr: l_m / l_r,
            lm_over_tr: l_m / t_r,
            n_p,
            torque_factor: n_p * 1.5 * (l_m / l_r),
            k_t,
            a: f_v / j,
            b: k_t / j,
            inv_j: 1.0 / j,
            i_sd_ref: psi_r_ref / l_m,
        })
    }
}

/// Validated motor parameters with the constants the control laws use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorModel {
    /// The parameters this model was built from.
    pub params: MotorParams,
    /// Total leakage factor σ = 1 − L_m²/(L_s L_r).
    pub sigma: f32,
    /// σL_s (H): the stator transient inductance.
    pub sigma_l_s: f32,
    /// Rotor time constant T_r = L_r/R_r (s).
    pub t_r: f32,
    /// R_s + R_r L_m²/L_r² (Ω), the resistance in (1).
    pub r_eq: f32,
    /// R_r L_m/L_r² (Ω/H), the rotor-flux coupling in (1).
    pub rr_lm_over_lr2: f32,
    /// L_m/L_r.
    pub lm_over_lr: f32,
    /// L_m/T_r (H/s = Ω·L_m/L_r), the slip gain of (5) and (7).
    pub lm_over_tr: f32,
    /// Pole pairs as `f32`.
    pub n_p: f32,
    /// n_p·(3/2)·L_m/L_r (N·m/(Wb·A)): T_e = torque_factor·ψ_rd·i_sq in (2).
    pub torque_factor: f32,
    /// K_t = n_p (3/2)(L_m/L_r) ψ_r* (N·m/A) of (6).
    pub k_t: f32,
    /// a = f_v/J (1/s) of (18).
    pub a: f32,
    /// b = K_t/J ((rad/s²)/A) of (18).
    pub b: f32,
    /// 1/J (1/(kg·m²)): f₁ = T_L/J of (18) from a load torque.
    pub inv_j: f32,
    /// Magnetizing-current reference i_sd* = ψ_r*/L_m (A).
    pub i_sd_ref: f32,
}

impl MotorModel {
    /// Slip frequency (7), ω_sl = (L_m/T_r)·i_sq/ψ_rd (rad/s, electrical).
    pub fn slip(&self, i_sq: f32, psi_rd: f32) -> f32 {
        self.lm_over_tr * i_sq / psi_rd
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(x: f32, y: f32, rel: f32) -> bool {
        ((x - y) / y).abs() < rel
    }

    #[test]
    fn derived_constants_match_design_section_2() {
        let m = MotorParams::PAPER.try_build().unwrap();
        assert!(close(m.sigma, 0.114_187, 1e-5), "sigma {}", m.sigma);
        assert!(close(m.sigma_l_s, 0.019_412, 1e-4));
        assert!(close(m.t_r, 0.092_39, 1e-4));
        assert!(close(m.r_eq, 3.4699, 1e-4));
        assert!(close(m.i_sd_ref, 6.1875, 1e-6), "isd* {}", m.i_sd_ref);
        assert!(close(m.k_t, 2.7953, 1e-4), "Kt {}", m.k_t);
        assert!(close(m.b, 181.51, 1e-4), "b {}", m.b);
        assert!(close(m.k_t * 7.0, 19.57, 1e-3));
        assert!(
            close(m.slip(7.0, 0.99), 12.24, 1e-3),
            "slip {}",
            m.slip(7.0, 0.99)
        );
    }

    #[test]
    fn every_parameter_is_validated_by_name() {
        type Breaker = fn(&mut MotorParams);
        let cases: [(&str, Breaker); 10] = [
            ("r_s", |p| p.r_s = -1.0),
            ("r_r", |p| p.r_r = f32::NAN),
            ("l_s", |p| p.l_s = 0.0),
            ("l_r", |p| p.l_r = f32::INFINITY),
            ("l_m", |p| p.l_m = 0.2),
            ("n_p", |p| p.n_p = 0),
            ("j", |p| p.j = 0.0),
            ("f_v", |p| p.f_v = -0.1),
            ("psi_r_ref", |p| p.psi_r_ref = f32::NEG_INFINITY),
            ("l_m", |p| p.l_m = f32::NAN),
        ];
        for (name, break_it) in cases {
            let mut p = MotorParams::PAPER;
            break_it(&mut p);
            assert_eq!(p.try_build().unwrap_err().name(), name);
        }
    }
}
