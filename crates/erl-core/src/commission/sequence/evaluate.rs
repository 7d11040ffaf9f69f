//! The long part of the sequence: the standstill fits and the designs,
//! without the drive ([`Sequence::evaluate`]).

use super::super::encoder::{EncoderCheckSettings, EncoderResult};
use super::super::mechanics::{Mechanics, MechanicsSettings};
use super::super::standstill::StandstillResult;
use super::super::{RatedFlux, Stage, flux_at_current, rated_flux};
use super::{
    Action, Commissioned, Electrical, INERTIA_REDESIGN_RATIO, Job, Sequence, SequenceError,
    implausible, inertia_guess, settings_error,
};
use crate::design::{Design, DesignError, design_with};
use crate::drive::{DriveConfig, DriveSettings, InverterCompensation, SpeedLead};
use crate::magnetizing::CURVE_POINTS;
use crate::math;
use crate::motor::MotorParams;

/// The share of the designed torque limit the mechanical stage uses
/// (`Sequence::mechanics_pass`).
pub const MECHANICS_TORQUE_SHARE: f32 = 0.85;

impl Sequence {
    pub(super) fn evaluate_job(&self, job: &Job) -> Result<Action, SequenceError> {
        match *job {
            Job::Standstill(ref m) => {
                let standstill = m.result().map_err(SequenceError::Stage)?;
                self.plausible(&standstill)?;
                let rated_flux = rated_flux(&standstill, self.rated.v_phase, self.rated.omega_e)
                    .map_err(SequenceError::Stage)?;
                let z = self.rated.v_phase / self.rated.i_peak;
                let x_m = rated_flux.l_m * self.rated.omega_e;
                if !(x_m > 0.3 * z && x_m < 30.0 * z) {
                    return Err(implausible(Stage::DcLevels, rated_flux.l_m));
                }
                let i_m = math::min(rated_flux.i_m, self.i_test());
                let plan = EncoderCheckSettings {
                    t_s: self.s.board.t_s,
                    i_m,
                    omega_f: 0.1 * self.rated.omega_e,
                    n_p: self.rated.n_p,
                    counts: self.s.board.encoder_counts_per_rev,
                    l_sigma: standstill.l_sigma,
                    r: standstill.r_s + standstill.r_r,
                    v_max: self.v_max(),
                    timeout: self.encoder_timeout(&rated_flux, i_m),
                    slip: 0.5 * standstill.r_r / rated_flux.l_m,
                    inverter_volts: math::max(0.75 * standstill.inverter_error, 0.0),
                    inverter_i0: 0.02 * self.i_test(),
                }
                .try_build()
                .map_err(|e| settings_error(Stage::Encoder, e))?;
                Ok(Action::Encoder {
                    standstill,
                    rated_flux,
                    plan,
                })
            }
            Job::Encoder {
                standstill,
                rated_flux,
                encoder,
            } => {
                let (standstill, rated_flux) = self
                    .with_no_load_flux(&standstill, &encoder)
                    .unwrap_or((standstill, rated_flux));
                let j_design = inertia_guess(self.rated.torque);
                let motor = self.motor(
                    &standstill,
                    &self.operating(&standstill, &rated_flux),
                    j_design,
                    0.0,
                );
                let (cfg, run) = self.mechanics_pass(&motor, &standstill, false)?;
                Ok(Action::Mechanics {
                    known: Electrical {
                        standstill,
                        rated_flux,
                        encoder,
                    },
                    cfg,
                    run,
                    j_design,
                    pass: 1,
                })
            }
            Job::Mechanics {
                known,
                result: r,
                j_design,
                pass,
            } => {
                let ratio = r.j / j_design;
                if pass == 1
                    && !(1.0 / INERTIA_REDESIGN_RATIO..=INERTIA_REDESIGN_RATIO).contains(&ratio)
                {
                    let motor = self.motor(
                        &known.standstill,
                        &self.operating(&known.standstill, &known.rated_flux),
                        r.j,
                        r.f_v,
                    );
                    let (cfg, run) = self.mechanics_pass(&motor, &known.standstill, true)?;
                    return Ok(Action::Mechanics {
                        known,
                        cfg,
                        run,
                        j_design: r.j,
                        pass: 2,
                    });
                }
                let motor = self.motor(
                    &known.standstill,
                    &self.operating(&known.standstill, &known.rated_flux),
                    r.j,
                    r.f_v,
                );
                let mut design = self.design(&motor, Stage::Mechanics)?;
                design.settings.inverter_compensation = self.compensation(&known.standstill);
                // The flux model and the weakener run on the measured curve.
                let st = &known.standstill;
                let c = &mut design.settings.flux.curve;
                c.points = st.points.min(CURVE_POINTS) as u8;
                c.i.copy_from_slice(&st.curve_i[..CURVE_POINTS]);
                c.psi.copy_from_slice(&st.curve_psi[..CURVE_POINTS]);
                self.keep_board(&mut design.settings);
                let cfg = build(&design.settings, Stage::Mechanics)?;
                let phase_error = match design.settings.inverter_compensation {
                    InverterCompensation::PhaseError { volts, .. } => volts,
                    InverterCompensation::Off => 0.0,
                };
                Ok(Action::Finish {
                    cfg,
                    done: Commissioned {
                        rated: self.rated,
                        standstill: known.standstill,
                        rated_flux: known.rated_flux,
                        encoder: known.encoder,
                        mechanics: r,
                        motor: design.settings.motor,
                        phase_error,
                        design,
                        mechanics_passes: pass,
                    },
                })
            }
        }
    }

    /// The encoder stage's limit (s): the field's ramp and settling, forty
    /// field turns, and the time the torque at half the peak slip,
    /// (3/2)·n_p·L_M·i_m²·0.4, takes to bring fifty times the guessed
    /// inertia (`inertia_guess`) up to the field's speed.
    fn encoder_timeout(&self, f: &RatedFlux, i_m: f32) -> f32 {
        let omega_f = 0.1 * self.rated.omega_e;
        let n_p = self.rated.n_p as f32;
        let torque = 1.5 * n_p * f.l_m * i_m * i_m * 0.4;
        let j = 50.0 * inertia_guess(self.rated.torque);
        let spin_up = j * omega_f / n_p / math::max(torque, 1e-9);
        20.0 + 40.0 * core::f32::consts::TAU / omega_f + math::min(spin_up, 600.0)
    }

    /// Results a motor of this nameplate cannot have, refused by stage: R_s
    /// and L_σ against the impedance base (R_s in 0.1–30 % of it, the
    /// reactance ω_n·L_σ in 1–50 %, R_R in 0.1–30 %).
    fn plausible(&self, r: &StandstillResult) -> Result<(), SequenceError> {
        let z = self.rated.v_phase / self.rated.i_peak;
        let within = |x: f32, lo: f32, hi: f32| x.is_finite() && x > lo * z && x < hi * z;
        if !within(r.r_s, 0.001, 0.3) {
            return Err(implausible(Stage::DcLevels, r.r_s));
        }
        if !within(r.r_r, 0.001, 0.3) {
            return Err(implausible(Stage::DcLevels, r.r_r));
        }
        if !within(r.l_sigma * self.rated.omega_e, 0.01, 0.5) {
            return Err(implausible(Stage::Inductance, r.l_sigma));
        }
        Ok(())
    }

    /// The standstill curve scaled onto the encoder stage's no-load flux
    /// (`commission::encoder`, "The no-load flux"), and the rated point on
    /// it. The curve's points come from integrals over the DC levels, whose
    /// errors (a level's residual creep, the inverter's error where the
    /// reversal crosses zero) add up to a percent or two of the flux; near
    /// the knee, where the rated point lies, L_M = ψ/i moves 3–5 times as
    /// much (the secant over the incremental inductance). The encoder
    /// stage measures ψ_s = v_q/ω_f at no load at the rated point's own
    /// current, without an integral: the curve is scaled so that it passes
    /// through that point. `None` (the curve kept) when the measurement is
    /// not usable: no current, or a ratio outside 0.8–1.25, which no
    /// integral error makes.
    fn with_no_load_flux(
        &self,
        s: &StandstillResult,
        e: &EncoderResult,
    ) -> Option<(StandstillResult, RatedFlux)> {
        let at = flux_at_current(s, e.i_d)?;
        let psi_m = e.psi_s - s.l_sigma * e.i_d;
        let ratio = psi_m / at.psi_m;
        if !(0.8..=1.25).contains(&ratio) {
            return None;
        }
        let mut c = *s;
        for p in c.curve_psi.iter_mut().take(c.points) {
            *p *= ratio;
        }
        let rated = rated_flux(&c, self.rated.v_phase, self.rated.omega_e).ok()?;
        Some((c, rated))
    }

    /// The flux point the designed drive runs at: the rated one, or, when
    /// the rated magnetizing current is above the design's cap
    /// (`rules::i_sd_reference`: 1/√2 of the current limit), the curve's
    /// point at the cap, whose secant L_M the drive then needs
    /// ([`flux_at_current`]).
    fn operating(&self, r: &StandstillResult, rated: &RatedFlux) -> RatedFlux {
        let cap = self.i_test() * core::f32::consts::FRAC_1_SQRT_2;
        if rated.i_m > cap {
            flux_at_current(r, cap).unwrap_or(*rated)
        } else {
            *rated
        }
    }

    /// The identified motor in the inverse-Γ form.
    fn motor(&self, r: &StandstillResult, f: &RatedFlux, j: f32, f_v: f32) -> MotorParams {
        MotorParams {
            r_s: r.r_s,
            r_r: f.r_r,
            l_s: f.l_sigma + f.l_m,
            l_r: f.l_m,
            l_m: f.l_m,
            n_p: self.rated.n_p,
            j,
            f_v: math::max(f_v, 0.0),
            psi_r_ref: f.psi_m,
        }
    }

    fn design(&self, motor: &MotorParams, stage: Stage) -> Result<Design, SequenceError> {
        design_with(motor, &self.s.nameplate, &self.s.board, &self.s.duty)
            .map_err(|error| SequenceError::Design { stage, error })
    }

    /// The drive designed for `motor`, built, and the mechanical stage for
    /// it. Before the inertia is measured (`j_known` false) the speed lead
    /// is off: it predicts the acceleration from the torque over J, and
    /// with J guessed low it predicts several times the real one, which
    /// turned the torque at its limit over every period (a limit cycle of
    /// ±i_sq,max at twice the sample period, the phase current 1.18 times
    /// the limit).
    fn mechanics_pass(
        &self,
        motor: &MotorParams,
        r: &StandstillResult,
        j_known: bool,
    ) -> Result<(DriveConfig, Mechanics), SequenceError> {
        let d = self.design(motor, Stage::Mechanics)?;
        let mut settings = d.settings;
        if !j_known {
            settings.speed_lead = SpeedLead::Off;
        }
        // The runs hold the torque limit for most of their ramps, where the
        // q-current loop's model error (the back-EMF and the saturation
        // under load it does not carry) leaves i_sq up to 15 % off i_sq*
        // on MW machines, whose σL_s/T_s gives the loop a layer gain under
        // 1 V/A: the stage uses MECHANICS_TORQUE_SHARE of the limit, so
        // that the phase current stays within 1.1·I_max.
        settings.speed.i_sq_max *= MECHANICS_TORQUE_SHARE;
        let t_max = d.t_max * MECHANICS_TORQUE_SHARE;
        settings.inverter_compensation = self.compensation(r);
        self.keep_board(&mut settings);
        let cfg = build(&settings, Stage::Mechanics)?;
        let omega_n = self.rated.omega;
        // The limit: a minute, and thirty crossings of the speed band at
        // the torque limit with the largest inertia this pass may meet
        // (fifty times the guess before J is measured, three times J
        // after): a 2 MW rotor crosses it in seconds.
        let j_bound = if j_known {
            3.0 * motor.j
        } else {
            50.0 * motor.j
        };
        let crossing = 0.3 * omega_n * j_bound / t_max;
        let plan = MechanicsSettings {
            t_s: self.s.board.t_s,
            omega: [0.2 * omega_n, 0.5 * omega_n],
            t_max,
            accel: 0.25 * t_max / motor.j,
            pairs: 3,
            timeout: 60.0 + 30.0 * crossing,
        }
        .try_build()
        .map_err(|e| settings_error(Stage::Mechanics, e))?;
        Ok((cfg, Mechanics::new(plan)))
    }

    fn keep_board(&self, s: &mut DriveSettings) {
        if let Some((sensing, svm)) = self.board_settings {
            s.sensing = sensing;
            s.svm = svm;
        }
    }

    /// The identified inverter error fed forward per phase: the α-axis
    /// error of the DC levels is 4/3 of a phase's (phase a carries i, b and
    /// c −i/2 each, every leg losing the same voltage against its current),
    /// building up over 2 % of the test current.
    fn compensation(&self, r: &StandstillResult) -> InverterCompensation {
        let volts = 0.75 * r.inverter_error;
        if volts > 0.0 {
            InverterCompensation::PhaseError {
                volts,
                i_0: 0.02 * self.i_test(),
            }
        } else {
            InverterCompensation::Off
        }
    }
}

fn build(settings: &DriveSettings, stage: Stage) -> Result<DriveConfig, SequenceError> {
    settings.try_build().map_err(|e| SequenceError::Design {
        stage,
        error: DesignError::Settings(e),
    })
}
