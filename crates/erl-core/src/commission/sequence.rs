//! The whole commissioning, from a nameplate to a designed drive: the stages
//! of this module's siblings run one after another through one [`Drive`].
//!
//! [`Sequence::poll`] is called once per PWM period *outside* the control
//! interrupt (before or after [`Drive::step`], from the main loop on the
//! board, from the simulation's hook on the host): it starts each stage,
//! waits for its outcome, evaluates the measurement (the curve fits and the
//! design are far too long for the interrupt) and starts the next. The order:
//!
//! 1. the nameplate: its pole pairs from the rated frequency and speed;
//! 2. standstill ([`Stage::DcLevels`], [`Stage::Inductance`]): R_s, the
//!    inverter's error, the magnetizing curve, R_R, L_σ; the rated-flux
//!    point on the curve ([`rated_flux`]) gives L_M and R_R there;
//! 3. the encoder ([`Stage::Encoder`]), shaft free, the field turned at a
//!    tenth of the rated frequency with the identified magnetizing current;
//! 4. the mechanics ([`Stage::Mechanics`]): the drive designed from the
//!    electrical parameters and an inertia guessed from the rated torque
//!    ([`inertia_guess`]) runs speed-controlled ramps; J and f_v; when J is
//!    far from the guess the drive is designed again with it and the stage
//!    repeated;
//! 5. the final design ([`design_with`]) from everything identified, with
//!    the inverter's identified voltage error fed forward.
//!
//! Every failure stops the sequence with the inverter off (the drive idle,
//! or faulted if its protection tripped) and a [`SequenceError`] naming the
//! stage. Nothing is stored: saving the result is the caller's decision.

use core::fmt;

use super::encoder::{EncoderCheckSettings, EncoderResult};
use super::mechanics::{Mechanics, MechanicsOutput, MechanicsResult, MechanicsSettings};
use super::standstill::{StandstillResult, StandstillSettings};
use super::{IdError, RatedFlux, Reason, Stage, rated_flux};
use crate::design::{Board, Design, DesignError, Duty, Nameplate, Rated, design_with};
use crate::drive::{
    CommandError, CommissionDone, CommissionStage, ControlMode, Drive, InverterCompensation, Mode,
    SpeedReference,
};
use crate::error::ParamError;
use crate::fault::Fault;
use crate::math;
use crate::motor::MotorParams;

/// What the sequence needs: the nameplate, the board, the duty to design
/// for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceSettings {
    /// The motor's rating plate.
    pub nameplate: Nameplate,
    /// The board (bus, current limit, period, encoder, sensor noise, dead
    /// time, fault limits).
    pub board: Board,
    /// What the designed drive must do.
    pub duty: Duty,
    /// DC levels of the standstill stage (4..=9).
    pub levels: u32,
}

/// Why the sequence stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SequenceError {
    /// A stage refused its measurement or did not finish.
    Stage(IdError),
    /// The drive's protection tripped during `stage`: the inverter is off
    /// and the fault latched.
    Fault {
        /// The stage that was running.
        stage: Stage,
        /// The latched fault.
        fault: Fault,
    },
    /// The drive refused to start `stage` (a fault latched before it, or
    /// the drive not idle).
    Refused {
        /// The stage.
        stage: Stage,
        /// Why.
        error: CommandError,
    },
    /// The settings of `stage` or the design were refused: the identified
    /// parameters do not make a drive.
    Design {
        /// The stage whose result fed the refused design or settings.
        stage: Stage,
        /// The design's error.
        error: DesignError,
    },
}

impl SequenceError {
    /// The stage that stopped.
    pub fn stage(&self) -> Stage {
        match self {
            Self::Stage(e) => e.stage,
            Self::Fault { stage, .. }
            | Self::Refused { stage, .. }
            | Self::Design { stage, .. } => *stage,
        }
    }
}

impl fmt::Display for SequenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Stage(e) => write!(f, "{e}"),
            Self::Fault { stage, fault } => {
                write!(f, "{}: protection tripped: {:?}", stage.name(), fault.kind)
            }
            Self::Refused { stage, error } => {
                write!(
                    f,
                    "{}: the drive refused the stage: {error:?}",
                    stage.name()
                )
            }
            Self::Design { stage, error } => write!(f, "{}: {error}", stage.name()),
        }
    }
}

impl core::error::Error for SequenceError {}

/// Everything identified, and the drive designed from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Commissioned {
    /// The rated point from the nameplate.
    pub rated: Rated,
    /// The standstill stages' results.
    pub standstill: StandstillResult,
    /// The rated-flux point on the identified curve.
    pub rated_flux: RatedFlux,
    /// The encoder check.
    pub encoder: EncoderResult,
    /// The mechanical stage (the last pass).
    pub mechanics: MechanicsResult,
    /// The identified motor in the inverse-Γ form the controller uses:
    /// L_m = L_r = L_M, L_s = L_σ + L_M, R_r = R_R; ψ_r* the designed one.
    pub motor: MotorParams,
    /// The inverter's identified voltage error per phase (V), fed forward
    /// by [`InverterCompensation::PhaseError`].
    pub phase_error: f32,
    /// The design (its settings are the drive's new settings).
    pub design: Design,
    /// Passes of the mechanical stage (2 when J was far from the guess).
    pub mechanics_passes: u32,
}

/// What [`Sequence::poll`] reports.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Progress {
    /// `stage` is running.
    Running(Stage),
    /// Finished: the drive is idle with the designed settings.
    Done(Commissioned),
    /// Stopped: the inverter is off.
    Failed(SequenceError),
}

/// The inertia (kg·m²) the first speed-controlled runs are designed with,
/// from the rated torque `t_rated` (N·m): 2·10⁻⁴·T^1.25, about the rotor of
/// a totally enclosed four-pole motor of that torque. It is meant to be
/// low: the speed loop's gain in torque per speed error is proportional to
/// the J it is designed for, so a guess below the true inertia makes the
/// loop slower but never unstable, and real shafts carry a load's inertia
/// besides the rotor's.
pub fn inertia_guess(t_rated: f32) -> f32 {
    2e-4 * t_rated * math::sqrt(math::sqrt(t_rated))
}

/// J beyond this factor of the inertia the drive was designed with repeats
/// the mechanical stage with the drive designed for the identified J.
pub const INERTIA_REDESIGN_RATIO: f32 = 2.0;

#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum State {
    Start,
    Standstill,
    Encoder {
        standstill: StandstillResult,
        rated_flux: RatedFlux,
    },
    Mechanics {
        standstill: StandstillResult,
        rated_flux: RatedFlux,
        encoder: EncoderResult,
        run: Mechanics,
        j_design: f32,
        pass: u32,
        result: Option<MechanicsResult>,
    },
    Finished(Progress),
}

/// The commissioning sequence (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sequence {
    s: SequenceSettings,
    rated: Rated,
    state: State,
}

impl Sequence {
    /// Checks the nameplate and the board; an error names the nameplate
    /// stage (a plate whose pole pairs contradict its speed, a current a
    /// motor of its power cannot draw) or the board's key.
    pub fn new(s: SequenceSettings) -> Result<Self, SequenceError> {
        let rated = s.nameplate.try_build().map_err(|e| SequenceError::Design {
            stage: Stage::Nameplate,
            error: DesignError::Input(e.within("nameplate")),
        })?;
        Ok(Self {
            s,
            rated,
            state: State::Start,
        })
    }

    /// The rated point derived from the nameplate.
    pub fn rated(&self) -> &Rated {
        &self.rated
    }

    /// The stage running now (the last one once finished).
    pub fn stage(&self) -> Stage {
        match self.state {
            State::Start => Stage::Nameplate,
            State::Standstill => Stage::DcLevels,
            State::Encoder { .. } => Stage::Encoder,
            State::Mechanics { .. } => Stage::Mechanics,
            State::Finished(Progress::Failed(e)) => e.stage(),
            State::Finished(_) => Stage::Mechanics,
        }
    }

    /// The largest test current (A, peak): the rated peak current, or the
    /// board's continuous limit if lower.
    fn i_test(&self) -> f32 {
        math::min(self.rated.i_peak, self.s.board.i_max)
    }

    /// The voltage the stages may use (V, αβ magnitude): 90 % of the
    /// linear range on the board's bus.
    fn v_max(&self) -> f32 {
        0.9 * self.s.board.u_dc / SQRT_3
    }

    /// Advances the sequence by one period; call it once per PWM period
    /// outside the control interrupt. The drive's commands it sends are
    /// those a user would (stop, a stage, reconfigure, run, references).
    pub fn poll(&mut self, drive: &mut Drive) -> Progress {
        let p = match self.state {
            State::Finished(p) => return p,
            _ => self.advance(drive),
        };
        match p {
            Ok(Some(p)) => {
                self.state = State::Finished(p);
                p
            }
            Ok(None) => Progress::Running(self.stage()),
            Err(e) => {
                // The inverter off: a failed stage has already stopped it;
                // a speed-controlled run is stopped here.
                let _ = drive.command(crate::drive::Command::Stop);
                let p = Progress::Failed(e);
                self.state = State::Finished(p);
                p
            }
        }
    }

    fn advance(&mut self, drive: &mut Drive) -> Result<Option<Progress>, SequenceError> {
        let stage = self.stage();
        if drive.mode() == Mode::Fault {
            let fault = drive.fault().unwrap_or(Fault {
                kind: crate::fault::FaultKind::NonFiniteOutput,
                t: crate::Instant::ZERO,
                value: 0.0,
                limit: 0.0,
            });
            return Err(SequenceError::Fault {
                stage: if stage == Stage::Nameplate {
                    Stage::DcLevels
                } else {
                    stage
                },
                fault,
            });
        }
        let t_s = self.s.board.t_s;
        match self.state {
            State::Start => {
                let plan = StandstillSettings {
                    t_s,
                    i_max: self.i_test(),
                    z_base: self.rated.v_phase / self.rated.i_peak,
                    omega_rated: self.rated.omega_e,
                    levels: self.s.levels,
                    level_timeout: 10.0,
                    v_max: self.v_max(),
                }
                .try_build()
                .map_err(|e| settings_error(Stage::DcLevels, e))?;
                drive
                    .command(crate::drive::Command::Stop)
                    .and_then(|_| drive.commission(CommissionStage::Standstill(plan)))
                    .map_err(|error| SequenceError::Refused {
                        stage: Stage::DcLevels,
                        error,
                    })?;
                self.state = State::Standstill;
                Ok(None)
            }
            State::Standstill => {
                let Some(outcome) = finished(drive) else {
                    return Ok(None);
                };
                let m = match outcome? {
                    CommissionDone::Standstill(m) => m,
                    CommissionDone::Encoder(_) => {
                        return Err(SequenceError::Stage(IdError::new(
                            Stage::DcLevels,
                            Reason::Implausible,
                            0.0,
                        )));
                    }
                };
                let standstill = m.result().map_err(SequenceError::Stage)?;
                self.plausible(&standstill)?;
                let rated_flux = rated_flux(&standstill, self.rated.v_phase, self.rated.omega_e)
                    .map_err(SequenceError::Stage)?;
                let z = self.rated.v_phase / self.rated.i_peak;
                let x_m = rated_flux.l_m * self.rated.omega_e;
                if !(x_m > 0.3 * z && x_m < 30.0 * z) {
                    return Err(SequenceError::Stage(IdError::new(
                        Stage::DcLevels,
                        Reason::Implausible,
                        rated_flux.l_m,
                    )));
                }
                let plan = EncoderCheckSettings {
                    t_s,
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
                drive
                    .commission(CommissionStage::Encoder(plan))
                    .map_err(|error| SequenceError::Refused {
                        stage: Stage::Encoder,
                        error,
                    })?;
                self.state = State::Encoder {
                    standstill,
                    rated_flux,
                };
                Ok(None)
            }
            State::Encoder {
                standstill,
                rated_flux,
            } => {
                let Some(outcome) = finished(drive) else {
                    return Ok(None);
                };
                let encoder = match outcome? {
                    CommissionDone::Encoder(r) => r,
                    CommissionDone::Standstill(_) => {
                        return Err(SequenceError::Stage(IdError::new(
                            Stage::Encoder,
                            Reason::Implausible,
                            0.0,
                        )));
                    }
                };
                let j_design = inertia_guess(self.rated.torque);
                let motor = self.motor(&standstill, &rated_flux, j_design, 0.0);
                let run = self.start_mechanics(drive, &motor, &standstill)?;
                self.state = State::Mechanics {
                    standstill,
                    rated_flux,
                    encoder,
                    run,
                    j_design,
                    pass: 1,
                    result: None,
                };
                Ok(None)
            }
            State::Mechanics {
                standstill,
                rated_flux,
                encoder,
                ref mut run,
                j_design,
                pass,
                ref mut result,
            } => {
                if let Some(r) = *result {
                    // Stopping: wait for standstill of the command, then
                    // decide on a second pass or the final design.
                    let ratio = r.j / j_design;
                    if pass == 1
                        && !(1.0 / INERTIA_REDESIGN_RATIO..=INERTIA_REDESIGN_RATIO).contains(&ratio)
                    {
                        let motor = self.motor(&standstill, &rated_flux, r.j, r.f_v);
                        let run = self.start_mechanics(drive, &motor, &standstill)?;
                        self.state = State::Mechanics {
                            standstill,
                            rated_flux,
                            encoder,
                            run,
                            j_design: r.j,
                            pass: 2,
                            result: None,
                        };
                        return Ok(None);
                    }
                    let done = self.finish(drive, standstill, rated_flux, encoder, r, pass)?;
                    return Ok(Some(Progress::Done(done)));
                }
                if !matches!(drive.mode(), Mode::Speed) {
                    // Calibrating or magnetizing: the reference stays at 0.
                    if drive.mode() == Mode::Idle {
                        return Err(SequenceError::Stage(IdError::new(
                            Stage::Mechanics,
                            Reason::Implausible,
                            0.0,
                        )));
                    }
                    return Ok(None);
                }
                let tel = drive.telemetry();
                let m = &drive.config().settings().motor;
                let t_e =
                    super::mechanics::airgap_torque(tel.u_dq, tel.i_dq, tel.omega_s, m.r_s, m.n_p)
                        .unwrap_or(tel.t_e_est);
                match run.step(tel.omega, t_e).map_err(SequenceError::Stage)? {
                    MechanicsOutput::Reference(r) => {
                        drive
                            .set_speed_reference(r)
                            .map_err(|error| SequenceError::Refused {
                                stage: Stage::Mechanics,
                                error,
                            })?
                    }
                    MechanicsOutput::Done(r) => {
                        if !(r.j.is_finite() && r.j > 0.0 && r.f_v.is_finite()) {
                            return Err(SequenceError::Stage(IdError::new(
                                Stage::Mechanics,
                                Reason::Implausible,
                                r.j,
                            )));
                        }
                        let _ = drive.set_speed_reference(SpeedReference::default());
                        let _ = drive.command(crate::drive::Command::Stop);
                        *result = Some(r);
                    }
                }
                Ok(None)
            }
            State::Finished(p) => Ok(Some(p)),
        }
    }

    /// Results a motor of this nameplate cannot have, refused by stage: R_s
    /// and L_σ against the impedance base (R_s in 0.1–30 % of it, the
    /// reactance ω_n·L_σ in 1–50 %, R_R in 0.1–30 %).
    fn plausible(&self, r: &StandstillResult) -> Result<(), SequenceError> {
        let z = self.rated.v_phase / self.rated.i_peak;
        let within = |x: f32, lo: f32, hi: f32| x.is_finite() && x > lo * z && x < hi * z;
        let bad = |stage, v| {
            Err(SequenceError::Stage(IdError::new(
                stage,
                Reason::Implausible,
                v,
            )))
        };
        if !within(r.r_s, 0.001, 0.3) {
            return bad(Stage::DcLevels, r.r_s);
        }
        if !within(r.r_r, 0.001, 0.3) {
            return bad(Stage::DcLevels, r.r_r);
        }
        if !within(r.l_sigma * self.rated.omega_e, 0.01, 0.5) {
            return bad(Stage::Inductance, r.l_sigma);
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

    /// The drive designed for `motor`, in speed control, and the mechanical
    /// stage for it.
    fn start_mechanics(
        &self,
        drive: &mut Drive,
        motor: &MotorParams,
        r: &StandstillResult,
    ) -> Result<Mechanics, SequenceError> {
        let d = self.design(motor, Stage::Mechanics)?;
        let mut settings = d.settings;
        settings.inverter_compensation = self.compensation(r);
        self.apply(drive, &settings, Stage::Mechanics)?;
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
        drive
            .command(crate::drive::Command::Run(ControlMode::Speed))
            .map_err(|error| SequenceError::Refused {
                stage: Stage::Mechanics,
                error,
            })?;
        Ok(Mechanics::new(plan))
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

    fn apply(
        &self,
        drive: &mut Drive,
        settings: &crate::drive::DriveSettings,
        stage: Stage,
    ) -> Result<(), SequenceError> {
        let cfg = settings.try_build().map_err(|e| SequenceError::Design {
            stage,
            error: DesignError::Settings(e),
        })?;
        drive.reconfigure(cfg).map_err(|_| SequenceError::Refused {
            stage,
            error: CommandError::NotIdle,
        })
    }

    fn finish(
        &self,
        drive: &mut Drive,
        standstill: StandstillResult,
        rated_flux: RatedFlux,
        encoder: EncoderResult,
        mechanics: MechanicsResult,
        passes: u32,
    ) -> Result<Commissioned, SequenceError> {
        if drive.mode() != Mode::Idle {
            let _ = drive.command(crate::drive::Command::Stop);
        }
        let motor = self.motor(&standstill, &rated_flux, mechanics.j, mechanics.f_v);
        let mut design = self.design(&motor, Stage::Mechanics)?;
        design.settings.inverter_compensation = self.compensation(&standstill);
        self.apply(drive, &design.settings, Stage::Mechanics)?;
        let phase_error = match design.settings.inverter_compensation {
            InverterCompensation::PhaseError { volts, .. } => volts,
            InverterCompensation::Off => 0.0,
        };
        Ok(Commissioned {
            rated: self.rated,
            standstill,
            rated_flux,
            encoder,
            mechanics,
            motor: design.settings.motor,
            phase_error,
            design,
            mechanics_passes: passes,
        })
    }
}

const SQRT_3: f32 = 1.732_050_8;

fn settings_error(stage: Stage, e: ParamError) -> SequenceError {
    SequenceError::Design {
        stage,
        error: DesignError::Settings(e),
    }
}

/// The outcome of the stage that has just ended (the drive idle again).
fn finished(drive: &Drive) -> Option<Result<CommissionDone, SequenceError>> {
    if drive.mode() != Mode::Idle {
        return None;
    }
    Some(match drive.commission_outcome() {
        Some(Ok(d)) => Ok(d),
        Some(Err(e)) => Err(SequenceError::Stage(e)),
        None => Err(SequenceError::Refused {
            stage: Stage::DcLevels,
            error: CommandError::NotIdle,
        }),
    })
}
