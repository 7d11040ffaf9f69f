//! `host-sim faults`: the faults of docs/design.md §7, injected and checked.
//!
//! # Design
//! Each case runs the digital drive at 100 rad/s under 5 N·m (the
//! `speed-steps` drive, board and plant) and injects one fault at 0.3 s.
//! Board faults are injected by a [`closed_loop::faulty::FaultyBoard`]
//! around the simulated board, which implements the same hardware traits
//! (as smoltcp's `FaultInjector` wraps a device): the readings the drive
//! receives (a stuck, offset or NaN current, a stale sample, an encoder cut
//! or noise, a gain drift, a hot heatsink) and the power stage (a stuck gate
//! signal, the overcurrent comparator). Plant faults change the plant
//! through the run's [`closed_loop::run::Hook`] (an open phase, a bus step,
//! a jammed shaft, an overhauling load); timing faults skip the drive's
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

mod catalogue;
mod harness;
mod report;
mod verdict;

pub use harness::{Finding, run_all};
pub use report::{csv, markdown, run_and_report};
pub use verdict::{Failure, FaultCaseResult};

/// When the injection starts (s).
pub(crate) const T_INJECT: f64 = 0.3;
/// The cause is removed this long after the detection (s).
pub(crate) const REMOVE_AFTER: f64 = 0.02;
/// The restart must run this long without a fault (s).
pub(crate) const RUN_AFTER_RESTART: f64 = 0.8;
/// The modelled independent watchdog's period (s), as in the firmware.
pub(crate) const WATCHDOG: f64 = 0.05;
