//! The console's `m commission`, `x` during it, and its progress and result
//! lines ([`crate::commission`] shares the sequence with the periodic
//! context).
//!
//! - `m commission` is refused unless the drive is idle, the bus ready,
//!   every `nameplate.*` field set and the plate consistent, and the bus
//!   voltage within the fault limits: `err commission <why>`. Accepted, it
//!   answers `ok commission u_dc=<V> i_max=<A>` (the bus measured now and
//!   the continuous current limit the stages keep below).
//! - While it runs, the console answers only `i`, `x`, `m idle`, `g`, `f`,
//!   `t`, `l` and `b`; anything else gets `err commissioning: x aborts it`.
//!   `x` (or `m idle`) aborts: inverter off, the settings in use before it
//!   back in the drive.
//! - Unsolicited lines: `commission stage <stage>` when the stage changes;
//!   at the end `commission motor …`, `commission mechanics …` and
//!   `commission done …` (the designed settings are then in use; `save`
//!   writes them with the nameplate), or `commission failed <stage>:
//!   <reason>` (inverter off, the previous settings back). Numbers through
//!   [`crate::fmt`]'s [`Sci`]/[`Fixed`], never `core`'s float formatting.

use erl_core::commission::Stage;
use erl_core::commission::sequence::{Progress, Sequence, SequenceError, SequenceSettings};
use erl_core::design::Duty;
use erl_core::{Mode, ReconfigureError};

use super::{Console, DriveAccess, command_error};
use crate::commission::board_of;
use crate::fmt::{Fixed, Sci};
use crate::params::NameplateField;
use crate::protocol::{ModeArg, OutLine, Request};

/// DC levels of the standstill stage (host-sim's default).
pub const LEVELS: u32 = 6;

/// What the console keeps of a commissioning to report it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Report {
    /// The stage last printed.
    stage: Option<Stage>,
    /// Lines of the outcome still to print.
    pending: Option<Outcome>,
    /// Of which this many are printed.
    printed: u8,
}

/// The outcome's numbers (a few words of what the sequence returns).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Outcome {
    Done {
        r_s: f32,
        l_sigma: f32,
        r_r: f32,
        l_m: f32,
        psi: f32,
        n_p: u32,
        j: f32,
        f_v: f32,
        counts: u32,
        direction: i8,
        passes: u32,
    },
    Failed(SequenceError),
}

/// `<lead><stage>: <reason>`: the reply `err commission …` to a refused
/// `m commission`, or the unsolicited `commission failed …` of a stop (a
/// line no client can take for the reply to its own request).
fn failure(out: &mut OutLine, lead: &str, e: &SequenceError) {
    put!(out, lead, e.stage().name(), ": ");
    match *e {
        SequenceError::Stage(id) => {
            put!(out, id.reason.text(), " (value ", Sci(id.value), ")");
        }
        SequenceError::Fault { fault, .. } => {
            put!(out, "protection tripped: ");
            super::fault::kind(out, fault.kind);
        }
        SequenceError::Refused { error, .. } => {
            put!(out, "the drive refused the stage: ", command_error(error));
        }
        SequenceError::Design { error, .. } => {
            let p = error.param();
            put!(out, p.path, " must be ", p.requirement);
        }
    }
}

impl Console {
    /// Requests the console answers while a commissioning runs.
    pub(super) fn allowed_while_commissioning(req: &Request) -> bool {
        matches!(
            req,
            Request::Info
                | Request::Stop
                | Request::Mode(ModeArg::Idle)
                | Request::Get(_)
                | Request::GetNameplate(_)
                | Request::FaultStatus
                | Request::Telemetry(_)
                | Request::Load
                | Request::Stream(_)
        )
    }

    /// `m commission`.
    pub(super) fn start_commission(&mut self, drive: &mut impl DriveAccess, out: &mut OutLine) {
        let e = |out: &mut OutLine, why: &str| {
            put!(out, "err commission ", why);
        };
        if drive.commissioning(|_| ()).is_none() {
            return e(out, "unavailable");
        }
        if !self.power_ready {
            return e(out, "bus-not-ready");
        }
        let (mode, u_dc) = drive.with(|d| (d.mode(), d.telemetry().u_dc));
        match mode {
            Mode::Idle => {}
            Mode::Fault => return e(out, "faulted: clear the fault first (f, f clear)"),
            _ => return e(out, "not-idle: stop the drive first (x)"),
        }
        if let Some(f) = NameplateField::unset(&self.nameplate) {
            put!(
                out,
                "err commission ",
                f.name(),
                " not set (s ",
                f.name(),
                " <",
                f.unit(),
                ">)"
            );
            return;
        }
        let l = &self.settings.limits;
        if !(u_dc > l.u_dc_min && u_dc < l.u_dc_max) {
            put!(
                out,
                "err commission bus u_dc=",
                Fixed(u_dc, 1),
                "V outside limits.u_dc_min..u_dc_max"
            );
            return;
        }
        let board = board_of(self.profile, &self.settings, u_dc);
        let settings = SequenceSettings {
            nameplate: self.nameplate,
            board,
            duty: Duty::DEFAULT,
            levels: LEVELS,
        };
        match Sequence::new(settings) {
            Err(err) => failure(out, "err commission ", &err),
            Ok(seq) => {
                let seq = seq.keeping_board_settings(&self.settings);
                drive.commissioning(|c| c.start(seq));
                self.report = Report::default();
                put!(
                    out,
                    "ok commission u_dc=",
                    Fixed(u_dc, 1),
                    "V i_max=",
                    Fixed(board.i_max, 2),
                    "A"
                );
            }
        }
    }

    /// `x` or `m idle`: a running commissioning is forgotten and the
    /// settings in use before it are back in the drive (the caller has
    /// stopped it). False if none ran.
    pub(super) fn abort_commission(&mut self, drive: &mut impl DriveAccess) -> bool {
        let active = drive
            .commissioning(|c| {
                let a = c.is_active();
                c.abort();
                a
            })
            .unwrap_or(false);
        if active {
            self.report = Report::default();
            self.restore(drive);
        }
        active
    }

    /// The settings in use back in the drive (after a stage swapped in a
    /// design of its own).
    fn restore(&mut self, drive: &mut impl DriveAccess) {
        if let Ok(cfg) = self.settings.try_build() {
            let r: Result<(), ReconfigureError> = drive.with(|d| d.reconfigure(cfg));
            let _ = r;
        }
    }

    /// A commissioning is running (not yet finished and reported).
    pub(super) fn commissioning(&mut self, drive: &mut impl DriveAccess) -> bool {
        self.sync_commission(drive);
        drive.commissioning(|c| c.is_active()).unwrap_or(false)
    }

    /// Takes a finished sequence's outcome: the designed settings adopted,
    /// or the previous ones restored.
    fn sync_commission(&mut self, drive: &mut impl DriveAccess) {
        let Some(Some(p)) = drive.commissioning(|c| c.take_finished()) else {
            return;
        };
        let outcome = match p {
            Progress::Done(c) => {
                // The sequence has swapped these in already.
                self.settings = c.design.settings;
                Outcome::Done {
                    r_s: c.motor.r_s,
                    l_sigma: c.rated_flux.l_sigma,
                    r_r: c.motor.r_r,
                    l_m: c.motor.l_m,
                    psi: c.motor.psi_r_ref,
                    n_p: c.motor.n_p,
                    j: c.motor.j,
                    f_v: c.motor.f_v,
                    counts: c.encoder.counts,
                    direction: c.encoder.direction,
                    passes: c.mechanics_passes,
                }
            }
            Progress::Failed(e) => {
                self.restore(drive);
                Outcome::Failed(e)
            }
            Progress::Running(_) => return,
        };
        self.report.pending = Some(outcome);
        self.report.printed = 0;
    }

    /// The next unsolicited commissioning line, if any (call it until it
    /// returns false): the stage when it changes, then the outcome's lines.
    pub fn poll_commission(&mut self, drive: &mut impl DriveAccess, out: &mut OutLine) -> bool {
        self.sync_commission(drive);
        out.clear();
        if let Some(Some(stage)) = drive.commissioning(|c| c.stage())
            && stage != Stage::Nameplate
            && self.report.stage != Some(stage)
        {
            self.report.stage = Some(stage);
            put!(out, "commission stage ", stage.name());
            return true;
        }
        let Some(outcome) = self.report.pending else {
            return false;
        };
        let line = self.report.printed;
        self.report.printed += 1;
        match (outcome, line) {
            (Outcome::Failed(e), 0) => failure(out, "commission failed ", &e),
            (
                Outcome::Done {
                    r_s,
                    l_sigma,
                    r_r,
                    l_m,
                    psi,
                    n_p,
                    ..
                },
                0,
            ) => put!(
                out,
                "commission motor r_s=",
                Sci(r_s),
                "ohm l_sigma=",
                Sci(l_sigma),
                "H r_r=",
                Sci(r_r),
                "ohm l_m=",
                Sci(l_m),
                "H psi_r=",
                Sci(psi),
                "Wb n_p=",
                n_p
            ),
            (
                Outcome::Done {
                    j,
                    f_v,
                    counts,
                    direction,
                    passes,
                    ..
                },
                1,
            ) => put!(
                out,
                "commission mechanics j=",
                Sci(j),
                "kg_m2 f_v=",
                Sci(f_v),
                "N_m_s encoder counts=",
                counts,
                " direction=",
                if direction < 0 { "-1" } else { "+1" },
                " passes=",
                passes
            ),
            (Outcome::Done { .. }, 2) => put!(
                out,
                "commission done: the designed settings are in use, not saved (save keeps them)"
            ),
            _ => {
                self.report.pending = None;
                return false;
            }
        };
        true
    }
}

#[cfg(test)]
mod tests {
    use erl_core::{Drive, Instant, Measurements, Mode};

    use crate::commission::{Commissioning, WithCommissioning};
    use crate::console::Console;
    use crate::profile::STEVAL_IPM15B as BOARD;
    use crate::protocol::OutLine;

    fn ask(c: &mut Console, d: &mut Drive, k: &mut Commissioning, line: &str) -> OutLine {
        let mut out = OutLine::new();
        let mut both = WithCommissioning {
            drive: d,
            commissioning: k,
        };
        c.handle_line(line.as_bytes(), &mut both, &mut out);
        out
    }

    fn plate(c: &mut Console, d: &mut Drive, k: &mut Commissioning) {
        for line in [
            "s nameplate.power 3000",
            "s nameplate.voltage 380",
            "s nameplate.current 6.9",
            "s nameplate.frequency 50",
            "s nameplate.speed 1415",
        ] {
            assert_eq!(ask(c, d, k, line).as_str(), "ok", "{line}");
        }
    }

    /// One idle period with the bus at `u_dc` (V), for the measured bus.
    fn bus(d: &mut Drive, u_dc: f32) {
        let _ = d.step(&Measurements {
            now: Instant::from_nanos(200_000),
            i_abc: Some([0.0; 3]),
            i_sampled_at: Instant::from_nanos(200_000),
            u_dc: Some(u_dc),
            encoder_count: Some(0),
            ..Default::default()
        });
    }

    #[test]
    fn commissioning_is_refused_with_the_reason_and_changes_nothing() {
        let s = BOARD.drive_settings();
        let mut d = Drive::new(s.try_build().unwrap());
        let mut c = Console::new(&BOARD, s);
        let mut k = Commissioning::new();
        // Without the commissioning context (a bare drive).
        let mut out = OutLine::new();
        c.handle_line(b"m commission", &mut d, &mut out);
        assert_eq!(out.as_str(), "err commission unavailable");
        c.set_power_ready(false);
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "m commission").as_str(),
            "err commission bus-not-ready"
        );
        c.set_power_ready(true);
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "m commission").as_str(),
            "err commission nameplate.power not set (s nameplate.power <W>)"
        );
        plate(&mut c, &mut d, &mut k);
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "m commission").as_str(),
            "err commission bus u_dc=0.0V outside limits.u_dc_min..u_dc_max"
        );
        bus(&mut d, 300.0);
        // A speed that is no synchronous speed's: the plate is refused.
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "s nameplate.speed 1600").as_str(),
            "ok"
        );
        let r = ask(&mut c, &mut d, &mut k, "m commission");
        assert!(
            r.starts_with("err commission nameplate: nameplate.speed must be"),
            "{r}"
        );
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "s nameplate.speed 1415").as_str(),
            "ok"
        );
        assert_eq!(ask(&mut c, &mut d, &mut k, "m calibrate").as_str(), "ok");
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "m commission").as_str(),
            "err commission not-idle: stop the drive first (x)"
        );
        assert_eq!(ask(&mut c, &mut d, &mut k, "x").as_str(), "ok");
        assert!(!k.is_active());
        assert_eq!(d.mode(), Mode::Idle);
    }

    #[test]
    fn a_started_commissioning_holds_the_console_until_x() {
        let s = BOARD.drive_settings();
        let mut d = Drive::new(s.try_build().unwrap());
        let mut c = Console::new(&BOARD, s);
        let mut k = Commissioning::new();
        plate(&mut c, &mut d, &mut k);
        bus(&mut d, 300.0);
        let r = ask(&mut c, &mut d, &mut k, "m commission");
        // The IPM15B's 12 A software trip over 1.5.
        assert_eq!(BOARD.i_phase_max, 12.0);
        assert_eq!(r.as_str(), "ok commission u_dc=300.0V i_max=8.00A");
        assert!(k.is_active());
        assert!(k.poll(&mut d), "the periodic part runs");
        assert_eq!(d.mode(), Mode::Calibrating, "the standstill stage started");
        let mut out = OutLine::new();
        let mut both = WithCommissioning {
            drive: &mut d,
            commissioning: &mut k,
        };
        assert!(c.poll_commission(&mut both, &mut out));
        assert_eq!(out.as_str(), "commission stage dc-levels");
        assert!(!c.poll_commission(&mut both, &mut out), "printed once");
        for line in ["m speed", "r s 10", "s motor.j 1", "save", "f clear"] {
            assert_eq!(
                ask(&mut c, &mut d, &mut k, line).as_str(),
                "err commissioning: x aborts it",
                "{line}"
            );
        }
        assert_eq!(
            ask(&mut c, &mut d, &mut k, "g motor.j").as_str(),
            "ok 1.54e-2"
        );
        assert_eq!(ask(&mut c, &mut d, &mut k, "x").as_str(), "ok");
        assert!(!k.is_active());
        assert_eq!(d.mode(), Mode::Idle);
        assert_eq!(*d.config(), BOARD.drive_settings().try_build().unwrap());
        assert_eq!(ask(&mut c, &mut d, &mut k, "s motor.j 0.02").as_str(), "ok");
    }
}
