//! The firmware's drive, as its board profiles build it, against the plant:
//! the same `DriveSettings` that `firmware-stm32` validates at boot, with
//! the board's current scaling (and its sign), dead time and limits, in the
//! paper's `speed-steps` scenario. The plant's current sensor is written
//! from ST's documents (shunt × gain, `Ia = offset − code`), not from the
//! profile, and must equal what the firmware's conversion implies. What this
//! does not show: anything about the hardware itself (docs/boards.md).

mod common;
use common::{load, run};
use erl_drive::sim::board_profile::simulated_board;
use firmware_stm32::profile::{STEVAL_IHM023V3, STEVAL_IPM15B};

/// ST's STEVAL-IPM15B-3Sh.xml: "Shunt resistor(s) value" 0.04 Ω,
/// "Amplifying network gain" 2.1; r3_2_g4xx_pwm_curr_fdbk.c: the code falls
/// as the current rises; bias 1.6 V from its "SettParamGain" network.
const IPM15B_VOLTS_PER_AMP: f64 = -(0.04 * 2.1);
const IPM15B_BIAS_V: f64 = 1.6;

/// `speed-steps` on the STEVAL-IPM15B at `u_dc` volts, with the firmware's
/// drive settings and the vendor's sensor.
fn on_the_ipm15b(u_dc: f64) -> erl_drive::sim::scenario::Scenario {
    let mut sc = load(
        "speed-steps",
        &[
            ("plant.dc_link.u_dc", &u_dc.to_string()),
            (
                "plant.current_sensor.gain",
                &IPM15B_VOLTS_PER_AMP.to_string(),
            ),
            ("plant.current_sensor.bias", &IPM15B_BIAS_V.to_string()),
            ("plant.inverter.dead_time", "1e-6"),
            ("plant.inverter.v_device", "1.5"),
            // The board's limits (its drive settings replace the rest
            // below): a scenario's limits must fit its sensor.
            (
                "controller.limits.i_sense_full_scale",
                &STEVAL_IPM15B
                    .drive_settings()
                    .limits
                    .i_sense_full_scale
                    .to_string(),
            ),
            (
                "controller.limits.i_phase_max",
                &STEVAL_IPM15B
                    .drive_settings()
                    .limits
                    .i_phase_max
                    .to_string(),
            ),
        ],
    );
    // The firmware's conversion implies the same sensor (a sign or scale
    // error in the profile fails here).
    let fw = simulated_board(&STEVAL_IPM15B).current_sensor;
    for s in &sc.case.current_sensors {
        assert!((s.gain - fw.gain).abs() < 1e-6, "{} vs {}", s.gain, fw.gain);
        assert!((s.bias - fw.bias).abs() < 1e-4, "{} vs {}", s.bias, fw.bias);
    }
    sc.case.drive = STEVAL_IPM15B.drive_settings();
    STEVAL_IPM15B
        .check_motor(&sc.case.drive, 100.0)
        .expect("the IPM15B drives the paper's motor");
    assert_eq!(
        sc.case.drive.encoder_counts_per_rev,
        4 * sc.case.encoder.lines,
        "the scenario's encoder is the board's"
    );
    sc
}

#[test]
fn the_firmwares_drive_runs_the_speed_steps_on_the_ipm15b_at_390_v() {
    // 390 V, inside the IPM15B's 400 V. The profile samples the two phases
    // with the widest low-side windows (erl_core::sensing) and leaves the
    // duty free: the speed steps meet the shared bounds.
    let sc = on_the_ipm15b(390.0);
    assert_eq!(sc.case.drive.svm.duty_max, 1.0);
    assert!(matches!(
        sc.case.drive.sensing,
        erl_drive::core::CurrentSensing::Selected { .. }
    ));
    // 100 rad/s with 10 N·m needs 224 V of the 225 V that 390 V gives: the
    // field weakener keeps its 8 % reserve by lowering the flux 2.7 %
    // (docs/field-weakening.md); the speed bounds are those of 540 V.
    let (_, m) = run(&sc);
    common::assert_speed_steps_bounds_with_flux(&m, 3.5);
    // Three fixed shunts need the duty limited to keep every window at
    // least dead time + Tnoise + Trise wide (95.5 %): at rated flux (the
    // weakener off) the 100 rad/s segment then runs on the limited circle,
    // 0.955·390 V/√3 = 215 V, and still holds the reference; with the field
    // weakened it holds it with reserve.
    let mut capped = sc;
    capped.case.drive.sensing = erl_drive::core::CurrentSensing::ThreePhase;
    capped.case.drive.svm.duty_max = 1.0 - STEVAL_IPM15B.min_low_side_window();
    let mut rated = capped.clone();
    rated.case.drive.field_weakening = erl_drive::core::weakening::FieldWeakeningSettings::Off;
    let (r, m) = run(&rated);
    assert!(m.fault.is_none(), "{:?}", m.fault);
    let limited = (1.0 - f64::from(STEVAL_IPM15B.min_low_side_window())) * 390.0 / 3f64.sqrt();
    let u_max = r
        .rows
        .iter()
        .filter(|x| x.t > 0.2 && x.t < 0.35)
        .map(|x| x.u_sd.hypot(x.u_sq))
        .fold(0.0f64, f64::max);
    assert!(
        u_max > 0.99 * limited && u_max < 1.01 * limited,
        "{u_max} V against {limited} V"
    );
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    let (_, m) = run(&capped);
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert!(m.weakening.is_some());
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
}

/// The paper's scenarios through `--board steval-ipm15b` at 390 V: the
/// board's sensors, dead time, limits, shunt ringing and phase selection.
#[test]
fn through_the_ipm15b_board_the_papers_scenarios_meet_their_bounds() {
    let board = [("board", "steval-ipm15b"), ("plant.dc_link.u_dc", "390")];
    let (_, m) = run(&load("speed-steps", &board));
    common::assert_speed_steps_bounds_with_flux(&m, 3.5);
    let (_, m) = run(&load("position-square", &board));
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        // The board's 1 µs dead time (uncompensated) leaves 0.16 rad of
        // overshoot on the reversal (the same without the board's
        // sensing: `--set plant.inverter.dead_time=1e-6`); within 0.05 rad
        // at the end of each half-period.
        assert!(s.overshoot < 0.2, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    assert!(m.flux.max_error_pct.abs() < 2.0, "{:?}", m.flux);
    // Outside the board's 125–400 V the scenario is refused, naming the key.
    let e = erl_drive::sim::scenario::Scenario::load(
        "speed-steps",
        &[
            ("board".to_string(), "steval-ipm15b".to_string()),
            ("plant.dc_link.u_dc".to_string(), "540".to_string()),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("plant.dc_link.u_dc") && e.contains("125–400 V"),
        "{e}"
    );
}

#[test]
fn on_rectified_230_v_mains_the_paper_motor_holds_100_rad_s_by_weakening_the_field() {
    // 325 V: the back-EMF at 100 rad/s with rated flux and 10 N·m needs more
    // than u_dc/√3 per phase. At rated flux the drive stays safe (no fault)
    // but cannot hold 100 rad/s; the field weakener lowers the flux and
    // holds it.
    let mut rated = on_the_ipm15b(325.0);
    rated.case.drive.field_weakening = erl_drive::core::weakening::FieldWeakeningSettings::Off;
    let (r, m) = run(&rated);
    {
        let seg: Vec<_> = r.rows.iter().filter(|x| x.t > 1.1 && x.t < 1.4).collect();
        let dmax = seg
            .iter()
            .map(|x| x.duty.iter().cloned().fold(0.0f64, f64::max))
            .fold(0.0f64, f64::max);
        let dspan = seg
            .iter()
            .map(|x| {
                let mx = x.duty.iter().cloned().fold(0.0f64, f64::max);
                let mn = x.duty.iter().cloned().fold(1.0f64, f64::min);
                mx - mn
            })
            .fold(0.0f64, f64::max);
        let umax = seg
            .iter()
            .map(|x| x.u_sd.hypot(x.u_sq))
            .fold(0.0f64, f64::max);
        let umean = seg.iter().map(|x| x.u_sd.hypot(x.u_sq)).sum::<f64>() / seg.len() as f64;
        eprintln!(
            "DEBUG dmax {dmax} dspan {dspan} umax {umax} umean {umean} n {}",
            seg.len()
        );
    }
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert!(m.steps[0].steady_state_error_max > 1.0, "{:?}", m.steps[0]);
    // 50 rad/s is within reach.
    assert!(m.steps[1].steady_state_error_max < 0.05, "{:?}", m.steps[1]);
    // Held within 0.5 rad/s (0.31 at −100 rad/s, where the flux is still
    // settling at the end of the 0.4 s segment).
    let (_, m) = run(&on_the_ipm15b(325.0));
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert!(m.weakening.is_some());
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.5, "{s:?}");
    }
}

#[test]
fn the_ihm023v3_refuses_the_paper_motor_naming_the_currents() {
    let sc = load("speed-steps", &[]);
    let e = STEVAL_IHM023V3
        .check_motor(&STEVAL_IHM023V3.drive_settings(), 100.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("6.19 A") && e.contains("5.60 A") && e.contains("6.25 A"),
        "{e}"
    );
    let mut sc = sc;
    assert!(
        simulated_board(&STEVAL_IHM023V3)
            .apply(&mut sc.case, 100.0)
            .is_err()
    );
    // `--board steval-ihm023v3` refuses the scenario the same way.
    let e = erl_drive::sim::scenario::Scenario::load(
        "speed-steps",
        &[
            ("board".to_string(), "steval-ihm023v3".to_string()),
            ("plant.dc_link.u_dc".to_string(), "390".to_string()),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("6.19 A") && e.contains("5.60 A"), "{e}");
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
