//! The verdict of a fault case: what must hold, as typed failures.

use std::fmt;

use closed_loop::case::CaseError;
use erl_core::{CommandError, FaultKind, Mode};

use super::RUN_AFTER_RESTART;
use super::catalogue::Spec;
use super::harness::Finding;

/// The result of one fault case.
#[derive(Clone, Debug)]
pub struct FaultCaseResult {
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
    pub failures: Vec<Failure>,
}

/// Why a fault case failed.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// The case could not run.
    DidNotRun(CaseError),
    /// A fault before the injection.
    FalseTrip(FaultKind),
    /// No fault was reported.
    NotDetected,
    /// Another fault than the expected one was reported.
    WrongKind {
        /// What the drive reported.
        reported: FaultKind,
        /// What the catalogue expects.
        expected: FaultKind,
    },
    /// Detected later than the bound.
    Late {
        /// Detection time from the onset (s).
        after: f64,
        /// The bound (s).
        bound: f64,
    },
    /// Detected, but the onset was never seen.
    NoOnset,
    /// The inverter switched after the detection.
    InverterOn,
    /// The fault did not stay latched.
    NotLatched,
    /// A restart was accepted with the fault latched.
    RestartNotRefused,
    /// Clearing with the cause present was not refused as `CauseActive`.
    ClearedWhileActive(Option<Result<(), CommandError>>),
    /// The fault never cleared after the cause was removed.
    NeverCleared,
    /// The restart after the clear was refused.
    RestartFailed(Option<Result<(), CommandError>>),
    /// A fault after the restart.
    FaultAfterRestart(FaultKind),
    /// The restart did not reach speed control.
    NoSpeedControl(Option<Mode>),
    /// The case ended before the restart had run long enough.
    EndedTooSoon,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::DidNotRun(e) => write!(f, "the case did not run: {e}"),
            Self::FalseTrip(k) => write!(f, "false trip before the injection: {k:?}"),
            Self::NotDetected => f.write_str("not detected"),
            Self::WrongKind { reported, expected } => {
                write!(f, "reported {reported:?}, expected {expected:?}")
            }
            Self::Late { after, bound } => write!(
                f,
                "detected after {:.2} ms, bound {:.2} ms",
                after * 1e3,
                bound * 1e3
            ),
            Self::NoOnset => f.write_str("no onset"),
            Self::InverterOn => f.write_str("the inverter was on after the detection"),
            Self::NotLatched => f.write_str("the fault did not stay latched"),
            Self::RestartNotRefused => f.write_str("a restart was not refused"),
            Self::ClearedWhileActive(r) => {
                write!(f, "clearing with the cause present gave {r:?}")
            }
            Self::NeverCleared => f.write_str("never cleared after the cause was removed"),
            Self::RestartFailed(r) => write!(f, "restart after the clear gave {r:?}"),
            Self::FaultAfterRestart(k) => write!(f, "fault after the restart: {k:?}"),
            Self::NoSpeedControl(m) => write!(
                f,
                "after the restart the drive reached {m:?}, not speed control"
            ),
            Self::EndedTooSoon => f.write_str("the case ended too soon after the restart"),
        }
    }
}

/// The detection time from the onset (s), if both were seen.
pub(super) fn detection(f: &Finding) -> Option<f64> {
    match (f.onset, f.detected) {
        (Some(o), Some((td, _))) => Some(td - o),
        _ => None,
    }
}

/// Whether `reported` is the kind `spec` expects (any phase, if it says so).
fn expected_kind(spec: &Spec, reported: FaultKind) -> bool {
    reported == spec.expect
        || (spec.any_phase
            && core::mem::discriminant(&reported) == core::mem::discriminant(&spec.expect))
}

/// What is wrong with a case's finding, against its catalogue entry, for a
/// case of `duration` seconds.
pub(super) fn verdict(f: &Finding, spec: &Spec, duration: f64) -> Vec<Failure> {
    let mut failures = Vec::new();
    let detection = detection(f);
    if let Some(ft) = f.false_trip {
        failures.push(Failure::FalseTrip(ft.kind));
    }
    match f.detected {
        None => failures.push(Failure::NotDetected),
        Some((_, fault)) if !expected_kind(spec, fault.kind) => failures.push(Failure::WrongKind {
            reported: fault.kind,
            expected: spec.expect,
        }),
        Some(_) => {}
    }
    match detection {
        Some(d) if d > spec.bound + 1e-9 => failures.push(Failure::Late {
            after: d,
            bound: spec.bound,
        }),
        Some(_) => {}
        None if f.detected.is_some() => failures.push(Failure::NoOnset),
        None => {}
    }
    if !f.off {
        failures.push(Failure::InverterOn);
    }
    if !f.latched {
        failures.push(Failure::NotLatched);
    }
    if f.restart_refused != Some(true) {
        failures.push(Failure::RestartNotRefused);
    }
    if spec.visible_when_off && f.clear_while_active != Some(Err(CommandError::CauseActive)) {
        failures.push(Failure::ClearedWhileActive(f.clear_while_active));
    }
    if f.cleared_at.is_none() {
        failures.push(Failure::NeverCleared);
    }
    if f.cleared_at.is_some() && f.restarted != Some(Ok(())) {
        failures.push(Failure::RestartFailed(f.restarted));
    }
    if let Some(a) = f.after_restart {
        failures.push(Failure::FaultAfterRestart(a.kind));
    }
    if f.cleared_at.is_some() && f.mode_after_restart != Some(Mode::Speed) {
        failures.push(Failure::NoSpeedControl(f.mode_after_restart));
    }
    if let Some(c) = f.cleared_at
        && c + RUN_AFTER_RESTART > duration
    {
        failures.push(Failure::EndedTooSoon);
    }
    failures
}

/// The result record of a case.
pub(super) fn result(spec: &Spec, finding: Finding, failures: Vec<Failure>) -> FaultCaseResult {
    FaultCaseResult {
        fault: spec.fault,
        injection: spec.injection,
        expected: spec.expect,
        detection: detection(&finding),
        finding,
        bound: spec.bound,
        bound_text: spec.bound_text,
        visible_when_off: spec.visible_when_off,
        failures,
    }
}
