//! Field weakening above base speed and on a low or sagging bus
//! (docs/field-weakening.md): the four shipped `fw-*` scenarios hold their
//! speeds, keep the orientation, put the flux reference, the estimate and
//! the plant's flux on the weakening curve (the voltage on its reserve),
//! stay within the current limits; a sag below `u_dc_min` trips cleanly.

mod common;

use common::{load, run};
use erl_drive::core::FaultKind;
use erl_drive::sim::metrics::Metrics;
use erl_drive::sim::weakening::{Stretch, WeakeningMetrics};

/// The paper motor's rated flux (Wb).
const PSI_RATED: f64 = 0.99;

fn weakened(m: &Metrics) -> &WeakeningMetrics {
    assert!(m.fault.is_none(), "{}: {:?}", m.scenario, m.fault);
    m.weakening.as_ref().expect("the field was weakened")
}

/// Every bound of the issue on one settled stretch.
fn on_the_curve(name: &str, s: &Stretch) {
    let at = format!("{name} at {:.0} rad/s, {:.0} V", s.speed_ref, s.u_dc);
    assert!(s.held <= 0.5, "{at}: held within {} rad/s", s.held);
    // The field is weakened there.
    assert!(s.psi_ref < 0.8 * PSI_RATED, "{at}: ψ* = {}", s.psi_ref);
    // The estimate is the plant's flux; the reference is the flux i_sd*
    // gives (the d current's error at 400-600 rad/s electrical is 1-2 %).
    assert!((s.psi_est - s.psi_plant).abs() <= 0.01, "{at}: {s:?}");
    assert!((s.psi_ref - s.psi_est).abs() <= 0.03, "{at}: {s:?}");
    // The voltage sits on the reserve, 92 % of the linear range.
    assert!(
        (0.87..=0.97).contains(&s.voltage_use),
        "{at}: |u|/(u_dc/√3) = {}",
        s.voltage_use
    );
}

fn within_limits(name: &str, w: &WeakeningMetrics) {
    assert!(
        w.max_abs_flux_rq <= 0.05,
        "{name}: |ψ_rq| {}",
        w.max_abs_flux_rq
    );
    assert!(
        w.peak_phase_current < w.i_phase_max,
        "{name}: peak {} A",
        w.peak_phase_current
    );
    assert!(
        w.peak_current_ref <= w.current_circle + 1e-3,
        "{name}: |i_dq*| {} A against the circle {} A",
        w.peak_current_ref,
        w.current_circle
    );
}

#[test]
fn on_325_v_the_motor_reaches_150_rad_s_with_5_n_m() {
    let (_, m) = run(&load("fw-325v", &[]));
    let w = weakened(&m);
    within_limits("fw-325v", w);
    assert_eq!(w.stretches.len(), 1);
    let s = &w.stretches[0];
    assert_eq!((s.speed_ref, s.u_dc), (150.0, 325.0));
    on_the_curve("fw-325v", s);
}

#[test]
fn without_field_weakening_325_v_does_not_carry_150_rad_s() {
    // The same run at rated flux: the speed loop saturates against the
    // voltage limit well below 150 rad/s.
    let sc = load("fw-325v", &[("controller.field_weakening.kind", "\"off\"")]);
    let (r, m) = run(&sc);
    assert!(m.weakening.is_none());
    let last = r.rows.last().unwrap();
    assert!(last.speed < 120.0, "reached {} rad/s", last.speed);
}

#[test]
fn on_540_v_300_rad_s_without_load_then_200_rad_s_with_5_n_m() {
    let (_, m) = run(&load("fw-540v", &[]));
    let w = weakened(&m);
    within_limits("fw-540v", w);
    let refs: Vec<f64> = w.stretches.iter().map(|s| s.speed_ref).collect();
    assert_eq!(refs, [300.0, 200.0]);
    for s in &w.stretches {
        on_the_curve("fw-540v", s);
    }
    // Twice the speed, about half the flux of 200 rad/s... and less.
    assert!(w.stretches[0].psi_ref < w.stretches[1].psi_ref);
}

#[test]
fn reversals_at_250_rad_s_stay_within_the_current_limit() {
    let (_, m) = run(&load("fw-reversal", &[]));
    let w = weakened(&m);
    within_limits("fw-reversal", w);
    let refs: Vec<f64> = w.stretches.iter().map(|s| s.speed_ref).collect();
    assert_eq!(refs, [250.0, -250.0, 250.0]);
    for s in &w.stretches {
        on_the_curve("fw-reversal", s);
    }
}

#[test]
fn a_bus_sag_to_400_v_weakens_further_and_keeps_the_speed() {
    let (_, m) = run(&load("fw-bus-sag", &[]));
    let w = weakened(&m);
    within_limits("fw-bus-sag", w);
    let [before, after] = &w.stretches[..] else {
        panic!("{:?}", w.stretches)
    };
    assert_eq!((before.u_dc, after.u_dc), (540.0, 400.0));
    on_the_curve("fw-bus-sag", before);
    on_the_curve("fw-bus-sag", after);
    // ψ ∝ u_dc at the same speed (and no load), within 3 %.
    let ratio = after.psi_ref / before.psi_ref;
    assert!((ratio / (400.0 / 540.0) - 1.0).abs() < 0.03, "{ratio}");
}

#[test]
fn a_sag_below_u_dc_min_trips_cleanly_on_undervoltage() {
    let sc = load("fw-bus-sag", &[("events", "[{at = 1.0, u_dc = 300.0}]")]);
    let (r, m) = run(&sc);
    let f = m.fault.expect("the drive trips");
    assert_eq!(f.kind, FaultKind::DcUndervoltage);
    // At the sag, not before; the inverter is off from then on.
    let t_trip = r.rows.iter().find(|x| x.mode == 5).unwrap().t;
    assert!((t_trip - 1.0).abs() < 1e-3, "tripped at {t_trip} s");
    assert!(
        r.rows
            .iter()
            .filter(|x| x.t >= t_trip)
            .all(|x| x.duty == [0.0; 3])
    );
}
