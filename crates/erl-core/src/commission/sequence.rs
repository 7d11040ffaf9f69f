//! The whole commissioning, from a nameplate to a designed drive: the stages
//! of this module's siblings run one after another through one [`Drive`].
//!
//! The order:
//!
//! 1. the nameplate: its pole pairs from the rated frequency and speed;
//! 2. standstill ([`Stage::DcLevels`], [`Stage::Inductance`]): R_s, the
//!    inverter's error, the magnetizing curve, R_R, L_σ; the rated-flux
//!    point on the curve ([`rated_flux`](super::rated_flux)) gives L_M;
//! 3. the encoder ([`Stage::Encoder`]), shaft free, the field turned at a
//!    tenth of the rated frequency with the identified magnetizing current;
//! 4. the mechanics ([`Stage::Mechanics`]): the drive designed from the
//!    electrical parameters and an inertia guessed from the rated torque
//!    ([`inertia_guess`]) runs speed-controlled ramps; J and f_v; when J is
//!    far from the guess the drive is designed again with it and the stage
//!    repeated;
//! 5. the final design ([`design_with`](crate::design::design_with)) from
//!    everything identified, with the inverter's identified voltage error
//!    fed forward.
//!
//! Every failure stops the sequence with the inverter off (the drive idle,
//! or faulted if its protection tripped) and a [`SequenceError`] naming the
//! stage. Nothing is stored: saving the result is the caller's decision.
//!
//! # Two calls: the drive's part and the long part
//! The sequence is driven once per PWM period *outside* the control
//! interrupt, and split so that the part that needs the drive is short:
//!
//! - [`Sequence::advance`] needs the [`Drive`] and is short (a few
//!   comparisons and copies; in the mechanical stage one step of its
//!   ramps): it starts a stage, steps the mechanical one, sees a stage end
//!   and *copies* its outcome, or applies what an evaluation prepared (a
//!   stage's plan, a built configuration swapped in, a run command). On the
//!   board it runs under the drive's lock, which holds the current-loop
//!   interrupt off only for that long.
//! - [`Sequence::evaluate`] does not take the drive: the standstill fits,
//!   the rated-flux point, the gain designs and their
//!   [`DriveSettings::try_build`](crate::drive::DriveSettings::try_build),
//!   milliseconds on a Cortex-M4F. It runs when [`Sequence::needs_evaluation`]
//!   says so, without any lock, at low priority; the next `advance` applies
//!   its result. Meanwhile `advance` only watches the drive for a fault (the
//!   drive is idle between stages).
//! - [`Sequence::poll`] is both in one call (`advance`, then `evaluate` and
//!   `advance` again when there is something to evaluate): the simulation's
//!   hook uses it, where nothing waits for the call. Its timing is the
//!   split one's with the evaluation taking no time.

mod evaluate;
mod outcome;

pub use outcome::{Commissioned, Progress, SequenceError};

use super::encoder::{EncoderCheckPlan, EncoderResult};
use super::mechanics::{Mechanics, MechanicsOutput, MechanicsResult};
use super::standstill::{Standstill, StandstillResult, StandstillSettings};
use super::{IdError, RatedFlux, Reason, Stage};
use crate::design::{Board, DesignError, Duty, Nameplate, Rated};
use crate::drive::{
    Command, CommandError, CommissionDone, CommissionStage, ControlMode, CurrentSensing, Drive,
    DriveConfig, DriveSettings, Mode, SpeedReference,
};
use crate::error::ParamError;
use crate::fault::Fault;
use crate::math;
use crate::svm::SvmSettings;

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

/// What is known once the standstill and encoder stages have run.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Electrical {
    standstill: StandstillResult,
    rated_flux: RatedFlux,
    encoder: EncoderResult,
}

/// A stage's outcome, copied out of the drive, waiting for
/// [`Sequence::evaluate`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum Job {
    /// The standstill measurement: fits, plausibility, the rated-flux
    /// point, the encoder stage's plan.
    Standstill(Standstill),
    /// The encoder checked: the first design, the mechanical stage's plan.
    Encoder {
        standstill: StandstillResult,
        rated_flux: RatedFlux,
        encoder: EncoderResult,
    },
    /// A mechanical pass done: a second pass or the final design.
    Mechanics {
        known: Electrical,
        result: MechanicsResult,
        j_design: f32,
        pass: u32,
    },
}

/// What an evaluation prepared, for the next [`Sequence::advance`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum Action {
    /// Start the encoder stage.
    Encoder {
        standstill: StandstillResult,
        rated_flux: RatedFlux,
        plan: EncoderCheckPlan,
    },
    /// Swap in the designed configuration and run a mechanical pass.
    Mechanics {
        known: Electrical,
        cfg: DriveConfig,
        run: Mechanics,
        j_design: f32,
        pass: u32,
    },
    /// Swap in the final configuration: done.
    Finish {
        cfg: DriveConfig,
        done: Commissioned,
    },
    /// The evaluation refused the measurement or the design.
    Fail(SequenceError),
}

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
        known: Electrical,
        run: Mechanics,
        j_design: f32,
        pass: u32,
        result: Option<MechanicsResult>,
    },
    Evaluate(Job),
    Apply(Action),
    Finished(Progress),
}

/// The commissioning sequence (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sequence {
    s: SequenceSettings,
    rated: Rated,
    /// The board's current sensing and modulator, kept in every designed
    /// configuration ([`Sequence::keeping_board_settings`]).
    board_settings: Option<(CurrentSensing, SvmSettings)>,
    state: State,
    /// Periods left of the rest before the first mechanical run (`None`:
    /// not begun), see [`REST_ROTOR_TIME_CONSTANTS`].
    rest: Option<u32>,
}

/// The inverter stays off this many identified rotor time constants
/// τ_r = L_M/R_R between the encoder stage and the first speed-controlled
/// run: the rotating field leaves a rotor flux at an angle the drive's flux
/// model does not know (it starts from zero), and magnetizing against it
/// gives torque −(3/2)n_p·ψ_rq·i_sd the drive does not see (on a 37 kW motor
/// with τ_r = 0.5 s the shaft ran up to 170 rad/s and tripped). After
/// 5·τ_r less than 1 % of the flux is left.
pub const REST_ROTOR_TIME_CONSTANTS: f32 = 5.0;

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
            board_settings: None,
            state: State::Start,
            rest: None,
        })
    }

    /// The sequence designing configurations that keep `base`'s current
    /// sensing and modulator settings (board facts the design does not
    /// decide: a firmware's sampling-window selection and duty limit);
    /// without it they are [`DriveSettings::digital`]'s.
    pub fn keeping_board_settings(mut self, base: &DriveSettings) -> Self {
        self.board_settings = Some((base.sensing, base.svm));
        self
    }

    /// The settings the sequence was built with.
    pub fn settings(&self) -> &SequenceSettings {
        &self.s
    }

    /// The rated point derived from the nameplate.
    pub fn rated(&self) -> &Rated {
        &self.rated
    }

    /// The stage running now (the last one once finished).
    pub fn stage(&self) -> Stage {
        match self.state {
            State::Start => Stage::Nameplate,
            State::Standstill
            | State::Evaluate(Job::Standstill(_))
            | State::Apply(Action::Encoder { .. }) => Stage::DcLevels,
            State::Encoder { .. } | State::Evaluate(Job::Encoder { .. }) => Stage::Encoder,
            State::Apply(Action::Fail(e)) => e.stage(),
            State::Finished(Progress::Failed(e)) => e.stage(),
            State::Mechanics { .. }
            | State::Evaluate(Job::Mechanics { .. })
            | State::Apply(_)
            | State::Finished(_) => Stage::Mechanics,
        }
    }

    /// A stage's outcome waits for [`evaluate`](Self::evaluate).
    pub fn needs_evaluation(&self) -> bool {
        matches!(self.state, State::Evaluate(_))
    }

    /// The sequence has finished (done or failed).
    pub fn is_finished(&self) -> bool {
        matches!(self.state, State::Finished(_))
    }

    /// How it finished ([`Progress::Done`] or [`Progress::Failed`]), or
    /// `None` while it runs.
    pub fn outcome(&self) -> Option<Progress> {
        match self.state {
            State::Finished(p) => Some(p),
            _ => None,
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

    /// [`advance`](Self::advance), and when a stage's outcome is waiting,
    /// [`evaluate`](Self::evaluate) and `advance` again: everything in one
    /// call, for a caller that nothing waits for (the simulation).
    pub fn poll(&mut self, drive: &mut Drive) -> Progress {
        let p = self.advance(drive);
        if self.needs_evaluation() {
            self.evaluate();
            return self.advance(drive);
        }
        p
    }

    /// The drive's part of one period (short; see the module's
    /// documentation): call it once per PWM period outside the control
    /// interrupt. The drive's commands it sends are those a user would
    /// (stop, a stage, reconfigure, run, references). While an outcome
    /// waits for [`evaluate`](Self::evaluate) it only watches for a fault.
    pub fn advance(&mut self, drive: &mut Drive) -> Progress {
        let p = match self.state {
            State::Finished(p) => return p,
            _ => self.step_state(drive),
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
                let _ = drive.command(Command::Stop);
                let p = Progress::Failed(e);
                self.state = State::Finished(p);
                p
            }
        }
    }

    /// The long part (see the module's documentation): evaluates the
    /// outcome that [`advance`](Self::advance) copied, without the drive.
    /// Nothing to do unless [`needs_evaluation`](Self::needs_evaluation).
    pub fn evaluate(&mut self) {
        if let State::Evaluate(job) = self.state {
            let action = match self.evaluate_job(&job) {
                Ok(a) => a,
                Err(e) => Action::Fail(e),
            };
            self.state = State::Apply(action);
        }
    }

    fn step_state(&mut self, drive: &mut Drive) -> Result<Option<Progress>, SequenceError> {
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
        match self.state {
            State::Start => {
                let plan = StandstillSettings {
                    t_s: self.s.board.t_s,
                    i_max: self.i_test(),
                    z_base: self.rated.v_phase / self.rated.i_peak,
                    omega_rated: self.rated.omega_e,
                    levels: self.s.levels,
                    level_timeout: first_level_timeout(self.rated.omega_e),
                    v_max: self.v_max(),
                }
                .try_build()
                .map_err(|e| settings_error(Stage::DcLevels, e))?;
                drive
                    .command(Command::Stop)
                    .and_then(|_| drive.commission(CommissionStage::Standstill(plan)))
                    .map_err(|error| refused(Stage::DcLevels, error))?;
                self.state = State::Standstill;
                Ok(None)
            }
            State::Standstill => {
                let Some(outcome) = finished(drive) else {
                    return Ok(None);
                };
                let CommissionDone::Standstill(m) = outcome? else {
                    return Err(implausible(Stage::DcLevels, 0.0));
                };
                self.state = State::Evaluate(Job::Standstill(m));
                Ok(None)
            }
            State::Encoder {
                standstill,
                rated_flux,
            } => {
                let Some(outcome) = finished(drive) else {
                    return Ok(None);
                };
                let CommissionDone::Encoder(encoder) = outcome? else {
                    return Err(implausible(Stage::Encoder, 0.0));
                };
                self.state = State::Evaluate(Job::Encoder {
                    standstill,
                    rated_flux,
                    encoder,
                });
                Ok(None)
            }
            State::Mechanics {
                known,
                ref mut run,
                j_design,
                pass,
                ref mut result,
            } => {
                if let Some(result) = *result {
                    // Stopped: a second pass or the final design.
                    self.state = State::Evaluate(Job::Mechanics {
                        known,
                        result,
                        j_design,
                        pass,
                    });
                    return Ok(None);
                }
                if !matches!(drive.mode(), Mode::Speed) {
                    // Calibrating or magnetizing: the reference stays at 0.
                    if drive.mode() == Mode::Idle {
                        return Err(implausible(Stage::Mechanics, 0.0));
                    }
                    return Ok(None);
                }
                let tel = drive.telemetry();
                // The torque from the air-gap power: it needs R_s only, not
                // the flux model (commission::mechanics::airgap_torque).
                let m = &drive.config().settings().motor;
                let t_e =
                    super::mechanics::airgap_torque(tel.u_dq, tel.i_dq, tel.omega_s, m.r_s, m.n_p)
                        .unwrap_or(tel.t_e_est);
                match run.step(tel.omega, t_e).map_err(SequenceError::Stage)? {
                    MechanicsOutput::Reference(r) => drive
                        .set_speed_reference(r)
                        .map_err(|error| refused(Stage::Mechanics, error))?,
                    MechanicsOutput::Done(r) => {
                        if !(r.j.is_finite() && r.j > 0.0 && r.f_v.is_finite()) {
                            return Err(implausible(Stage::Mechanics, r.j));
                        }
                        let _ = drive.set_speed_reference(SpeedReference::default());
                        let _ = drive.command(Command::Stop);
                        *result = Some(r);
                    }
                }
                Ok(None)
            }
            State::Evaluate(_) => Ok(None),
            State::Apply(action) => self.apply(drive, action),
            State::Finished(p) => Ok(Some(p)),
        }
    }

    /// Applies what [`evaluate`](Self::evaluate) prepared: only drive
    /// commands and a configuration swap. Not inlined: the call copies the
    /// action out of the state, so that the new state is written from that
    /// copy and not moved within the old one (an overlapping copy that
    /// would link `memmove`'s 1.5 kB into the image).
    #[inline(never)]
    fn apply(
        &mut self,
        drive: &mut Drive,
        action: Action,
    ) -> Result<Option<Progress>, SequenceError> {
        match action {
            Action::Encoder {
                standstill,
                rated_flux,
                plan,
            } => {
                drive
                    .commission(CommissionStage::Encoder(plan))
                    .map_err(|error| refused(Stage::Encoder, error))?;
                self.state = State::Encoder {
                    standstill,
                    rated_flux,
                };
                Ok(None)
            }
            Action::Mechanics {
                known,
                cfg,
                run,
                j_design,
                pass,
            } => {
                if pass == 1 {
                    let left = match self.rest {
                        Some(n) => n,
                        None => {
                            let m = &cfg.settings().motor;
                            let tau_r = m.l_r / m.r_r;
                            (REST_ROTOR_TIME_CONSTANTS * tau_r / self.s.board.t_s) as u32
                        }
                    };
                    if left > 0 {
                        self.rest = Some(left - 1);
                        self.state = State::Apply(action);
                        return Ok(None);
                    }
                }
                swap(drive, cfg, Stage::Mechanics)?;
                drive
                    .command(Command::Run(ControlMode::Speed))
                    .map_err(|error| refused(Stage::Mechanics, error))?;
                self.state = State::Mechanics {
                    known,
                    run,
                    j_design,
                    pass,
                    result: None,
                };
                Ok(None)
            }
            Action::Finish { cfg, done } => {
                if drive.mode() != Mode::Idle {
                    let _ = drive.command(Command::Stop);
                }
                swap(drive, cfg, Stage::Mechanics)?;
                Ok(Some(Progress::Done(done)))
            }
            Action::Fail(e) => Err(e),
        }
    }
}

const SQRT_3: f32 = 1.732_050_8;

/// The largest ω_n·τ_r a cage motor has (rated angular frequency times the
/// rotor time constant, x_m/r_r in per unit): 1500, above the MW machines'
/// 600–1000 (x_m up to 6 pu, r_r down to 0.004 pu).
pub const OMEGA_TAU_R_MAX: f32 = 1500.0;

/// The first DC level's limit (s): twelve of the longest rotor time
/// constant a motor of this rated frequency can have (the level settles in
/// eight of its own), and two seconds. The later levels' limits follow from
/// what the first one measured (`commission::standstill`).
pub fn first_level_timeout(omega_e: f32) -> f32 {
    12.0 * OMEGA_TAU_R_MAX / omega_e + 2.0
}

fn settings_error(stage: Stage, e: ParamError) -> SequenceError {
    SequenceError::Design {
        stage,
        error: DesignError::Settings(e),
    }
}

fn refused(stage: Stage, error: CommandError) -> SequenceError {
    SequenceError::Refused { stage, error }
}

fn implausible(stage: Stage, value: f32) -> SequenceError {
    SequenceError::Stage(IdError::new(stage, Reason::Implausible, value))
}

/// Swaps a built configuration in (the drive idle).
fn swap(drive: &mut Drive, cfg: DriveConfig, stage: Stage) -> Result<(), SequenceError> {
    drive
        .reconfigure(cfg)
        .map_err(|_| refused(stage, CommandError::NotIdle))
}

/// The outcome of the stage that has just ended (the drive idle again).
fn finished(drive: &Drive) -> Option<Result<CommissionDone, SequenceError>> {
    if drive.mode() != Mode::Idle {
        return None;
    }
    Some(match drive.commission_outcome() {
        Some(Ok(d)) => Ok(d),
        Some(Err(e)) => Err(SequenceError::Stage(e)),
        None => Err(refused(Stage::DcLevels, CommandError::NotIdle)),
    })
}
