//! d/q stator-current sliding-mode controllers, (26)–(35).
//!
//! # The law
//! Surfaces (26)–(27): S_d = i_sd* − i_sd, S_q = i_sq* − i_sq. The stator
//! equations of (1) in the rotor-flux frame, with R_eq = R_s + R_r L_m²/L_r²:
//!
//! σL_s·di_sd/dt = −R_eq i_sd + σL_s ω_s i_sq + (R_r L_m/L_r²) ψ_rd + v_sd
//! σL_s·di_sq/dt = −R_eq i_sq − σL_s ω_s i_sd − (L_m/L_r) ω ψ_rd + v_sq
//!
//! (ψ_rq = 0 under orientation (4); ω = n_p Ω). The voltages are the
//! equivalent control plus the switching term (30)–(31):
//!
//! v_sd,eq = σL_s(di_sd*/dt − ω_s i_sq) + R_eq i_sd − (R_r L_m/L_r²) ψ_rd   (32)
//! v_sq,eq = σL_s(di_sq*/dt + ω_s i_sd) + R_eq i_sq + (L_m/L_r) ω ψ_rd      (33)
//! v_sd,n = k_id·sw(S_d)/N(S_d),  v_sq,n = k_iq·sw(S_q)/N(S_q)              (34)–(35)
//!
//! so that σL_s·dS/dt = −k·sw(S)/N(S) + d. Two corrections to the printed
//! paper: (33) is labelled v_sdeq, and its back-EMF term must be
//! *+*(L_m/L_r)ω ψ_rd (the paper prints −), otherwise the switching gain has
//! to overcome twice the back-EMF (372 V at 100 rad/s, above k_iq = 250 V).
//! ψ_rd is the controller's flux estimate (the paper writes ψ_rd*; the two
//! agree once magnetized).
//!
//! # Delay compensation
//! In a digital drive the voltage computed from the sample at t_k is applied
//! over [t_{k+1}, t_{k+2}]. With [`CurrentPredictor`] the drive first
//! predicts i(t_{k+1}) from the sample and the *realized* voltage being
//! applied over [t_k, t_{k+1}] (a forward-Euler step of the equations above),
//! and the surfaces are evaluated on the prediction.

use crate::control::Controller;
use crate::error::{ParamError, Within};
use crate::motor::MotorModel;
use crate::reaching::{ReachingLaw, ReachingLawSettings};
use crate::transforms::Dq;

/// Current-controller settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CurrentSmcSettings {
    /// d-axis reaching law; its gain k_id is in V.
    pub reaching_d: ReachingLawSettings,
    /// q-axis reaching law; its gain k_iq is in V.
    pub reaching_q: ReachingLawSettings,
}

impl CurrentSmcSettings {
    /// The paper's speed-drive gains (4.1): k_id = 30 V, k_iq = 250 V, ERL
    /// δ₀ = 0.01, α = 3, p = 2.
    pub const PAPER_SPEED: Self = Self {
        reaching_d: ReachingLawSettings::erl(30.0, 0.01, 3.0, 2),
        reaching_q: ReachingLawSettings::erl(250.0, 0.01, 3.0, 2),
    };

    /// The paper's position-drive gains (4.2): k_id = k_iq = 150 V.
    pub const PAPER_POSITION: Self = Self {
        reaching_d: ReachingLawSettings::erl(150.0, 0.01, 3.0, 2),
        reaching_q: ReachingLawSettings::erl(150.0, 0.01, 3.0, 2),
    };

    /// Validates and builds the controller for `motor`.
    pub fn try_build(&self, motor: &MotorModel) -> Result<CurrentSmc, ParamError> {
        Ok(CurrentSmc {
            d: self.reaching_d.try_build().within("reaching_d")?,
            q: self.reaching_q.try_build().within("reaching_q")?,
            sigma_l_s: motor.sigma_l_s,
            r_eq: motor.r_eq,
            rr_lm_over_lr2: motor.rr_lm_over_lr2,
            lm_over_lr: motor.lm_over_lr,
        })
    }
}

/// A validated pair of current controllers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurrentSmc {
    d: ReachingLaw,
    q: ReachingLaw,
    sigma_l_s: f32,
    r_eq: f32,
    rr_lm_over_lr2: f32,
    lm_over_lr: f32,
}

/// Inputs of one current-controller step, all in the rotor-flux frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentInput {
    /// Stator current (A): measured, or predicted for delay compensation.
    pub i: Dq,
    /// References i_sd*, i_sq* (A).
    pub i_ref: Dq,
    /// Their time derivatives (A/s).
    pub i_ref_dot: Dq,
    /// Frame speed ω_s (rad/s, electrical).
    pub omega_s: f32,
    /// Rotor speed ω = n_p Ω (rad/s, electrical).
    pub omega_e: f32,
    /// Rotor-flux estimate ψ_rd (Wb).
    pub psi_rd: f32,
    /// The rotor-resistance terms of an adapted R̂_r; `None` for the
    /// controller's nominal ones.
    pub rotor: Option<RotorTerms>,
}

/// The terms of (32)–(33) that carry R_r, for an estimate R̂_r.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RotorTerms {
    /// R_eq = R_s + R̂_r L_m²/L_r² (Ω).
    pub r_eq: f32,
    /// R̂_r L_m/L_r² (Ω/H).
    pub rr_lm_over_lr2: f32,
}

/// Output of one current-controller step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentOutput {
    /// Voltage reference v_sd*, v_sq* (V), before the modulator's limit.
    pub v_ref: Dq,
    /// Its equivalent part (V): (32)–(33) for the SMCs, the integral and
    /// decoupling for the PIs. The voltage limit keeps it and cuts the rest.
    pub v_eq: Dq,
    /// Sliding variables S_d, S_q (A).
    pub s: Dq,
}

impl CurrentSmc {
    /// The d-axis reaching law.
    pub fn reaching_d(&self) -> &ReachingLaw {
        &self.d
    }

    /// The q-axis reaching law.
    pub fn reaching_q(&self) -> &ReachingLaw {
        &self.q
    }
}

/// What became of a current-loop output: the voltage reference, and the
/// voltage the limit and the modulator realized, both in the controller's
/// frame (V).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentRealized {
    /// The controller's reference v* (V).
    pub v_ref: Dq,
    /// The realized voltage (V).
    pub v_realized: Dq,
}

impl Controller for CurrentSmc {
    /// Stateless: the surfaces (26)–(27) need only the present currents.
    type State = ();
    type Input = CurrentInput;
    type Output = CurrentOutput;
    type Realized = CurrentRealized;

    /// Equivalent control (32)–(33) plus switching (34)–(35).
    #[inline(always)]
    fn output(&self, _: &(), x: &CurrentInput) -> CurrentOutput {
        let s_d = x.i_ref.d - x.i.d; // (26)
        let s_q = x.i_ref.q - x.i.q; // (27)
        let (r_eq, rr_lm_over_lr2) = match x.rotor {
            Some(t) => (t.r_eq, t.rr_lm_over_lr2),
            None => (self.r_eq, self.rr_lm_over_lr2),
        };
        let v_d_eq = self.sigma_l_s * (x.i_ref_dot.d - x.omega_s * x.i.q) + r_eq * x.i.d
            - rr_lm_over_lr2 * x.psi_rd; // (32)
        let v_q_eq = self.sigma_l_s * (x.i_ref_dot.q + x.omega_s * x.i.d)
            + r_eq * x.i.q
            + self.lm_over_lr * x.omega_e * x.psi_rd; // (33), back-EMF sign corrected
        CurrentOutput {
            v_ref: Dq::new(v_d_eq + self.d.term(s_d), v_q_eq + self.q.term(s_q)), // (30)–(31)
            v_eq: Dq::new(v_d_eq, v_q_eq),
            s: Dq::new(s_d, s_q),
        }
    }

    /// Nothing to advance: the sliding mode needs no anti-windup.
    #[inline(always)]
    fn update(&self, _: &mut (), _: &CurrentInput, _: &CurrentRealized) {}
}

/// The one-period current prediction of the delay compensation: a
/// forward-Euler step of the stator equations above, over T_s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurrentPredictor {
    /// T_s/(σL_s) (A/(V·s)·s = A/V).
    h: f32,
    sigma_l_s: f32,
    r_eq: f32,
    rr_lm_over_lr2: f32,
    lm_over_lr: f32,
}

impl CurrentPredictor {
    /// The predictor for `motor` over the period `t_s` (s).
    pub fn new(motor: &MotorModel, t_s: f32) -> Self {
        Self {
            h: t_s * (1.0 / motor.sigma_l_s),
            sigma_l_s: motor.sigma_l_s,
            r_eq: motor.r_eq,
            rr_lm_over_lr2: motor.rr_lm_over_lr2,
            lm_over_lr: motor.lm_over_lr,
        }
    }

    /// The current (A) one period after the sample `i` under the voltage
    /// `v` (V), at the frame speed `omega_s`, the rotor speed `omega_e`
    /// (rad/s, electrical) and the flux `psi_rd` (Wb).
    #[inline(always)]
    pub fn predict(&self, i: Dq, v: Dq, omega_s: f32, omega_e: f32, psi_rd: f32) -> Dq {
        self.predict_with(i, v, omega_s, omega_e, psi_rd, None)
    }

    /// [`predict`](Self::predict) with the rotor-resistance terms of an
    /// adapted R̂_r (`None`: the nominal ones).
    #[inline(always)]
    pub fn predict_with(
        &self,
        i: Dq,
        v: Dq,
        omega_s: f32,
        omega_e: f32,
        psi_rd: f32,
        rotor: Option<RotorTerms>,
    ) -> Dq {
        let (r_eq, rr_lm_over_lr2) = match rotor {
            Some(t) => (t.r_eq, t.rr_lm_over_lr2),
            None => (self.r_eq, self.rr_lm_over_lr2),
        };
        let di_d = v.d - r_eq * i.d + self.sigma_l_s * omega_s * i.q + rr_lm_over_lr2 * psi_rd;
        let di_q =
            v.q - r_eq * i.q - self.sigma_l_s * omega_s * i.d - self.lm_over_lr * omega_e * psi_rd;
        Dq::new(i.d + self.h * di_d, i.q + self.h * di_q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;

    #[test]
    fn the_prediction_is_one_euler_step_of_the_stator_equations() {
        // Computed here in f64 from the raw parameters.
        let p = MotorParams::PAPER;
        let (r_s, r_r, l_s, l_r, l_m) = (
            p.r_s as f64,
            p.r_r as f64,
            p.l_s as f64,
            p.l_r as f64,
            p.l_m as f64,
        );
        let sigma_l_s = (1.0 - l_m * l_m / (l_s * l_r)) * l_s;
        let r_eq = r_s + r_r * l_m * l_m / (l_r * l_r);
        let rr_lm_lr2 = r_r * l_m / (l_r * l_r);
        let lm_lr = l_m / l_r;
        let m = p.try_build().unwrap();
        for (t_s, i, v, w_s, w_e, psi) in [
            (2e-4, (6.0, 3.0), (20.0, 150.0), 210.0, 200.0, 0.98),
            (1e-4, (-2.0, 7.0), (-90.0, -30.0), -50.0, -60.0, 0.5),
            (2e-4, (1.0, -4.0), (0.0, 0.0), 0.0, 0.0, 0.0),
        ] {
            let pr = CurrentPredictor::new(&m, t_s as f32);
            let got = pr.predict(
                Dq::new(i.0 as f32, i.1 as f32),
                Dq::new(v.0 as f32, v.1 as f32),
                w_s as f32,
                w_e as f32,
                psi as f32,
            );
            let di_d = v.0 - r_eq * i.0 + sigma_l_s * w_s * i.1 + rr_lm_lr2 * psi;
            let di_q = v.1 - r_eq * i.1 - sigma_l_s * w_s * i.0 - lm_lr * w_e * psi;
            let h = t_s / sigma_l_s;
            // Compare the increments, so that every term counts.
            let (inc_d, inc_q) = (h * di_d, h * di_q);
            let (got_d, got_q) = (got.d as f64 - i.0, got.q as f64 - i.1);
            assert!(
                (got_d - inc_d).abs() < 1e-5 * inc_d.abs() + 1e-6,
                "{got_d} vs {inc_d}"
            );
            assert!(
                (got_q - inc_q).abs() < 1e-5 * inc_q.abs() + 1e-6,
                "{got_q} vs {inc_q}"
            );
        }
    }

    #[test]
    fn the_prediction_of_the_first_case_by_hand() {
        // σL_s = 0.019412 H, R_eq = 3.4699 Ω, R_r L_m/L_r² = 10.187 Ω/H,
        // L_m/L_r = 0.94118: at 6 A, 3 A, 20 V, 150 V, ω_s = 210, ω = 200,
        // ψ = 0.98 Wb the currents move by +0.22041 and −0.71440 A in 200 µs.
        let m = MotorParams::PAPER.try_build().unwrap();
        let pr = CurrentPredictor::new(&m, 2e-4);
        let i = pr.predict(Dq::new(6.0, 3.0), Dq::new(20.0, 150.0), 210.0, 200.0, 0.98);
        assert!((i.d - (6.0 + 0.22041)).abs() < 2e-5, "{}", i.d);
        assert!((i.q - (3.0 - 0.71440)).abs() < 2e-5, "{}", i.q);
    }

    #[test]
    fn steady_state_voltage_matches_the_flux_frame_equations() {
        // On the surfaces, v_sq = R_s i_sq + ω_s(σL_s i_sd + (L_m/L_r)ψ_rd),
        // v_sd = R_s i_sd − ω_s σL_s i_sq at ψ_rd = L_m i_sd (steady flux).
        let m = MotorParams::PAPER.try_build().unwrap();
        let c = CurrentSmcSettings::PAPER_SPEED.try_build(&m).unwrap();
        let i = Dq::new(m.i_sd_ref, 5.0);
        let psi = 0.99;
        let omega_e = 2.0 * 100.0;
        let omega_s = omega_e + m.slip(i.q, psi);
        let out = c.output(
            &(),
            &CurrentInput {
                i,
                i_ref: i,
                i_ref_dot: Dq::default(),
                omega_s,
                omega_e,
                psi_rd: psi,
                rotor: None,
            },
        );
        let p = m.params;
        let v_q = p.r_s * i.q + omega_s * (m.sigma_l_s * i.d + m.lm_over_lr * psi);
        let v_d = p.r_s * i.d - omega_s * m.sigma_l_s * i.q;
        assert!(
            (out.v_ref.q - v_q).abs() < 1e-3 * v_q.abs(),
            "{} vs {v_q}",
            out.v_ref.q
        );
        assert!(
            (out.v_ref.d - v_d).abs() < 1e-3 * v_d.abs().max(1.0),
            "{} vs {v_d}",
            out.v_ref.d
        );
    }
}
