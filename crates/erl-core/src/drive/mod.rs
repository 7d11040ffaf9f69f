//! The drive: one [`Drive::step`] per PWM period, from measurements to duties
//! or a fault.
//!
//! # Design
//! Three tiers (see the crate docs): [`DriveSettings`] in physical units is
//! validated and built into a [`DriveConfig`] outside the interrupt; the
//! [`Drive`] holds a config and a [`DriveState`]; [`Drive::step`] never
//! validates, allocates or divides by a configuration value, and never panics.
//! A new config can be swapped in with [`Drive::reconfigure`] without touching
//! the state (bumpless); a change of the sample period, the encoder, the pole
//! pairs or the current sensing is refused while the inverter runs.
//!
//! # One step, in order
//! Each stage is a function in the file of its concern; [`Drive::step`] is
//! their outline.
//! 1. Timing (`protection`): the interval since the last step (missed
//!    deadline).
//! 2. Sensors (`protection`, `phase_open`): presence, age, finiteness,
//!    saturation, phase sum, overcurrent, open phase, the hardware break
//!    input, DC bus, temperature. Offsets are removed. With
//!    [`CurrentSensing::Selected`] the two phases with the widest low-side
//!    windows under the duties applied around the sample are read and the
//!    third reconstructed ([`crate::sensing`]).
//! 3. Encoder (`encoder`): the increment since the last step (wrapping),
//!    impossible jumps, the rotor's electrical angle.
//! 4. Speed and load from the observer's prediction for this sample;
//!    overspeed; the outer loop (`cascade`), every `outer_decimation` steps:
//!    speed SMC (17)–(25) or PI, or position SMC (37)–(42) → i_sq*. It needs
//!    only the state, so it runs before the current path.
//! 5. Clarke, then Park at the flux angle θ_s of the sample instant.
//! 6. The mechanical observer advances with this sample's torque.
//! 7. The modes without switching: idle and fault keep the inverter off;
//!    calibration averages the offsets.
//! 8. Current SMCs (26)–(35) or PIs, on the predicted current when the
//!    computation delay is compensated → v_dq*.
//! 9. The voltage limit (keeping the equivalent control), inverse Park at
//!    the angle the voltage will be applied at, SVM → duties and the
//!    realized voltage, which the state keeps and the current loop's
//!    anti-windup uses.
//! 10. Flux model (5) and slip angle (7)–(8); output check.
//!
//! Every controller is called the same way ([`Controller`]): `output`, then
//! `update` with what was realized.
//!
//! # Timing convention
//! With [`ComputationDelay::OnePeriod`] (a digital drive), the voltage
//! computed from the sample at t_k is applied over [t_{k+1}, t_{k+2}]; its
//! mid-period angle is θ_s(t_k) + 1.5·ω_s·T_s. With [`ComputationDelay::None`]
//! (the paper's continuous setting emulated at a small T_s) it is applied over
//! [t_k, t_{k+1}] at θ_s + 0.5·ω_s·T_s.
//!
//! [`Controller`]: crate::control::Controller

mod cascade;
pub(crate) use cascade::inverter_error;
mod commissioning;
mod config;
mod encoder;
mod io;
mod phase_open;
mod protection;
mod settings;
mod state;
mod voltage;

pub use commissioning::{CommissionDone, CommissionStage};
pub use config::{CurrentCtl, DriveConfig, SpeedCtl};
pub use io::{Measurements, PositionReference, PwmCommand, SpeedReference, Telemetry};
pub use settings::{
    ComputationDelay, ControlMode, CurrentDisturbance, CurrentLaw, CurrentSensing, DriveSettings,
    InverterCompensation, LoadCompensation, ReferenceDerivative, SpeedLaw, SpeedLead, SpeedSource,
    VoltageLimit,
};
pub use state::{DriveState, Mode};

use crate::fault::{Fault, FaultKind, Trip};
#[cfg(feature = "sim")]
use crate::irfoc::FluxState;
use crate::math;
use crate::time::Instant;
use crate::transforms::Dq;

/// Why a command was refused. Nothing changes when a command is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandError {
    /// A fault is latched: clear it first.
    Faulted,
    /// The latched fault's cause is still present.
    CauseActive,
    /// A reference was NaN or infinite.
    NonFinite,
    /// A speed reference beyond the overspeed limit.
    OutOfRange,
    /// The command needs the drive to be idle.
    NotIdle,
}

/// Why [`Drive::reconfigure`] refused a configuration. Nothing changes when
/// it is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReconfigureError {
    /// The new configuration changes `field` (`t_s`,
    /// `encoder_counts_per_rev`, `motor.n_p` or `sensing`), which the running
    /// state depends on: stop the drive first.
    Structural {
        /// The settings path of the first structural difference.
        field: &'static str,
    },
}

impl core::fmt::Display for ReconfigureError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Structural { field } => {
                write!(
                    f,
                    "{field} cannot change while the inverter runs: stop first"
                )
            }
        }
    }
}

/// Drive commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Calibrate if needed, magnetize, then run in this mode; while running,
    /// switch to it (bumpless).
    Run(ControlMode),
    /// Inverter off, back to idle.
    Stop,
    /// Clear a latched fault whose cause is gone; the drive goes idle.
    ClearFault,
    /// Measure the current offsets again (from idle).
    Calibrate,
}

/// The drive: a configuration and a state.
#[derive(Clone, Debug)]
pub struct Drive {
    cfg: DriveConfig,
    st: DriveState,
}

/// A latched fault can be cleared only after this many steps in a row with
/// no tripped check (2 ms at 5 kHz).
pub const CLEAR_QUIET_PERIODS: u32 = 10;

impl Drive {
    /// A drive in the idle mode, inverter off, offsets not yet calibrated.
    pub fn new(cfg: DriveConfig) -> Self {
        let mut st = DriveState::new(cfg.flux.psi_min());
        st.fw = crate::weakening::WeakeningState::rated(cfg.motor.i_sd_ref);
        st.reset_rotor_estimate(&cfg);
        Self { cfg, st }
    }

    /// Swaps in a new configuration, keeping the state (flux, angle,
    /// integrals, observer, offsets): bumpless.
    ///
    /// A structural change (the sample period, the encoder counts, the pole
    /// pairs, the current sensing) is refused unless the drive is idle or
    /// faulted, with the field named; when it is accepted, the encoder and
    /// the estimators start over (the next count is a new reference, the
    /// observer and the flux model restart from rest), and a change of the
    /// sensing needs a new offset calibration. The rotor-resistance
    /// estimate is kept unless the nominal rotor or the adaptation changes.
    pub fn reconfigure(&mut self, cfg: DriveConfig) -> Result<(), ReconfigureError> {
        if let Some(field) = self.cfg.structural_difference(&cfg) {
            if !matches!(self.st.mode, Mode::Idle | Mode::Fault) {
                return Err(ReconfigureError::Structural { field });
            }
            self.st.restart_estimators(cfg.flux.psi_min());
            if cfg.sensing != self.cfg.sensing {
                self.st.calibrated = false;
            }
        }
        let (a, b) = (&self.cfg.settings, &cfg.settings);
        let rotor_changed = a.motor.r_r != b.motor.r_r
            || a.motor.l_r != b.motor.l_r
            || a.motor.l_m != b.motor.l_m
            || a.rotor_adaptation != b.rotor_adaptation;
        self.cfg = cfg;
        if rotor_changed {
            self.st.reset_rotor_estimate(&self.cfg);
        } else {
            self.st.apply_rotor_estimate(&self.cfg);
        }
        if self.st.outer_tick >= cfg.outer_decimation {
            self.st.outer_tick = 0;
        }
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &DriveConfig {
        &self.cfg
    }

    /// The mode.
    pub fn mode(&self) -> Mode {
        self.st.mode
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.st.fault
    }

    /// True while the latched fault's cause is still present: some check
    /// tripped within the last [`CLEAR_QUIET_PERIODS`] steps.
    pub fn fault_cause_active(&self) -> bool {
        self.st.fault_cause_active
    }

    /// What the last step computed.
    pub fn telemetry(&self) -> Telemetry {
        let st = &self.st;
        let r = &st.rec;
        // A commissioning stage's voltage is stationary-frame (α, β).
        let u_dq = match st.commission {
            Some(_) => Dq::new(st.commission_v[0].alpha, st.commission_v[0].beta),
            None => st.v_applied,
        };
        Telemetry {
            mode: st.mode.code(),
            i_abc: r.i_abc,
            i_dq: r.i_dq,
            i_dq_ref: r.i_dq_ref,
            u_dq,
            u_dq_ref: r.u_dq_ref,
            u_saturated: st.v_saturated,
            u_dc: r.u_dc,
            duties: r.duties,
            psi_rd_est: st.flux.psi_rd,
            theta_s: st.flux.theta_s,
            omega_s: st.flux.omega_s,
            omega: r.omega,
            omega_est: st.obs.omega_now,
            t_l_est: st.obs.t_l,
            t_e_est: r.t_e_est,
            theta: r.theta,
            omega_ref: st.speed_ref.omega,
            theta_ref: st.pos_ref.theta,
            s_speed: st.speed_smc.s,
            s_position: r.s_position,
            s_dq: r.s_dq,
            r_r_est: st.adapt.r_r,
            // The last step's gate while the loops run; off otherwise (the
            // MRAS does not step with the inverter off).
            r_r_gate: match st.mode {
                Mode::Speed | Mode::Position => st.adapt.gate as u8,
                _ => crate::adapt::MrasGate::Off as u8,
            },
        }
    }

    /// The state (read-only).
    pub fn state(&self) -> &DriveState {
        &self.st
    }

    /// The current-sensor offsets (A) and whether they were calibrated.
    pub fn offsets(&self) -> ([f32; 3], bool) {
        (self.st.offsets, self.st.calibrated)
    }

    /// The encoder position (rad, mechanical, unwrapped from power-up).
    pub fn position(&self) -> f32 {
        self.st.pos_counts as f32 * self.cfg.rad_per_count
    }

    /// The speed reference.
    pub fn speed_reference(&self) -> SpeedReference {
        self.st.speed_ref
    }

    /// The position reference.
    pub fn position_reference(&self) -> PositionReference {
        self.st.pos_ref
    }

    /// Sets the speed reference; refused if not finite or beyond the
    /// overspeed limit.
    pub fn set_speed_reference(&mut self, r: SpeedReference) -> Result<(), CommandError> {
        if !(r.omega.is_finite() && r.omega_dot.is_finite()) {
            return Err(CommandError::NonFinite);
        }
        if math::abs(r.omega) >= self.cfg.limits.omega_max {
            return Err(CommandError::OutOfRange);
        }
        self.st.speed_ref = r;
        Ok(())
    }

    /// Sets the position reference; refused if not finite.
    pub fn set_position_reference(&mut self, r: PositionReference) -> Result<(), CommandError> {
        if !(r.theta.is_finite() && r.theta_dot.is_finite() && r.theta_ddot.is_finite()) {
            return Err(CommandError::NonFinite);
        }
        if math::abs(r.theta_dot) >= self.cfg.limits.omega_max {
            return Err(CommandError::OutOfRange);
        }
        self.st.pos_ref = r;
        Ok(())
    }

    /// Applies a command. A refused command changes nothing.
    pub fn command(&mut self, cmd: Command) -> Result<(), CommandError> {
        let rpc = self.cfg.rad_per_count;
        let st = &mut self.st;
        match cmd {
            Command::Run(target) => {
                if st.mode == Mode::Fault {
                    return Err(CommandError::Faulted);
                }
                match st.mode {
                    Mode::Idle => {
                        st.target = Some(target);
                        if st.calibrated {
                            st.enter_magnetizing();
                        } else {
                            st.enter_calibrating();
                        }
                    }
                    Mode::Calibrating | Mode::Magnetizing => st.target = Some(target),
                    Mode::Commissioning => return Err(CommandError::NotIdle),
                    Mode::Speed | Mode::Position => {
                        st.target = Some(target);
                        st.enter_control(target, rpc);
                    }
                    Mode::Fault => {}
                }
                Ok(())
            }
            Command::Stop => {
                if st.mode != Mode::Fault {
                    st.mode = Mode::Idle;
                    st.target = None;
                    st.commission = None;
                }
                Ok(())
            }
            Command::ClearFault => {
                if st.mode != Mode::Fault {
                    return Ok(());
                }
                if st.fault_cause_active {
                    return Err(CommandError::CauseActive);
                }
                if let Some(f) = st.fault
                    && matches!(
                        f.kind,
                        FaultKind::CurrentOffset(_)
                            | FaultKind::CurrentSaturation(_)
                            | FaultKind::CurrentSum
                            | FaultKind::CurrentNonFinite(_)
                    )
                {
                    // A current-sensor fault: measure the offsets again.
                    st.calibrated = false;
                }
                st.fault = None;
                st.mode = Mode::Idle;
                st.target = None;
                Ok(())
            }
            Command::Calibrate => {
                if st.mode != Mode::Idle {
                    return Err(CommandError::NotIdle);
                }
                st.target = None;
                st.enter_calibrating();
                Ok(())
            }
        }
    }

    /// Starts a commissioning stage from idle (calibrating the current
    /// offsets first if they are not): the stage drives the inverter until it
    /// finishes or stops, then the drive is idle and
    /// [`commission_outcome`](Self::commission_outcome) holds what it found
    /// or why it stopped. A protection fault ends it as in any mode.
    pub fn commission(&mut self, stage: CommissionStage) -> Result<(), CommandError> {
        let st = &mut self.st;
        match st.mode {
            Mode::Fault => return Err(CommandError::Faulted),
            Mode::Idle => {}
            _ => return Err(CommandError::NotIdle),
        }
        st.commission = Some(commissioning::CommissionRun::new(stage));
        st.commission_outcome = None;
        st.commission_v = Default::default();
        st.target = None;
        if st.calibrated {
            st.mode = Mode::Commissioning;
        } else {
            st.enter_calibrating();
        }
        Ok(())
    }

    /// The inverter did not apply the duties of the step just taken: the
    /// board held its outputs for a bootstrap charge (all low sides on) at
    /// the start of a switching run. A start in progress begins again at its
    /// first period, so that nothing integrates voltages that were never
    /// applied: magnetizing is entered again, and a commissioning stage is
    /// re-created from its plan. Other modes are left as they are (a board
    /// charges only when the inverter goes from off to on, which only the
    /// starts do). The host's boards never hold their outputs and never call
    /// it.
    pub fn restart_start(&mut self) {
        let st = &mut self.st;
        match st.mode {
            Mode::Magnetizing => st.enter_magnetizing(),
            Mode::Commissioning => {
                if let Some(run) = &st.commission {
                    st.commission = Some(run.restarted());
                    st.commission_v = Default::default();
                }
            }
            _ => {}
        }
    }

    /// The outcome of the last commissioning stage, once it has ended.
    pub fn commission_outcome(&self) -> Option<Result<CommissionDone, crate::commission::IdError>> {
        self.st.commission_outcome
    }

    /// Starts directly in `mode` in the magnetized steady state at standstill
    /// (ψ̂_rd = ψ_r* on θ_s = 0, offsets zero): the paper's initial condition,
    /// for simulation only (feature `sim`; a real drive must calibrate and
    /// magnetize). Call it after the first step, or at encoder count 0.
    /// Refused while a fault is latched.
    #[cfg(feature = "sim")]
    pub fn start_magnetized(&mut self, mode: ControlMode) -> Result<(), CommandError> {
        if self.st.mode == Mode::Fault {
            return Err(CommandError::Faulted);
        }
        let st = &mut self.st;
        st.calibrated = true;
        st.offsets = [0.0; 3];
        // Flux on the present rotor angle's frame at θ_s = 0: θ_sl = −n_p·θ.
        let theta_e = st.elec_count as f32 * self.cfg.rad_per_count;
        st.flux = FluxState {
            theta_sl: math::wrap_pi(-theta_e),
            ..FluxState::with_flux(self.cfg.motor.params.psi_r_ref, self.cfg.flux.psi_min())
        };
        st.apply_rotor_estimate(&self.cfg);
        st.i_ref = Dq::new(self.cfg.motor.i_sd_ref, 0.0);
        st.i_ref_prev = st.i_ref;
        st.fw = crate::weakening::WeakeningState::rated(self.cfg.motor.i_sd_ref);
        st.target = Some(mode);
        st.enter_control(mode, self.cfg.rad_per_count);
        Ok(())
    }

    /// Latches an externally detected fault (watchdog reset at boot, an
    /// interrupt overrun measured by the firmware). The inverter must be
    /// turned off by the caller.
    pub fn trip(&mut self, kind: FaultKind, t: Instant, value: f32, limit: f32) {
        self.st.latch(Trip::new(kind, value, limit).at(t));
    }

    /// One control period. Returns the PWM command, or the latched fault
    /// (then the inverter must be in its safe state). Never panics.
    pub fn step(&mut self, m: &Measurements) -> Result<PwmCommand, Fault> {
        let st = &mut self.st;
        match Self::stages(&self.cfg, st, m) {
            Ok(_) if st.mode == Mode::Fault => {
                // No check tripped: the cause is gone once that has held for
                // CLEAR_QUIET_PERIODS steps (an intermittent cause, such as
                // encoder noise, does not clear between bursts).
                st.fault_quiet = st.fault_quiet.saturating_add(1);
                st.fault_cause_active = st.fault_quiet < CLEAR_QUIET_PERIODS;
            }
            Ok(cmd) => return Ok(cmd),
            Err(trip) => {
                if st.mode == Mode::Fault {
                    // Still faulted, and a fault condition is present: a
                    // restart would trip again, so clearing is refused.
                    st.fault_cause_active = true;
                    st.fault_quiet = 0;
                } else {
                    st.latch(trip.at(m.now));
                }
                st.rec.duties = [0.0; 3];
            }
        }
        Err(self.reported_fault(m.now))
    }

    /// The stages of one period, in order; the first check that trips ends
    /// the period.
    #[inline]
    fn stages(
        cfg: &DriveConfig,
        st: &mut DriveState,
        m: &Measurements,
    ) -> Result<PwmCommand, Trip> {
        protection::check_timing(cfg, st, m)?;
        let sensed = protection::sense(cfg, st, m)?;
        let shaft = encoder::read(cfg, st, sensed.count)?;
        let omega = cascade::outer_loop(cfg, st, &sensed, &shaft)?;
        let fbk = cascade::feedback(cfg, st, &sensed, &shaft, omega);
        if st.mode == Mode::Commissioning {
            return commissioning::step(cfg, st, &sensed, &shaft);
        }
        if !st.mode.is_powered() {
            return cascade::inverter_off(cfg, st, &sensed, &fbk);
        }
        let (current, duties) = cascade::current_loop(cfg, st, &sensed, &fbk);
        cascade::advance(cfg, st, &fbk, &current, duties)
    }

    /// The latched fault to report (a placeholder if none is latched, which
    /// the step never leaves).
    fn reported_fault(&self, now: Instant) -> Fault {
        self.st
            .fault
            .unwrap_or(Trip::new(FaultKind::NonFiniteOutput, 0.0, 0.0).at(now))
    }
}
