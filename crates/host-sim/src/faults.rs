//! `host-sim faults`: the faults of DESIGN §7, injected and checked.
//!
//! # Design
//! Each case runs the digital drive at 100 rad/s under 5 N·m (the
//! `speed-steps` drive, board and plant) and injects one fault at 0.3 s
//! through a [`closed_loop::run::Hook`]: between the plant and the drive, as
//! smoltcp's `FaultInjector` sits between a device and the stack. Plant and
//! board faults change the plant (an open phase, a bus step, a jammed shaft,
//! an overhauling load, a stuck gate signal); sensor faults change the
//! measurements the drive receives (stuck, offset, NaN, stale, encoder cut
//! or noise, a gain drift, a hot heatsink); timing faults skip the drive's
//! step (a missed deadline, a hung processor that the modelled watchdog
//! resets). The board's overcurrent comparator is armed at 1.25 × the
//! software threshold in every case.
//!
//! A case passes when, with no fault before the injection:
//! - the drive reports the expected fault (kind, with its value and limit)
//!   within the stated time of the fault's onset;
//! - from that period on the inverter is off and the fault stays latched;
//! - a restart is refused, and (where the cause is visible with the
//!   inverter off) so is clearing the fault while the cause is present;
//! - once the cause is removed, the fault clears, the drive restarts
//!   (calibration, magnetizing) and runs for the rest of the case without a
//!   fault.

use std::fmt::Write as _;
use std::path::Path;

use closed_loop::board::HostBoard;
use closed_loop::run::Hook;
use erl_core::{
    Channel, Command, CommandError, ControlMode, Drive, DriveConfig, Fault, FaultKind, Instant,
    Measurements, Mode, Phase, PwmCommand,
};
use im_plant::Rng;
use im_plant::plant::{DcLink, LoadTorque, Mechanics};

use crate::scenario::Scenario;

/// When the injection starts (s).
const T_INJECT: f64 = 0.3;
/// The cause is removed this long after the detection (s).
const REMOVE_AFTER: f64 = 0.02;
/// The restart must run this long without a fault (s).
const RUN_AFTER_RESTART: f64 = 0.8;
/// The modelled independent watchdog's period (s), as in the firmware.
const WATCHDOG: f64 = 0.05;

/// One injected fault.
#[derive(Clone, Copy, Debug)]
enum Injection {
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

/// From when the detection time is counted.
#[derive(Clone, Copy, Debug)]
enum Onset {
    /// The injection.
    Injection,
    /// The first sample with a plant phase current above this (A).
    PlantCurrent(f64),
    /// The first sample with the plant speed above the overspeed limit.
    Overspeed,
    /// The first sample with the heatsink above the limit.
    Temperature,
}

struct Spec {
    fault: &'static str,
    injection: &'static str,
    inject: Injection,
    expect: FaultKind,
    onset: Onset,
    /// Detection bound (s) from the onset.
    bound: f64,
    bound_text: &'static str,
    /// The cause still trips the checks with the inverter off, so clearing
    /// must be refused while it is present.
    visible_when_off: bool,
    /// Any phase will do (the overcurrent shows where the current returns).
    any_phase: bool,
    /// Overrides of the base scenario for this case.
    set: &'static [(&'static str, &'static str)],
}

const I_PHASE_MAX: f64 = erl_core::FaultLimits::PAPER.i_phase_max as f64;
const COMPARATOR: f64 = 1.25 * I_PHASE_MAX;
const T_S: f64 = 2e-4;

fn specs() -> Vec<Spec> {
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[],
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
            set: &[("controller.limits.omega_max", "150.0")],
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
            set: &[],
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
            set: &[],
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
            set: &[],
        },
    ]
}

/// Where a case is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    Before,
    Active,
    Removed,
    Restarted,
}

/// What a case found.
#[derive(Clone, Debug, Default)]
pub struct Finding {
    /// A fault before the injection.
    pub false_trip: Option<Fault>,
    /// The onset (s).
    pub onset: Option<f64>,
    /// The first fault after the injection and when (s).
    pub detected: Option<(f64, Fault)>,
    /// The inverter was off in every period from the detection to the
    /// restart.
    pub off: bool,
    /// The fault stayed latched until cleared.
    pub latched: bool,
    /// `Run` after the detection was refused with `Faulted`.
    pub restart_refused: Option<bool>,
    /// `ClearFault` while the cause was present (where visible).
    pub clear_while_active: Option<Result<(), CommandError>>,
    /// When the fault cleared after the cause was removed (s).
    pub cleared_at: Option<f64>,
    /// `Run` after the clear.
    pub restarted: Option<Result<(), CommandError>>,
    /// A fault after the restart.
    pub after_restart: Option<Fault>,
    /// The mode reached after the restart.
    pub mode_after_restart: Option<Mode>,
}

struct Harness<'a> {
    spec: &'a Spec,
    cfg: DriveConfig,
    mode: ControlMode,
    stage: Stage,
    f: Finding,
    rng: Rng,
    stuck: Option<f32>,
    frozen_at: Option<Instant>,
    frozen_count: Option<u32>,
    removed_at: f64,
    skipped: usize,
    hang: bool,
    temperature: f64,
    dc_link: Option<DcLink>,
    mechanics: Option<Mechanics>,
    load: Option<LoadTorque>,
}

impl Harness<'_> {
    fn inject(&mut self, b: &mut HostBoard) {
        match self.spec.inject {
            Injection::PhaseOpen(k) => b.plant.set_open_phase(Some(k)),
            Injection::Bus(u) => {
                self.dc_link = Some(b.plant.params().dc_link);
                let _ = b.plant.set_dc_link(DcLink::Stiff(u));
            }
            Injection::LoadJam => {
                self.mechanics = Some(b.plant.params().mechanics);
                let _ = b.plant.set_speed(0.0);
                let _ = b.plant.set_mechanics(Mechanics::FixedSpeed);
            }
            Injection::OverhaulingLoad(t0) => {
                let load = b.plant.params().load;
                self.load = Some(load);
                let _ = b.plant.set_load(LoadTorque { t0, ..load });
            }
            Injection::LegStuck(k, d) => b.stuck_leg = Some((k, d)),
            Injection::WatchdogHang => self.hang = true,
            _ => {}
        }
    }

    fn remove(&mut self, b: &mut HostBoard) {
        match self.spec.inject {
            Injection::PhaseOpen(_) => b.plant.set_open_phase(None),
            Injection::LegStuck(..) => b.stuck_leg = None,
            _ => {}
        }
        if let Some(dc) = self.dc_link.take() {
            let _ = b.plant.set_dc_link(dc);
        }
        if let Some(m) = self.mechanics.take() {
            let _ = b.plant.set_mechanics(m);
        }
        if self.load.take().is_some() {
            // A viscous brake (0.1 N·m per rad/s) brings the shaft back
            // below the limit and towards rest without reversing it.
            let _ = b.plant.set_load(LoadTorque {
                t0: 0.0,
                k1: 0.1,
                k2: 0.0,
            });
        }
    }

    fn onset_now(&self, b: &HostBoard) -> bool {
        match self.spec.onset {
            Onset::Injection => true,
            Onset::PlantCurrent(level) => b.plant.phase_currents().iter().any(|i| i.abs() > level),
            Onset::Overspeed => b.plant.speed().abs() > self.cfg.settings().limits.omega_max as f64,
            Onset::Temperature => {
                self.temperature > self.cfg.settings().limits.temperature_max as f64
            }
        }
    }
}

impl Hook for Harness<'_> {
    fn before_step(&mut self, _k: usize, t: f64, b: &mut HostBoard, drive: &mut Drive) {
        let t_s = self.cfg.settings().t_s as f64;
        if self.stage == Stage::Before && t >= T_INJECT - 1e-12 {
            self.stage = Stage::Active;
            self.inject(b);
        }
        if let Injection::Heating(rate) = self.spec.inject {
            self.temperature = 45.0
                + if self.stage == Stage::Active {
                    rate * (t - T_INJECT)
                } else {
                    0.0
                };
        }
        if self.stage == Stage::Active && self.f.onset.is_none() && self.onset_now(b) {
            self.f.onset = Some(t);
        }
        // The watchdog: a hung processor is reset after its period; the
        // outputs go off with the reset, and the rebooted firmware latches
        // WatchdogReset before anything else (as firmware-stm32's `init`).
        if self.hang && t >= T_INJECT + WATCHDOG - 1e-12 {
            self.hang = false;
            use erl_core::hal::ThreePhasePwm;
            b.disable();
            *drive = Drive::new(self.cfg);
            drive.trip(
                FaultKind::WatchdogReset,
                b.now,
                WATCHDOG as f32,
                WATCHDOG as f32,
            );
        }
        let Some((td, _)) = self.f.detected else {
            return;
        };
        if matches!(self.stage, Stage::Active | Stage::Removed) {
            if b.enabled {
                self.f.off = false;
            }
            if drive.mode() != Mode::Fault {
                self.f.latched = false;
            }
        }
        if self.f.restart_refused.is_none() && t >= td + 5.0 * t_s {
            let r = drive.command(Command::Run(self.mode));
            self.f.restart_refused = Some(r == Err(CommandError::Faulted));
            if self.spec.visible_when_off {
                self.f.clear_while_active = Some(drive.command(Command::ClearFault));
            }
        }
        if self.stage == Stage::Active && t >= td + REMOVE_AFTER {
            self.remove(b);
            self.stage = Stage::Removed;
            self.removed_at = t;
        }
        if self.stage == Stage::Removed && t >= self.removed_at + 10.0 * t_s {
            // Retry every period: a spinning shaft must slow down first.
            if drive.command(Command::ClearFault).is_ok() {
                self.f.cleared_at = Some(t);
                self.f.restarted = Some(drive.command(Command::Run(self.mode)));
                self.stage = Stage::Restarted;
            }
        }
        if self.stage == Stage::Restarted {
            let m = drive.mode();
            if m == Mode::Speed || m == Mode::Position || self.f.mode_after_restart.is_none() {
                self.f.mode_after_restart = Some(m);
            }
        }
    }

    fn skip_step(&mut self, _k: usize, _t: f64) -> bool {
        if self.stage != Stage::Active {
            return false;
        }
        match self.spec.inject {
            Injection::MissedDeadline(n) if self.skipped < n => {
                self.skipped += 1;
                true
            }
            Injection::WatchdogHang => self.hang,
            _ => false,
        }
    }

    fn measure(&mut self, _k: usize, _t: f64, m: &mut Measurements) {
        if let Injection::Heating(_) = self.spec.inject {
            m.temperature = Some(self.temperature as f32);
        }
        if self.stage != Stage::Active {
            return;
        }
        match self.spec.inject {
            Injection::CurrentStuck(k) => {
                if let Some(i) = m.i_abc.as_mut() {
                    let v = *self.stuck.get_or_insert(i[k]);
                    i[k] = v;
                }
            }
            Injection::CurrentOffset(k, a) => {
                if let Some(i) = m.i_abc.as_mut() {
                    i[k] += a;
                }
            }
            Injection::CurrentNonFinite(k) => {
                if let Some(i) = m.i_abc.as_mut() {
                    i[k] = f32::NAN;
                }
            }
            Injection::StaleSample => {
                m.i_sampled_at = *self.frozen_at.get_or_insert(m.i_sampled_at);
            }
            Injection::SensorGain(g) => {
                if let Some(i) = m.i_abc.as_mut() {
                    for x in i.iter_mut() {
                        *x *= g;
                    }
                }
            }
            Injection::EncoderCut => {
                if let Some(c) = m.encoder_count {
                    m.encoder_count = Some(*self.frozen_count.get_or_insert(c));
                }
            }
            Injection::EncoderNoise(n) => {
                if let Some(c) = m.encoder_count {
                    let noise = (self.rng.uniform() * 2.0 - 1.0) * n as f64;
                    m.encoder_count = Some(c.wrapping_add(noise as i32 as u32));
                }
            }
            _ => {}
        }
    }

    fn after_step(&mut self, _k: usize, t: f64, outcome: &Result<PwmCommand, Fault>) {
        let Err(fault) = outcome else { return };
        match self.stage {
            Stage::Before => {
                self.f.false_trip.get_or_insert(*fault);
            }
            Stage::Active | Stage::Removed if self.f.detected.is_none() => {
                self.f.detected = Some((t, *fault));
            }
            Stage::Restarted => {
                self.f.after_restart.get_or_insert(*fault);
            }
            _ => {}
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug)]
pub struct Row {
    /// The fault.
    pub fault: &'static str,
    /// What was injected.
    pub injection: &'static str,
    /// The expected report.
    pub expected: FaultKind,
    /// What was found.
    pub finding: Finding,
    /// Detection time from the onset (s).
    pub detection: Option<f64>,
    /// The bound (s) and its text.
    pub bound: f64,
    /// The bound, in words.
    pub bound_text: &'static str,
    /// The clearing policy checked.
    pub visible_when_off: bool,
    /// Why it failed, if it did.
    pub failures: Vec<String>,
}

fn base_scenario(extra: &[(&str, &str)]) -> Result<Scenario, String> {
    let set = |k: &str, v: &str| (k.to_string(), v.to_string());
    let mut sets = vec![
        set("duration", "2.0"),
        set("reference.steps", "[[0.0, 0.0], [0.05, 100.0]]"),
        set("load.steps", "[[0.0, 5.0]]"),
    ];
    sets.extend(extra.iter().map(|(k, v)| set(k, v)));
    Scenario::load("speed-steps", &sets).map_err(|e| e.to_string())
}

fn run_case(sc: &Scenario, spec: &Spec) -> Row {
    let case = crate::sim::case(sc);
    let cfg = sc.drive.try_build().expect("validated");
    let mut h = Harness {
        spec,
        cfg,
        mode: case.mode,
        stage: Stage::Before,
        f: Finding {
            off: true,
            latched: true,
            ..Finding::default()
        },
        rng: Rng::new(7),
        stuck: None,
        frozen_at: None,
        frozen_count: None,
        removed_at: f64::INFINITY,
        skipped: 0,
        hang: false,
        temperature: 45.0,
        dc_link: None,
        mechanics: None,
        load: None,
    };
    let mut hooked = WithComparator { inner: &mut h };
    let outcome = closed_loop::run::run(&case, &mut hooked, &mut (), &mut ());
    let mut failures = Vec::new();
    if let Err(e) = outcome {
        failures.push(format!("the case did not run: {e:?}"));
    }
    let f = h.f.clone();
    let detection = match (f.onset, f.detected) {
        (Some(o), Some((td, _))) => Some(td - o),
        _ => None,
    };
    if let Some(ft) = f.false_trip {
        failures.push(format!("false trip before the injection: {:?}", ft.kind));
    }
    match f.detected {
        None => failures.push("not detected".into()),
        Some((_, fault))
            if fault.kind != spec.expect
                && !(spec.any_phase && fault.kind.name() == spec.expect.name()) =>
        {
            failures.push(format!(
                "reported {:?}, expected {:?}",
                fault.kind, spec.expect
            ))
        }
        Some(_) => {}
    }
    match detection {
        Some(d) if d > spec.bound + 1e-9 => failures.push(format!(
            "detected after {:.2} ms, bound {:.2} ms",
            d * 1e3,
            spec.bound * 1e3
        )),
        Some(_) => {}
        None if f.detected.is_some() => failures.push("no onset".into()),
        None => {}
    }
    if !f.off {
        failures.push("the inverter was on after the detection".into());
    }
    if !f.latched {
        failures.push("the fault did not stay latched".into());
    }
    if f.restart_refused != Some(true) {
        failures.push("a restart was not refused".into());
    }
    if spec.visible_when_off && f.clear_while_active != Some(Err(CommandError::CauseActive)) {
        failures.push(format!(
            "clearing with the cause present gave {:?}",
            f.clear_while_active
        ));
    }
    if f.cleared_at.is_none() {
        failures.push("never cleared after the cause was removed".into());
    }
    if f.cleared_at.is_some() && f.restarted != Some(Ok(())) {
        failures.push(format!("restart after the clear gave {:?}", f.restarted));
    }
    if let Some(a) = f.after_restart {
        failures.push(format!("fault after the restart: {:?}", a.kind));
    }
    if f.cleared_at.is_some() && f.mode_after_restart != Some(Mode::Speed) {
        failures.push(format!(
            "after the restart the drive reached {:?}, not speed control",
            f.mode_after_restart
        ));
    }
    if let Some(c) = f.cleared_at
        && c + RUN_AFTER_RESTART > sc.file.duration
    {
        failures.push("the case ended too soon after the restart".into());
    }
    Row {
        fault: spec.fault,
        injection: spec.injection,
        expected: spec.expect,
        finding: f,
        detection,
        bound: spec.bound,
        bound_text: spec.bound_text,
        visible_when_off: spec.visible_when_off,
        failures,
    }
}

/// The board's comparator armed around a harness.
struct WithComparator<'a, 'b> {
    inner: &'a mut Harness<'b>,
}

impl Hook for WithComparator<'_, '_> {
    fn before_step(&mut self, k: usize, t: f64, b: &mut HostBoard, d: &mut Drive) {
        b.hw_trip_level = Some(COMPARATOR);
        self.inner.before_step(k, t, b, d);
    }
    fn skip_step(&mut self, k: usize, t: f64) -> bool {
        self.inner.skip_step(k, t)
    }
    fn measure(&mut self, k: usize, t: f64, m: &mut Measurements) {
        self.inner.measure(k, t, m);
    }
    fn after_step(&mut self, k: usize, t: f64, o: &Result<PwmCommand, Fault>) {
        self.inner.after_step(k, t, o);
    }
}

/// Runs every case.
pub fn run_all() -> Result<Vec<Row>, String> {
    specs()
        .iter()
        .map(|s| Ok(run_case(&base_scenario(s.set)?, s)))
        .collect()
}

fn reaction(r: &Row) -> String {
    let f = &r.finding;
    let mut s = String::new();
    s.push_str(if f.off { "inverter off" } else { "INVERTER ON" });
    s.push_str(if f.latched {
        ", latched"
    } else {
        ", NOT LATCHED"
    });
    match f.restart_refused {
        Some(true) => s.push_str(", restart refused"),
        _ => s.push_str(", RESTART NOT REFUSED"),
    }
    if r.visible_when_off {
        match f.clear_while_active {
            Some(Err(CommandError::CauseActive)) => s.push_str(", clear refused while present"),
            other => {
                let _ = write!(s, ", CLEAR WHILE PRESENT: {other:?}");
            }
        }
    }
    match (f.cleared_at, f.after_restart) {
        (Some(_), None) if f.mode_after_restart == Some(Mode::Speed) => {
            s.push_str(", cleared and restarted once removed")
        }
        _ => s.push_str(", NO CLEAN RESTART"),
    }
    s
}

fn report(r: &Row) -> String {
    match r.finding.detected {
        // The break input carries no value.
        Some((_, f)) if f.kind == FaultKind::HardwareOvercurrent => {
            "HardwareOvercurrent (break input)".into()
        }
        Some((_, f)) => format!(
            "{:?} value={} limit={}",
            f.kind,
            fmt_num(f.value),
            fmt_num(f.limit)
        ),
        None => "none".into(),
    }
}

/// Four significant digits, plain for ordinary magnitudes.
fn fmt_num(v: f32) -> String {
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if v.abs() >= 1e-2 && v.abs() < 1e5 {
        format!("{}", (v as f64 * 1e4).round() / 1e4)
    } else {
        format!("{v:.3e}")
    }
}

fn detection_text(r: &Row) -> String {
    match r.detection {
        Some(d) => format!("{:.2} ms ({} periods)", d * 1e3, (d / T_S).round() as i64),
        None => "—".into(),
    }
}

/// The table as Markdown (for the README).
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| fault | injection | reported (kind, value, limit) | detected after | bound | reaction | |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.fault,
            r.injection,
            report(r),
            detection_text(r),
            r.bound_text,
            reaction(r),
            if r.failures.is_empty() {
                "pass"
            } else {
                "**FAIL**"
            }
        );
    }
    s
}

/// The table as CSV.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "fault,injection,expected,reported,value,limit,detection_s,bound_s,reaction,result\n",
    );
    for r in rows {
        let (kind, value, limit) = match r.finding.detected {
            Some((_, f)) => (format!("{:?}", f.kind), f.value, f.limit),
            None => ("none".into(), f32::NAN, f32::NAN),
        };
        let _ = writeln!(
            s,
            "\"{}\",\"{}\",\"{:?}\",\"{}\",{},{},{},{},\"{}\",{}",
            r.fault,
            r.injection,
            r.expected,
            kind,
            value,
            limit,
            r.detection.map_or(f64::NAN, |d| d),
            r.bound,
            reaction(r),
            if r.failures.is_empty() {
                "pass"
            } else {
                "fail"
            }
        );
    }
    s
}

/// Runs the table, prints it, writes `faults.csv` and `faults.md` to `dir`;
/// an error if any case failed.
pub fn run_and_report(dir: &Path) -> Result<(), String> {
    let rows = run_all()?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::write(dir.join("faults.csv"), csv(&rows)).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("faults.md"), markdown(&rows)).map_err(|e| e.to_string())?;
    let mut failed = 0;
    for r in &rows {
        println!(
            "{:<30} {:<40} {:<16} {}",
            r.fault,
            report(r),
            detection_text(r),
            if r.failures.is_empty() {
                "pass".to_string()
            } else {
                format!("FAIL: {}", r.failures.join("; "))
            }
        );
        if !r.failures.is_empty() {
            failed += 1;
        }
    }
    println!("wrote {}", dir.display());
    if failed > 0 {
        Err(format!("{failed} of {} fault cases failed", rows.len()))
    } else {
        println!(
            "all {} fault cases detected, safe, latched and cleared",
            rows.len()
        );
        Ok(())
    }
}
