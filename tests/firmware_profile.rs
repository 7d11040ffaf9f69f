//! The firmware's drive, as its board profile builds it, against the plant:
//! the same `DriveSettings` that `firmware-stm32` validates at boot, with
//! the board's current scaling, dead time and limits, in the paper's
//! `speed-steps` scenario. What this does not show: anything about the
//! hardware itself (README, "What was and was not verified").

mod common;
use common::{load, run};
use firmware_stm32::profile::DEFAULT;

/// `speed-steps` on the default board at `u_dc` volts, with the firmware's
/// drive settings.
fn on_the_board(u_dc: f64) -> erl_drive::sim::scenario::Scenario {
    let p = DEFAULT;
    let gain = (p.shunt * p.amp_gain) as f64;
    let dead_time = p.dead_time_ns as f64 * 1e-9;
    let mut sc = load(
        "speed-steps",
        &[
            ("plant.dc_link.u_dc", &u_dc.to_string()),
            ("plant.current_sensor.gain", &gain.to_string()),
            ("plant.current_sensor.bias", &p.amp_bias.to_string()),
            ("plant.inverter.dead_time", &dead_time.to_string()),
            ("plant.inverter.v_device", "1.5"),
            ("controller.limits.u_dc_max", &p.u_dc_max.to_string()),
            ("controller.limits.u_dc_min", &p.u_dc_min.to_string()),
        ],
    );
    sc.case.drive = DEFAULT.drive_settings();
    assert_eq!(
        sc.case.drive.encoder_counts_per_rev,
        4 * sc.case.encoder.lines,
        "the scenario's encoder is the board's"
    );
    sc
}

#[test]
fn the_firmwares_drive_runs_the_speed_steps_on_a_390_v_bus() {
    // 390 V: at 100 rad/s, rated flux and 10 N·m the drive uses 96 % of
    // u_dc/√3; the board's 1 µs dead time and 1.5 V device drop take the
    // rest of the margin (at 380 V, u_sq saturates and the speed sags by
    // 1-2 rad/s).
    let (_, m) = run(&on_the_board(390.0));
    // With the dead time the flux sags 1.5 % (0.1 % without it): within
    // the shared 2 % bound.
    common::assert_speed_steps_bounds(&m);
}

#[test]
fn on_rectified_230_v_mains_the_paper_motor_is_voltage_limited_at_100_rad_s() {
    // 325 V: the back-EMF at 100 rad/s with rated flux and 10 N·m needs more
    // than u_dc/√3 per phase. The drive stays safe (no fault) but cannot
    // hold 100 rad/s: the README says to use a 380-400 V bus for it.
    let (_, m) = run(&on_the_board(325.0));
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert!(m.steps[0].steady_state_error_max > 1.0, "{:?}", m.steps[0]);
    // 50 rad/s is within reach.
    assert!(m.steps[1].steady_state_error_max < 0.05, "{:?}", m.steps[1]);
}

/// The shipped drive is written once, in erl-core: `speed-steps.toml`'s
/// `[controller]` is `DriveSettings::digital` at its period, field for field
/// (a drifted gain in either place fails here).
#[test]
fn the_speed_steps_controller_is_the_shipped_digital_drive() {
    let sc = load("speed-steps", &[]);
    let digital = erl_drive::core::DriveSettings::digital(sc.case.drive.t_s);
    assert_eq!(sc.case.drive, digital);
}
