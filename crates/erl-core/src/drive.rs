//! The drive: one [`Drive::step`] per PWM period, from measurements to duties
//! or a fault.
//!
//! # Design
//! Three tiers (see the crate docs): [`DriveSettings`] in physical units is
//! validated and built into a [`DriveConfig`] outside the interrupt; the
//! [`Drive`] holds a config and a [`DriveState`]; [`Drive::step`] never
//! validates, allocates or divides by a configuration value, and never panics.
//! A new config can be swapped in at any time with [`Drive::reconfigure`]
//! without touching the state (bumpless).
//!
//! # One step, in order
//! 1. Timing: the interval since the last step (missed deadline) and the age
//!    of the current sample (stale).
//! 2. Sensors: presence, finiteness, saturation, phase sum, overcurrent, the
//!    hardware break input, DC bus, temperature. Offsets are removed.
//! 3. Encoder: the increment since the last step (wrapping), impossible
//!    jumps, the rotor's electrical angle.
//! 4. Speed and load from the observer's prediction for this sample;
//!    overspeed; the outer loop, every `outer_decimation` steps: speed SMC
//!    (17)–(25) or position SMC (37)–(42) → i_sq*. It needs only the state,
//!    so it runs before the current path.
//! 5. Clarke, then Park at the flux angle θ_s of the sample instant.
//! 6. The mechanical observer advances with this sample's torque.
//! 7. The mode: idle and fault keep the inverter off; calibration averages
//!    the offsets; magnetizing, speed and position go on.
//! 8. Current SMCs (26)–(35), on the predicted current when the computation
//!    delay is compensated → v_dq*.
//! 9. Inverse Park at the angle the voltage will be applied at, SVM → duties
//!    and the realized voltage, which the state keeps.
//! 10. Flux model (5) and slip angle (7)–(8); output check.
//!
//! # Timing convention
//! With [`ComputationDelay::OnePeriod`] (a digital drive), the voltage
//! computed from the sample at t_k is applied over [t_{k+1}, t_{k+2}]; its
//! mid-period angle is θ_s(t_k) + 1.5·ω_s·T_s. With [`ComputationDelay::None`]
//! (the paper's continuous setting emulated at a small T_s) it is applied over
//! [t_k, t_{k+1}] at θ_s + 0.5·ω_s·T_s.

use crate::current::{CurrentInput, CurrentOutput, CurrentSmc, CurrentSmcSettings};
use crate::error::{ParamError, Within, positive, require};
use crate::fault::{Channel, Fault, FaultKind, FaultLimits, PHASE_OPEN_RATIO, Phase};
use crate::irfoc::{FluxModel, FluxModelSettings, FluxState};
use crate::math;
use crate::motor::{MotorModel, MotorParams};
use crate::observer::{Observer, ObserverSettings, ObserverState};
use crate::pi::{
    CurrentPi, CurrentPiSettings, CurrentPiState, SpeedPi, SpeedPiSettings, SpeedPiState,
};
use crate::position::{PositionInput, PositionSmc, PositionSmcSettings};
use crate::reaching::ReachingLawSettings;
use crate::speed::{SpeedInput, SpeedSmc, SpeedSmcSettings, SpeedSmcState};
use crate::svm::{Svm, SvmSettings};
use crate::time::Instant;
use crate::transforms::{Dq, Rotation, clarke, clarke_two_phase, inverse_park, park};

/// The computation delay between a sample and the voltage it produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ComputationDelay {
    /// The voltage is applied from the sample instant (ideal, continuous-like).
    None,
    /// The voltage is applied one period later (a real digital drive); the
    /// current is predicted over the delay and the angle advanced by 1.5 T_s.
    OnePeriod,
}

/// Where f₁ = T_L/J in (25) and (41) comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum LoadCompensation {
    /// f₁ = 0: the load is left to the switching and feedback terms.
    None,
    /// f₁ = T̂_L/J from the mechanical observer (the default).
    Observer,
    /// f₁ = T_L/J from a measured load torque (the paper's known-load setting).
    Measured,
}

/// Where the speed used by the controllers comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpeedSource {
    /// The mechanical observer on the encoder position (the default).
    Observer,
    /// A speed measurement in [`Measurements::speed`] (a tachometer, or the
    /// exact speed in the paper's ideal setting).
    Sensor,
}

/// How many phase currents are measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CurrentSensing {
    /// Three shunts: the sum check is active.
    ThreePhase,
    /// Phases a and b; c is −a − b and its reading is ignored.
    TwoPhase,
}

/// The feed-forward of the reference derivatives di*/dt in (32)–(33).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ReferenceDerivative {
    /// di*/dt = 0 in the equivalent control.
    Off,
    /// The finite difference of the references, low-pass filtered with the
    /// time constant `tau` (s, 0 for none).
    Filtered {
        /// Filter time constant (s).
        tau: f32,
    },
}

/// The speed controller.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpeedLaw {
    /// The sliding-mode controller (17)–(25).
    SlidingMode,
    /// The reference PI.
    Pi(SpeedPiSettings),
}

/// The current controllers.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CurrentLaw {
    /// The sliding-mode controllers (26)–(35).
    SlidingMode,
    /// The reference PIs with decoupling.
    Pi(CurrentPiSettings),
}

/// How the current controllers' voltage reference is limited before the
/// modulator.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum VoltageLimit {
    /// Only the modulator's angle-keeping overmodulation: d and q shrink
    /// together when the reference leaves the hexagon.
    Hexagon,
    /// First a circle of `fraction` × the linear limit V_dc/√3 with d-axis
    /// priority: v_d keeps up to the whole radius, v_q gets what is left. The
    /// flux-producing current stays controlled when the q axis asks too
    /// much (a detuned, over-excited machine at speed, a switching term
    /// at k/δ₀).
    DPriority {
        /// Radius as a fraction of the linear limit, in (0, 1.155].
        fraction: f32,
    },
}

/// The closed-loop mode the drive runs once magnetized.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ControlMode {
    /// Speed control (section 3.2).
    Speed,
    /// Position control (section 3.4).
    Position,
}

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
}

impl Mode {
    /// The integer code of the mode.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// True when the inverter is switching in this mode.
    pub const fn is_powered(self) -> bool {
        matches!(self, Self::Magnetizing | Self::Speed | Self::Position)
    }
}

/// Speed reference with its derivative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedReference {
    /// Ω* (rad/s).
    pub omega: f32,
    /// dΩ*/dt (rad/s²); 0 for steps.
    pub omega_dot: f32,
}

/// Position reference with its derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionReference {
    /// θ* (rad).
    pub theta: f32,
    /// dθ*/dt (rad/s).
    pub theta_dot: f32,
    /// d²θ*/dt² (rad/s²).
    pub theta_ddot: f32,
}

/// All settings of the drive, in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DriveSettings {
    /// What the controller believes about the motor.
    pub motor: MotorParams,
    /// Current-loop (PWM) period T_s (s).
    pub t_s: f32,
    /// The speed or position loop runs every this many current steps (≥ 1).
    pub outer_decimation: u32,
    /// Computation delay model.
    pub delay: ComputationDelay,
    /// Which speed controller runs (the SMC, or the reference PI).
    pub speed_law: SpeedLaw,
    /// Which current controllers run.
    pub current_law: CurrentLaw,
    /// Speed controller.
    pub speed: SpeedSmcSettings,
    /// Position controller.
    pub position: PositionSmcSettings,
    /// Current controllers in speed mode and while magnetizing.
    pub current_speed: CurrentSmcSettings,
    /// Current controllers in position mode.
    pub current_position: CurrentSmcSettings,
    /// di*/dt feed-forward in the equivalent control.
    pub reference_derivative: ReferenceDerivative,
    /// Mechanical observer.
    pub observer: ObserverSettings,
    /// Source of f₁.
    pub load: LoadCompensation,
    /// Source of the speed.
    pub speed_source: SpeedSource,
    /// Rotor-flux model.
    pub flux: FluxModelSettings,
    /// Modulator.
    pub svm: SvmSettings,
    /// Voltage limit before the modulator.
    pub voltage_limit: VoltageLimit,
    /// Encoder counts per mechanical revolution (lines × 4 for quadrature).
    pub encoder_counts_per_rev: u32,
    /// Current sensing.
    pub sensing: CurrentSensing,
    /// Fault thresholds.
    pub limits: FaultLimits,
    /// Samples averaged for the current offsets (PWM off).
    pub calibration_samples: u32,
    /// Magnetizing ends when ψ̂_rd reaches this fraction of ψ_r* (0, 1).
    pub magnetized_fraction: f32,
}

impl DriveSettings {
    /// The paper's controllers (section 4) as a digital drive at `t_s`
    /// (5 kHz: 200 µs) with one-period delay, the load observer, a 10 000-count
    /// encoder and three shunts.
    pub const fn paper(t_s: f32) -> Self {
        Self {
            motor: MotorParams::PAPER,
            t_s,
            outer_decimation: 1,
            delay: ComputationDelay::OnePeriod,
            speed_law: SpeedLaw::SlidingMode,
            current_law: CurrentLaw::SlidingMode,
            speed: SpeedSmcSettings::PAPER,
            position: PositionSmcSettings::PAPER,
            current_speed: CurrentSmcSettings::PAPER_SPEED,
            current_position: CurrentSmcSettings::PAPER_POSITION,
            reference_derivative: ReferenceDerivative::Off,
            observer: ObserverSettings { bandwidth: 400.0 },
            load: LoadCompensation::Observer,
            speed_source: SpeedSource::Observer,
            flux: FluxModelSettings { psi_min: 0.05 },
            svm: SvmSettings {
                duty_min: 0.0,
                duty_max: 1.0,
            },
            voltage_limit: VoltageLimit::DPriority { fraction: 1.0 },
            encoder_counts_per_rev: 10_000,
            sensing: CurrentSensing::ThreePhase,
            limits: FaultLimits::PAPER,
            calibration_samples: 1024,
            magnetized_fraction: 0.98,
        }
    }

    /// The drive that ships: the paper's motor and controllers retuned for a
    /// sampled current loop at `t_s` with one period of computation delay
    /// (the firmware's default, host-sim's `speed-steps`, the benches).
    ///
    /// Against [`DriveSettings::paper`]: k_Ω = −1000 1/s (−5000 doubles the
    /// torque ripple at 5 kHz); boundary layers (36) ε = 1 rad/s (speed),
    /// 5 rad/s (position), 1.5/4 A (d/q in speed mode) and 3/3 A (position
    /// mode); the current loops' α = 0.05 1/A², which moves the ERL's
    /// transition from k/δ₀ to k to |S| = 2–6 A, beyond the 3.2 A that one
    /// full-voltage period moves the current; k_id = 150 V (the paper's
    /// 30 V is below the d-axis disturbance of a detuned flux).
    pub const fn digital(t_s: f32) -> Self {
        const fn current(k: f32, epsilon: f32) -> ReachingLawSettings {
            ReachingLawSettings::erl(k, 0.01, 0.05, 2).with_boundary_layer(epsilon)
        }
        let paper = Self::paper(t_s);
        Self {
            speed: SpeedSmcSettings {
                k_omega: -1000.0,
                reaching: paper.speed.reaching.with_boundary_layer(1.0),
                ..paper.speed
            },
            position: PositionSmcSettings {
                reaching: paper.position.reaching.with_boundary_layer(5.0),
                ..paper.position
            },
            current_speed: CurrentSmcSettings {
                reaching_d: current(150.0, 1.5),
                reaching_q: current(250.0, 4.0),
            },
            current_position: CurrentSmcSettings {
                reaching_d: current(150.0, 3.0),
                reaching_q: current(150.0, 3.0),
            },
            ..paper
        }
    }

    /// Validates everything and builds the runtime configuration. The error
    /// names the parameter by its path, e.g. `speed.reaching.delta0`.
    pub fn try_build(&self) -> Result<DriveConfig, ParamError> {
        let t_s = require(
            "t_s",
            self.t_s,
            self.t_s >= 1.0e-6 && self.t_s <= 0.01,
            "in [1e-6, 0.01] s",
        )?;
        if self.outer_decimation == 0 || self.outer_decimation > 1000 {
            return Err(ParamError::new(
                "outer_decimation",
                self.outer_decimation as f32,
                "an integer in 1..=1000",
            ));
        }
        let motor = self.motor.try_build().within("motor")?;
        let t_outer = t_s * self.outer_decimation as f32;
        let speed = self.speed.try_build(&motor, t_outer).within("speed")?;
        let position = self.position.try_build(&motor).within("position")?;
        let speed_pi = match self.speed_law {
            SpeedLaw::SlidingMode => None,
            SpeedLaw::Pi(p) => Some(p.try_build(&motor, t_outer).within("speed_pi")?),
        };
        let current_pi = match self.current_law {
            CurrentLaw::SlidingMode => None,
            CurrentLaw::Pi(p) => Some(p.try_build(&motor, t_s).within("current_pi")?),
        };
        let current_speed = self
            .current_speed
            .try_build(&motor)
            .within("current_speed")?;
        let current_position = self
            .current_position
            .try_build(&motor)
            .within("current_position")?;
        let ref_dot = match self.reference_derivative {
            ReferenceDerivative::Off => None,
            ReferenceDerivative::Filtered { tau } => {
                let tau = require("tau", tau, tau >= 0.0, "finite and >= 0 s")
                    .within("reference_derivative")?;
                Some(t_s / (tau + t_s))
            }
        };
        let observer = self.observer.try_build(&motor, t_s).within("observer")?;
        let flux = self.flux.try_build(&motor, t_s).within("flux")?;
        let svm = self.svm.try_build().within("svm")?;
        let v_limit_per_u_dc = match self.voltage_limit {
            VoltageLimit::Hexagon => None,
            VoltageLimit::DPriority { fraction } => {
                let f = require(
                    "fraction",
                    fraction,
                    fraction > 0.0 && fraction <= 1.155,
                    "in (0, 1.155]",
                )
                .within("voltage_limit")?;
                Some(f * svm.linear_limit(1.0))
            }
        };
        let cpr = self.encoder_counts_per_rev;
        if !(4..=(1 << 30)).contains(&cpr) {
            return Err(ParamError::new(
                "encoder_counts_per_rev",
                cpr as f32,
                "an integer in 4..=2^30",
            ));
        }
        let limits = validate_limits(&self.limits).within("limits")?;
        if self.calibration_samples == 0 || self.calibration_samples > 1 << 20 {
            return Err(ParamError::new(
                "calibration_samples",
                self.calibration_samples as f32,
                "an integer in 1..=2^20",
            ));
        }
        let magnetized_fraction = require(
            "magnetized_fraction",
            self.magnetized_fraction,
            self.magnetized_fraction > 0.0 && self.magnetized_fraction < 1.0,
            "in (0, 1)",
        )?;
        let rad_per_count = math::TAU / cpr as f32;
        // An increment beyond twice the overspeed limit in one period is
        // physically impossible; at least 2 counts for coarse encoders.
        let jump = 2.0 * limits.omega_max * t_s / rad_per_count;
        let max_counts_per_step = if jump < 2.0 { 2 } else { jump as i32 };
        // The electrical counter advances by n_p·Δ per step and is wrapped
        // once: that needs n_p·Δ_max < counts per revolution.
        if (self.motor.n_p as i64) * (max_counts_per_step as i64) >= cpr as i64 {
            return Err(ParamError::new(
                "encoder_counts_per_rev",
                cpr as f32,
                "above n_p * 2 * omega_max * t_s / (2 pi / counts): too coarse for the speed limit",
            ));
        }
        Ok(DriveConfig {
            settings: *self,
            motor,
            t_s,
            t_s_ns: (t_s as f64 * 1e9 + 0.5) as u64,
            outer_decimation: self.outer_decimation,
            speed,
            position,
            speed_pi,
            current_pi,
            current_speed,
            current_position,
            ref_dot_alpha: ref_dot.unwrap_or(0.0),
            ref_dot_on: ref_dot.is_some(),
            inv_t_s: 1.0 / t_s,
            observer,
            flux,
            svm,
            v_limit_per_u_dc: v_limit_per_u_dc.unwrap_or(0.0),
            d_priority: v_limit_per_u_dc.is_some(),
            predict: self.delay == ComputationDelay::OnePeriod,
            advance: match self.delay {
                ComputationDelay::None => 0.5 * t_s,
                ComputationDelay::OnePeriod => 1.5 * t_s,
            },
            load: self.load,
            speed_source: self.speed_source,
            rad_per_count,
            max_counts_per_step,
            cpr: cpr as i32,
            n_p: self.motor.n_p as i32,
            sensing: self.sensing,
            limits,
            sample_age_max_ns: (limits.sample_age_max as f64 * t_s as f64 * 1e9 + 0.5) as u64,
            step_interval_max_ns: (limits.step_interval_max as f64 * t_s as f64 * 1e9 + 0.5) as u64,
            phase_open_periods_max: (0.25 / t_s) as u32,
            calibration_samples: self.calibration_samples,
            inv_calibration_samples: 1.0 / self.calibration_samples as f32,
            psi_ready: magnetized_fraction * motor.params.psi_r_ref,
        })
    }
}

fn validate_limits(l: &FaultLimits) -> Result<FaultLimits, ParamError> {
    positive("i_phase_max", l.i_phase_max)?;
    require(
        "i_sense_full_scale",
        l.i_sense_full_scale,
        l.i_sense_full_scale > l.i_phase_max,
        "above i_phase_max",
    )?;
    positive("i_sum_max", l.i_sum_max)?;
    positive("i_offset_max", l.i_offset_max)?;
    positive("u_dc_max", l.u_dc_max)?;
    require(
        "u_dc_min",
        l.u_dc_min,
        l.u_dc_min > 0.0 && l.u_dc_min < l.u_dc_max,
        "in (0, u_dc_max)",
    )?;
    positive("omega_max", l.omega_max)?;
    positive("encoder_timeout", l.encoder_timeout)?;
    require(
        "sample_age_max",
        l.sample_age_max,
        l.sample_age_max > 0.0 && l.sample_age_max < 1.0,
        "in (0, 1) sample periods",
    )?;
    require(
        "step_interval_max",
        l.step_interval_max,
        l.step_interval_max > 1.0 && l.step_interval_max <= 10.0,
        "in (1, 10] sample periods",
    )?;
    positive("temperature_max", l.temperature_max)?;
    positive("magnetizing_timeout", l.magnetizing_timeout)?;
    require(
        "phase_open_current",
        l.phase_open_current,
        l.phase_open_current > 0.0 && l.phase_open_current < l.i_phase_max,
        "in (0, i_phase_max)",
    )?;
    Ok(*l)
}

/// A validated drive configuration: every controller built, every constant
/// precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveConfig {
    settings: DriveSettings,
    motor: MotorModel,
    t_s: f32,
    t_s_ns: u64,
    outer_decimation: u32,
    speed: SpeedSmc,
    position: PositionSmc,
    speed_pi: Option<SpeedPi>,
    current_pi: Option<CurrentPi>,
    current_speed: CurrentSmc,
    current_position: CurrentSmc,
    ref_dot_alpha: f32,
    ref_dot_on: bool,
    inv_t_s: f32,
    observer: Observer,
    flux: FluxModel,
    svm: Svm,
    /// Radius of the d-priority circle per volt of bus (0: off).
    v_limit_per_u_dc: f32,
    d_priority: bool,
    predict: bool,
    advance: f32,
    load: LoadCompensation,
    speed_source: SpeedSource,
    rad_per_count: f32,
    max_counts_per_step: i32,
    /// Encoder counts per revolution, and per electrical revolution × n_p.
    cpr: i32,
    n_p: i32,
    sensing: CurrentSensing,
    limits: FaultLimits,
    sample_age_max_ns: u64,
    step_interval_max_ns: u64,
    /// The open-phase detector gives up on a revolution after this many
    /// periods (0.25 s: the frame turns too slowly for a verdict).
    phase_open_periods_max: u32,
    calibration_samples: u32,
    inv_calibration_samples: f32,
    psi_ready: f32,
}

impl DriveConfig {
    /// The settings this configuration was built from.
    pub fn settings(&self) -> &DriveSettings {
        &self.settings
    }

    /// The controller's motor model.
    pub fn motor(&self) -> &MotorModel {
        &self.motor
    }

    /// Sample period (s).
    pub fn t_s(&self) -> f32 {
        self.t_s
    }

    /// Sample period (ns), rounded.
    pub fn t_s_ns(&self) -> u64 {
        self.t_s_ns
    }

    /// Radians per encoder count.
    pub fn rad_per_count(&self) -> f32 {
        self.rad_per_count
    }

    /// The built speed controller.
    pub fn speed(&self) -> &SpeedSmc {
        &self.speed
    }

    /// The built position controller.
    pub fn position(&self) -> &PositionSmc {
        &self.position
    }

    /// The built current controllers of speed mode and magnetizing.
    pub fn current_speed(&self) -> &CurrentSmc {
        &self.current_speed
    }

    /// The built current controllers of position mode.
    pub fn current_position(&self) -> &CurrentSmc {
        &self.current_position
    }

    /// The modulator.
    pub fn svm(&self) -> &Svm {
        &self.svm
    }
}

/// One period's measurements, as the hardware delivers them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    /// When this step runs.
    pub now: Instant,
    /// Phase currents a, b, c (A), sensor offsets *not* removed; `None` if
    /// the conversion did not complete.
    pub i_abc: Option<[f32; 3]>,
    /// When the currents were sampled.
    pub i_sampled_at: Instant,
    /// DC-bus voltage (V).
    pub u_dc: Option<f32>,
    /// Encoder counter, free-running and wrapping.
    pub encoder_count: Option<u32>,
    /// Measured mechanical speed (rad/s), used with [`SpeedSource::Sensor`].
    pub speed: Option<f32>,
    /// Measured load torque (N·m), used with [`LoadCompensation::Measured`].
    pub load_torque: Option<f32>,
    /// Power-stage temperature (°C), if the board has a sensor.
    pub temperature: Option<f32>,
    /// The hardware overcurrent (break) input is active.
    pub hardware_fault: bool,
}

/// What the inverter must do for the next period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PwmCommand {
    /// All switches off (the safe state).
    Off,
    /// Switch with these upper-switch duties of legs a, b, c, in [0, 1].
    On([f32; 3]),
}

/// Everything the step computed, for telemetry and plots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// Mode code ([`Mode::code`]).
    pub mode: u8,
    /// Phase currents with offsets removed (A).
    pub i_abc: [f32; 3],
    /// Stator current in the controller's frame (A).
    pub i_dq: Dq,
    /// Current references (A).
    pub i_dq_ref: Dq,
    /// Realized stator voltage in the controller's frame (V).
    pub u_dq: Dq,
    /// Voltage reference before the modulator's limit (V).
    pub u_dq_ref: Dq,
    /// The modulator limited the voltage.
    pub u_saturated: bool,
    /// DC-bus voltage (V).
    pub u_dc: f32,
    /// Duties a, b, c (0 when off).
    pub duties: [f32; 3],
    /// Estimated rotor flux ψ̂_rd (Wb).
    pub psi_rd_est: f32,
    /// Flux angle θ_s at the sample (rad).
    pub theta_s: f32,
    /// Frame speed ω_s (rad/s, electrical).
    pub omega_s: f32,
    /// Speed the controllers used (rad/s).
    pub omega: f32,
    /// Observer speed Ω̂ (rad/s).
    pub omega_est: f32,
    /// Observer load torque T̂_L (N·m).
    pub t_l_est: f32,
    /// Electromagnetic torque estimate K_t(ψ̂) i_sq (N·m).
    pub t_e_est: f32,
    /// Encoder position (rad, mechanical, unwrapped).
    pub theta: f32,
    /// Speed reference (rad/s).
    pub omega_ref: f32,
    /// Position reference (rad).
    pub theta_ref: f32,
    /// S_Ω (rad/s).
    pub s_speed: f32,
    /// S_θ (rad/s).
    pub s_position: f32,
    /// S_d, S_q (A).
    pub s_dq: Dq,
}

/// Step-local values kept for telemetry (the rest is read from the state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct StepRecord {
    i_abc: [f32; 3],
    i_dq: Dq,
    i_dq_ref: Dq,
    u_dq_ref: Dq,
    u_dc: f32,
    duties: [f32; 3],
    omega: f32,
    t_e_est: f32,
    theta: f32,
    s_position: f32,
    s_dq: Dq,
}

/// The open-phase detector's accumulators over one electrical revolution of
/// the current vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct PhaseOpenState {
    /// Peak |i| of each phase (A).
    peak: [f32; 3],
    /// Electrical angle the flux frame has turned (rad).
    angle: f32,
    /// Periods accumulated.
    periods: u32,
}

/// The drive's state; SI units throughout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveState {
    mode: Mode,
    /// The mode to enter after calibration and magnetizing.
    target: Option<ControlMode>,
    fault: Option<Fault>,
    fault_cause_active: bool,
    /// Steps in a row without a tripped check while faulted.
    fault_quiet: u32,
    primed: bool,
    last_now: Instant,
    last_count: u32,
    pos_counts: i64,
    /// n_p·counts modulo counts per revolution: the rotor's electrical angle.
    elec_count: i32,
    offsets: [f32; 3],
    calibrated: bool,
    cal_sum: [f32; 3],
    cal_n: u32,
    flux: FluxState,
    obs: ObserverState,
    speed_smc: SpeedSmcState,
    speed_pi: SpeedPiState,
    current_pi: CurrentPiState,
    outer_tick: u32,
    i_ref: Dq,
    i_ref_prev: Dq,
    i_ref_dot: Dq,
    outer_limited: bool,
    v_applied: Dq,
    v_saturated: bool,
    magnetizing_time: f32,
    encoder_still_time: f32,
    phase_open: PhaseOpenState,
    speed_ref: SpeedReference,
    pos_ref: PositionReference,
    rec: StepRecord,
}

impl Default for DriveState {
    fn default() -> Self {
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
            flux: FluxState::with_flux(0.0, 0.05),
            obs: ObserverState::default(),
            speed_smc: SpeedSmcState::default(),
            speed_pi: SpeedPiState::default(),
            current_pi: CurrentPiState::default(),
            outer_tick: 0,
            i_ref: Dq::default(),
            i_ref_prev: Dq::default(),
            i_ref_dot: Dq::default(),
            outer_limited: false,
            v_applied: Dq::default(),
            v_saturated: false,
            magnetizing_time: 0.0,
            encoder_still_time: 0.0,
            phase_open: PhaseOpenState::default(),
            speed_ref: SpeedReference::default(),
            pos_ref: PositionReference::default(),
            rec: StepRecord::default(),
        }
    }
}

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

/// A fault detected by a check: kind, value, limit.
type Trip = (FaultKind, f32, f32);

/// A latched fault can be cleared only after this many steps in a row with
/// no tripped check (2 ms at 5 kHz).
pub const CLEAR_QUIET_PERIODS: u32 = 10;

/// Limits `v` to the circle of radius `v_max` with d-axis priority; returns
/// the limited voltage and whether it was limited. NaN passes through.
#[inline(always)]
fn limit_d_priority(v: Dq, v_max: f32) -> (Dq, bool) {
    let v_max2 = v_max * v_max;
    if v.d * v.d + v.q * v.q <= v_max2 {
        return (v, false);
    }
    let d = math::clamp_sym(v.d, v_max);
    let q_max = math::sqrt(math::max(v_max2 - d * d, 0.0));
    (Dq::new(d, math::clamp_sym(v.q, q_max)), true)
}

impl Drive {
    /// A drive in the idle mode, inverter off, offsets not yet calibrated.
    pub fn new(cfg: DriveConfig) -> Self {
        let st = DriveState {
            flux: FluxState::with_flux(0.0, cfg.flux.psi_min()),
            ..DriveState::default()
        };
        Self { cfg, st }
    }

    /// Swaps in a new configuration, keeping the state (flux, angle,
    /// integrals, observer, offsets): bumpless.
    pub fn reconfigure(&mut self, cfg: DriveConfig) {
        self.cfg = cfg;
        if self.st.outer_tick >= cfg.outer_decimation {
            self.st.outer_tick = 0;
        }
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
        Telemetry {
            mode: st.mode.code(),
            i_abc: r.i_abc,
            i_dq: r.i_dq,
            i_dq_ref: r.i_dq_ref,
            u_dq: st.v_applied,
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
                            Self::enter_magnetizing(st);
                        } else {
                            Self::enter_calibrating(st);
                        }
                    }
                    Mode::Calibrating | Mode::Magnetizing => st.target = Some(target),
                    Mode::Speed | Mode::Position => {
                        st.target = Some(target);
                        Self::enter_control(st, target, rpc);
                    }
                    Mode::Fault => {}
                }
                Ok(())
            }
            Command::Stop => {
                if st.mode != Mode::Fault {
                    st.mode = Mode::Idle;
                    st.target = None;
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
                Self::enter_calibrating(st);
                Ok(())
            }
        }
    }

    /// Starts directly in `mode` in the magnetized steady state at standstill
    /// (ψ̂_rd = ψ_r* on θ_s = 0, offsets zero): the paper's initial condition,
    /// for simulation. Call it after the first step, or at encoder count 0.
    /// Refused while a fault is latched.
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
        st.i_ref = Dq::new(self.cfg.motor.i_sd_ref, 0.0);
        st.i_ref_prev = st.i_ref;
        st.target = Some(mode);
        Self::enter_control(st, mode, self.cfg.rad_per_count);
        Ok(())
    }

    /// Latches an externally detected fault (watchdog reset at boot, an
    /// interrupt overrun measured by the firmware). The inverter must be
    /// turned off by the caller.
    pub fn trip(&mut self, kind: FaultKind, t: Instant, value: f32, limit: f32) {
        Self::latch(
            &mut self.st,
            Fault {
                kind,
                t,
                value,
                limit,
            },
        );
    }

    fn enter_calibrating(st: &mut DriveState) {
        st.mode = Mode::Calibrating;
        st.cal_sum = [0.0; 3];
        st.cal_n = 0;
    }

    fn enter_magnetizing(st: &mut DriveState) {
        st.mode = Mode::Magnetizing;
        st.current_pi = CurrentPiState::default();
        st.magnetizing_time = 0.0;
        st.v_applied = Dq::default();
        st.i_ref_prev = Dq::new(0.0, 0.0);
        st.i_ref_dot = Dq::default();
    }

    /// Enters closed-loop control. Bumpless: position control starts by
    /// holding the present position; speed control entered from position
    /// control starts at the present speed. The speed integral starts at 0,
    /// so S_Ω starts at e_Ω as in (17).
    fn enter_control(st: &mut DriveState, mode: ControlMode, rad_per_count: f32) {
        st.speed_smc = SpeedSmcState::default();
        st.speed_pi = SpeedPiState::default();
        st.outer_tick = 0;
        st.encoder_still_time = 0.0;
        match mode {
            ControlMode::Speed => {
                if st.mode == Mode::Position {
                    st.speed_ref = SpeedReference {
                        omega: st.rec.omega,
                        omega_dot: 0.0,
                    };
                }
                st.mode = Mode::Speed;
            }
            ControlMode::Position => {
                if st.mode != Mode::Position {
                    st.pos_ref = PositionReference {
                        theta: st.pos_counts as f32 * rad_per_count,
                        theta_dot: 0.0,
                        theta_ddot: 0.0,
                    };
                }
                st.mode = Mode::Position;
            }
        }
    }

    fn latch(st: &mut DriveState, fault: Fault) {
        if st.mode != Mode::Fault {
            st.fault = Some(fault);
            st.mode = Mode::Fault;
            st.target = None;
        }
        st.fault_cause_active = true;
        st.fault_quiet = 0;
    }

    /// One control period. Returns the PWM command, or the latched fault
    /// (then the inverter must be in its safe state). Never panics.
    pub fn step(&mut self, m: &Measurements) -> Result<PwmCommand, Fault> {
        match self.step_inner(m) {
            Ok(cmd) => {
                if self.st.mode == Mode::Fault {
                    // No check tripped: the cause is gone once that has held
                    // for CLEAR_QUIET_PERIODS steps (an intermittent cause,
                    // such as encoder noise, does not clear between bursts).
                    let st = &mut self.st;
                    st.fault_quiet = st.fault_quiet.saturating_add(1);
                    st.fault_cause_active = st.fault_quiet < CLEAR_QUIET_PERIODS;
                    return Err(self.latched_or(m.now));
                }
                Ok(cmd)
            }
            Err((kind, value, limit)) => {
                let fault = Fault {
                    kind,
                    t: m.now,
                    value,
                    limit,
                };
                if self.st.mode == Mode::Fault {
                    // Still faulted, and a fault condition is present: a
                    // restart would trip again, so clearing is refused.
                    self.st.fault_cause_active = true;
                    self.st.fault_quiet = 0;
                } else {
                    Self::latch(&mut self.st, fault);
                }
                self.st.rec.duties = [0.0; 3];
                Err(self.latched_or(m.now))
            }
        }
    }

    /// The open phase of one revolution's peaks, if any: the weakest phase
    /// below [`PHASE_OPEN_RATIO`] of the strongest, which reached `i_min`.
    #[cold]
    fn phase_open_verdict(peak: [f32; 3], i_min: f32) -> Option<Trip> {
        let top = math::max(math::max(peak[0], peak[1]), peak[2]);
        if !(top >= i_min) {
            return None;
        }
        let (mut k, mut low) = (0, peak[0]);
        for (j, &p) in peak.iter().enumerate().skip(1) {
            if p < low {
                (k, low) = (j, p);
            }
        }
        let limit = PHASE_OPEN_RATIO * top;
        (low < limit).then_some((FaultKind::PhaseOpen(Phase::from_index(k)), low, limit))
    }

    fn latched_or(&self, now: Instant) -> Fault {
        self.st.fault.unwrap_or(Fault {
            kind: FaultKind::NonFiniteOutput,
            t: now,
            value: 0.0,
            limit: 0.0,
        })
    }

    #[inline]
    fn step_inner(&mut self, m: &Measurements) -> Result<PwmCommand, Trip> {
        let cfg = &self.cfg;
        let st = &mut self.st;
        let lim = &cfg.limits;

        // 1. Timing.
        if st.primed {
            let dt = m.now.nanos_since(st.last_now);
            if dt > cfg.step_interval_max_ns {
                st.last_now = m.now;
                return Err((
                    FaultKind::DeadlineMissed,
                    dt as f32 * 1e-9,
                    cfg.step_interval_max_ns as f32 * 1e-9,
                ));
            }
        }
        st.last_now = m.now;

        // 2. Sensors.
        if m.hardware_fault {
            return Err((FaultKind::HardwareOvercurrent, 1.0, 0.0));
        }
        let Some(raw) = m.i_abc else {
            return Err((FaultKind::MeasurementMissing(Channel::Currents), 0.0, 0.0));
        };
        let age = m.now.nanos_since(m.i_sampled_at);
        if age > cfg.sample_age_max_ns {
            return Err((
                FaultKind::MeasurementStale(Channel::Currents),
                age as f32 * 1e-9,
                cfg.sample_age_max_ns as f32 * 1e-9,
            ));
        }
        // One comparison each for the common case; the cold paths name the
        // phase. NaN fails every comparison, and a NaN or ±∞ reading makes
        // the sum NaN or ±∞.
        let three = cfg.sensing == CurrentSensing::ThreePhase;
        let [ra, rb, rc] = raw;
        let rc_sensed = if three { rc } else { 0.0 };
        let raw_max = math::max(
            math::max(math::abs(ra), math::abs(rb)),
            math::abs(rc_sensed),
        );
        let raw_sum = ra + rb + rc_sensed;
        if raw_max >= lim.i_sense_full_scale || raw_sum.is_nan() {
            return Err(Self::classify_raw(raw, three, lim.i_sense_full_scale));
        }
        let [oa, ob, oc] = st.offsets;
        let (ia, ib) = (ra - oa, rb - ob);
        let ic = if three {
            let ic = rc - oc;
            let sum = ia + ib + ic;
            if math::abs(sum) > lim.i_sum_max {
                return Err((FaultKind::CurrentSum, sum, lim.i_sum_max));
            }
            ic
        } else {
            -ia - ib
        };
        let i_abc = [ia, ib, ic];
        let (aa, ab, ac) = (math::abs(ia), math::abs(ib), math::abs(ic));
        let i_max = math::max(math::max(aa, ab), ac);
        if i_max > lim.i_phase_max {
            return Err(Self::classify_overcurrent(i_abc, lim.i_phase_max));
        }
        // Open phase: over one electrical revolution of the frame every
        // connected phase reaches the current vector's magnitude; one that
        // stays near zero while the others carry current is disconnected
        // (the phase sum cannot see it: the open phase reads zero, and the
        // other two carry opposite currents).
        if st.mode.is_powered() {
            let po = &mut st.phase_open;
            po.peak = [
                math::max(po.peak[0], aa),
                math::max(po.peak[1], ab),
                math::max(po.peak[2], ac),
            ];
            po.angle += math::abs(st.flux.omega_s) * cfg.t_s;
            po.periods += 1;
            if po.angle >= core::f32::consts::TAU {
                if let Some(trip) = Self::phase_open_verdict(po.peak, lim.phase_open_current) {
                    return Err(trip);
                }
                *po = PhaseOpenState::default();
            } else if po.periods > cfg.phase_open_periods_max {
                *po = PhaseOpenState::default();
            }
        } else {
            st.phase_open = PhaseOpenState::default();
        }
        let Some(u_dc) = m.u_dc else {
            return Err((FaultKind::MeasurementMissing(Channel::DcBus), 0.0, 0.0));
        };
        if !(u_dc <= lim.u_dc_max && u_dc > -lim.u_dc_max) {
            return Err(if u_dc.is_finite() {
                (FaultKind::DcOvervoltage, u_dc, lim.u_dc_max)
            } else {
                (FaultKind::MeasurementNonFinite(Channel::DcBus), u_dc, 0.0)
            });
        }
        if st.mode.is_powered() && u_dc < lim.u_dc_min {
            return Err((FaultKind::DcUndervoltage, u_dc, lim.u_dc_min));
        }
        if let Some(temp) = m.temperature
            && !(temp <= lim.temperature_max)
        {
            return Err((FaultKind::OverTemperature, temp, lim.temperature_max));
        }
        let Some(count) = m.encoder_count else {
            return Err((FaultKind::MeasurementMissing(Channel::Encoder), 0.0, 0.0));
        };
        let speed_meas = match cfg.speed_source {
            SpeedSource::Observer => None,
            SpeedSource::Sensor => match m.speed {
                None => return Err((FaultKind::MeasurementMissing(Channel::Speed), 0.0, 0.0)),
                Some(w) if !w.is_finite() => {
                    return Err((FaultKind::MeasurementNonFinite(Channel::Speed), w, 0.0));
                }
                Some(w) => Some(w),
            },
        };
        let t_l_meas = match cfg.load {
            LoadCompensation::Measured => match m.load_torque {
                None => return Err((FaultKind::MeasurementMissing(Channel::LoadTorque), 0.0, 0.0)),
                Some(t) if !t.is_finite() => {
                    return Err((FaultKind::MeasurementNonFinite(Channel::LoadTorque), t, 0.0));
                }
                Some(t) => t,
            },
            _ => 0.0,
        };

        // 3. Encoder increment.
        let d_count = if st.primed {
            count.wrapping_sub(st.last_count) as i32
        } else {
            0
        };
        st.last_count = count;
        st.primed = true;
        // |Δ| > max as one unsigned comparison.
        if (d_count.wrapping_add(cfg.max_counts_per_step) as u32)
            > 2 * cfg.max_counts_per_step as u32
        {
            return Err((
                FaultKind::EncoderJump,
                d_count as f32,
                cfg.max_counts_per_step as f32,
            ));
        }
        st.pos_counts = st.pos_counts.wrapping_add(d_count as i64);
        // i64 → f32 is a library call on the Cortex-M (≈40 instructions);
        // within ±2³¹ counts (214 000 revolutions at 10 000 counts) the
        // count converts from i32 in one instruction, to the same value.
        let pos = st.pos_counts;
        let theta = if pos as i32 as i64 == pos {
            pos as i32 as f32
        } else {
            pos as f32
        } * cfg.rad_per_count;
        // |n_p·Δ| < cpr (checked at build): one wrap in either direction.
        let mut e = st.elec_count + cfg.n_p * d_count;
        if e >= cfg.cpr {
            e -= cfg.cpr;
        } else if e < 0 {
            e += cfg.cpr;
        }
        st.elec_count = e;
        cfg.flux
            .update_angle(&mut st.flux, e as f32 * cfg.rad_per_count);

        // 4. Speed and load from the state (the observer's prediction for this
        //    sample), then the outer loop. Both need only the state and the
        //    encoder, so they come before the current path: on an
        //    out-of-order host core the long ERL chain of the outer loop then
        //    overlaps the sensor and transform work.
        let omega = speed_meas.unwrap_or(st.obs.omega);
        if !(math::abs(omega) <= lim.omega_max) {
            // Keep the estimate tracking the shaft (without torque: the
            // inverter is off, or about to be), or it would stay above the
            // limit and the fault could never clear. (Found by the
            // overhauling-load case of `host-sim faults`.)
            cfg.observer
                .step(&mut st.obs, d_count as f32 * cfg.rad_per_count, 0.0);
            return Err((FaultKind::Overspeed, omega, lim.omega_max));
        }
        let f1 = match cfg.load {
            LoadCompensation::None => 0.0,
            LoadCompensation::Observer => cfg.observer.f1(&st.obs),
            LoadCompensation::Measured => t_l_meas / cfg.motor.params.j,
        };
        let i_sd_ref = cfg.motor.i_sd_ref;
        match st.mode {
            Mode::Magnetizing => {
                st.i_ref = Dq::new(i_sd_ref, 0.0);
                st.magnetizing_time += cfg.t_s;
                if st.magnetizing_time > lim.magnetizing_timeout {
                    return Err((FaultKind::MagnetizingTimeout, st.flux.psi_rd, cfg.psi_ready));
                }
            }
            Mode::Speed | Mode::Position => {
                if st.outer_tick == 0 {
                    let (i_sq_ref, limited) = if st.mode == Mode::Speed {
                        let x = SpeedInput {
                            omega,
                            omega_ref: st.speed_ref.omega,
                            omega_ref_dot: st.speed_ref.omega_dot,
                            f1,
                        };
                        if let Some(pi) = &cfg.speed_pi {
                            let i = pi.step(&mut st.speed_pi, omega, x.omega_ref, f1);
                            (i, st.speed_pi.limited)
                        } else {
                            let i = cfg.speed.step(&mut st.speed_smc, &x, st.v_saturated);
                            (i, st.speed_smc.limited)
                        }
                    } else {
                        let out = cfg.position.step(&PositionInput {
                            theta,
                            omega,
                            theta_ref: st.pos_ref.theta,
                            theta_ref_dot: st.pos_ref.theta_dot,
                            theta_ref_ddot: st.pos_ref.theta_ddot,
                            f1,
                        });
                        st.rec.s_position = out.s;
                        (out.i_sq_ref, out.limited)
                    };
                    st.i_ref = Dq::new(i_sd_ref, i_sq_ref);
                    st.outer_limited = limited;
                }
                st.outer_tick += 1;
                if st.outer_tick >= cfg.outer_decimation {
                    st.outer_tick = 0;
                }
                // Encoder plausibility: torque at its limit and no counts.
                if st.outer_limited && d_count == 0 {
                    st.encoder_still_time += cfg.t_s;
                    if st.encoder_still_time > lim.encoder_timeout {
                        return Err((
                            FaultKind::EncoderNoCounts,
                            st.encoder_still_time,
                            lim.encoder_timeout,
                        ));
                    }
                } else {
                    st.encoder_still_time = 0.0;
                }
            }
            _ => {}
        }

        // 5. Transforms at the flux angle of the sample instant.
        let i_ab = match cfg.sensing {
            CurrentSensing::ThreePhase => clarke(crate::transforms::Abc::from_array(i_abc)),
            CurrentSensing::TwoPhase => clarke_two_phase(i_abc[0], i_abc[1]),
        };
        let rot = Rotation::from_angle(st.flux.theta_s);
        let i_dq = park(i_ab, rot);

        // 6. The observer advances with the torque of this sample.
        let t_e = cfg.motor.torque_factor * st.flux.psi_rd * i_dq.q;
        cfg.observer
            .step(&mut st.obs, d_count as f32 * cfg.rad_per_count, t_e);

        let rec = &mut st.rec;
        rec.i_abc = i_abc;
        rec.i_dq = i_dq;
        rec.u_dc = u_dc;
        rec.omega = omega;
        rec.t_e_est = t_e;
        rec.theta = theta;

        // 7. Modes without switching.
        match st.mode {
            Mode::Idle | Mode::Fault => {
                cfg.flux.update_speed(&mut st.flux, i_dq.q, omega);
                cfg.flux.advance(&mut st.flux, i_dq.d);
                Self::off_record(st);
                return Ok(PwmCommand::Off);
            }
            Mode::Calibrating => {
                for (s, r) in st.cal_sum.iter_mut().zip(raw.iter()) {
                    *s += r;
                }
                st.cal_n += 1;
                if st.cal_n >= cfg.calibration_samples {
                    let mut offsets = [0.0f32; 3];
                    for (k, (o, s)) in offsets.iter_mut().zip(st.cal_sum.iter()).enumerate() {
                        *o = s * cfg.inv_calibration_samples;
                        let checked = k < 2 || cfg.sensing == CurrentSensing::ThreePhase;
                        if checked && !(math::abs(*o) <= lim.i_offset_max) {
                            return Err((
                                FaultKind::CurrentOffset(Phase::from_index(k)),
                                *o,
                                lim.i_offset_max,
                            ));
                        }
                    }
                    st.offsets = offsets;
                    st.calibrated = true;
                    if st.target.is_some() {
                        Self::enter_magnetizing(st);
                    } else {
                        st.mode = Mode::Idle;
                    }
                }
                cfg.flux.update_speed(&mut st.flux, i_dq.q, omega);
                cfg.flux.advance(&mut st.flux, i_dq.d);
                Self::off_record(st);
                return Ok(PwmCommand::Off);
            }
            Mode::Magnetizing | Mode::Speed | Mode::Position => {}
        }
        // 8. Current loop.
        let cur = if st.mode == Mode::Position {
            &cfg.current_position
        } else {
            &cfg.current_speed
        };
        cfg.flux.update_speed(&mut st.flux, i_dq.q, omega);
        let omega_s = st.flux.omega_s;
        let omega_e = cfg.motor.n_p * omega;
        let psi = st.flux.psi_rd;
        let i_ctrl = if cfg.predict {
            cur.predict(i_dq, st.v_applied, omega_s, omega_e, psi, cfg.t_s)
        } else {
            i_dq
        };
        if cfg.ref_dot_on {
            let raw_d = Dq::new(
                (st.i_ref.d - st.i_ref_prev.d) * cfg.inv_t_s,
                (st.i_ref.q - st.i_ref_prev.q) * cfg.inv_t_s,
            );
            st.i_ref_dot.d += cfg.ref_dot_alpha * (raw_d.d - st.i_ref_dot.d);
            st.i_ref_dot.q += cfg.ref_dot_alpha * (raw_d.q - st.i_ref_dot.q);
        }
        st.i_ref_prev = st.i_ref;
        let out = match &cfg.current_pi {
            None => cur.step(&CurrentInput {
                i: i_ctrl,
                i_ref: st.i_ref,
                i_ref_dot: st.i_ref_dot,
                omega_s,
                omega_e,
                psi_rd: psi,
            }),
            Some(pi) => CurrentOutput {
                v_ref: pi.step(&mut st.current_pi, i_ctrl, st.i_ref, omega_s, omega_e, psi),
                s: Dq::new(st.i_ref.d - i_ctrl.d, st.i_ref.q - i_ctrl.q),
            },
        };

        // 9. Voltage limit, modulation at the angle of application.
        let (v_lim, limited) = if cfg.d_priority {
            limit_d_priority(out.v_ref, cfg.v_limit_per_u_dc * u_dc)
        } else {
            (out.v_ref, false)
        };
        let rot_out = rot.advanced(st.flux.theta_s, cfg.advance * omega_s);
        let svm = cfg.svm.modulate(inverse_park(v_lim, rot_out), u_dc);
        let v_real = park(svm.v_realized, rot_out);
        st.v_applied = v_real;
        st.v_saturated = svm.saturated || limited;
        if let Some(pi) = &cfg.current_pi {
            pi.update(&mut st.current_pi, v_real);
        }

        // 10. Flux model and angle.
        cfg.flux.advance(&mut st.flux, i_dq.d);
        if st.mode == Mode::Magnetizing
            && st.flux.psi_rd >= cfg.psi_ready
            && let Some(target) = st.target
        {
            Self::enter_control(st, target, cfg.rad_per_count);
        }

        let d = svm.duties;
        if !(d[0].is_finite() && d[1].is_finite() && d[2].is_finite() && st.flux.psi_rd.is_finite())
        {
            return Err((FaultKind::NonFiniteOutput, f32::NAN, 0.0));
        }
        let rec = &mut st.rec;
        rec.i_dq_ref = st.i_ref;
        rec.u_dq_ref = out.v_ref;
        rec.duties = d;
        rec.s_dq = out.s;
        Ok(PwmCommand::On(d))
    }

    #[cold]
    fn classify_raw(raw: [f32; 3], three: bool, full_scale: f32) -> Trip {
        let n = if three { 3 } else { 2 };
        for (k, r) in raw.iter().take(n).enumerate() {
            if !r.is_finite() {
                return (FaultKind::CurrentNonFinite(Phase::from_index(k)), *r, 0.0);
            }
        }
        for (k, r) in raw.iter().take(n).enumerate() {
            if !(math::abs(*r) < full_scale) {
                return (
                    FaultKind::CurrentSaturation(Phase::from_index(k)),
                    *r,
                    full_scale,
                );
            }
        }
        (FaultKind::CurrentNonFinite(Phase::A), f32::NAN, 0.0)
    }

    #[cold]
    fn classify_overcurrent(i: [f32; 3], limit: f32) -> Trip {
        let mut worst = 0;
        for k in 1..3 {
            if math::abs(i[k]) > math::abs(i[worst]) {
                worst = k;
            }
        }
        (
            FaultKind::Overcurrent(Phase::from_index(worst)),
            i[worst],
            limit,
        )
    }

    fn off_record(st: &mut DriveState) {
        st.v_applied = Dq::default();
        st.v_saturated = false;
        st.speed_smc = SpeedSmcState::default();
        st.speed_pi = SpeedPiState::default();
        st.current_pi = CurrentPiState::default();
        let rec = &mut st.rec;
        rec.i_dq_ref = Dq::default();
        rec.u_dq_ref = Dq::default();
        rec.duties = [0.0; 3];
        rec.s_dq = Dq::default();
        rec.s_position = 0.0;
    }
}
