//! Faults the drive detects (docs/design.md §7).
//!
//! A fault is a value returned by the step, never a panic. On any fault the
//! caller drives the inverter to its safe state (all switches off; the
//! hardware break input does this without software), the drive latches the
//! fault with its cause, time and the values that tripped it, and refuses to
//! run until the fault is cleared by command *and* its cause is gone.

use core::fmt;

use crate::time::Instant;

/// A phase of the inverter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Phase a.
    A,
    /// Phase b.
    B,
    /// Phase c.
    C,
}

impl Phase {
    /// The phase of index 0, 1, 2 (a, b, c); anything else maps to c.
    pub const fn from_index(i: usize) -> Self {
        match i {
            0 => Self::A,
            1 => Self::B,
            _ => Self::C,
        }
    }
}

/// A measurement channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Phase currents.
    Currents,
    /// DC-bus voltage.
    DcBus,
    /// Encoder position.
    Encoder,
    /// Speed sensor (only when the drive is configured to use one).
    Speed,
    /// Load-torque measurement (known-load mode).
    LoadTorque,
}

/// What went wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaultKind {
    /// The hardware overcurrent comparator tripped the break input.
    HardwareOvercurrent,
    /// A phase current exceeded the software threshold.
    Overcurrent(Phase),
    /// DC bus above its maximum.
    DcOvervoltage,
    /// DC bus below its minimum while the inverter was needed.
    DcUndervoltage,
    /// Speed above its maximum.
    Overspeed,
    /// No encoder counts while the torque current was at its limit.
    EncoderNoCounts,
    /// An encoder increment larger than the maximum speed allows.
    EncoderJump,
    /// A current-sensor offset out of range at calibration.
    CurrentOffset(Phase),
    /// A current reading at the sensor's full scale.
    CurrentSaturation(Phase),
    /// A current reading that is NaN or infinite.
    CurrentNonFinite(Phase),
    /// The three phase currents do not sum to zero.
    CurrentSum,
    /// A measurement that did not arrive.
    MeasurementMissing(Channel),
    /// A measurement older than allowed.
    MeasurementStale(Channel),
    /// A measurement that is NaN or infinite (other than the currents).
    MeasurementNonFinite(Channel),
    /// The step was not called within its period (a missed deadline), or the
    /// firmware measured an interrupt that overran its period.
    DeadlineMissed,
    /// The independent watchdog reset the processor.
    WatchdogReset,
    /// The controller produced a NaN or infinite output.
    NonFiniteOutput,
    /// Power-stage temperature above its maximum.
    OverTemperature,
    /// The flux did not build up within the magnetizing timeout (a phase
    /// open, or no bus).
    MagnetizingTimeout,
    /// A phase carries no current over a whole electrical revolution while
    /// the others do: its connection is open.
    PhaseOpen(Phase),
}

impl FaultKind {
    /// A short stable name, for logs and tables.
    pub const fn name(self) -> &'static str {
        match self {
            Self::HardwareOvercurrent => "hardware-overcurrent",
            Self::Overcurrent(_) => "overcurrent",
            Self::DcOvervoltage => "dc-overvoltage",
            Self::DcUndervoltage => "dc-undervoltage",
            Self::Overspeed => "overspeed",
            Self::EncoderNoCounts => "encoder-no-counts",
            Self::EncoderJump => "encoder-jump",
            Self::CurrentOffset(_) => "current-offset",
            Self::CurrentSaturation(_) => "current-saturation",
            Self::CurrentNonFinite(_) => "current-non-finite",
            Self::CurrentSum => "current-sum",
            Self::MeasurementMissing(_) => "measurement-missing",
            Self::MeasurementStale(_) => "measurement-stale",
            Self::MeasurementNonFinite(_) => "measurement-non-finite",
            Self::DeadlineMissed => "deadline-missed",
            Self::WatchdogReset => "watchdog-reset",
            Self::NonFiniteOutput => "non-finite-output",
            Self::OverTemperature => "over-temperature",
            Self::MagnetizingTimeout => "magnetizing-timeout",
            Self::PhaseOpen(_) => "phase-open",
        }
    }
}

/// A latched fault: what, when, and the values that tripped it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// The cause.
    pub kind: FaultKind,
    /// When it was detected (the step's measurement time).
    pub t: Instant,
    /// The value that tripped it (unit of the checked quantity; for timing
    /// faults, seconds).
    pub value: f32,
    /// The limit it crossed (same unit).
    pub limit: f32,
}

/// A check that tripped, before it is stamped with the time: what, the value
/// that tripped it and the limit it crossed (as in [`Fault`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trip {
    /// The cause.
    pub kind: FaultKind,
    /// The value that tripped it.
    pub value: f32,
    /// The limit it crossed.
    pub limit: f32,
}

impl Trip {
    /// A trip of `kind` at `value` against `limit`.
    pub const fn new(kind: FaultKind, value: f32, limit: f32) -> Self {
        Self { kind, value, limit }
    }

    /// The fault detected at `t`.
    pub const fn at(self, t: Instant) -> Fault {
        Fault {
            kind: self.kind,
            t,
            value: self.value,
            limit: self.limit,
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:?} at t = {:.6} s: value {} (limit {})",
            self.kind,
            self.t.0 as f64 * 1e-9,
            self.value,
            self.limit
        )
    }
}

/// Fault thresholds, in SI units.
///
/// As data (feature `serde`), unknown fields are refused and missing ones
/// take [`FaultLimits::PAPER`]'s values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct FaultLimits {
    /// Software overcurrent threshold on any phase (A).
    pub i_phase_max: f32,
    /// Current-sensor full scale (A): a reading at or beyond it is saturated.
    pub i_sense_full_scale: f32,
    /// Largest |i_a + i_b + i_c| accepted with three sensors (A).
    pub i_sum_max: f32,
    /// Largest current-sensor offset accepted at calibration (A).
    pub i_offset_max: f32,
    /// DC-bus overvoltage threshold (V).
    pub u_dc_max: f32,
    /// DC-bus undervoltage threshold while running (V).
    pub u_dc_min: f32,
    /// Overspeed threshold (rad/s).
    pub omega_max: f32,
    /// How long the torque current may sit at its limit with no encoder
    /// count before an encoder fault (s).
    pub encoder_timeout: f32,
    /// Largest age of a current sample at the step, in sample periods
    /// (a fraction: a sample from the previous period is stale).
    pub sample_age_max: f32,
    /// Largest interval between two steps, in sample periods (a missed
    /// deadline beyond it).
    pub step_interval_max: f32,
    /// Power-stage over-temperature threshold (°C).
    pub temperature_max: f32,
    /// Magnetizing timeout (s).
    pub magnetizing_timeout: f32,
    /// Open-phase detection: the largest phase peak over an electrical
    /// revolution must reach this (A) for a verdict; a phase whose peak stays
    /// below [`PHASE_OPEN_RATIO`] of it is open.
    pub phase_open_current: f32,
}

/// An open phase's peak current is below this fraction of the largest
/// phase peak over the same electrical revolution (a connected phase
/// reaches the current vector's magnitude once per revolution).
pub const PHASE_OPEN_RATIO: f32 = 0.1;

impl Default for FaultLimits {
    fn default() -> Self {
        Self::PAPER
    }
}

impl FaultLimits {
    /// Limits for the paper's motor on a 540 V bus: 3 kW, 6.9 A rated
    /// (9.76 A peak), 7 A torque-current limit (peak phase current
    /// √(6.19² + 7²) = 9.34 A).
    pub const PAPER: Self = Self {
        i_phase_max: 20.0,
        i_sense_full_scale: 33.0,
        i_sum_max: 2.0,
        i_offset_max: 1.0,
        u_dc_max: 750.0,
        u_dc_min: 350.0,
        omega_max: 200.0,
        encoder_timeout: 0.2,
        sample_age_max: 0.5,
        step_interval_max: 1.5,
        temperature_max: 100.0,
        magnetizing_timeout: 1.5,
        phase_open_current: 2.0,
    };
}
