//! The paper's claims for `speed-steps` (Fig. 3) and `position-square`
//! (Fig. 4), in the ideal setting (the paper's gains) and the digital drive.
//! Bounds, not traces; docs/results.md lists the measured values.

mod common;
use common::{load, run};

/// Rotor flux within ±2 % of 0.99 Wb.
const FLUX_BAND_PCT: f64 = 2.0;

#[test]
fn speed_steps_digital() {
    let (_, m) = run(&load("speed-steps", &[]));
    common::assert_speed_steps_bounds(&m);
    assert!(m.flux.max_error_pct.abs() < FLUX_BAND_PCT, "{:?}", m.flux);
    assert!(m.flux.max_abs_flux_rq < 0.01, "orientation {:?}", m.flux);
}

#[test]
fn speed_steps_ideal_with_the_papers_gains() {
    let (_, m) = run(&load("speed-steps-ideal", &[]));
    assert!(m.fault.is_none());
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.005, "{s:?}");
        assert!(s.overshoot < 0.5, "{s:?}");
    }
    // Known load and k_Ω = -5000: the load step hardly shows.
    assert!(m.load_steps[0].dip < 0.5, "{:?}", m.load_steps);
    assert!(m.flux.max_error_pct.abs() < FLUX_BAND_PCT, "{:?}", m.flux);
    assert!(m.flux.max_abs_flux_rq < 0.001, "{:?}", m.flux);
}

#[test]
fn position_square_digital_has_no_overshoot() {
    let (_, m) = run(&load("position-square", &[]));
    assert!(m.fault.is_none());
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        // No overshoot: less than 0.01 rad (0.6°) beyond the target.
        assert!(s.overshoot < 0.01, "{s:?}");
        // On S_θ = 0 the error decays with 1/λ = 72 ms: within 0.05 rad
        // (2.9°) at the end of each 0.5 s half-period, even under 10 N·m.
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    assert!(m.flux.max_error_pct.abs() < FLUX_BAND_PCT, "{:?}", m.flux);
    assert!(m.flux.max_abs_flux_rq < 0.01, "{:?}", m.flux);
}

#[test]
fn position_square_ideal_with_the_papers_gains() {
    let (_, m) = run(&load("position-square-ideal", &[]));
    assert!(m.fault.is_none());
    for s in &m.steps {
        assert!(s.overshoot < 0.01, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    assert!(m.flux.max_error_pct.abs() < FLUX_BAND_PCT, "{:?}", m.flux);
    assert!(m.flux.max_abs_flux_rq < 0.001, "{:?}", m.flux);
}

#[test]
fn d_priority_voltage_limit_keeps_the_flux() {
    // With the paper's sign-switching gains the q-axis ERL term asks for up
    // to k_iq/δ₀ = 15 kV during the moves. With only the modulator's
    // angle-keeping limit, v_d shrinks with v_q and the flux sags by 3.4 %;
    // the drive's d-priority limit keeps it within 0.1 %.
    let hexagon = load(
        "position-square-ideal",
        &[("controller.voltage_limit.kind", "\"hexagon\"")],
    );
    let (_, sag) = run(&hexagon);
    let (_, kept) = run(&load("position-square-ideal", &[]));
    assert!(sag.flux.max_error_pct < -3.0, "{:?}", sag.flux);
    assert!(kept.flux.max_error_pct.abs() < 0.1, "{:?}", kept.flux);
}

#[test]
fn paper_gains_fail_in_the_digital_drive() {
    // k_Ω = -5000 1/s with sign switching at 5 kHz: encoder noise through
    // k_Ω/b = 27.5 A per rad/s and a one-period delay give 11.8 N·m of torque
    // ripple and a 0.8 rad/s tracking error; speed-steps' k_Ω = -1000 with
    // boundary layers gives 1.5 N·m and 0.02 rad/s.
    let (_, bad) = run(&load("speed-steps-paper-digital", &[]));
    let (_, good) = run(&load("speed-steps", &[]));
    assert!(bad.chattering.torque_ripple_rms > 5.0 * good.chattering.torque_ripple_rms);
    assert!(bad.worst_steady_state_error > 10.0 * good.worst_steady_state_error);
    assert!(good.chattering.torque_ripple_rms < 2.0);
}

#[test]
fn startup_calibrates_magnetizes_and_runs() {
    let (r, m) = run(&load("startup", &[]));
    assert!(m.fault.is_none());
    // Modes in order: calibrating, magnetizing, speed.
    let mut modes: Vec<u8> = r.rows.iter().map(|x| x.mode).collect();
    modes.dedup();
    assert_eq!(modes, [1, 2, 3]);
    // 1024 samples of calibration at 5 kHz, then magnetizing to 98 % of ψ_r*
    // (≈ 4 T_r), then the run-up: at speed within 0.75 s.
    let s = &m.steps[0];
    assert!(
        s.settling_time.unwrap() < 0.75 && s.steady_state_error_max < 0.05,
        "{s:?}"
    );
}
