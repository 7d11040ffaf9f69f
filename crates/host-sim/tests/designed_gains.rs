//! Gains from `erl_core::design` (`[controller] gains = "designed"`): the
//! bounds of docs/gain-design.md on a motor other than the paper's, and the
//! shipped `speed-steps`/`position-square` bounds on the paper's motor with
//! designed gains.

use host_sim::metrics::{self, Metrics};
use host_sim::scenario::Scenario;
use host_sim::sim::run_drive;

fn run(path: &str, set: &[(&str, &str)]) -> Metrics {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let sc = Scenario::load(path, &set).unwrap_or_else(|e| panic!("{e}"));
    let r = run_drive(&sc).expect("the case runs");
    let m = metrics::compute(&sc, &r);
    eprintln!("{}", metrics::table(&m));
    m
}

/// Krause's 3 hp motor, rated 1710 rpm = 179.07 rad/s and 12.50 N·m: speed
/// steps of 2/3, 1/2, −2/3 rated against 2/3 rated torque.
#[test]
fn krause_3hp_speed_steps_meet_the_design_bounds() {
    let m = run("scenarios/designed/krause-3hp-speed.toml", &[]);
    let rated = 179.07;
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        assert!(s.overshoot_pct <= 2.0, "overshoot {} %", s.overshoot_pct);
        assert!(
            s.steady_state_error_max <= 0.005 * rated,
            "steady-state error {}",
            s.steady_state_error_max
        );
        assert!(s.settling_time.is_some());
    }
    let l = &m.load_steps[0];
    assert!(l.recovery_time.is_some_and(|t| t <= 0.1), "{l:?}");
    assert!(m.flux.max_error_pct.abs() <= 3.0, "{:?}", m.flux);
}

/// The same motor: a ±240° square wave against 2/3 rated torque.
/// Krause's 50 hp motor, rated 1705 rpm = 178.55 rad/s: the same steps and
/// load, with the board's dead time fed forward by the design.
#[test]
fn krause_50hp_speed_steps_meet_the_design_bounds() {
    let m = run("scenarios/designed/krause-50hp-speed.toml", &[]);
    let rated = 178.55;
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        assert!(s.overshoot_pct <= 2.0, "overshoot {} %", s.overshoot_pct);
        assert!(s.steady_state_error_max <= 0.005 * rated, "{s:?}");
    }
    let l = &m.load_steps[0];
    assert!(l.recovery_time.is_some_and(|t| t <= 0.1), "{l:?}");
    assert!(m.flux.max_error_pct.abs() <= 3.0, "{:?}", m.flux);
}

#[test]
fn krause_3hp_position_square_meets_the_design_bounds() {
    let m = run("scenarios/designed/krause-3hp-position.toml", &[]);
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        assert!(
            s.overshoot <= 1f64.to_radians(),
            "overshoot {} rad",
            s.overshoot
        );
        assert!(
            s.steady_state_error_max <= 0.5f64.to_radians(),
            "final error {} rad",
            s.steady_state_error_max
        );
    }
    assert!(m.flux.max_error_pct.abs() <= 3.0, "{:?}", m.flux);
}

/// With the dead time the design's rules assume away (0 instead of 1 µs),
/// the same design on the same motor holds the flux within 1 %: what is
/// left of the ±3 % is the inverter's voltage error inside the d layer.
#[test]
fn without_dead_time_the_flux_holds_within_one_percent() {
    let m = run(
        "scenarios/designed/krause-3hp-speed.toml",
        &[("plant.inverter.dead_time", "0.0")],
    );
    assert!(m.fault.is_none());
    assert!(m.flux.max_error_pct.abs() <= 1.0, "{:?}", m.flux);
}

/// The paper's motor with designed gains against the bounds the shipped
/// `speed-steps` test asserts.
#[test]
fn paper_motor_with_designed_gains_meets_the_speed_steps_bounds() {
    let m = run("scenarios/designed/paper-speed.toml", &[]);
    assert!(m.fault.is_none());
    for s in &m.steps {
        assert!(s.rise_time.is_some_and(|t| t < 0.08), "{s:?}");
        assert!(s.settling_time.is_some_and(|t| t < 0.1), "{s:?}");
        assert!(s.overshoot < 0.5, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    let l = &m.load_steps[0];
    assert!(
        l.dip < 3.0 && l.recovery_time.is_some_and(|t| t < 0.05),
        "{l:?}"
    );
    assert!(m.flux.max_error_pct.abs() < 2.0 && m.flux.max_abs_flux_rq < 0.01);
}

/// … and the bounds of the shipped `position-square` test.
#[test]
fn paper_motor_with_designed_gains_meets_the_position_square_bounds() {
    let m = run("scenarios/designed/paper-position.toml", &[]);
    assert!(m.fault.is_none());
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        assert!(s.overshoot < 0.01, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    assert!(m.flux.max_error_pct.abs() < 2.0);
}

/// The designed drive's speed integral tracks the error while limited; a
/// file's own `anti_windup` wins, and the paper's drive holds it.
#[test]
fn the_speed_anti_windup_is_designed_unless_the_file_gives_one() {
    use erl_core::speed::AntiWindup;
    let path = "scenarios/designed/krause-3hp-speed.toml";
    let designed = Scenario::load(path, &[]).unwrap();
    assert_eq!(designed.case.drive.speed.anti_windup, AntiWindup::Track);
    let own = Scenario::load(
        path,
        &[("controller.speed.anti_windup".into(), "\"hold\"".into())],
    )
    .unwrap();
    assert_eq!(own.case.drive.speed.anti_windup, AntiWindup::Hold);
    let paper = Scenario::load("speed-steps", &[]).unwrap();
    assert_eq!(paper.case.drive.speed.anti_windup, AntiWindup::Hold);
    let Err(e) = Scenario::load(
        "speed-steps",
        &[("controller.speed.anti_windup".into(), "\"wind\"".into())],
    ) else {
        panic!("accepted");
    };
    assert_eq!(e.key, "controller.speed.anti_windup", "{e}");
}

/// The design's adaptation reaches the scenario: its gains for the rotor,
/// its current floor for the motor, its frequency floor for the board and
/// its transient gate on the filtered lag (dropped once, the gate closed on
/// the slip's ripple and kept the estimate settling on 19 of 200 generated
/// motors' warming runs) and its gate's rate for the motor's ramp; a file's
/// own values win.
#[test]
fn the_designed_adaptation_reaches_the_scenario() {
    use erl_core::adapt::{MrasSettings, RotorAdaptation};
    let path = "scenarios/designed/krause-3hp-speed.toml";
    let mras = |set: &[(String, String)]| match Scenario::load(path, set)
        .unwrap()
        .case
        .drive
        .rotor_adaptation
    {
        RotorAdaptation::Mras(m) => m,
        RotorAdaptation::Off => panic!("adaptation off"),
    };
    let d = MrasSettings::DEFAULT;
    let designed = mras(&[]);
    assert!(designed.filtered_gate);
    assert_ne!(designed.k_i, d.k_i);
    assert_ne!(designed.i_sq_min, d.i_sq_min);
    assert!(designed.omega_s_min >= d.omega_s_min);
    assert!(designed.omega_s_dot_max >= d.omega_s_dot_max);
    let own = mras(&[("controller.rotor_adaptation.k_i".into(), "12.5".into())]);
    assert_eq!(own.k_i, 12.5);
    assert!(own.filtered_gate);
    let own = mras(&[(
        "controller.rotor_adaptation.omega_s_dot_max".into(),
        "250.0".into(),
    )]);
    assert_eq!(own.omega_s_dot_max, 250.0);
}

/// The design's errors name the scenario key.
#[test]
fn design_errors_name_the_key() {
    let path = "scenarios/designed/krause-3hp-speed.toml";
    // 1200 rpm at 60 Hz is a synchronous speed: no slip.
    let Err(e) = Scenario::load(path, &[("controller.design.speed".into(), "1200".into())]) else {
        panic!("accepted");
    };
    assert_eq!(e.key, "controller.design.speed", "{e}");
    // 1140 rpm: three pole pairs, the motor has two.
    let Err(e) = Scenario::load(path, &[("controller.design.speed".into(), "1140".into())]) else {
        panic!("accepted");
    };
    assert_eq!(e.key, "controller.design.speed", "{e}");
    assert!(e.reason.contains("n_p"), "{e}");
    // The file's own gains need no nameplate; designed ones do.
    let Err(e) = Scenario::load(
        "speed-steps",
        &[("controller.gains".into(), "designed".into())],
    ) else {
        panic!("accepted");
    };
    assert_eq!(e.key, "controller.design", "{e}");
}
