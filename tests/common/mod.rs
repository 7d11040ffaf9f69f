//! Helpers of the closed-loop tests: run a shipped scenario through host-sim
//! and reduce it to metrics.
#![allow(dead_code)]

use erl_drive::sim::metrics::{self, Metrics};
use erl_drive::sim::scenario::Scenario;
use erl_drive::sim::sim::{DriveRun, run_drive};

pub fn load(name: &str, set: &[(&str, &str)]) -> Scenario {
    let set: Vec<(String, String)> = set
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    Scenario::load(name, &set).unwrap_or_else(|e| panic!("{e}"))
}

pub fn run(sc: &Scenario) -> (DriveRun, Metrics) {
    let r = run_drive(sc).expect("the scenario runs");
    let m = metrics::compute(sc, &r);
    eprintln!("{}", metrics::table(&m));
    (r, m)
}

/// Mean of `f` over the rows with t in [t0, t1).
pub fn mean(r: &DriveRun, t0: f64, t1: f64, f: impl Fn(&erl_drive::sim::sim::Row) -> f64) -> f64 {
    let v: Vec<f64> = r
        .rows
        .iter()
        .filter(|x| x.t >= t0 && x.t < t1)
        .map(f)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// The bounds of the digital `speed-steps` run (tests/speed_and_position.rs),
/// shared by every test that runs it on other terms (the firmware's
/// settings, the emulated processor).
pub fn assert_speed_steps_bounds(m: &Metrics) {
    assert_speed_steps_bounds_with_flux(m, 2.0);
}

/// The same with the flux within `flux_pct` % of rated: on a bus where
/// 100 rad/s with 10 N·m is at the voltage limit the field weakener lowers
/// the flux to keep its voltage reserve.
pub fn assert_speed_steps_bounds_with_flux(m: &Metrics, flux_pct: f64) {
    assert!(m.fault.is_none(), "{:?}", m.fault);
    assert_eq!(m.steps.len(), 3);
    for s in &m.steps {
        // Tracking after settling: within 0.05 rad/s (0.05 % of 100 rad/s).
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
        // Torque-limited ramps at 7 A: 100 rad/s in 63 ms (b·7 A = 1270 rad/s²).
        let rise = s.rise_time.unwrap();
        assert!(rise < 0.08 && s.settling_time.unwrap() < 0.1, "{s:?}");
        assert!(s.overshoot < 0.5, "overshoot {s:?}");
    }
    let l = &m.load_steps[0];
    assert!(l.dip < 3.0 && l.recovery_time.unwrap() < 0.05, "{l:?}");
    assert!(m.flux.max_error_pct.abs() < flux_pct, "{:?}", m.flux);
}
