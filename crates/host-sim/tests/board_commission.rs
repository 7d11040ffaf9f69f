//! `m commission` through the virtual board: the firmware's own console,
//! its commissioning contexts and its settings store against the
//! krause-3hp commission scenario's plant. The nameplate typed in, the
//! progress and result lines, the identified set against `host-sim
//! commission`'s on the same plant, `save`; an abort; an open phase
//! stopping the DC levels with the drive idle and the settings unchanged.

use std::path::PathBuf;

use erl_core::Mode;
use host_sim::board::SimBoard;
use host_sim::commission;
use host_sim::scenario::Scenario;
use host_sim::virtual_board::{Core, case_of};

/// The krause-3hp commission scenario as it ships, its `[load]` included:
/// the virtual board applies a load only while the drive runs (speed or
/// position control), so commissioning sees the shaft free, as `host-sim
/// commission` runs it.
fn scenario() -> Scenario {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/commission/krause-3hp.toml");
    Scenario::load(&path.display().to_string(), &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn ask(c: &mut Core, line: &str) -> String {
    let mut out = Vec::new();
    c.feed(format!("{line}\n").as_bytes(), &mut out);
    String::from_utf8(out).unwrap().trim_end().to_string()
}

/// Runs periods until a line starting with one of `ends` arrives (or
/// `seconds` of board time); every line that arrived.
fn run_until(c: &mut Core, ends: &[&str], seconds: f64) -> Vec<String> {
    let mut lines = Vec::new();
    let mut out = Vec::new();
    for _ in 0..(seconds / c.t_s()) as u64 {
        c.step(&mut out);
        if out.is_empty() {
            continue;
        }
        let text = String::from_utf8(std::mem::take(&mut out)).unwrap();
        for l in text.split("\r\n").filter(|l| !l.is_empty()) {
            lines.push(l.to_string());
        }
        if lines.iter().any(|l| ends.iter().any(|e| l.starts_with(e))) {
            break;
        }
    }
    lines
}

/// `key=<number><unit>` of a line.
fn field(line: &str, key: &str) -> f64 {
    let w = line
        .split(' ')
        .find_map(|w| w.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("{key} missing in {line}"));
    let n: String = w
        .chars()
        .take_while(|ch| ch.is_ascii_digit() || "+-.e".contains(*ch))
        .collect();
    n.parse().unwrap_or_else(|_| panic!("{key}: {w}"))
}

fn set_nameplate(c: &mut Core, sc: &Scenario) {
    let n = sc.meta.nameplate.expect("the scenario's nameplate");
    for (f, v) in [
        ("power", n.power),
        ("voltage", n.voltage),
        ("current", n.current),
        ("frequency", n.frequency),
        ("speed", n.speed),
    ] {
        assert_eq!(ask(c, &format!("s nameplate.{f} {v}")), "ok", "{f}");
    }
}

#[test]
fn commissioning_from_the_console_identifies_the_motor_and_saves() {
    let sc = scenario();
    let mut c = Core::new(&case_of(&sc)).unwrap();
    run_until(&mut c, &[], 0.01);
    assert_eq!(
        ask(&mut c, "m commission"),
        "err commission nameplate.power not set (s nameplate.power <W>)"
    );
    assert_eq!(
        ask(&mut c, "s nameplate.frequency 0"),
        "err param nameplate.frequency must be in [1, 1000] Hz"
    );
    set_nameplate(&mut c, &sc);
    assert_eq!(ask(&mut c, "g nameplate.speed"), "ok 1.71e3");
    let r = ask(&mut c, "m commission");
    assert_eq!(r, "ok commission u_dc=325.0V i_max=13.33A");
    assert_eq!(
        ask(&mut c, "s speed.k_omega -300"),
        "err commissioning: x aborts it"
    );
    assert_eq!(ask(&mut c, "save"), "err commissioning: x aborts it");
    let lines = run_until(&mut c, &["commission done", "commission failed"], 400.0);
    eprintln!("{}", lines.join("\n"));
    let stages: Vec<&str> = lines
        .iter()
        .filter_map(|l| l.strip_prefix("commission stage "))
        .collect();
    assert_eq!(stages, ["dc-levels", "encoder", "mechanics"]);
    let find = |p: &str| {
        lines
            .iter()
            .find(|l| l.starts_with(p))
            .unwrap_or_else(|| panic!("no {p} line in {lines:?}"))
            .clone()
    };
    let motor = find("commission motor ");
    let mech = find("commission mechanics ");
    assert!(
        lines.last().unwrap().starts_with("commission done"),
        "{lines:?}"
    );
    assert_eq!(c.drive().mode(), Mode::Idle, "inverter off at the end");

    // The same identification as `host-sim commission` on this plant (its
    // own tests hold that one against the plant's parameters): the
    // firmware's path (the split evaluation, the board from the profile)
    // changes the timing of the stages by at most a period and the design's
    // sensor-noise figure, not what the standstill and encoder stages find.
    let host = commission::run(&sc).unwrap().outcome.unwrap();
    for (key, want, tol) in [
        ("r_s", host.motor.r_s, 0.01),
        ("l_sigma", host.rated_flux.l_sigma, 0.01),
        ("r_r", host.motor.r_r, 0.01),
        ("l_m", host.motor.l_m, 0.01),
    ] {
        let got = field(&motor, key);
        let e = got / f64::from(want) - 1.0;
        assert!(e.abs() < tol, "{key}: board {got}, host-sim {want}");
    }
    let j = field(&mech, "j");
    assert!(
        (j / f64::from(host.motor.j) - 1.0).abs() < 0.05,
        "j {j} vs {}",
        host.motor.j
    );
    assert_eq!(field(&mech, "counts") as u32, host.encoder.counts);
    assert!(mech.contains("direction=+1"), "{mech}");

    // The designed settings are in use: the console's and the drive's.
    let r_s = ask(&mut c, "g motor.r_s");
    assert_eq!(r_s, format!("ok {}", field_text(&motor, "r_s", "ohm")));
    let in_drive = c.drive().config().settings().motor.r_s;
    assert_eq!(r_s, format!("ok {}", firmware_stm32::fmt::Sci(in_drive)));
    let r = ask(&mut c, "save");
    assert!(r.starts_with("ok saved slot=0 seq=1 bytes="), "{r}");
    assert_eq!(ask(&mut c, "s nameplate.speed 1500"), "ok");
    assert_eq!(ask(&mut c, "load"), "ok loaded slot=0 seq=1");
    assert_eq!(ask(&mut c, "g nameplate.speed"), "ok 1.71e3");

    // Running it again and aborting: the inverter off, no more lines.
    assert!(ask(&mut c, "m commission").starts_with("ok commission"));
    let lines = run_until(&mut c, &["commission stage dc-levels"], 1.0);
    assert!(!lines.is_empty());
    assert_eq!(ask(&mut c, "x"), "ok");
    assert_eq!(c.drive().mode(), Mode::Idle);
    let after = run_until(&mut c, &["commission", "err"], 2.0);
    assert!(after.is_empty(), "{after:?}");
    assert_eq!(ask(&mut c, "g motor.r_s"), r_s, "the settings in use kept");
}

/// The text of `key=<text><unit>`.
fn field_text<'a>(line: &'a str, key: &str, unit: &str) -> &'a str {
    line.split(' ')
        .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))
        .and_then(|w| w.strip_suffix(unit))
        .unwrap_or_else(|| panic!("{key} missing in {line}"))
}

#[test]
fn the_scenarios_load_turns_the_shaft_only_while_the_drive_runs() {
    // Idle for 6 s on krause-3hp's commission scenario: its load steps to
    // 8.3 N·m at 2 s of a run, not of the board's time.
    let sc = scenario();
    let mut c = Core::new(&case_of(&sc)).unwrap();
    let lines = run_until(&mut c, &["fault"], 6.0);
    assert!(lines.is_empty(), "{lines:?}");
    assert_eq!(c.drive().mode(), Mode::Idle);
    assert!(c.plant_speed().abs() < 1e-6, "{}", c.plant_speed());

    // The paper's speed steps (a drive tuned for its motor; 10 N·m from
    // 0.65 s): idle for 2 s, no load and the shaft stays; in a run the load
    // comes on 0.65 s after the start; stopped, it is off again.
    let sc = Scenario::load("speed-steps", &[]).unwrap();
    let mut c = Core::new(&case_of(&sc)).unwrap();
    run_until(&mut c, &["fault"], 2.0);
    assert_eq!(c.load_torque(), 0.0);
    assert!(c.plant_speed().abs() < 1e-6, "{}", c.plant_speed());
    assert_eq!(ask(&mut c, "r s 60"), "ok");
    assert_eq!(ask(&mut c, "m speed"), "ok");
    run_until(&mut c, &["fault"], 0.6);
    assert_eq!(c.load_torque(), 0.0, "0.6 s into the run");
    let lines = run_until(&mut c, &["fault"], 1.4);
    assert!(lines.is_empty(), "{lines:?}");
    assert_eq!(c.load_torque(), 10.0, "2 s into the run");
    assert_eq!(c.drive().mode(), Mode::Speed);
    assert!((c.plant_speed() - 60.0).abs() < 2.0, "{}", c.plant_speed());
    assert_eq!(ask(&mut c, "x"), "ok");
    run_until(&mut c, &["fault"], 0.01);
    assert_eq!(c.load_torque(), 0.0, "stopped");
    // The shaft coasts down, not driven backwards.
    run_until(&mut c, &["fault"], 3.0);
    assert!(c.plant_speed() >= -1e-3, "{}", c.plant_speed());
}

#[test]
fn an_open_phase_stops_the_dc_levels_with_the_drive_idle() {
    let sc = scenario();
    let mut c = Core::new(&case_of(&sc)).unwrap();
    c.board_mut().host_mut().plant.set_open_phase(Some(1));
    run_until(&mut c, &[], 0.01);
    set_nameplate(&mut c, &sc);
    let before = ask(&mut c, "g motor.r_s");
    assert!(ask(&mut c, "m commission").starts_with("ok commission"));
    let lines = run_until(&mut c, &["commission failed", "commission done"], 120.0);
    let last = lines.last().unwrap();
    assert!(
        last.starts_with("commission failed dc-levels: phases b and c do not share the current"),
        "{lines:?}"
    );
    assert!(
        matches!(c.drive().mode(), Mode::Idle | Mode::Fault),
        "{:?}",
        c.drive().mode()
    );
    assert_eq!(c.drive().mode(), Mode::Idle);
    assert_eq!(ask(&mut c, "g motor.r_s"), before);
    assert_eq!(
        ask(&mut c, "s speed.k_omega -300"),
        "ok",
        "the console is free again"
    );
}
