//! The tool against the virtual board over loopback: the firmware's console
//! code on a simulated board, reached the way a user reaches the real one.
//! Every wait is bounded; every check is on content, not on timing.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::Command;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use common::{scratch, target, tool};
use drive_tool::client::{Client, ClientError};
use drive_tool::commands::{self, StartMode};
use drive_tool::{csv, feed};
use host_sim::scenario::Scenario;
use host_sim::virtual_board::{Core, case_of, tcp};

fn board(speed_up: f64) -> tcp::Running {
    let sc = Scenario::load("startup", &[]).unwrap();
    let core = Core::new(&case_of(&sc)).unwrap();
    tcp::start(core, "127.0.0.1:0", speed_up).unwrap()
}

fn client(b: &tcp::Running) -> Client {
    let mut c = Client::connect(&target(b), 0).unwrap();
    c.timeout = Duration::from_secs(10);
    c
}

/// Pumps until `done` holds, at most `secs` of wall time.
fn pump_until(c: &mut Client, secs: u64, mut done: impl FnMut(&mut Client) -> bool) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(secs) {
        c.pump().unwrap();
        if done(c) {
            return true;
        }
    }
    false
}

#[test]
fn the_cli_starts_the_drive_and_records_it_reaching_100_rad_s() {
    let b = board(4.0);
    let (ok, out, err) = tool(&b, &["info"]);
    assert!(ok, "{err}");
    assert!(out.starts_with("erl-drive "), "{out}");
    assert!(
        out.contains("virtual board") && out.contains("pwm=5000Hz"),
        "{out}"
    );
    let (ok, _, err) = tool(&b, &["ref", "100"]);
    assert!(ok, "{err}");
    let (ok, out, err) = tool(&b, &["start", "speed", "--detach"]);
    assert!(ok && out.trim() == "ok", "{out} {err}");
    let dir = scratch("record");
    let csv_path = dir.join("run.csv");
    let (ok, out, err) = tool(
        &b,
        &[
            "record",
            "--seconds",
            "1",
            "--out",
            csv_path.to_str().unwrap(),
        ],
    );
    assert!(ok, "{err}");
    assert!(
        out.contains("binary stream, 5000 records/s, 0 lost, 0 bad frames"),
        "{out}"
    );
    let rows = csv::read_rows(&csv_path).unwrap();
    // One second of records at every period of 0.2 ms.
    assert!((4990..=5010).contains(&rows.len()), "{}", rows.len());
    let span = rows.last().unwrap().t - rows[0].t;
    assert!((span - 1.0).abs() < 1e-3, "{span}");
    let top = rows.iter().map(|r| r.speed).fold(f64::MIN, f64::max);
    assert!(top >= 99.0, "speed reached only {top} rad/s");
    let end = rows.last().unwrap();
    assert!((end.speed - 100.0).abs() < 2.0, "ends at {}", end.speed);
    assert_eq!((end.speed_ref, end.mode), (100.0, 3));
    // host-sim's figure of it.
    let png = dir.join("run.png");
    let (ok, _, err) = Command::new(env!("CARGO_BIN_EXE_erl-drive"))
        .args([
            "plot",
            csv_path.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ])
        .output()
        .map(|o| {
            (
                o.status.success(),
                (),
                String::from_utf8_lossy(&o.stderr).into_owned(),
            )
        })
        .unwrap();
    assert!(ok, "{err}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(bytes.len() > 20_000, "{} bytes", bytes.len());
    let (ok, out, _) = tool(&b, &["stop"]);
    assert!(ok && out.trim() == "ok");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_parameter_round_trips_and_a_bad_value_changes_nothing() {
    let b = board(1.0);
    let (ok, out, err) = tool(&b, &["set", "speed.k_omega", "-500"]);
    assert!(ok && out.trim() == "ok", "{out} {err}");
    let (ok, out, _) = tool(&b, &["get", "speed.k_omega"]);
    assert!(ok);
    assert_eq!(out.trim(), "-5e2");
    let (ok, _, err) = tool(&b, &["set", "speed.k_omega", "10"]);
    assert!(!ok);
    assert!(
        err.contains("refused: param speed.k_omega must be finite and < 0"),
        "{err}"
    );
    let (_, out, _) = tool(&b, &["get", "speed.k_omega"]);
    assert_eq!(out.trim(), "-5e2", "unchanged");
    let (ok, _, err) = tool(&b, &["get", "speed.nope"]);
    assert!(
        !ok && err.contains("unknown parameter `speed.nope`"),
        "{err}"
    );
    let (ok, out, _) = tool(&b, &["params"]);
    assert!(ok);
    assert!(
        out.lines()
            .any(|l| l.starts_with("motor.j") && l.contains("1.54e-2")),
        "{out}"
    );
}

#[test]
fn a_bad_checksum_is_retried() {
    let b = board(1.0);
    let mut c = client(&b);
    c.corrupt_next_request();
    assert_eq!(c.request("g motor.j").unwrap(), "ok 1.54e-2");
    assert_eq!(c.counters().retries, 1);
    // What the board said to the corrupted line, seen on a raw socket.
    drop(c);
    let mut s = TcpStream::connect(b.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(b"g motor.j *1\n").unwrap();
    let mut line = String::new();
    BufReader::new(&s).read_line(&mut line).unwrap();
    assert_eq!(line, "err bad-checksum\r\n");
}

#[test]
fn a_lost_reply_times_out_with_a_clear_message() {
    // A listener that accepts and never answers.
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    let mut c = Client::connect(&format!("tcp:{addr}"), 0).unwrap();
    let _peer = l.accept().unwrap();
    c.timeout = Duration::from_millis(300);
    let e = c.request("i").unwrap_err();
    assert!(matches!(e, ClientError::Timeout { .. }));
    assert!(
        e.to_string().starts_with("no reply to `i` within 0.3 s"),
        "{e}"
    );
}

#[test]
fn an_injected_fault_is_reported_and_cleared() {
    let b = board(2.0);
    let mut c = client(&b);
    assert_eq!(c.request("v trip").unwrap(), "ok");
    assert!(
        pump_until(&mut c, 10, |c| !c.faults.is_empty()),
        "no fault report"
    );
    assert!(
        c.faults[0].starts_with("fault HardwareOvercurrent t="),
        "{:?}",
        c.faults
    );
    drop(c);
    let (ok, out, _) = tool(&b, &["fault"]);
    assert!(ok && out.starts_with("HardwareOvercurrent t="), "{out}");
    // The cause goes after the trip's periods and the drive's quiet time:
    // a few milliseconds of board time; poll for it, bounded.
    let t0 = Instant::now();
    loop {
        let (_, out, _) = tool(&b, &["fault"]);
        if out.trim_end().ends_with("active=0") {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "cause never cleared: {out}"
        );
    }
    let (ok, out, err) = tool(&b, &["fault", "clear"]);
    assert!(ok && out.trim() == "ok", "{out} {err}");
    let (_, out, _) = tool(&b, &["fault"]);
    assert_eq!(out.trim(), "none");
}

#[test]
fn commission_without_a_nameplate_is_refused_and_save_writes_the_store() {
    let b = board(1.0);
    // Without a nameplate the firmware says what is missing, and the tool
    // passes the refusal on.
    let (ok, _, err) = tool(&b, &["start", "commission", "--detach"]);
    assert!(!ok && err.contains("nameplate.power not set"), "{err}");
    // The virtual board's store takes a save while the drive is idle.
    let (ok, out, err) = tool(&b, &["save"]);
    assert!(ok && out.contains("ok saved slot="), "{out} {err}");
}

#[test]
fn one_client_at_a_time_and_a_dropped_one_changes_nothing() {
    let b = board(2.0);
    let mut first = client(&b);
    assert!(first.request("i").unwrap().starts_with("ok erl-drive"));
    let mut second = TcpStream::connect(b.addr).unwrap();
    second
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut text = String::new();
    second.read_to_string(&mut text).unwrap();
    assert_eq!(text, tcp::BUSY, "refused, then closed");
    // The first client goes; the next one sends half a request and drops.
    drop(first);
    let mut raw = TcpStream::connect(b.addr).unwrap();
    raw.write_all(b"m spe").unwrap();
    std::thread::sleep(Duration::from_millis(50));
    drop(raw);
    let periods = b.stats.periods.load(std::sync::atomic::Ordering::Relaxed);
    let mut c = client(&b);
    let t_s = feed::stream_period(&mut c).unwrap().unwrap();
    assert_eq!(t_s, 2e-4);
    c.start_stream(1).unwrap();
    assert!(pump_until(&mut c, 10, |c| c.records.len() > 10));
    c.stop_stream().unwrap();
    assert!(c.records.iter().all(|r| r.mode == 0), "still idle");
    assert!(
        b.stats.periods.load(std::sync::atomic::Ordering::Relaxed) > periods,
        "the board kept running"
    );
}

#[test]
fn the_stream_carries_60_s_of_records_without_loss() {
    // 60 s of board time at 5 kHz (a record every period), 300 000
    // records, at up to 10× real time (3.6 MB/s over loopback: a loaded
    // machine keeps up; a client that did not would show as dropped
    // chunks below, not pass by luck).
    let b = board(10.0);
    let mut c = client(&b);
    c.request("r s 100").unwrap();
    commands::start(&mut c, StartMode::Speed).unwrap();
    let rec = feed::record(&mut c, 60.0, Some(1), None, &AtomicBool::new(false)).unwrap();
    assert_eq!(rec.lost, 0);
    assert_eq!(rec.bad_frames, 0);
    assert_eq!(c.counters().stray_lines, 0);
    assert!(
        (299_990..=300_010).contains(&rec.samples.len()),
        "{}",
        rec.samples.len()
    );
    let dt_ok = rec
        .samples
        .windows(2)
        .all(|w| ((w[1].t - w[0].t) - 2e-4).abs() < 1e-9);
    assert!(dt_ok, "consecutive periods");
    let end = rec.samples.last().unwrap();
    assert!((end.omega - 100.0).abs() < 2.0, "{}", end.omega);
    assert_eq!(
        b.stats
            .dropped_chunks
            .load(std::sync::atomic::Ordering::Relaxed),
        0
    );
}

#[test]
fn a_plain_python_socket_client_gets_the_firmwares_replies() {
    let b = board(2.0);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python_client.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(b.addr.ip().to_string())
        .arg(b.addr.port().to_string())
        .output()
        .expect("python3 runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("python client: 8 checks passed"),
        "{stdout}"
    );
}

#[test]
fn the_tool_talks_to_the_virtual_board_on_a_pseudo_terminal() {
    let sc = Scenario::load("startup", &[]).unwrap();
    let core = Core::new(&case_of(&sc)).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // The board thread runs until the test process ends.
    std::thread::spawn(move || {
        host_sim::virtual_board::pty::run(core, 1.0, |p| tx.send(p.clone()).unwrap()).unwrap();
    });
    let path = rx.recv_timeout(Duration::from_secs(10)).unwrap();
    let mut c = Client::connect(path.to_str().unwrap(), 115_200).unwrap();
    c.timeout = Duration::from_secs(10);
    assert_eq!(c.request("g motor.j").unwrap(), "ok 1.54e-2");
    assert!(c.request("i").unwrap().contains("virtual board"));
}

#[test]
fn ctrl_c_during_start_stops_the_drive() {
    use std::process::Stdio;
    let b = board(1.0);
    let mut child = Command::new(env!("CARGO_BIN_EXE_erl-drive"))
        .args(["--port", &target(&b), "--timeout", "10", "start", "speed"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait (bounded) for the first status line: the drive is running.
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "ok");
    let status = lines.next().unwrap().unwrap();
    assert!(status.starts_with("t="), "{status}");
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    assert!(child.wait().unwrap().success());
    assert_eq!(
        rest.last().map(String::as_str),
        Some("interrupted: drive stopped (x)"),
        "{rest:?}"
    );
    // The drive is idle again.
    let mut c = client(&b);
    c.start_stream(1).unwrap();
    assert!(pump_until(&mut c, 10, |c| c.records.len() > 10));
    c.stop_stream().unwrap();
    assert!(c.records.iter().all(|r| r.mode == 0), "idle after Ctrl-C");
}
