//! The rotor-resistance adaptation (docs/adaptation.md): the detuned
//! scenarios with the estimator on, the slow thermal drift and the cold
//! start, each against its bounds; the estimate frozen without load and at
//! standstill.

mod common;
use common::{load, run};
use erl_drive::sim::rotor_metrics::{SegmentKind, flux_window};

#[test]
fn rr_step_keeps_the_field_oriented() {
    let sc = load("robust-rr", &[]);
    let (r, m) = run(&sc);
    assert!(m.fault.is_none());
    // From 0.3 s after the step (0.7 s) to the end: |ψ_r| within ±3 % of
    // ψ_r* and |ψ_rq| ≤ 0.03 Wb.
    let w = m.rotor.flux_after_event.as_ref().unwrap();
    assert!((w.from - 1.0).abs() < 1e-9);
    assert!(w.max_error_pct < 3.0 && w.max_abs_flux_rq < 0.03, "{w:?}");
    // Without adaptation the same window is far outside (the test of the
    // metric: it can fail).
    let off = load("robust-rr", &[("controller.rotor_adaptation.kind", "off")]);
    let (r_off, _) = run(&off);
    let w_off = flux_window(&r_off.rows, r_off.t_s, 1.0, 0.99);
    assert!(
        w_off.max_error_pct > 5.0 && w_off.max_abs_flux_rq > 0.1,
        "{w_off:?}"
    );
    // The estimate within 5 % of the plant's at the end of each loaded
    // segment (0.65-0.9 s at 50 rad/s, 0.9-1.3 s at -100 rad/s).
    let loaded: Vec<_> = m
        .rotor
        .segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Loaded)
        .collect();
    assert_eq!(loaded.len(), 2, "{:?}", m.rotor.segments);
    for s in &loaded {
        assert!(s.error_pct.abs() < 5.0, "{s:?}");
    }
    assert!((loaded[1].r_r_plant_end - 1.7 * 1.84).abs() < 1e-6);
    // The speed still tracks.
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.1, "{s:?}");
    }
    // Before the step (nominal plant) the estimate stays near the nominal.
    let before = r.rows[(0.69 / r.t_s) as usize].r_r_est;
    assert!((before - 1.84).abs() < 0.03 * 1.84, "{before}");
}

#[test]
fn rr_step_in_position_mode_has_no_overshoot() {
    let (_, m) = run(&load("robust-rr-position", &[]));
    assert!(m.fault.is_none());
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        assert!(s.overshoot <= 0.02, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
}

/// The drift and cold scenarios: the flux once the estimator has had 1 s
/// of loaded running, the estimate at the end of each loaded segment, and
/// the freeze.
fn drift_like(name: &str, plant_end: f64) {
    let sc = load(name, &[]);
    let (r, m) = run(&sc);
    assert!(m.fault.is_none(), "{name}");
    let w = m.rotor.flux_after_loaded_second.as_ref().unwrap();
    assert!(w.max_error_pct < 3.0, "{name}: {w:?}");
    let kinds: Vec<SegmentKind> = m.rotor.segments.iter().map(|s| s.kind).collect();
    assert!(kinds.contains(&SegmentKind::NoLoad), "{name}: {kinds:?}");
    assert!(
        kinds.contains(&SegmentKind::Standstill),
        "{name}: {kinds:?}"
    );
    for s in &m.rotor.segments {
        match s.kind {
            SegmentKind::Loaded => assert!(s.error_pct.abs() < 5.0, "{name}: {s:?}"),
            _ => assert!(s.drift_pct.abs() < 2.0, "{name}: {s:?}"),
        }
    }
    let end = r.rows.last().unwrap();
    assert!(
        ((end.r_r_est - plant_end) / plant_end).abs() < 0.03,
        "{name}: {} vs {plant_end}",
        end.r_r_est
    );
}

#[test]
fn thermal_drift_is_tracked_and_frozen_without_load() {
    drift_like("thermal-drift", 1.84 * 1.0414f64.powi(10));
}

#[test]
fn cold_start_converges_and_is_frozen_without_load() {
    drift_like("cold-start", 1.288);
}

#[test]
fn nominal_plant_the_estimate_stays_nominal() {
    // The plant is the controller's motor: the estimate must not wander.
    for name in ["speed-steps", "position-square"] {
        let (r, m) = run(&load(name, &[]));
        assert!(m.fault.is_none());
        let worst = r
            .rows
            .iter()
            .map(|x| (x.r_r_est - 1.84).abs() / 1.84)
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "{name}: {worst}");
    }
}
