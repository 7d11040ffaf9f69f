//! Faults that must not trip: the paper's load step and speed
//! reversal (`speed-steps`), the position square wave, the +70 % R_r step,
//! the inertia changes, the start from rest, every controller variant of
//! `compare-smc`, and the 1000-run ±20 % Monte Carlo sweep of `robust-rr`.
//! Every one of them runs with every fault check armed, the open-phase
//! detector included.

mod common;
use common::load;
use erl_drive::sim::scenario::Scenario;
use erl_drive::sim::sim::run_drive;
use erl_drive::sim::sweep;

fn no_fault(sc: &Scenario) {
    let r = run_drive(sc).expect("the scenario runs");
    assert!(
        r.fault.is_none(),
        "{}: false trip {:?}",
        sc.meta.name,
        r.fault
    );
}

#[test]
fn the_papers_scenarios_do_not_trip() {
    for name in [
        "speed-steps",
        "speed-steps-ideal",
        "speed-steps-paper-digital",
        "position-square",
        "position-square-ideal",
        "robust-rr",
        "robust-rr-position",
        "robust-inertia",
        "robust-inertia-position",
        "startup",
    ] {
        let sc = load(name, &[]);
        no_fault(&sc);
        for v in &sc.meta.variants {
            no_fault(&sc.variant(v).unwrap());
        }
    }
}

#[test]
fn no_controller_variant_trips() {
    let sc = load("compare-smc", &[]);
    for v in erl_drive::sim::compare::VARIANTS {
        no_fault(&v.apply(&sc).unwrap());
    }
}

#[test]
fn the_monte_carlo_sweep_has_zero_false_trips() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/crates/host-sim/sweeps/robust-rr-mc.toml"
    );
    let (_, scenarios) = sweep::load(path).unwrap();
    assert_eq!(scenarios.len(), 1000);
    let rows = sweep::run(scenarios, 1.0, || {}).unwrap();
    let tripped: Vec<_> = rows
        .iter()
        .filter(|r| r.metrics.fault.is_some())
        .map(|r| (r.index, r.metrics.fault))
        .collect();
    assert!(
        tripped.is_empty(),
        "{} of 1000 runs tripped: {tripped:?}",
        tripped.len()
    );
}
