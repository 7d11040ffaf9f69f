//! The inverter's voltage error fed forward: `position-square` on a bus
//! with 1 µs dead time and 1.5 V device drops (4.2 V a leg at 540 V, 5 kHz)
//! with and without the correction.

mod common;
use common::{load, run};

const DEAD_TIME: [(&str, &str); 2] = [
    ("plant.inverter.dead_time", "1e-6"),
    ("plant.inverter.v_device", "1.5"),
];

#[test]
fn the_dead_time_costs_the_position_loop_its_overshoot_bound() {
    let (_, m) = run(&load("position-square", &DEAD_TIME));
    assert!(m.fault.is_none());
    let worst = m.steps.iter().map(|s| s.overshoot).fold(0.0, f64::max);
    assert!(worst > 0.2, "uncompensated overshoot {worst} rad");
    assert!(m.flux.max_error_pct < -2.0, "{:?}", m.flux);
}

#[test]
fn fed_forward_the_error_is_gone() {
    let mut set = DEAD_TIME.to_vec();
    // t_d/T_s·u_dc + v_device = 1e-6·5e3·540 + 1.5 = 4.2 V.
    set.push((
        "controller.inverter_compensation",
        "{ volts = 4.2, i_0 = 0.3 }",
    ));
    let (_, m) = run(&load("position-square", &set));
    assert!(m.fault.is_none());
    for s in &m.steps {
        assert!(s.overshoot < 0.01, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    assert!(m.flux.max_error_pct.abs() < 1.0, "{:?}", m.flux);
}
