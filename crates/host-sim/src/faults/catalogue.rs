//! The fault table as data: what is injected, what must be reported, and
//! how fast.

use closed_loop::faulty::SensorFault;
use erl_core::{Channel, DriveSettings, FaultKind, Phase};

use super::WATCHDOG;

/// One injected fault.
#[derive(Clone, Copy, Debug)]
pub(super) enum Injection {
    /// A phase-current reading frozen at its value at the injection.
    CurrentStuck(usize),
    /// A phase-current reading offset (A).
    CurrentOffset(usize, f32),
    /// A phase-current reading NaN.
    CurrentNonFinite(usize),
    /// The current samples keep the injection's timestamp (the ADC stopped).
    StaleSample,
    /// Every current reading scaled (an amplifier reference drift).
    SensorGain(f32),
    /// A stator phase disconnected.
    PhaseOpen(usize),
    /// The encoder lines cut: the count stops.
    EncoderCut,
    /// Spurious encoder counts each period, uniform in ±n.
    EncoderNoise(i32),
    /// The stiff bus steps to this voltage (V).
    Bus(f64),
    /// The shaft jammed at standstill.
    LoadJam,
    /// An overhauling load (N·m, negative: driving the motor).
    OverhaulingLoad(f64),
    /// A leg's gate signal stuck at a duty.
    LegStuck(usize, f64),
    /// The drive's step skipped for this many periods.
    MissedDeadline(usize),
    /// The processor hangs; the watchdog resets it.
    WatchdogHang,
    /// The heatsink heats at this rate (°C/s) from 45 °C.
    Heating(f64),
}

impl Injection {
    /// The reading fault this injection puts on the board, if it is one.
    pub(super) const fn sensor_fault(self) -> Option<SensorFault> {
        Some(match self {
            Self::CurrentStuck(k) => SensorFault::CurrentStuck(k),
            Self::CurrentOffset(k, a) => SensorFault::CurrentOffset(k, a),
            Self::CurrentNonFinite(k) => SensorFault::CurrentNonFinite(k),
            Self::StaleSample => SensorFault::StaleSample,
            Self::SensorGain(g) => SensorFault::Gain(g),
            Self::EncoderCut => SensorFault::EncoderCut,
            Self::EncoderNoise(n) => SensorFault::EncoderNoise(n),
            _ => return None,
        })
    }
}

/// From when the detection time is counted.
#[derive(Clone, Copy, Debug)]
pub(super) enum Onset {
    /// The injection.
    Injection,
    /// The first sample with a plant phase current above this (A).
    PlantCurrent(f64),
    /// The first sample with the plant speed above the overspeed limit.
    Overspeed,
    /// The first sample with the heatsink above the limit.
    Temperature,
}

pub(super) struct Spec {
    pub(super) fault: &'static str,
    pub(super) injection: &'static str,
    pub(super) inject: Injection,
    pub(super) expect: FaultKind,
    pub(super) onset: Onset,
    /// Detection bound (s) from the onset.
    pub(super) bound: f64,
    pub(super) bound_text: &'static str,
    /// The cause still trips the checks with the inverter off, so clearing
    /// must be refused while it is present.
    pub(super) visible_when_off: bool,
    /// Any phase will do (the overcurrent shows where the current returns).
    pub(super) any_phase: bool,
    /// A typed edit of the base scenario's drive for this case.
    pub(super) edit: Option<fn(&mut DriveSettings)>,
}

pub(super) const I_PHASE_MAX: f64 = erl_core::FaultLimits::PAPER.i_phase_max as f64;
pub(super) const COMPARATOR: f64 = 1.25 * I_PHASE_MAX;
pub(super) const T_S: f64 = 2e-4;

pub(super) fn specs() -> Vec<Spec> {
    use Injection as I;
    vec![
        Spec {
            fault: "current sensor stuck",
            injection: "phase a reading frozen at its value",
            inject: I::CurrentStuck(0),
            expect: FaultKind::CurrentSum,
            onset: Onset::Injection,
            bound: 0.01,
            bound_text: "10 ms (a third of an electrical period)",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "current sensor offset",
            injection: "phase b reading +3 A",
            inject: I::CurrentOffset(1, 3.0),
            expect: FaultKind::CurrentSum,
            onset: Onset::Injection,
            bound: T_S,
            bound_text: "1 period",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "current sensor non-finite",
            injection: "phase c reading NaN",
            inject: I::CurrentNonFinite(2),
            expect: FaultKind::CurrentNonFinite(Phase::C),
            onset: Onset::Injection,
            bound: T_S,
            bound_text: "1 period",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "stale measurement",
            injection: "current samples keep their timestamp (ADC stopped)",
            inject: I::StaleSample,
            expect: FaultKind::MeasurementStale(Channel::Currents),
            onset: Onset::Injection,
            bound: 2.0 * T_S,
            bound_text: "2 periods",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "overcurrent (software)",
            injection: "leg a gate signal stuck on",
            inject: I::LegStuck(0, 1.0),
            expect: FaultKind::Overcurrent(Phase::A),
            onset: Onset::PlantCurrent(I_PHASE_MAX),
            bound: 2.0 * T_S,
            bound_text: "2 periods after a phase passes 20 A",
            visible_when_off: false,
            any_phase: true,
            edit: None,
        },
        Spec {
            fault: "overcurrent (hardware break)",
            injection: "every current reading ×0.2 (reference drift): real currents 5× what the drive sees",
            inject: I::SensorGain(0.2),
            expect: FaultKind::HardwareOvercurrent,
            onset: Onset::PlantCurrent(COMPARATOR),
            bound: 2.0 * T_S,
            bound_text: "2 periods after a phase passes the 25 A comparator",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "phase open",
            injection: "stator phase a disconnected",
            inject: I::PhaseOpen(0),
            expect: FaultKind::PhaseOpen(Phase::A),
            onset: Onset::Injection,
            bound: 0.07,
            bound_text: "70 ms (two electrical revolutions at 100 rad/s)",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "encoder lines cut",
            injection: "the count stops",
            inject: I::EncoderCut,
            expect: FaultKind::EncoderNoCounts,
            onset: Onset::Injection,
            bound: 0.3,
            bound_text: "0.3 s (0.2 s encoder timeout at the torque limit)",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "encoder noise",
            injection: "spurious counts each period, up to ±3000",
            inject: I::EncoderNoise(3000),
            expect: FaultKind::EncoderJump,
            onset: Onset::Injection,
            bound: 3.0 * T_S,
            bound_text: "3 periods",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "DC-bus sag",
            injection: "bus 540 V → 300 V",
            inject: I::Bus(300.0),
            expect: FaultKind::DcUndervoltage,
            onset: Onset::Injection,
            bound: T_S,
            bound_text: "1 period",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "DC-bus surge",
            injection: "bus 540 V → 800 V",
            inject: I::Bus(800.0),
            expect: FaultKind::DcOvervoltage,
            onset: Onset::Injection,
            bound: T_S,
            bound_text: "1 period",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "load jam (stall)",
            injection: "shaft locked at standstill",
            inject: I::LoadJam,
            expect: FaultKind::EncoderNoCounts,
            onset: Onset::Injection,
            bound: 0.3,
            bound_text: "0.3 s (0.2 s without counts at the torque limit)",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "overspeed",
            injection: "overhauling load −40 N·m (beyond the 7 A torque limit), limit 150 rad/s",
            inject: I::OverhaulingLoad(-40.0),
            expect: FaultKind::Overspeed,
            onset: Onset::Overspeed,
            bound: 0.005,
            bound_text: "5 ms after the shaft passes the limit",
            visible_when_off: true,
            any_phase: false,
            // At 166 rad/s the voltage-limited machine brakes −40 N·m by
            // itself (the current leaves the controller's hands): the
            // default 200 rad/s is never reached. An application limit of
            // 150 rad/s is.
            edit: Some(|d| d.limits.omega_max = 150.0),
        },
        Spec {
            fault: "missed control deadline",
            injection: "two steps not run",
            inject: I::MissedDeadline(2),
            expect: FaultKind::DeadlineMissed,
            onset: Onset::Injection,
            bound: 3.0 * T_S,
            bound_text: "3 periods (the first late step)",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "watchdog timeout",
            injection: "the processor hangs; the 50 ms watchdog resets it",
            inject: I::WatchdogHang,
            expect: FaultKind::WatchdogReset,
            onset: Onset::Injection,
            bound: WATCHDOG + 2.0 * T_S,
            bound_text: "50 ms watchdog + 2 periods",
            visible_when_off: false,
            any_phase: false,
            edit: None,
        },
        Spec {
            fault: "over-temperature",
            injection: "heatsink heating at 200 °C/s from 45 °C",
            inject: I::Heating(200.0),
            expect: FaultKind::OverTemperature,
            onset: Onset::Temperature,
            bound: T_S,
            bound_text: "1 period after 100 °C",
            visible_when_off: true,
            any_phase: false,
            edit: None,
        },
    ]
}
