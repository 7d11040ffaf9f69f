//! Bad scenario input is rejected with the key path and the reason, before
//! anything runs.

use erl_drive::sim::scenario::Scenario;

fn error_of(name: &str, key: &str, value: &str) -> (String, String) {
    let e = Scenario::load(name, &[(key.to_string(), value.to_string())])
        .expect_err(&format!("{key} = {value} must be refused"));
    (e.key, e.reason)
}

#[test]
fn the_shipped_scenarios_load() {
    for (name, _) in erl_drive::sim::scenario::BUILTIN {
        Scenario::load(name, &[]).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn an_unknown_key_is_named() {
    let (key, reason) = error_of("speed-steps", "controller.speed.k_omegaa", "-300.0");
    assert_eq!(key, "controller.speed.k_omegaa");
    assert!(reason.contains("unknown field"), "{reason}");
}

#[test]
fn a_wrong_type_is_named() {
    let (key, reason) = error_of("speed-steps", "plant.machine.r_s", "\"big\"");
    assert_eq!(key, "plant.machine.r_s");
    assert!(reason.contains("invalid type"), "{reason}");
}

#[test]
fn out_of_range_values_are_named_by_their_toml_path() {
    for (key, value, expect) in [
        (
            "controller.speed.reaching.delta0",
            "1.5",
            "controller.speed.reaching.delta0",
        ),
        (
            "controller.speed.k_omega",
            "300.0",
            "controller.speed.k_omega",
        ),
        (
            "controller.current_speed.reaching_q.p",
            "0",
            "controller.current_speed.reaching_q.p",
        ),
        (
            "controller.observer.bandwidth",
            "1e6",
            "controller.observer.bandwidth",
        ),
        ("plant.machine.l_m", "0.5", "plant.machine.l_m"),
        ("plant.mechanics.j", "-1.0", "plant.mechanics.j"),
        (
            "plant.inverter.dead_time",
            "-1e-6",
            "plant.inverter.dead_time",
        ),
        (
            "plant.current_sensor.gain",
            "0.0",
            "plant.current_sensor.gain",
        ),
        ("sampling.t_s", "1.0", "sampling.t_s"),
        ("duration", "-1.0", "duration"),
    ] {
        let (k, reason) = error_of("speed-steps", key, value);
        assert_eq!(k, expect, "{key} = {value}: {reason}");
        assert!(!reason.is_empty());
    }
}

#[test]
fn non_finite_values_are_named() {
    for key in [
        "controller.motor.r_r",
        "plant.machine.r_r",
        "controller.speed.reaching.k",
    ] {
        for v in ["nan", "inf", "-inf"] {
            let (k, _) = error_of("speed-steps", key, v);
            assert_eq!(k, key, "{key} = {v}");
        }
    }
}

#[test]
fn bad_time_series_are_named_by_index() {
    let (k, _) = error_of(
        "speed-steps",
        "reference.steps",
        "[[0.0, 0.0], [0.5, 1.0], [0.4, 2.0]]",
    );
    assert_eq!(k, "reference.steps[2][0]");
    let (k, _) = error_of("speed-steps", "load.steps", "[[0.0, nan]]");
    assert_eq!(k, "load.steps[0][1]");
}

#[test]
fn a_speed_reference_the_drive_would_refuse_is_named() {
    // speed-steps' drive limits Ω to 200 rad/s (controller.limits.omega_max).
    let (k, reason) = error_of(
        "speed-steps",
        "reference.steps",
        "[[0.0, 0.0], [0.5, 100.0], [1.0, -297.0]]",
    );
    assert_eq!(k, "reference.steps[2][1]");
    assert!(reason.contains("omega_max = 200"), "{reason}");
    // At the limit is refused too (the drive refuses |Ω*| >= omega_max) ...
    let (k, _) = error_of("speed-steps", "reference.steps", "[[0.0, 200.0]]");
    assert_eq!(k, "reference.steps[0][1]");
    // ... and just under it runs.
    Scenario::load(
        "speed-steps",
        &[("reference.steps".into(), "[[0.0, 199.9]]".into())],
    )
    .expect("199.9 rad/s is inside the limit");
}

#[test]
fn a_missing_file_says_what_exists() {
    let e = Scenario::load("no-such-scenario", &[]).unwrap_err();
    assert!(e.reason.contains("speed-steps"), "{e}");
}
