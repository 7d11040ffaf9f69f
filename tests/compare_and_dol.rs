//! `compare-smc`: the paper's claim that the ERL chatters less than
//! conventional SMC at no longer reaching time; and `dol`: the plant alone
//! against the equivalent circuit.

mod common;
use common::load;
use erl_drive::plant::machine::MachineParams;
use erl_drive::plant::steady_state::EquivalentCircuit;
use erl_drive::sim::compare::Variant;
use erl_drive::sim::metrics::{self, Metrics};
use erl_drive::sim::sim::{run_dol, run_drive};

fn variant(base: &str, set: &[(&str, &str)], name: Variant) -> Metrics {
    let sc = load(base, set);
    let vs = name.apply(&sc).unwrap();
    let m = metrics::compute(&vs, &run_drive(&vs).expect("the scenario runs"));
    eprintln!("[{name}] {}", metrics::table(&m));
    m
}

fn reach(m: &Metrics) -> f64 {
    m.steps
        .iter()
        .filter_map(|s| s.reaching_outer)
        .fold(0.0, f64::max)
}

#[test]
fn erl_chatters_less_than_conventional_smc_at_the_same_reaching_time() {
    // The conventional gains reach in the ERL's time (10) = (15) from the
    // scenario's |S₀| (100 rad/s on S_Ω, 7 A on S_q): the paper's comparison.
    for (smc, erl) in [
        (Variant::SmcSign, Variant::ErlSign),
        (Variant::SmcSat, Variant::ErlSat),
    ] {
        let a = variant("compare-smc", &[], smc);
        let b = variant("compare-smc", &[], erl);
        assert!(a.fault.is_none() && b.fault.is_none());
        let (ca, cb) = (&a.chattering, &b.chattering);
        assert!(
            cb.tv_u_sq < ca.tv_u_sq,
            "{erl} TV(u_sq) {} vs {smc} {}",
            cb.tv_u_sq,
            ca.tv_u_sq
        );
        assert!(
            cb.tv_i_sq_ref < 0.8 * ca.tv_i_sq_ref,
            "{erl} TV(i_sq*) {} vs {}",
            cb.tv_i_sq_ref,
            ca.tv_i_sq_ref
        );
        assert!(
            cb.torque_ripple_rms < ca.torque_ripple_rms,
            "{erl} ripple {} vs {}",
            cb.torque_ripple_rms,
            ca.torque_ripple_rms
        );
        // No longer reaching time (one control period of slack).
        assert!(
            reach(&b) <= reach(&a) + 2e-4,
            "{erl} reaches in {} vs {}",
            reach(&b),
            reach(&a)
        );
    }
}

#[test]
fn with_the_same_k_the_erl_is_no_better() {
    // What is true with equal gains: the ERL reaches no later, and its
    // chattering is within 10 % of conventional SMC's (it is not lower: the
    // gain near the surface is the same k). docs/results.md.
    let set = [("compare.conventional_gain", "\"same-k\"")];
    let a = variant("compare-smc", &set, Variant::SmcSat);
    let b = variant("compare-smc", &set, Variant::ErlSat);
    assert!(reach(&b) <= reach(&a) + 2e-4);
    let r = b.chattering.tv_u_sq / a.chattering.tv_u_sq;
    assert!(r > 0.9 && r < 1.1, "TV ratio {r}");
}

#[test]
fn the_pi_cascade_is_the_smoothest_but_overshoots() {
    let pi = variant("compare-smc", &[], Variant::Pi);
    let erl = variant("compare-smc", &[], Variant::ErlSat);
    assert!(pi.fault.is_none());
    assert!(pi.chattering.tv_u_sq < erl.chattering.tv_u_sq);
    assert!(pi.worst_overshoot > 3.0 * erl.worst_overshoot);
    assert!(pi.load_steps[0].dip > erl.load_steps[0].dip);
}

#[test]
fn dol_matches_the_equivalent_circuit() {
    let sc = load("dol", &[]);
    let rows = run_dol(&sc).expect("the scenario runs");
    // Columns: t, u_a, u_b, u_c, i_a, i_b, i_c, ψ_rα, ψ_rβ, Ω, θ, T_e, T_L.
    let at = |t: f64| rows.iter().find(|r| (r[0] - t).abs() < 5e-5).unwrap();
    let ec = EquivalentCircuit::new(MachineParams::PAPER);
    let omega = std::f64::consts::TAU * 50.0;
    let v = 310.27;
    let loaded = ec.operating_point(v, omega, |_| 10.0).unwrap();
    let locked = ec.at_slip(v, omega, 1.0);
    // No load, no friction: synchronous speed before 0.6 s.
    assert!(
        (at(0.599)[9] - omega / 2.0).abs() < 0.05,
        "{}",
        at(0.599)[9]
    );
    // 10 N·m: the circuit's speed and the torque at 1.0 s.
    assert!(
        (at(1.0)[9] - loaded.omega_m).abs() < 0.05,
        "{} vs {}",
        at(1.0)[9],
        loaded.omega_m
    );
    assert!((at(1.0)[11] - 10.0).abs() < 0.1);
    // Start-up current peak between 1 and 2 times the locked-rotor current.
    let peak = rows
        .iter()
        .take_while(|r| r[0] < 0.05)
        .map(|r| r[4].abs().max(r[5].abs()).max(r[6].abs()))
        .fold(0.0, f64::max);
    assert!(
        peak > locked.i_s && peak < 2.0 * locked.i_s,
        "{peak} vs {}",
        locked.i_s
    );
    // Rows every 100 µs from 0 to 1 s.
    assert_eq!(rows.len(), 10_001);
}
