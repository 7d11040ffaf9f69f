//! The virtual board: the firmware's own console and protocol code and the
//! same `Drive`, against im-plant, paced to real time, behind a TCP port or
//! a pseudo-terminal. A host tool, picocom or a script talks to it as to the
//! NUCLEO's virtual COM port and gets the same replies, byte for byte.
//!
//! # Design
//! [`Core`] is the board without any I/O: bytes in, bytes out, periods run
//! on request. It reads lines as the firmware's console task does (`\r` or
//! `\n` ends a line, an empty line is ignored, an overlong one is discarded
//! and answered `err too-long`), hands them to
//! [`firmware_stm32::console::Console`], and writes each reply, fault report
//! and telemetry line with `\r\n`, as the firmware's `send` does. Binary
//! stream frames ([`firmware_stm32::stream`]) go out after the period they
//! record.
//!
//! The sensors' noise is drawn from the scenario's seed again when a
//! commissioning starts: a commissioning on the virtual board identifies
//! the same motor whenever it is started, and sees the noise `host-sim
//! commission` sees from its first period (the identification's own
//! repeatability under other noise draws is measured there, not here).
//!
//! The board's settings store is RAM ([`firmware_stm32::store::model`]'s
//! flash, told whether the inverter is on): `save` and `load` work as on
//! the board and are forgotten when it stops. Commissioning (`m commission`)
//! runs as on the board: [`Commissioning::poll`] once per period after the
//! drive's step, the long evaluations and the progress lines with the
//! console's other work after it.
//!
//! One request exists only here: `v trip` holds the board's hardware break
//! input active for [`TRIP_PERIODS`] periods (closed-loop's
//! [`FaultyBoard`] comparator at a level every sample exceeds: the
//! inverter's overcurrent comparator firing), so a test can see a fault latch, be reported and be
//! cleared. The firmware answers `v` with `err unknown-command`.
//!
//! [`serve`] runs a core on its own thread at `speed_up` times real time
//! and connects one client at a time from a TCP listener ([`tcp`]) or a
//! pseudo-terminal ([`pty`]).

pub mod pty;
pub mod tcp;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError};
use std::time::{Duration, Instant as WallClock};

use closed_loop::board::{HostBoard, SimBoard};
use closed_loop::case::{Start, Step};
use closed_loop::faulty::FaultyBoard;
use erl_core::hal::{apply, read_measurements};
use erl_core::{Drive, Instant, Mode};
use firmware_stm32::commission::{Commissioning, WithCommissioning, evaluate_pending};
use firmware_stm32::console::{Console, LoopLoad};
use firmware_stm32::profile::{BoardProfile, STEVAL_IHM023V3};
use firmware_stm32::protocol::{self, MAX_LINE, OutLine};
use firmware_stm32::store::format::board_id;
use firmware_stm32::store::model::ModelFlash;
use firmware_stm32::store::{Pages, SettingsStore, Store};
use firmware_stm32::stream::MAX_FRAME;
use im_plant::plant::LoadTorque;

use crate::scenario::{HostCase, Scenario};

/// Periods the `v trip` request holds the break input active.
pub const TRIP_PERIODS: u32 = 10;

/// The scenario as the virtual board's case: the only place that reads
/// host-sim's scenario types. The board starts as a real one does, at rest,
/// unmagnetized and idle, whatever the scenario's start; the scenario's
/// reference is not used (the client sends references); its parameter
/// events are not applied. Its load profile is the load of a *run*: its
/// clock starts each time the drive enters speed or position control, and
/// while the drive is in any other mode (idle, calibrating, magnetizing,
/// commissioning, faulted) the shaft carries no load torque (the load's
/// speed-proportional terms, which only brake, stay). An idle drive is
/// never spun into a fault by the scenario's own load, and commissioning
/// sees the shaft free, as `host-sim commission` runs it.
pub fn case_of(sc: &Scenario) -> HostCase {
    let mut case = sc.case.clone();
    case.start = Start::Rest;
    case
}

/// Why a board could not be built.
#[derive(Debug)]
pub struct BoardError(pub String);

impl std::fmt::Display for BoardError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BoardError {}

/// The board without I/O.
pub struct Core {
    drive: Drive,
    board: FaultyBoard<HostBoard>,
    console: Console,
    t_s: f64,
    t_s_ns: u64,
    load: Vec<Step>,
    load_at: usize,
    load_now: f64,
    load_k1: f64,
    load_k2: f64,
    /// The period the present run (speed or position control) started.
    run_since: Option<u64>,
    /// The scenario's seed, and whether a commissioning ran last period.
    seed: u64,
    commissioning_seen: bool,
    /// Periods run.
    k: u64,
    line: Vec<u8>,
    discarding: bool,
    trip_left: u32,
    next_telemetry_ms: u64,
    load_meter: LoopLoad,
    commissioning: Commissioning,
    store: Store<ModelFlash>,
}

impl Core {
    /// A board for `case` (at rest, idle).
    pub fn new(case: &HostCase) -> Result<Self, BoardError> {
        let bad = |what: &str| BoardError(format!("the scenario's {what} does not build"));
        let cfg = case.drive.try_build().map_err(|_| bad("controller"))?;
        let plant = closed_loop::run::initial_plant(case).map_err(|_| bad("plant"))?;
        let board = closed_loop::run::board(case, plant).map_err(|_| bad("inverter"))?;
        let pwm_hz = (1.0 / case.t_s).round() as u32;
        // The simulated board: the info reply names it, and its limits are
        // the scenario's (the console checks a motor against the profile's
        // current and bus limits before it runs it); its current scaling
        // and dead time are the scenario's too (commissioning reads the
        // sensor's resolution and the dead time from the profile); the rest
        // is the firmware's default profile, which the console does not
        // read.
        let l = &case.drive.limits;
        let sensor = &case.current_sensors[0];
        let dead_time_ns = (case.inverter.dead_time * 1e9).round() as u32;
        let profile: &'static BoardProfile = Box::leak(Box::new(BoardProfile {
            name: "virtual board (host-sim, im-plant)",
            id: "virtual",
            pwm_hz,
            i_phase_max: l.i_phase_max,
            i_hw_trip: l.i_phase_max * 1.25,
            i_rated_peak: l.i_phase_max,
            u_dc_max: l.u_dc_max,
            u_dc_min: l.u_dc_min,
            shunt: sensor.gain as f32,
            amp_gain: 1.0,
            sense_inverted: false,
            amp_bias: sensor.bias as f32,
            v_ref: sensor.adc.v_ref as f32,
            adc_max: ((1u32 << sensor.adc.bits.min(16)) - 1) as u16,
            dead_time_ns,
            min_dead_time_ns: dead_time_ns,
            encoder_lines: case.drive.encoder_counts_per_rev / 4,
            ..STEVAL_IHM023V3
        }));
        let budget = (case.t_s * SYSCLK_HZ * 0.9) as u32;
        Ok(Self {
            drive: Drive::new(cfg),
            board: FaultyBoard::new(board, case.seed),
            console: Console::new(profile, case.drive),
            t_s: case.t_s,
            t_s_ns: (case.t_s * 1e9).round() as u64,
            load: case.load.to_vec(),
            load_at: 0,
            load_now: f64::NAN,
            load_k1: case.plant.load.k1,
            load_k2: case.plant.load.k2,
            run_since: None,
            seed: case.seed,
            commissioning_seen: false,
            k: 0,
            line: Vec::with_capacity(MAX_LINE),
            discarding: false,
            trip_left: 0,
            next_telemetry_ms: 0,
            load_meter: LoopLoad {
                budget,
                ..LoopLoad::default()
            },
            commissioning: Commissioning::new(),
            store: Store::new(ModelFlash::new(case.seed), board_id(profile), Pages::Usable),
        })
    }

    /// The control period (s).
    pub fn t_s(&self) -> f64 {
        self.t_s
    }

    /// Periods run since the start.
    pub fn periods(&self) -> u64 {
        self.k
    }

    /// The drive (for tests).
    pub fn drive(&self) -> &Drive {
        &self.drive
    }

    /// The simulated board (for tests: an open phase, a sensor fault).
    pub fn board_mut(&mut self) -> &mut FaultyBoard<HostBoard> {
        &mut self.board
    }

    /// The plant's speed (rad/s).
    pub fn plant_speed(&self) -> f64 {
        self.board.host().plant.speed()
    }

    /// The load torque the plant carries now (N·m; see [`case_of`]).
    pub fn load_torque(&self) -> f64 {
        if self.load_now.is_nan() {
            0.0
        } else {
            self.load_now
        }
    }

    /// A client went away: a partial line is dropped, nothing else changes.
    pub fn drop_partial_line(&mut self) {
        self.line.clear();
        self.discarding = false;
    }

    /// Reads request bytes; replies go to `out`.
    pub fn feed(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        for &b in bytes {
            match b {
                b'\n' | b'\r' => {
                    let mut reply = OutLine::new();
                    if self.discarding {
                        Console::too_long(&mut reply);
                        self.discarding = false;
                    } else if self.line.is_empty() {
                        continue;
                    } else {
                        let line = std::mem::take(&mut self.line);
                        if !self.board_request(&line, &mut reply) {
                            self.console.set_load(self.load_meter);
                            self.console.handle_line_with(
                                &line,
                                &mut WithCommissioning {
                                    drive: &mut self.drive,
                                    commissioning: &mut self.commissioning,
                                },
                                Some(&mut self.store as &mut dyn SettingsStore),
                                &mut reply,
                            );
                        }
                        self.line = line;
                    }
                    self.line.clear();
                    send(out, &reply);
                }
                _ if self.discarding => {}
                _ => {
                    if self.line.len() >= MAX_LINE {
                        self.discarding = true;
                        self.line.clear();
                    } else {
                        self.line.push(b);
                    }
                }
            }
        }
    }

    /// `v trip` (optionally checksummed): the virtual board's own request.
    fn board_request(&mut self, line: &[u8], reply: &mut OutLine) -> bool {
        let (body, sealed) = match line.windows(2).rposition(|w| w == b" *") {
            Some(at) => {
                let digits = std::str::from_utf8(&line[at + 2..]).ok();
                match digits.and_then(|d| d.parse::<u8>().ok()) {
                    Some(n) if n == protocol::checksum(&line[..at]) => (&line[..at], true),
                    _ => return false,
                }
            }
            None => (line, false),
        };
        let mut words = body.split(|&b| b == b' ').filter(|w| !w.is_empty());
        if words.next() != Some(b"v") {
            return false;
        }
        reply.clear();
        match (words.next(), words.next()) {
            (Some(b"trip"), None) => {
                self.trip_left = TRIP_PERIODS;
                let _ = reply.push_str("ok");
            }
            _ => {
                let _ = reply.push_str("err bad-argument");
            }
        }
        protocol::seal(reply, sealed);
        true
    }

    /// Runs one control period; its stream frame, fault report and
    /// telemetry line go to `out`.
    pub fn step(&mut self, out: &mut Vec<u8>) {
        let now = Instant::from_nanos(self.k * self.t_s_ns);
        self.board.host_mut().now = now;
        let t_l = self.run_load();
        if t_l != self.load_now {
            let _ = self.board.host_mut().plant.set_load(LoadTorque {
                t0: t_l,
                k1: self.load_k1,
                k2: self.load_k2,
            });
            self.load_now = t_l;
        }
        // The overcurrent comparator at a level every sample exceeds: the
        // break input is active for the trip's periods.
        self.board.comparator = (self.trip_left > 0).then_some(f64::NEG_INFINITY);
        self.trip_left = self.trip_left.saturating_sub(1);

        let wall = WallClock::now();
        let m = read_measurements(&mut self.board, now);
        let outcome = self.drive.step(&m);
        apply(&mut self.board, &outcome);
        // The store's interlock sees the inverter as TIM1's MOE would.
        self.store.flash().inverter = matches!(outcome, Ok(erl_core::PwmCommand::On(_)));
        // The step's host time, as cycles of the STM32's 170 MHz clock.
        let cycles = (wall.elapsed().as_secs_f64() * SYSCLK_HZ) as u32;
        self.load_meter.last = cycles;
        self.load_meter.max = self.load_meter.max.max(cycles);
        // The firmware's periodic commissioning task, after the loop.
        self.commissioning.poll(&mut self.drive);
        // A commissioning sees the sensors' noise from the scenario's seed
        // on from the period its first stage runs, as `host-sim commission`
        // does from its first period: the same identification whenever it
        // is started.
        let commissioning = self.commissioning.is_active();
        if commissioning && !self.commissioning_seen {
            self.board.host_mut().rng = im_plant::Rng::new(self.seed);
        }
        self.commissioning_seen = commissioning;
        let mut frame = [0u8; MAX_FRAME];
        let n = self
            .console
            .stream_frame(self.k as u32, &mut self.drive, &mut frame);
        out.extend_from_slice(&frame[..n]);
        self.board.advance(self.t_s);
        self.k += 1;
        self.after_period(out);
    }

    /// What the console task does between requests: fault reports and
    /// telemetry at its rate (board time).
    fn after_period(&mut self, out: &mut Vec<u8>) {
        let mut line = OutLine::new();
        if self.console.poll_fault(&mut self.drive, &mut line) {
            send(out, &line);
        }
        let mut both = WithCommissioning {
            drive: &mut self.drive,
            commissioning: &mut self.commissioning,
        };
        evaluate_pending(&mut both);
        while self.console.poll_commission(&mut both, &mut line) {
            send(out, &line);
        }
        let hz = self.console.telemetry_hz();
        let t_ms = self.k * self.t_s_ns / 1_000_000;
        if hz > 0 && t_ms >= self.next_telemetry_ms {
            self.next_telemetry_ms = t_ms + (1000 / u64::from(hz)).max(1);
            Console::telemetry(&mut self.drive, t_ms, &mut line);
            send(out, &line);
        }
    }

    /// The load torque of this period: the profile at the run's time while
    /// the drive runs, none otherwise (see [`case_of`]).
    fn run_load(&mut self) -> f64 {
        // The mechanical stage runs the speed loop too: not a run.
        let running = matches!(self.drive.mode(), Mode::Speed | Mode::Position)
            && !self.commissioning.is_active();
        match (running, self.run_since) {
            (true, None) => {
                self.run_since = Some(self.k);
                self.load_at = 0;
            }
            (false, Some(_)) => self.run_since = None,
            _ => {}
        }
        match self.run_since {
            Some(k0) => self.load_value((self.k - k0) as f64 * self.t_s),
            None => 0.0,
        }
    }

    fn load_value(&mut self, t: f64) -> f64 {
        while self.load_at + 1 < self.load.len() && self.load[self.load_at + 1].at <= t + 1e-12 {
            self.load_at += 1;
        }
        self.load.get(self.load_at).map_or(0.0, |s| s.value)
    }
}

/// The STM32G474's clock (Hz), for the `l` reply's cycle counts.
const SYSCLK_HZ: f64 = 170e6;

fn send(out: &mut Vec<u8>, line: &OutLine) {
    out.extend_from_slice(line.as_bytes());
    out.extend_from_slice(b"\r\n");
}

/// What a transport tells the board.
pub enum Event {
    /// A client connected; its output goes through this channel.
    Connected(SyncSender<Vec<u8>>),
    /// Bytes from the client.
    Bytes(Vec<u8>),
    /// The client went away.
    Disconnected,
}

/// Counters of a running board.
#[derive(Debug, Default)]
pub struct Stats {
    /// Output chunks dropped because the client did not drain them.
    pub dropped_chunks: std::sync::atomic::AtomicU64,
    /// Periods run.
    pub periods: std::sync::atomic::AtomicU64,
}

/// Most periods run between two looks at the input (bounds a request's
/// latency when the simulation cannot keep up).
const MAX_BATCH: u64 = 500;

/// Runs `core` at `speed_up` × real time until `stop`, with its client
/// events from `events`.
pub fn serve(
    mut core: Core,
    speed_up: f64,
    events: Receiver<Event>,
    stop: Arc<AtomicBool>,
    stats: Arc<Stats>,
) {
    let start = WallClock::now();
    let mut client: Option<SyncSender<Vec<u8>>> = None;
    let mut out = Vec::with_capacity(64 * 1024);
    let per_second = speed_up / core.t_s();
    while !stop.load(Ordering::Relaxed) {
        loop {
            match events.try_recv() {
                Ok(Event::Connected(tx)) => client = Some(tx),
                Ok(Event::Bytes(b)) => core.feed(&b, &mut out),
                Ok(Event::Disconnected) => {
                    client = None;
                    core.drop_partial_line();
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let due = (start.elapsed().as_secs_f64() * per_second) as u64;
        let n = due.saturating_sub(core.periods()).min(MAX_BATCH);
        for _ in 0..n {
            core.step(&mut out);
        }
        stats.periods.store(core.periods(), Ordering::Relaxed);
        if !out.is_empty() {
            let chunk = std::mem::replace(&mut out, Vec::with_capacity(64 * 1024));
            if let Some(tx) = &client {
                match tx.try_send(chunk) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => {
                        stats.dropped_chunks.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(TrySendError::Disconnected(_)) => client = None,
                }
            }
        }
        if n < MAX_BATCH {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

/// `host-sim board`: runs the board of `sc` until killed, on `listen` or a
/// pseudo-terminal, printing where to connect.
pub fn run_cli(sc: &Scenario, listen: &str, pty: bool, speed_up: f64) -> Result<(), String> {
    if !(speed_up.is_finite() && speed_up > 0.0) {
        return Err(format!("--speed-up {speed_up}: must be finite and > 0"));
    }
    let core = Core::new(&case_of(sc)).map_err(|e| e.to_string())?;
    if pty {
        return pty::run(core, speed_up, |path| {
            println!(
                "virtual board on {} ({speed_up}× real time)",
                path.display()
            );
        })
        .map_err(|e| format!("pseudo-terminal: {e}"));
    }
    let running =
        tcp::start(core, listen, speed_up).map_err(|e| format!("--listen {listen}: {e}"))?;
    println!(
        "virtual board listening on {} ({speed_up}× real time)",
        running.addr
    );
    running.wait();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn core() -> Core {
        let sc = Scenario::load("startup", &[]).unwrap();
        Core::new(&case_of(&sc)).unwrap()
    }

    fn ask(c: &mut Core, line: &str) -> String {
        let mut out = Vec::new();
        c.feed(line.as_bytes(), &mut out);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn replies_are_the_firmware_consoles_with_crlf() {
        let mut c = core();
        assert_eq!(ask(&mut c, "g motor.j\r\n"), "ok 1.54e-2\r\n");
        assert_eq!(ask(&mut c, "\r\n\n"), "", "empty lines get no reply");
        assert_eq!(ask(&mut c, "q\n"), "err unknown-command\r\n");
        let long = "i".repeat(MAX_LINE + 5) + "\n";
        assert_eq!(ask(&mut c, &long), "err too-long\r\n");
        assert!(ask(&mut c, "i\n").starts_with("ok erl-drive "));
        assert!(ask(&mut c, "i\n").contains("board=\"virtual board"));
        // A partial line dropped by a client that went away is not run.
        assert_eq!(ask(&mut c, "m spe"), "");
        c.drop_partial_line();
        assert_eq!(ask(&mut c, "f\n"), "ok none\r\n");
        assert_eq!(c.drive().mode(), erl_core::Mode::Idle);
    }

    #[test]
    fn the_drive_starts_and_reaches_its_reference() {
        let mut c = core();
        assert_eq!(ask(&mut c, "r s 100\n"), "ok\r\n");
        assert_eq!(ask(&mut c, "m speed\n"), "ok\r\n");
        let mut out = Vec::new();
        for _ in 0..(1.5 / c.t_s()) as usize {
            c.step(&mut out);
        }
        assert!(out.is_empty(), "no telemetry asked for");
        assert_eq!(c.drive().mode(), erl_core::Mode::Speed);
        assert!((c.plant_speed() - 100.0).abs() < 2.0, "{}", c.plant_speed());
    }

    #[test]
    fn a_trip_latches_is_reported_and_clears() {
        let mut c = core();
        assert_eq!(ask(&mut c, "v trip\n"), "ok\r\n");
        let mut out = Vec::new();
        c.step(&mut out);
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(
            text.starts_with("fault HardwareOvercurrent t=0.0000"),
            "{text}"
        );
        assert_eq!(ask(&mut c, "f clear\n"), "err cause-active\r\n");
        for _ in 0..TRIP_PERIODS + erl_core::CLEAR_QUIET_PERIODS + 2 {
            c.step(&mut out);
        }
        assert_eq!(ask(&mut c, "f clear\n"), "ok\r\n");
        assert_eq!(ask(&mut c, "f\n"), "ok none\r\n");
        assert_eq!(ask(&mut c, "v jump\n"), "err bad-argument\r\n");
    }
}
