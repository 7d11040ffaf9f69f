//! The long part of the sequence: the standstill fits and the designs,
//! without the drive ([`Sequence::evaluate`]).

use super::super::encoder::EncoderCheckSettings;
use super::super::mechanics::{Mechanics, MechanicsSettings};
use super::super::standstill::StandstillResult;
use super::super::{RatedFlux, Stage, rated_flux};
use super::{
    Action, Commissioned, Electrical, INERTIA_REDESIGN_RATIO, Job, Sequence, SequenceError,
    implausible, inertia_guess, settings_error,
};
use crate::design::{Design, DesignError, design_with};
use crate::drive::{DriveConfig, DriveSettings, InverterCompensation};
use crate::math;
use crate::motor::MotorParams;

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
                let plan = EncoderCheckSettings {
                    t_s: self.s.board.t_s,
                    i_m: math::min(rated_flux.i_m, self.i_test()),
                    omega_f: 0.1 * self.rated.omega_e,
                    n_p: self.rated.n_p,
                    counts: self.s.board.encoder_counts_per_rev,
                    l_sigma: standstill.l_sigma,
                    r: standstill.r_s + standstill.r_r,
                    v_max: self.v_max(),
                    timeout: 20.0 + 40.0 * core::f32::consts::TAU / (0.1 * self.rated.omega_e),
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
                let j_design = inertia_guess(self.rated.torque);
                let motor = self.motor(&standstill, &rated_flux, j_design, 0.0);
                let (cfg, run) = self.mechanics_pass(&motor, &standstill)?;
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
                    let motor = self.motor(&known.standstill, &known.rated_flux, r.j, r.f_v);
                    let (cfg, run) = self.mechanics_pass(&motor, &known.standstill)?;
                    return Ok(Action::Mechanics {
                        known,
                        cfg,
                        run,
                        j_design: r.j,
                        pass: 2,
                    });
                }
                let motor = self.motor(&known.standstill, &known.rated_flux, r.j, r.f_v);
                let mut design = self.design(&motor, Stage::Mechanics)?;
                design.settings.inverter_compensation = self.compensation(&known.standstill);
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
    /// it.
    fn mechanics_pass(
        &self,
        motor: &MotorParams,
        r: &StandstillResult,
    ) -> Result<(DriveConfig, Mechanics), SequenceError> {
        let d = self.design(motor, Stage::Mechanics)?;
        let mut settings = d.settings;
        settings.inverter_compensation = self.compensation(r);
        self.keep_board(&mut settings);
        let cfg = build(&settings, Stage::Mechanics)?;
        let omega_n = self.rated.omega;
        let plan = MechanicsSettings {
            t_s: self.s.board.t_s,
            omega: [0.2 * omega_n, 0.5 * omega_n],
            t_max: d.t_max,
            accel: 0.25 * d.t_max / motor.j,
            pairs: 3,
            timeout: 60.0,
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
