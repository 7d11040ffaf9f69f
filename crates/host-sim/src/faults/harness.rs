//! The injection harness: a [`Hook`] that injects the case's fault, watches
//! the drive's reaction, removes the cause and restarts.

use closed_loop::board::HostBoard;
use closed_loop::case::CaseError;
use closed_loop::faulty::FaultyBoard;
use closed_loop::run::Hook;
use erl_core::{
    Command, CommandError, ControlMode, Drive, DriveConfig, Fault, FaultKind, Mode, PwmCommand,
};
use im_plant::plant::{DcLink, LoadTorque, Mechanics};

use super::catalogue::{COMPARATOR, Injection, Onset, Spec, specs};
use super::verdict::{Failure, FaultCaseResult, result, verdict};
use super::{REMOVE_AFTER, T_INJECT, WATCHDOG};
use crate::scenario::Scenario;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Stage {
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

pub(super) struct Harness<'a> {
    pub(super) spec: &'a Spec,
    pub(super) cfg: DriveConfig,
    pub(super) mode: ControlMode,
    pub(super) stage: Stage,
    pub(super) f: Finding,
    pub(super) removed_at: f64,
    pub(super) skipped: usize,
    pub(super) hang: bool,
    pub(super) temperature: f64,
    pub(super) dc_link: Option<DcLink>,
    pub(super) mechanics: Option<Mechanics>,
    pub(super) load: Option<LoadTorque>,
}

/// The board of every case: the comparator armed at 1.25 × the software
/// threshold, a leg's gate signal for the stuck-leg case.
type Board = FaultyBoard<HostBoard>;

impl Harness<'_> {
    fn inject(&mut self, b: &mut Board) {
        b.set_sensor_fault(self.spec.inject.sensor_fault());
        match self.spec.inject {
            Injection::PhaseOpen(k) => b.inner.plant.set_open_phase(Some(k)),
            Injection::Bus(u) => {
                self.dc_link = Some(b.inner.plant.params().dc_link);
                let _ = b.inner.plant.set_dc_link(DcLink::Stiff(u));
            }
            Injection::LoadJam => {
                self.mechanics = Some(b.inner.plant.params().mechanics);
                let _ = b.inner.plant.set_speed(0.0);
                let _ = b.inner.plant.set_mechanics(Mechanics::FixedSpeed);
            }
            Injection::OverhaulingLoad(t0) => {
                let load = b.inner.plant.params().load;
                self.load = Some(load);
                let _ = b.inner.plant.set_load(LoadTorque { t0, ..load });
            }
            Injection::LegStuck(k, d) => b.stuck_leg = Some((k, d)),
            Injection::WatchdogHang => self.hang = true,
            _ => {}
        }
    }

    fn remove(&mut self, b: &mut Board) {
        b.set_sensor_fault(None);
        match self.spec.inject {
            Injection::PhaseOpen(_) => b.inner.plant.set_open_phase(None),
            Injection::LegStuck(..) => b.stuck_leg = None,
            _ => {}
        }
        if let Some(dc) = self.dc_link.take() {
            let _ = b.inner.plant.set_dc_link(dc);
        }
        if let Some(m) = self.mechanics.take() {
            let _ = b.inner.plant.set_mechanics(m);
        }
        if self.load.take().is_some() {
            // A viscous brake (0.1 N·m per rad/s) brings the shaft back
            // below the limit and towards rest without reversing it.
            let _ = b.inner.plant.set_load(LoadTorque {
                t0: 0.0,
                k1: 0.1,
                k2: 0.0,
            });
        }
    }

    fn onset_now(&self, b: &Board) -> bool {
        match self.spec.onset {
            Onset::Injection => true,
            Onset::PlantCurrent(level) => b
                .inner
                .plant
                .phase_currents()
                .iter()
                .any(|i| i.abs() > level),
            Onset::Overspeed => {
                b.inner.plant.speed().abs() > self.cfg.settings().limits.omega_max as f64
            }
            Onset::Temperature => {
                self.temperature > self.cfg.settings().limits.temperature_max as f64
            }
        }
    }
}

impl Hook<Board> for Harness<'_> {
    fn before_step(&mut self, _k: usize, t: f64, b: &mut Board, drive: &mut Drive) {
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
            b.temperature = Some(self.temperature as f32);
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
                b.inner.now,
                WATCHDOG as f32,
                WATCHDOG as f32,
            );
        }
        let Some((td, _)) = self.f.detected else {
            return;
        };
        if matches!(self.stage, Stage::Active | Stage::Removed) {
            if b.inner.enabled {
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

/// The base scenario of every case, with the case's typed edit.
fn base_scenario(spec: &Spec) -> Result<Scenario, String> {
    let set = |k: &str, v: &str| (k.to_string(), v.to_string());
    let sets = vec![
        set("duration", "2.0"),
        set("reference.steps", "[[0.0, 0.0], [0.05, 100.0]]"),
        set("load.steps", "[[0.0, 5.0]]"),
    ];
    let mut sc = Scenario::load("speed-steps", &sets).map_err(|e| e.to_string())?;
    if let Some(edit) = spec.edit {
        sc.edit_drive(spec.fault, edit).map_err(|e| e.to_string())?;
    }
    Ok(sc)
}

/// Runs one case.
fn run_case(sc: &Scenario, spec: &Spec) -> FaultCaseResult {
    let case = &sc.case;
    let mut failures = Vec::new();
    let cfg = match sc.case.drive.try_build() {
        Ok(cfg) => cfg,
        Err(e) => {
            failures.push(Failure::DidNotRun(CaseError::Drive(e)));
            return result(spec, Finding::default(), failures);
        }
    };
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
        removed_at: f64::INFINITY,
        skipped: 0,
        hang: false,
        temperature: 45.0,
        dc_link: None,
        mechanics: None,
        load: None,
    };
    let board = |b| {
        let mut b = FaultyBoard::new(b, 7);
        b.comparator = Some(COMPARATOR);
        b
    };
    let outcome = closed_loop::run::run_on(case, board, &mut h, &mut (), &mut ());
    if let Err(e) = outcome {
        failures.push(Failure::DidNotRun(e));
    }
    failures.extend(verdict(&h.f, spec, sc.meta.duration));
    result(spec, h.f, failures)
}

/// Runs every case.
pub fn run_all() -> Result<Vec<FaultCaseResult>, String> {
    specs()
        .iter()
        .map(|s| Ok(run_case(&base_scenario(s)?, s)))
        .collect()
}
