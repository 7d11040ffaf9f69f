//! The whole commissioning from a nameplate (`host-sim commission`): the
//! identified parameters against the plant's, the drive designed from them
//! running the speed steps and the position square wave under 2/3 rated
//! torque, and the stops (no motor, an open phase, a locked shaft, a
//! reversed encoder) with the inverter off and nothing written a run could
//! use.

use std::path::PathBuf;

use erl_core::Mode;
use erl_core::commission::Stage;
use host_sim::commission::{self, report::Report};
use host_sim::metrics;
use host_sim::scenario::Scenario;

fn scenario_path(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/commission")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("host-sim-commission-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn value(rep: &Report, name: &str) -> (f64, Option<f64>) {
    let p = rep
        .parameters
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("{name} missing"));
    (p.identified, p.error_rel)
}

/// Commissions `motor` and checks the identified set: R_s within ±3 %,
/// σL_s and R_R (±7 % on the Γ-model Qu machine), L_M (at rated flux) and J within ±5 %, the encoder's counts
/// and direction; the inverter off at the end; every file written.
fn commission_checked(motor: &str) -> (PathBuf, commission::Run) {
    let sc = Scenario::load(&scenario_path(motor), &[]).unwrap_or_else(|e| panic!("{e}"));
    let dir = out_dir(motor);
    let (run, rep) = commission::run_and_write(&sc, &dir).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{}", rep.table());
    assert!(run.outcome.is_ok(), "{:?}", run.outcome.err());
    assert_eq!(run.final_mode, Mode::Idle, "the inverter is off at the end");
    // Qu's machine is the Γ model: its leakage lies all on the rotor side,
    // which the two injection biases' split reads as shared (l_ls 8.7 mH,
    // l_lr 11.6 mH), and it saturates steeply (S = 7). σL_s referred from
    // the biases to the rated flux carries that split (−6.0 %), and the
    // chords' R_R, read against the split, scatter (spread 0.67): R_R moves
    // between −3.4 % and +8.8 % with where the levels end. The other
    // motors have both leakages: ±5 %.
    let bound_gamma = if motor == "qu-2k2" { 0.07 } else { 0.05 };
    for (name, bound) in [
        ("r_s", 0.03),
        ("l_sigma", bound_gamma),
        ("r_R", bound_gamma),
        ("l_M", 0.05),
        ("j", 0.05),
    ] {
        let (id, e) = value(&rep, name);
        let e = e.unwrap();
        assert!(
            e.abs() <= bound,
            "{motor} {name}: {id} is {:+.2} %",
            100.0 * e
        );
    }
    assert_eq!(value(&rep, "encoder_direction").0, 1.0);
    let (counts, e) = value(&rep, "encoder_counts");
    assert!(e.unwrap().abs() < 0.01, "{counts}");
    for f in [
        "commission.json",
        "motor.toml",
        "drive.toml",
        "standstill.png",
        "magnetizing-curve.png",
        "encoder.png",
        "mechanics.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} not written");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("commission.json")).unwrap())
            .unwrap();
    let names: Vec<&str> = json["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    for n in [
        "r_s",
        "l_sigma",
        "r_R",
        "l_M",
        "j",
        "f_v",
        "encoder_counts",
        "encoder_direction",
    ] {
        assert!(names.contains(&n), "{n} not in commission.json");
    }
    (dir, run)
}

/// Commissions `motor` ([`commission_checked`]), then runs the written
/// drive.toml (speed steps) and a file that extends it (the ±240° square
/// wave under the same load).
fn commission_and_run(motor: &str, t_rated: f64, omega_rated: f64) {
    commission_and_run_from(motor, t_rated, omega_rated, 1.0);
}

/// [`commission_and_run`] with the square wave's first move at `first`
/// (s): after the magnetizing of a motor with a long rotor time constant.
fn commission_and_run_from(motor: &str, t_rated: f64, omega_rated: f64, first: f64) {
    let (dir, run) = commission_checked(motor);
    // The written drive: the input's speed steps on the same plant.
    let drive = Scenario::load(dir.join("drive.toml").to_str().unwrap(), &[])
        .unwrap_or_else(|e| panic!("drive.toml: {e}"));
    let designed = &run.outcome.as_ref().unwrap().design.settings;
    let s = &drive.case.drive;
    assert_eq!(s.motor.r_r, designed.motor.r_r);
    assert_eq!(
        s.speed, designed.speed,
        "drive.toml runs the designed speed gains"
    );
    assert_eq!(s.position, designed.position);
    assert_eq!(s.current_speed, designed.current_speed);
    assert_eq!(s.inverter_compensation, designed.inverter_compensation);
    let finished = host_sim::run_one(&drive, &dir.join("speed")).unwrap();
    let m = finished.metrics.unwrap();
    eprintln!("{}", metrics::table(&m));
    assert!(m.fault.is_none(), "{:?}", m.fault);
    for st in &m.steps {
        let step = (st.to - st.from).abs();
        assert!(
            st.overshoot <= 0.02 * step,
            "{motor}: overshoot {} of a {step} rad/s step",
            st.overshoot
        );
        assert!(
            st.steady_state_error <= 0.005 * omega_rated,
            "{motor}: steady-state error {}",
            st.steady_state_error
        );
    }
    assert_eq!(m.load_steps.len(), 1, "the load step is measured");
    let rec = m.load_steps[0]
        .recovery_time
        .expect("the load dip recovers");
    assert!(rec <= 0.1, "{motor}: load dip recovered in {rec} s");
    assert!(
        m.flux.max_error_pct.abs() <= 3.0,
        "{motor}: flux {} %",
        m.flux.max_error_pct
    );

    // A file that extends drive.toml and sets other references: the ±240°
    // square wave under the same load.
    let pos = dir.join("position.toml");
    std::fs::write(
        &pos,
        format!(
            "name = \"{motor}-position\"\nextends = \"drive.toml\"\nduration = {:.3}\n\
             [reference]\nkind = \"position\"\nsteps = [[0.0, 0.0], [{first:.3}, 4.18879], [{:.3}, -4.18879]]\n\
             [load]\nsteps = [[0.0, 0.0], [{:.3}, {:.4}]]\n",
            first + 6.0,
            first + 3.0,
            first - 0.4,
            2.0 / 3.0 * t_rated
        ),
    )
    .unwrap();
    let sc = Scenario::load(pos.to_str().unwrap(), &[]).unwrap_or_else(|e| panic!("{e}"));
    let m = host_sim::run_one(&sc, &dir.join("position"))
        .unwrap()
        .metrics
        .unwrap();
    eprintln!("{}", metrics::table(&m));
    assert!(m.fault.is_none(), "{:?}", m.fault);
    let deg = std::f64::consts::PI / 180.0;
    for st in m.steps.iter().filter(|s| s.from != s.to) {
        assert!(
            st.overshoot <= deg,
            "{motor}: overshoot {} rad",
            st.overshoot
        );
        assert!(
            st.steady_state_error <= 0.5 * deg,
            "{motor}: final error {} rad",
            st.steady_state_error
        );
    }
}

#[test]
fn krause_3hp_from_its_nameplate() {
    commission_and_run("krause-3hp", 12.498, 179.07);
}

#[test]
fn mathworks_4kw_from_its_nameplate() {
    commission_and_run("mathworks-4kw", 26.711, 149.75);
}

#[test]
fn qu_2k2_saturated_gamma_model_from_its_nameplate() {
    commission_and_run("qu-2k2", 14.599, 150.69);
}

#[test]
fn leeson_one_third_hp_from_its_nameplate() {
    commission_and_run("leeson-1-3hp", 0.688, 361.28);
}

#[test]
fn paper_3kw_from_its_nameplate() {
    commission_and_run("paper-3kw", 20.246, 148.18);
}

#[test]
fn krause_50hp_from_its_nameplate() {
    commission_and_run("krause-50hp", 208.91, 178.55);
}

#[test]
fn krause_500hp_from_its_nameplate() {
    commission_and_run_from("krause-500hp", 2008.15, 185.67, 1.475);
}

#[test]
fn krause_2250hp_from_its_nameplate() {
    commission_and_run_from("krause-2250hp", 8970.9, 187.03, 2.70);
}

#[test]
fn mathworks_200hp_from_its_nameplate() {
    commission_and_run_from("mathworks-200hp", 957.11, 155.82, 1.82);
}

#[test]
fn labvolt_175w_from_its_nameplate() {
    commission_and_run("labvolt-8221", 1.0007, 174.88);
}

/// A stopped sequence: its stage, the inverter off, no motor.toml or
/// drive.toml.
fn stops(inject: &str, stage: Stage) {
    let sc = Scenario::load(
        &scenario_path("krause-3hp"),
        &[("commission.inject".into(), inject.into())],
    )
    .unwrap();
    let dir = out_dir(inject);
    let (run, rep) = commission::run_and_write(&sc, &dir).unwrap();
    let e = run
        .outcome
        .err()
        .unwrap_or_else(|| panic!("{inject} did not stop"));
    assert_eq!(e.stage(), stage, "{inject}: {e}");
    assert!(
        matches!(run.final_mode, Mode::Idle | Mode::Fault),
        "{inject}"
    );
    assert_eq!(rep.stopped_at, Some(stage.name()));
    assert!(!dir.join("drive.toml").exists() && !dir.join("motor.toml").exists());
    assert!(dir.join("commission.json").is_file());
    assert!(
        run.seconds < 30.0,
        "{inject}: stopped after {} s",
        run.seconds
    );
}

#[test]
fn no_motor_stops_the_dc_levels() {
    stops("disconnected", Stage::DcLevels);
}

#[test]
fn an_open_phase_stops_the_dc_levels() {
    stops("open-phase-b", Stage::DcLevels);
    stops("open-phase-c", Stage::DcLevels);
}

#[test]
fn a_locked_shaft_or_a_reversed_encoder_stops_the_encoder_stage() {
    stops("locked-shaft", Stage::Encoder);
    stops("reversed-encoder", Stage::Encoder);
}

#[test]
fn a_nameplate_whose_pole_pairs_contradict_its_speed_is_refused() {
    let e = Scenario::load(
        &scenario_path("krause-3hp"),
        &[("nameplate.speed".into(), "1000".into())],
    )
    .unwrap_err();
    assert_eq!(e.key, "nameplate.speed", "{e}");
    // The sequence's own check, for a caller that builds it directly.
    let mut s =
        commission::settings_of(&Scenario::load(&scenario_path("krause-3hp"), &[]).unwrap())
            .unwrap();
    s.nameplate.speed = 1000.0;
    let e = erl_core::commission::sequence::Sequence::new(s).unwrap_err();
    assert_eq!(e.stage(), Stage::Nameplate, "{e}");
}
