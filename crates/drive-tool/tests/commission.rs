//! Commissioning from the PC through `erl-drive` alone, against the virtual
//! board serving shipped commission scenarios as they ship (their `[load]`
//! included: the board applies it only while the drive runs): docs/
//! commissioning.md's "On the board" followed command by command. Every
//! wait is bounded.

mod common;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

use common::{scratch, target, tool};
use drive_tool::client::Client;
use firmware_stm32::params::{NameplateField, Path};
use host_sim::commission;
use host_sim::scenario::Scenario;
use host_sim::virtual_board::{Core, case_of, tcp};

fn scenario_path(motor: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../host-sim/scenarios/commission")
        .join(format!("{motor}.toml"))
}

fn scenario(motor: &str) -> Scenario {
    Scenario::load(&scenario_path(motor).display().to_string(), &[])
        .unwrap_or_else(|e| panic!("{e}"))
}

fn board(sc: &Scenario, speed_up: f64) -> tcp::Running {
    let core = Core::new(&case_of(sc)).unwrap();
    tcp::start(core, "127.0.0.1:0", speed_up).unwrap()
}

fn get(b: &tcp::Running, path: &str) -> String {
    let (ok, out, err) = tool(b, &["get", path]);
    assert!(ok, "get {path}: {err}");
    out.trim().to_string()
}

/// docs/commissioning.md's "On the board" through the tool: commission
/// from the scenario's nameplate and save; change a setting and load the
/// saved ones back; run a speed step on the designed drive. The identified
/// set agrees with `host-sim commission` on the same scenario within 1 %.
fn commission_save_load_run(motor: &str) {
    let sc = scenario(motor);
    let b = board(&sc, 1000.0);
    let dir = scratch(motor);
    let json = dir.join("commission.json");
    let from = scenario_path(motor).display().to_string();
    let (ok, out, err) = tool(
        &b,
        &[
            "commission",
            "--from",
            &from,
            "--save",
            "--json",
            &json.display().to_string(),
        ],
    );
    eprintln!("{err}{out}");
    assert!(ok, "{err}");
    for stage in ["dc-levels", "encoder", "mechanics"] {
        assert!(err.contains(&format!("  {stage} started")), "{err}");
    }
    assert!(out.contains("identified (inverse-Γ model"), "{out}");
    assert!(out.contains("ok saved slot=0 seq=1"), "{out}");

    // commission.json in host-sim's format, against host-sim's own run.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["status"], "done");
    let got = |name: &str| -> f64 {
        report["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap_or_else(|| panic!("{name} missing in {report}"))["identified"]
            .as_f64()
            .unwrap()
    };
    let host = commission::run(&sc).unwrap();
    let c = host.outcome.as_ref().unwrap();
    for (name, want) in [
        ("r_s", c.motor.r_s),
        ("l_sigma", c.rated_flux.l_sigma),
        ("r_R", c.motor.r_r),
        ("l_M", c.motor.l_m),
        ("j", c.motor.j),
    ] {
        let e = got(name) / f64::from(want) - 1.0;
        assert!(
            e.abs() < 0.01,
            "{motor} {name}: tool {} host-sim {want} ({:+.2} %)",
            got(name),
            100.0 * e
        );
    }
    assert_eq!(got("encoder_counts") as u32, c.encoder.counts);
    assert_eq!(got("n_p") as u32, c.motor.n_p);
    let stages: Vec<&str> = report["stage_seconds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["stage"].as_str().unwrap())
        .collect();
    assert_eq!(stages, ["dc-levels", "encoder", "mechanics"]);
    let seconds = report["seconds"].as_f64().unwrap();
    assert!(
        (seconds / host.seconds - 1.0).abs() < 0.25,
        "{seconds} s on the board, {} s in host-sim",
        host.seconds
    );
    let peak = report["i_peak_over_i_max"].as_f64().unwrap();
    assert!(peak > 0.9 && peak < 1.1, "{peak}");

    // The designed settings are in use and saved: a change is undone by
    // `recall` (the console's `load`).
    let r_s = get(&b, "motor.r_s");
    let saved: f64 = r_s.parse().unwrap();
    assert!((saved / f64::from(c.motor.r_s) - 1.0).abs() < 0.01, "{r_s}");
    let (ok, _, err) = tool(&b, &["set", "motor.r_s", &format!("{}", saved * 1.2)]);
    assert!(ok, "{err}");
    assert_ne!(get(&b, "motor.r_s"), r_s);
    let (ok, out, err) = tool(&b, &["recall"]);
    assert!(ok && out.starts_with("loaded slot=0 seq=1"), "{out}{err}");
    assert_eq!(get(&b, "motor.r_s"), r_s);

    // A speed step on the designed drive, to half the rated speed, loaded
    // by the scenario's own load once the run has lasted 2 s.
    let n = sc.meta.nameplate.unwrap();
    let half = 0.5 * n.omega();
    let (ok, _, err) = tool(&b, &["ref", &format!("{half:.3}")]);
    assert!(ok, "{err}");
    let (ok, _, err) = tool(&b, &["start", "speed", "--detach"]);
    assert!(ok, "{err}");
    let csv = dir.join("run.csv");
    let (ok, _, err) = tool(
        &b,
        &[
            "record",
            "--seconds",
            "4",
            "--out",
            &csv.display().to_string(),
        ],
    );
    assert!(ok, "{err}");
    let (ok, _, _) = tool(&b, &["stop"]);
    assert!(ok);
    let run = drive_tool::csv::read_run(&csv).unwrap();
    let last = run.rows.last().unwrap();
    let err = (last.speed - half) / half;
    assert!(
        err.abs() < 0.01,
        "{motor}: {} rad/s at the end, {half} asked",
        last.speed
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn krause_3hp_is_commissioned_saved_loaded_and_run_through_the_tool() {
    commission_save_load_run("krause-3hp");
}

#[test]
fn paper_3kw_is_commissioned_saved_loaded_and_run_through_the_tool() {
    commission_save_load_run("paper-3kw");
}

/// A value `s` should accept for the path, different from `v`.
fn candidates(p: Path, v: f64) -> Vec<f64> {
    match p {
        Path::Nameplate(f) => vec![match f {
            NameplateField::Power => 2238.0,
            NameplateField::Voltage => 220.0,
            NameplateField::Current => 8.1,
            NameplateField::Frequency => 60.0,
            NameplateField::Speed => 1710.0,
        }],
        Path::Setting(_) => vec![v * 1.05, v * 0.95, v + 1.0, 2.0, 0.5],
    }
}

#[test]
fn set_and_get_round_trip_every_path_the_console_accepts() {
    let sc = Scenario::load("startup", &[]).unwrap();
    let b = board(&sc, 1.0);
    let (ok, listed, _) = tool(&b, &["params"]);
    assert!(ok);
    for p in Path::all() {
        let name = p.name();
        assert!(
            listed
                .lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "params lacks {name}"
        );
        let before: f64 = get(&b, name).parse().unwrap();
        let mut changed = None;
        for v in candidates(p, before) {
            if v as f32 == before as f32 {
                continue;
            }
            let (ok, _, err) = tool(&b, &["set", name, &format!("{v}")]);
            if ok {
                changed = Some(v);
                break;
            }
            // A refusal names the path and changes nothing.
            assert!(err.contains(name), "{name}: {err}");
            assert_eq!(get(&b, name).parse::<f64>().unwrap(), before, "{name}");
        }
        let v = changed.unwrap_or_else(|| panic!("{name}: no changed value accepted"));
        let back: f64 = get(&b, name).parse().unwrap();
        assert_eq!(back as f32, v as f32, "{name}");
        if let Path::Setting(_) = p {
            let (ok, _, err) = tool(&b, &["set", name, &format!("{before}")]);
            assert!(ok, "{name} back to {before}: {err}");
            assert_eq!(get(&b, name).parse::<f64>().unwrap(), before, "{name}");
        }
    }
}

#[test]
fn ctrl_c_mid_stage_aborts_with_the_inverter_off_and_the_settings_kept() {
    let sc = scenario("krause-3hp");
    // Slow enough that the DC levels last seconds of wall time.
    let b = board(&sc, 2.0);
    // Every setting (`params`, the nameplate aside: the tool sends the
    // plate before it starts).
    let settings = |b: &tcp::Running| -> Vec<String> {
        let (ok, out, err) = tool(b, &["params"]);
        assert!(ok, "{err}");
        out.lines()
            .filter(|l| !l.starts_with("nameplate."))
            .map(str::to_string)
            .collect()
    };
    let kept = settings(&b);
    assert_eq!(kept.len(), firmware_stm32::params::ParamId::ALL.len());
    let mut child = Command::new(env!("CARGO_BIN_EXE_erl-drive"))
        .args(["--port", &target(&b), "--timeout", "10", "commission"])
        .args(["--from", &scenario_path("krause-3hp").display().to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = Vec::new();
    for l in err.by_ref() {
        let l = l.unwrap();
        seen.push(l.clone());
        if l.contains("dc-levels started") {
            break;
        }
    }
    assert!(
        seen.last().is_some_and(|l| l.contains("dc-levels started")),
        "{seen:?}"
    );
    std::thread::sleep(Duration::from_millis(500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let rest: Vec<String> = err.map(|l| l.unwrap()).collect();
    let status = child.wait().unwrap();
    assert!(!status.success(), "an aborted commissioning exits non-zero");
    assert!(
        rest.iter()
            .any(|l| l.contains("interrupted in dc-levels") && l.contains("inverter off")),
        "{rest:?}"
    );
    // Idle, no current, nothing latched, the settings of before in use.
    let mut c = Client::connect(&target(&b), 0).unwrap();
    c.timeout = Duration::from_secs(10);
    assert_eq!(c.request("f").unwrap(), "ok none");
    c.start_stream(1).unwrap();
    let t0 = std::time::Instant::now();
    while c.records.len() < 200 && t0.elapsed() < Duration::from_secs(10) {
        c.pump().unwrap();
    }
    c.stop_stream().unwrap();
    assert!(c.records.len() >= 200);
    for r in c.records.iter().skip(100) {
        assert_eq!(r.mode, 0, "idle");
        assert!(
            r.i_a.abs() < 0.2 && r.i_b.abs() < 0.2,
            "{} {} A",
            r.i_a,
            r.i_b
        );
    }
    drop(c);
    assert_eq!(settings(&b), kept);
}

#[test]
fn start_commission_passes_the_consoles_lines_through_and_ends_with_it() {
    let sc = scenario("krause-3hp");
    let b = board(&sc, 1000.0);
    // Refused without a nameplate, with the console's reason.
    let (ok, _, err) = tool(&b, &["start", "commission"]);
    assert!(!ok);
    assert!(err.contains("nameplate.power not set"), "{err}");
    let n = sc.meta.nameplate.unwrap();
    for (f, v) in ["power", "voltage", "current", "frequency", "speed"]
        .into_iter()
        .zip([n.power, n.voltage, n.current, n.frequency, n.speed])
    {
        let (ok, _, err) = tool(&b, &["set", &format!("nameplate.{f}"), &format!("{v}")]);
        assert!(ok, "nameplate.{f}: {err}");
    }
    let (ok, out, err) = tool(&b, &["start", "commission"]);
    assert!(ok, "{out}{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].starts_with("ok commission u_dc="), "{out}");
    let stages: Vec<&str> = lines
        .iter()
        .filter_map(|l| l.strip_prefix("commission stage "))
        .collect();
    assert_eq!(stages, ["dc-levels", "encoder", "mechanics"]);
    assert!(lines.iter().any(|l| l.starts_with("commission motor r_s=")));
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("commission mechanics j="))
    );
    assert!(
        lines.last().unwrap().starts_with("commission done"),
        "{out}"
    );
}
