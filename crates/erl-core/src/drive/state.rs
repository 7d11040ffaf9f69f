//! The drive's state, the mode entries and the latch.

use super::commissioning::{CommissionDone, CommissionRun};
use super::config::DriveConfig;
use super::io::{PositionReference, SpeedReference};
use super::phase_open::PhaseOpenState;
use super::settings::ControlMode;
use crate::adapt::MrasState;
use crate::commission::IdError;
use crate::current::RotorTerms;
use crate::fault::Fault;
use crate::irfoc::FluxState;
use crate::observer::ObserverState;
use crate::pi::{CurrentPiState, SpeedPiState};
use crate::speed::SpeedSmcState;
use crate::time::Instant;
use crate::transforms::{AlphaBeta, Dq};
use crate::weakening::WeakeningState;

/// The drive's mode. The integer codes are what host-sim writes in its CSV.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Mode {
    /// Inverter off, waiting for a command.
    Idle = 0,
    /// Inverter off, averaging the current-sensor offsets.
    Calibrating = 1,
    /// Building the rotor flux at i_sq* = 0.
    Magnetizing = 2,
    /// Speed control.
    Speed = 3,
    /// Position control.
    Position = 4,
    /// Latched fault, inverter off.
    Fault = 5,
    /// A commissioning stage drives the inverter
    /// ([`Drive::commission`](super::Drive::commission)).
    Commissioning = 6,
}

impl Mode {
    /// The integer code of the mode.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// True when the inverter is switching in this mode.
    pub const fn is_powered(self) -> bool {
        matches!(
            self,
            Self::Magnetizing | Self::Speed | Self::Position | Self::Commissioning
        )
    }
}

/// Step-local values kept for telemetry (the rest is read from the state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct StepRecord {
    pub(super) i_abc: [f32; 3],
    pub(super) i_dq: Dq,
    pub(super) i_dq_ref: Dq,
    pub(super) u_dq_ref: Dq,
    pub(super) u_dc: f32,
    pub(super) duties: [f32; 3],
    pub(super) omega: f32,
    pub(super) t_e_est: f32,
    pub(super) theta: f32,
    pub(super) s_position: f32,
    pub(super) s_dq: Dq,
}

/// The drive's state; SI units throughout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveState {
    pub(super) mode: Mode,
    /// The mode to enter after calibration and magnetizing.
    pub(super) target: Option<ControlMode>,
    pub(super) fault: Option<Fault>,
    pub(super) fault_cause_active: bool,
    /// Steps in a row without a tripped check while faulted.
    pub(super) fault_quiet: u32,
    /// A first encoder count has been seen (the next increment is real).
    pub(super) primed: bool,
    pub(super) last_now: Instant,
    pub(super) last_count: u32,
    /// Encoder position since power-up (counts, unwrapped).
    pub(super) pos_counts: i64,
    /// n_p·counts modulo counts per revolution: the rotor's electrical angle.
    pub(super) elec_count: i32,
    pub(super) offsets: [f32; 3],
    pub(super) calibrated: bool,
    pub(super) cal_sum: [f32; 3],
    pub(super) cal_n: u32,
    pub(super) flux: FluxState,
    /// The rotor-resistance estimate (kept across stops: the rotor keeps
    /// its temperature).
    pub(super) adapt: MrasState,
    /// The current loops' R_r terms for the estimate (`None`: nominal).
    pub(super) rotor_terms: Option<RotorTerms>,
    pub(super) obs: ObserverState,
    pub(super) speed_smc: SpeedSmcState,
    pub(super) speed_pi: SpeedPiState,
    pub(super) current_pi: CurrentPiState,
    pub(super) outer_tick: u32,
    pub(super) i_ref: Dq,
    /// i_sq* before the voltage bound (A): what the weakener aims at.
    pub(super) i_sq_demand: f32,
    pub(super) i_ref_prev: Dq,
    pub(super) i_ref_dot: Dq,
    pub(super) outer_limited: bool,
    /// Outer periods the speed lead still holds after the output left its
    /// limit (settings::SpeedLead).
    pub(super) lead_hold: u32,
    /// The d-axis disturbance estimate ΔV̂_d (V).
    pub(super) v_d_dist: f32,
    /// The d-current the predictor gave for this sample (A), and whether
    /// it is from the last period.
    pub(super) i_d_pred: f32,
    pub(super) i_d_pred_valid: bool,
    /// The realized stator voltage of the last period, in the frame (V).
    pub(super) v_applied: Dq,
    /// The last period's voltage was limited (circle or modulator).
    pub(super) v_saturated: bool,
    pub(super) magnetizing_time: f32,
    pub(super) encoder_still_time: f32,
    pub(super) phase_open: PhaseOpenState,
    /// The duties output two steps ago (kept with
    /// [`CurrentSensing::Selected`](super::CurrentSensing::Selected) only:
    /// with one period of delay they were applied over the period that
    /// ends at this step's sample).
    pub(super) duties_before: [f32; 3],
    /// The field weakener's state (i_sd* for the next sample).
    pub(super) fw: WeakeningState,
    pub(super) speed_ref: SpeedReference,
    pub(super) pos_ref: PositionReference,
    pub(super) rec: StepRecord,
    /// The commissioning stage running or pending calibration.
    pub(super) commission: Option<CommissionRun>,
    /// The last commissioning stage's outcome.
    pub(super) commission_outcome: Option<Result<CommissionDone, IdError>>,
    /// The voltage (V, αβ) the stage's last two steps realized, newest first.
    pub(super) commission_v: [AlphaBeta; 2],
}

impl DriveState {
    /// Power-up: idle, no flux (its reciprocal bounded by `psi_min`, Wb),
    /// offsets not calibrated.
    pub(super) fn new(psi_min: f32) -> Self {
        Self {
            mode: Mode::Idle,
            target: None,
            fault: None,
            fault_cause_active: false,
            fault_quiet: 0,
            primed: false,
            last_now: Instant::ZERO,
            last_count: 0,
            pos_counts: 0,
            elec_count: 0,
            offsets: [0.0; 3],
            calibrated: false,
            cal_sum: [0.0; 3],
            cal_n: 0,
            flux: FluxState::with_flux(0.0, psi_min),
            adapt: MrasState::default(),
            rotor_terms: None,
            obs: ObserverState::default(),
            speed_smc: SpeedSmcState::default(),
            speed_pi: SpeedPiState::default(),
            current_pi: CurrentPiState::default(),
            outer_tick: 0,
            i_ref: Dq::default(),
            i_sq_demand: 0.0,
            i_ref_prev: Dq::default(),
            i_ref_dot: Dq::default(),
            outer_limited: false,
            lead_hold: 0,
            v_d_dist: 0.0,
            i_d_pred: 0.0,
            i_d_pred_valid: false,
            v_applied: Dq::default(),
            v_saturated: false,
            magnetizing_time: 0.0,
            encoder_still_time: 0.0,
            phase_open: PhaseOpenState::default(),
            duties_before: [0.0; 3],
            fw: WeakeningState::default(),
            speed_ref: SpeedReference::default(),
            pos_ref: PositionReference::default(),
            rec: StepRecord::default(),
            commission: None,
            commission_outcome: None,
            commission_v: [AlphaBeta::default(); 2],
        }
    }

    pub(super) fn enter_calibrating(&mut self) {
        self.mode = Mode::Calibrating;
        self.cal_sum = [0.0; 3];
        self.cal_n = 0;
    }

    pub(super) fn enter_magnetizing(&mut self) {
        self.mode = Mode::Magnetizing;
        self.current_pi = CurrentPiState::default();
        self.magnetizing_time = 0.0;
        self.v_applied = Dq::default();
        self.i_ref_prev = Dq::new(0.0, 0.0);
        self.i_ref_dot = Dq::default();
        self.i_sq_demand = 0.0;
    }

    /// Enters closed-loop control. Bumpless: position control starts by
    /// holding the present position; speed control entered from position
    /// control starts at the present speed. The speed integral starts at 0,
    /// so S_Ω starts at e_Ω as in (17).
    pub(super) fn enter_control(&mut self, mode: ControlMode, rad_per_count: f32) {
        self.speed_smc = SpeedSmcState::default();
        self.speed_pi = SpeedPiState::default();
        self.outer_tick = 0;
        self.encoder_still_time = 0.0;
        match mode {
            ControlMode::Speed => {
                if self.mode == Mode::Position {
                    self.speed_ref = SpeedReference {
                        omega: self.rec.omega,
                        omega_dot: 0.0,
                    };
                }
                self.mode = Mode::Speed;
            }
            ControlMode::Position => {
                if self.mode != Mode::Position {
                    self.pos_ref = PositionReference {
                        theta: self.pos_counts as f32 * rad_per_count,
                        theta_dot: 0.0,
                        theta_ddot: 0.0,
                    };
                }
                self.mode = Mode::Position;
            }
        }
    }

    /// After a structural reconfiguration: the next encoder count is a new
    /// reference, and the observer and the flux model restart from rest.
    pub(super) fn restart_estimators(&mut self, psi_min: f32) {
        self.primed = false;
        self.pos_counts = 0;
        self.elec_count = 0;
        self.obs = ObserverState::default();
        self.flux = FluxState::with_flux(0.0, psi_min);
        self.phase_open = PhaseOpenState::default();
        self.duties_before = [0.0; 3];
    }

    /// Sets the flux model's rotor-time-constant coefficients from the
    /// estimate, or the nominal ones when the adaptation is off.
    pub(super) fn apply_rotor_estimate(&mut self, cfg: &DriveConfig) {
        match &cfg.adapt {
            Some(m) => {
                cfg.flux
                    .set_rotor_resistance(&mut self.flux, m.flux_coefficients(self.adapt.r_r));
                self.rotor_terms = Some(m.rotor_terms(self.adapt.r_r));
            }
            None => {
                cfg.flux.seed(&mut self.flux);
                self.rotor_terms = None;
            }
        }
    }

    /// The estimate back at the configuration's nominal R_r.
    pub(super) fn reset_rotor_estimate(&mut self, cfg: &DriveConfig) {
        self.adapt = match &cfg.adapt {
            Some(m) => m.initial(),
            None => MrasState {
                r_r: cfg.motor.params.r_r,
                r_int: cfg.motor.params.r_r,
                ..MrasState::default()
            },
        };
        self.apply_rotor_estimate(cfg);
    }

    /// Latches `fault` (the first one wins) and marks its cause present.
    pub(super) fn latch(&mut self, fault: Fault) {
        if self.mode != Mode::Fault {
            self.fault = Some(fault);
            self.mode = Mode::Fault;
            self.target = None;
            self.commission = None;
        }
        self.fault_cause_active = true;
        self.fault_quiet = 0;
    }

    /// The inverter is off this period: no voltage was applied, the
    /// integrators of the speed and current loops restart from zero, and the
    /// control part of the record is cleared.
    pub(super) fn reset_for_inverter_off(&mut self) {
        self.v_d_dist = 0.0;
        self.i_d_pred_valid = false;
        self.v_applied = Dq::default();
        self.v_saturated = false;
        self.speed_smc = SpeedSmcState::default();
        self.speed_pi = SpeedPiState::default();
        self.current_pi = CurrentPiState::default();
        let rec = &mut self.rec;
        rec.i_dq_ref = Dq::default();
        rec.u_dq_ref = Dq::default();
        rec.duties = [0.0; 3];
        rec.s_dq = Dq::default();
        rec.s_position = 0.0;
    }
}
