//! The console: requests from the UART applied to the drive, replies,
//! unsolicited fault reports and telemetry lines.
//!
//! # Design
//! The console runs at low priority. It reaches the drive only through
//! [`DriveAccess`] (an RTIC lock in the firmware, a plain reference in the
//! tests), for as short as possible: a new parameter set is validated and
//! built here, outside the lock and outside the interrupt, and only the built
//! configuration is swapped in. A refused request changes nothing.
//!
//! The motor's nameplate (`nameplate.*`) is held here with the settings
//! and saved with them; `m commission` runs erl-core's commissioning
//! sequence from it ([`commission`](self::commission) for the requests and
//! lines, [`crate::commission`] for the contexts).

use erl_core::design::Nameplate;
use erl_core::{
    Command, CommandError, ControlMode, Drive, DriveSettings, Fault, PositionReference,
    ReconfigureError, SpeedReference,
};

use crate::commission::Commissioning;
use crate::fmt::{Fixed, Seconds, fixed, sci};
use crate::params::{NO_NAMEPLATE, NameplateField, ParamId};
use crate::profile::{BoardMismatch, BoardProfile};
use crate::protocol::{self, ModeArg, OutLine, ProtoError, Request};
use crate::store::SettingsStore;

pub mod commission;
mod fault;
mod stored;

/// Access to the drive, for the duration of a closure.
pub trait DriveAccess {
    /// Runs `f` with the drive.
    fn with<R>(&mut self, f: impl FnOnce(&mut Drive) -> R) -> R;

    /// Runs `f` with the commissioning shared with the periodic context;
    /// `None` where there is none (then `m commission` answers `err
    /// commission unavailable`).
    fn commissioning<R>(&mut self, f: impl FnOnce(&mut Commissioning) -> R) -> Option<R> {
        let _ = f;
        None
    }
}

impl DriveAccess for Drive {
    fn with<R>(&mut self, f: impl FnOnce(&mut Drive) -> R) -> R {
        f(self)
    }
}

/// The current loop's cost, in CPU cycles, as the firmware measures it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoopLoad {
    /// The last run.
    pub last: u32,
    /// The longest run since boot.
    pub max: u32,
    /// The budget: beyond it the loop trips `DeadlineMissed`.
    pub budget: u32,
}

/// The console's state.
pub struct Console {
    settings: DriveSettings,
    profile: &'static BoardProfile,
    telemetry_hz: u16,
    reported: Option<Fault>,
    load: LoopLoad,
    stream_every: u16,
    power_ready: bool,
    nameplate: Nameplate,
    report: commission::Report,
}

/// `err board …`: what the motor needs and what the board allows (numbers
/// through [`Fixed`], not `core`'s float formatting, which would cost the
/// image about 14 KiB).
fn board_err(out: &mut OutLine, e: &BoardMismatch) {
    let a = |v: f32| Fixed(v, 2);
    match *e {
        BoardMismatch::Magnetizing {
            i_sd,
            i_board,
            i_hw_trip,
        } => put!(
            out,
            "err board i_sd=",
            a(i_sd),
            "A exceeds limit=",
            a(i_board),
            "A (hw trip ",
            a(i_hw_trip),
            "A)"
        ),
        BoardMismatch::Current {
            i_sd,
            i_sq,
            i_peak,
            i_board,
            i_sq_allowed,
            ..
        } => put!(
            out,
            "err board i_peak=",
            a(i_peak),
            "A (i_sd=",
            a(i_sd),
            "A i_sq=",
            a(i_sq),
            "A) exceeds limit=",
            a(i_board),
            "A: speed.i_sq_max <= ",
            a(i_sq_allowed)
        ),
        BoardMismatch::Voltage {
            omega_m,
            u_dc_needed,
            u_dc_board,
        } => put!(
            out,
            "err board u_dc=",
            Fixed(u_dc_needed, 0),
            "V needed at ",
            Fixed(omega_m, 1),
            "rad/s exceeds limit=",
            Fixed(u_dc_board, 0),
            "V"
        ),
    }
}

pub(crate) fn command_error(e: CommandError) -> &'static str {
    match e {
        CommandError::Faulted => "faulted",
        CommandError::CauseActive => "cause-active",
        CommandError::NonFinite => "non-finite",
        CommandError::OutOfRange => "out-of-range",
        CommandError::NotIdle => "not-idle",
    }
}

impl Console {
    /// A console for the drive built from `settings` on `profile`.
    pub fn new(profile: &'static BoardProfile, settings: DriveSettings) -> Self {
        Self {
            settings,
            profile,
            telemetry_hz: 0,
            reported: None,
            load: LoopLoad::default(),
            stream_every: 0,
            power_ready: true,
            nameplate: NO_NAMEPLATE,
            report: commission::Report::default(),
        }
    }

    /// The motor's nameplate (fields not set are 0).
    pub fn nameplate(&self) -> &Nameplate {
        &self.nameplate
    }

    /// Sets the nameplate (the firmware's boot, from the store).
    pub fn set_nameplate(&mut self, n: Nameplate) {
        self.nameplate = n;
    }

    /// Whether the power stage may run (the bus charged and checked, the
    /// inrush limiter bypassed: [`crate::inrush`]). While it is false, a
    /// request to run (`m speed`, `m position`) is refused with
    /// `err bus-not-ready`; stopping and calibrating (PWM off) are not. A
    /// new console allows running: the firmware clears it at boot.
    pub fn set_power_ready(&mut self, ready: bool) {
        self.power_ready = ready;
    }

    /// The parameter set in use.
    pub fn settings(&self) -> &DriveSettings {
        &self.settings
    }

    /// The telemetry rate (Hz, 0 = off).
    pub fn telemetry_hz(&self) -> u16 {
        self.telemetry_hz
    }

    /// The binary stream's decimation: a record every this many control
    /// periods (0 = off).
    pub fn stream_decimation(&self) -> u16 {
        self.stream_every
    }

    /// The frame of period `k` into `out` when the binary stream wants
    /// this period; its length (0: no frame this period).
    pub fn stream_frame(
        &self,
        k: u32,
        drive: &mut impl DriveAccess,
        out: &mut [u8; crate::stream::MAX_FRAME],
    ) -> usize {
        let n = self.stream_every;
        if n == 0 || !k.is_multiple_of(u32::from(n)) {
            return 0;
        }
        let rec = drive.with(|d| crate::stream::Record::from_telemetry(k, &d.telemetry()));
        crate::stream::encode(&rec, out)
    }

    /// Updates the loop load that `l` reports.
    pub fn set_load(&mut self, load: LoopLoad) {
        self.load = load;
    }

    /// Handles one line (without its terminator) and writes the reply;
    /// without a settings store (`save` and `load` answer `err no-store`).
    pub fn handle_line(&mut self, line: &[u8], drive: &mut impl DriveAccess, out: &mut OutLine) {
        self.handle_line_with(line, drive, None, out);
    }

    /// Handles one line with the settings store `store` (the firmware's
    /// flash) for `save` and `load`.
    pub fn handle_line_with(
        &mut self,
        line: &[u8],
        drive: &mut impl DriveAccess,
        store: Option<&mut dyn SettingsStore>,
        out: &mut OutLine,
    ) {
        out.clear();
        let parsed = protocol::parse(line);
        let sealed = matches!(parsed, Ok(l) if l.checksummed);
        // A finished commissioning's settings are adopted before any
        // request reads them.
        let commissioning = self.commissioning(drive);
        match parsed {
            Err(e) => Self::err(out, e.name()),
            Ok(l) if commissioning && !Self::allowed_while_commissioning(&l.request) => {
                Self::err(out, "commissioning: x aborts it");
            }
            Ok(l) => match l.request {
                Request::Save | Request::Recall | Request::Defaults => {
                    self.stored(l.request, drive, store, out)
                }
                r => self.execute(r, drive, out),
            },
        }
        protocol::seal(out, sealed);
    }

    /// The reply to an oversized line (the reader discarded it).
    pub fn too_long(out: &mut OutLine) {
        out.clear();
        Self::err(out, ProtoError::TooLong.name());
    }

    fn err(out: &mut OutLine, reason: &str) {
        put!(out, "err ", reason);
    }

    fn ok(out: &mut OutLine) {
        let _ = out.push_str("ok");
    }

    fn result(out: &mut OutLine, r: Result<(), CommandError>) {
        match r {
            Ok(()) => Self::ok(out),
            Err(e) => Self::err(out, command_error(e)),
        }
    }

    fn execute(&mut self, req: Request, drive: &mut impl DriveAccess, out: &mut OutLine) {
        match req {
            Request::Info => {
                put!(
                    out,
                    concat!("ok erl-drive ", env!("CARGO_PKG_VERSION"), " board=\""),
                    self.profile.name,
                    "\" pwm=",
                    self.profile.pwm_hz,
                    "Hz"
                );
            }
            Request::Stop | Request::Mode(ModeArg::Idle) => {
                let r = drive.with(|d| d.command(Command::Stop));
                self.abort_commission(drive);
                Self::result(out, r);
            }
            Request::Mode(ModeArg::Commission) => self.start_commission(drive, out),
            Request::GetNameplate(f) => {
                let _ = out.push_str("ok ");
                sci(out, f.get(&self.nameplate));
            }
            Request::SetNameplate(f, v) => self.set_nameplate_field(f, v, out),
            Request::Mode(ModeArg::Speed | ModeArg::Position) if !self.power_ready => {
                Self::err(out, "bus-not-ready");
            }
            // The motor-versus-board check: a motor whose magnetizing plus
            // torque current does not fit the board never runs on it.
            Request::Mode(ModeArg::Speed | ModeArg::Position)
                if self.profile.check_motor(&self.settings, 0.0).is_err() =>
            {
                if let Err(e) = self.profile.check_motor(&self.settings, 0.0) {
                    board_err(out, &e);
                }
            }
            // A speed the board's bus cannot reach with this motor (one the
            // drive accepts at all: beyond its overspeed limit it answers).
            Request::SpeedRef(v)
                if v.abs() <= self.settings.limits.omega_max
                    && self.profile.check_motor(&self.settings, v.abs()).is_err() =>
            {
                if let Err(e) = self.profile.check_motor(&self.settings, v.abs()) {
                    board_err(out, &e);
                }
            }
            Request::Mode(ModeArg::Speed) => {
                let r = drive.with(|d| d.command(Command::Run(ControlMode::Speed)));
                Self::result(out, r);
            }
            Request::Mode(ModeArg::Position) => {
                let r = drive.with(|d| d.command(Command::Run(ControlMode::Position)));
                Self::result(out, r);
            }
            Request::Mode(ModeArg::Calibrate) => {
                let r = drive.with(|d| d.command(Command::Calibrate));
                Self::result(out, r);
            }
            Request::SpeedRef(v) => {
                let r = drive.with(|d| {
                    d.set_speed_reference(SpeedReference {
                        omega: v,
                        omega_dot: 0.0,
                    })
                });
                Self::result(out, r);
            }
            Request::PositionRef(v) => {
                let r = drive.with(|d| {
                    d.set_position_reference(PositionReference {
                        theta: v,
                        theta_dot: 0.0,
                        theta_ddot: 0.0,
                    })
                });
                Self::result(out, r);
            }
            Request::Get(p) => {
                let _ = out.push_str("ok ");
                sci(out, p.get(&self.settings));
            }
            Request::Set(p, v) => self.set(p, v, drive, out),
            Request::FaultStatus => {
                let (fault, active) = drive.with(|d| (d.fault(), d.fault_cause_active()));
                match fault {
                    None => {
                        let _ = out.push_str("ok none");
                    }
                    Some(f) => {
                        let _ = out.push_str("ok ");
                        fault_text(out, &f);
                        put!(out, " active=", active as u8);
                    }
                }
            }
            Request::FaultClear => {
                let r = drive.with(|d| d.command(Command::ClearFault));
                if r.is_ok() {
                    self.reported = None;
                }
                Self::result(out, r);
            }
            Request::Telemetry(hz) => {
                self.telemetry_hz = hz;
                Self::ok(out);
            }
            Request::Stream(n) => {
                self.stream_every = n;
                let _ = out.push_str("ok ");
                sci(out, self.settings.t_s);
            }
            // Handled by `stored`.
            Request::Save | Request::Recall | Request::Defaults => Self::err(out, "no-store"),
            Request::Load => {
                let l = self.load;
                put!(
                    out, "ok last=", l.last, " max=", l.max, " budget=", l.budget, " cycles"
                );
            }
        }
    }

    fn set_nameplate_field(&mut self, f: NameplateField, v: f32, out: &mut OutLine) {
        match f.set(&self.nameplate, v) {
            Ok(n) => {
                self.nameplate = n;
                Self::ok(out);
            }
            Err(req) => {
                put!(out, "err param ", f.name(), " must be ", req, " ", f.unit());
            }
        }
    }

    fn set(&mut self, p: ParamId, v: f32, drive: &mut impl DriveAccess, out: &mut OutLine) {
        let candidate = p.set(&self.settings, v);
        match candidate.try_build() {
            Ok(cfg) => match drive.with(|d| d.reconfigure(cfg)) {
                Ok(()) => {
                    self.settings = candidate;
                    Self::ok(out);
                }
                // Not reachable from the parameter table today (it has no
                // structural parameter), but answered, not ignored.
                Err(ReconfigureError::Structural { field }) => {
                    put!(
                        out,
                        "err param ",
                        field,
                        " must be unchanged while the inverter runs"
                    );
                }
            },
            Err(e) => {
                put!(out, "err param ", e.path, " must be ", e.requirement);
            }
        }
    }

    /// A `fault …` line when the drive has latched a fault not yet reported.
    pub fn poll_fault(&mut self, drive: &mut impl DriveAccess, out: &mut OutLine) -> bool {
        let fault = drive.with(|d| d.fault());
        if fault.is_some() && fault != self.reported {
            self.reported = fault;
            out.clear();
            let _ = out.push_str("fault ");
            if let Some(f) = fault {
                fault_text(out, &f);
            }
            return true;
        }
        if fault.is_none() {
            self.reported = None;
        }
        false
    }

    /// A telemetry line: `T t mode Ω Ω* θ i_sd i_sq i_sq* ψ̂ u_dc T̂_L R̂_r`.
    ///
    /// `t_ms` is the time since boot (ms), printed as seconds with three
    /// decimals, exact however long the board has run.
    pub fn telemetry(drive: &mut impl DriveAccess, t_ms: u64, out: &mut OutLine) {
        let tel = drive.with(|d| d.telemetry());
        out.clear();
        let _ = out.push_str("T ");
        seconds(out, t_ms.saturating_mul(1_000_000), 3);
        put!(out, " ", tel.mode);
        for (v, dec) in [
            (tel.omega, 2),
            (tel.omega_ref, 2),
            (tel.theta, 4),
            (tel.i_dq.d, 3),
            (tel.i_dq.q, 3),
            (tel.i_dq_ref.q, 3),
            (tel.psi_rd_est, 4),
            (tel.u_dc, 1),
            (tel.t_l_est, 2),
            (tel.r_r_est, 4),
        ] {
            let _ = out.push(' ');
            fixed(out, v, dec);
        }
    }
}

/// `ns` nanoseconds as seconds with `decimals` (≤ 9) digits, truncated:
/// exact at any uptime (an `f32` of seconds would lose the milliseconds
/// after four hours).
fn seconds(out: &mut OutLine, ns: u64, decimals: u32) {
    put!(out, Seconds(ns, decimals));
}

/// `<kind> t=<s> value=<v> limit=<l>`.
fn fault_text(out: &mut OutLine, f: &Fault) {
    fault::kind(out, f.kind);
    let _ = out.push_str(" t=");
    seconds(out, f.t.nanos(), 4);
    let _ = out.push_str(" value=");
    sci(out, f.value);
    let _ = out.push_str(" limit=");
    sci(out, f.limit);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::{BoardProfile, STEVAL_IHM023V3 as DEFAULT_IHM023V3, STEVAL_IPM15B};
    use erl_core::{Instant, Measurements, Mode};

    /// The paper's motor on the board that can drive it.
    fn setup() -> (Console, Drive) {
        on(&STEVAL_IPM15B)
    }

    fn on(p: &'static BoardProfile) -> (Console, Drive) {
        let s = p.drive_settings();
        let d = Drive::new(s.try_build().unwrap());
        (Console::new(p, s), d)
    }

    #[test]
    fn a_motor_the_board_cannot_drive_never_runs() {
        // The paper's motor on the STEVAL-IHM023V3: refused, naming both
        // currents.
        let (mut c, mut d) = on(&DEFAULT_IHM023V3);
        let r = ask(&mut c, &mut d, "m speed");
        assert_eq!(
            r.as_str(),
            "err board i_sd=6.19A exceeds limit=5.60A (hw trip 6.25A)"
        );
        assert_eq!(d.mode(), Mode::Idle);
        // On the IPM15B it runs; 150 rad/s needs more than its 400 V bus.
        let (mut c, mut d) = setup();
        assert_eq!(ask(&mut c, &mut d, "m speed").as_str(), "ok");
        let r = ask(&mut c, &mut d, "r s 150");
        assert!(r.starts_with("err board u_dc="), "{r}");
        assert!(r.ends_with("exceeds limit=400V"), "{r}");
        assert_eq!(d.speed_reference().omega, 0.0);
        assert_eq!(ask(&mut c, &mut d, "r s -100").as_str(), "ok");
        // A torque-current limit beyond the board: refused with the limit
        // that fits.
        let (mut c, mut d) = setup();
        assert_eq!(ask(&mut c, &mut d, "s speed.i_sq_max 12").as_str(), "ok");
        let r = ask(&mut c, &mut d, "m speed");
        assert!(r.ends_with("speed.i_sq_max <= 9.57"), "{r}");
    }

    fn ask(c: &mut Console, d: &mut Drive, line: &str) -> OutLine {
        let mut out = OutLine::new();
        c.handle_line(line.as_bytes(), d, &mut out);
        out
    }

    #[test]
    fn a_session() {
        let (mut c, mut d) = setup();
        assert!(ask(&mut c, &mut d, "i").starts_with("ok erl-drive"));
        assert_eq!(ask(&mut c, &mut d, "g speed.k_omega").as_str(), "ok -1e3");
        assert_eq!(ask(&mut c, &mut d, "s speed.k_omega -500").as_str(), "ok");
        assert_eq!(c.settings().speed.k_omega, -500.0);
        assert_eq!(
            d.config().speed_smc().map(|c| c.k_omega()),
            Some(-500.0),
            "swapped into the drive"
        );
        assert_eq!(ask(&mut c, &mut d, "r s 50").as_str(), "ok");
        assert_eq!(d.speed_reference().omega, 50.0);
        assert_eq!(ask(&mut c, &mut d, "m speed").as_str(), "ok");
        assert_eq!(d.mode(), Mode::Calibrating);
        assert_eq!(ask(&mut c, &mut d, "x").as_str(), "ok");
        assert_eq!(d.mode(), Mode::Idle);
        assert_eq!(ask(&mut c, &mut d, "f").as_str(), "ok none");
        assert_eq!(ask(&mut c, &mut d, "t 20").as_str(), "ok");
        assert_eq!(c.telemetry_hz(), 20);
        assert_eq!(ask(&mut c, &mut d, "b 5").as_str(), "ok 2e-4");
        assert_eq!(c.stream_decimation(), 5);
        let mut frame = [0u8; crate::stream::MAX_FRAME];
        assert_eq!(c.stream_frame(7, &mut d, &mut frame), 0, "not a 5th period");
        let n = c.stream_frame(10, &mut d, &mut frame);
        let rec = crate::stream::decode_frame(&mut frame[1..n - 1]).unwrap();
        assert_eq!((rec.k, rec.omega_ref), (10, 50.0));
        assert_eq!(ask(&mut c, &mut d, "b 0").as_str(), "ok 2e-4");
        assert_eq!(c.stream_frame(10, &mut d, &mut frame), 0, "off");
        c.set_load(LoopLoad {
            last: 2100,
            max: 2600,
            budget: 30600,
        });
        assert_eq!(
            ask(&mut c, &mut d, "l").as_str(),
            "ok last=2100 max=2600 budget=30600 cycles"
        );
    }

    #[test]
    fn refused_requests_change_nothing() {
        let (mut c, mut d) = setup();
        let before_settings = *c.settings();
        let before_cfg = *d.config();
        for (line, reply) in [
            (
                "s speed.k_omega 10",
                "err param speed.k_omega must be finite and < 0",
            ),
            (
                "s speed.reaching.delta0 1.5",
                "err param speed.reaching.delta0 must be in (0, 1)",
            ),
            (
                "s limits.u_dc_min 1000",
                "err param limits.u_dc_min must be in (0, u_dc_max)",
            ),
            (
                "s observer.bandwidth 1e6",
                "err param observer.bandwidth must be > 0 and at most 0.5/t_s",
            ),
            ("r s 1e4", "err out-of-range"),
            ("r s nan", "err bad-argument"),
            ("s speed.k_omega", "err missing-argument"),
            ("bogus", "err unknown-command"),
        ] {
            assert_eq!(ask(&mut c, &mut d, line).as_str(), reply, "{line}");
        }
        assert_eq!(*c.settings(), before_settings);
        assert_eq!(*d.config(), before_cfg);
        assert_eq!(d.speed_reference().omega, 0.0);
        // A bus not yet charged and checked: no run request goes through.
        c.set_power_ready(false);
        for line in ["m speed", "m position"] {
            assert_eq!(ask(&mut c, &mut d, line).as_str(), "err bus-not-ready");
            assert_eq!(d.mode(), erl_core::Mode::Idle);
        }
        assert_eq!(ask(&mut c, &mut d, "m idle").as_str(), "ok");
        c.set_power_ready(true);
    }

    #[test]
    fn checksummed_requests_get_checksummed_replies() {
        let (mut c, mut d) = setup();
        let body = "g motor.j";
        let req = std::format!("{body} *{}", protocol::checksum(body.as_bytes()));
        let out = ask(&mut c, &mut d, &req);
        let (reply, n) = out.rsplit_once(" *").unwrap();
        assert_eq!(reply, "ok 1.54e-2");
        assert_eq!(
            n.parse::<u8>().unwrap(),
            protocol::checksum(reply.as_bytes())
        );
        let bad = std::format!("{body} *{}", protocol::checksum(body.as_bytes()) ^ 7);
        assert_eq!(ask(&mut c, &mut d, &bad).as_str(), "err bad-checksum");
    }

    #[test]
    fn faults_are_reported_once_and_cleared_only_when_gone() {
        let (mut c, mut d) = setup();
        let m = |k: u64, u_dc: f32| Measurements {
            now: Instant::from_nanos(k * 200_000),
            i_abc: Some([0.0; 3]),
            i_sampled_at: Instant::from_nanos(k * 200_000),
            u_dc: Some(u_dc),
            encoder_count: Some(0),
            ..Default::default()
        };
        d.step(&m(0, 300.0)).unwrap();
        let _ = d.step(&m(1, 500.0)); // above this board's 400 V
        let mut out = OutLine::new();
        assert!(c.poll_fault(&mut d, &mut out));
        assert!(
            out.starts_with("fault DcOvervoltage t=0.0002 value=5e2 limit=4e2"),
            "{out}"
        );
        assert!(!c.poll_fault(&mut d, &mut out), "reported once");
        assert_eq!(ask(&mut c, &mut d, "f clear").as_str(), "err cause-active");
        assert_eq!(ask(&mut c, &mut d, "m speed").as_str(), "err faulted");
        // The cause is gone once the checks pass for CLEAR_QUIET_PERIODS steps.
        let _ = d.step(&m(2, 300.0));
        assert!(ask(&mut c, &mut d, "f").ends_with("active=1"));
        for k in 3..2 + erl_core::CLEAR_QUIET_PERIODS as u64 {
            let _ = d.step(&m(k, 300.0));
        }
        assert!(ask(&mut c, &mut d, "f").ends_with("active=0"));
        assert_eq!(ask(&mut c, &mut d, "f clear").as_str(), "ok");
        assert_eq!(d.mode(), Mode::Idle);
    }

    #[test]
    fn telemetry_line_has_its_fields() {
        let (_, mut d) = setup();
        let mut out = OutLine::new();
        Console::telemetry(&mut d, 1_500, &mut out);
        assert_eq!(out.split(' ').count(), 13, "{out}");
        assert!(out.starts_with("T 1.500 0 "), "{out}");
        // The last field is the rotor-resistance estimate (the nominal R_r
        // before any adaptation).
        assert!(out.ends_with(" 1.8400"), "{out}");
        Console::telemetry(&mut d, 86_400_007, &mut out);
        assert!(out.starts_with("T 86400.007 0 "), "{out}");
    }
}
