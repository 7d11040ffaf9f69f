//! The saturated machine: its steady state against the equivalent circuit
//! with the secant L_m of the operating point, the incremental and secant
//! inductances of its flux–current map, the energy balance, the open stator
//! and the open phase, and the limit of a vanishing curve.

use std::f64::consts::TAU;

use im_plant::machine::MachineParams;
use im_plant::plant::{Excitation, LoadTorque, Mechanics, MechanicsParams, Plant, PlantParams};
use im_plant::saturation::Saturation;
use im_plant::steady_state::EquivalentCircuit;

/// The paper's motor (T-form, both leakages 10 mH) with a curve that
/// lowers L_m by about a quarter at its 380 V operating point.
fn t_form() -> MachineParams {
    MachineParams {
        saturation: Some(Saturation { beta: 0.85, s: 7.0 }),
        ..MachineParams::PAPER
    }
}

/// The Γ form (no stator leakage): the measured 2.2 kW curve of Qu et al.
/// (2012) as motulator's saturated example uses it.
fn gamma_form() -> MachineParams {
    MachineParams {
        r_s: 3.7,
        r_r: 2.5,
        l_s: 0.34,
        l_r: 0.34 + 0.023,
        l_m: 0.34,
        n_p: 2,
        saturation: Some(Saturation { beta: 0.84, s: 7.0 }),
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn norm(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// At a fixed speed on the grid: mean torque, peak stator current and the
/// magnetizing-flux magnitude over the last cycle.
fn fixed_speed_steady_state(m: MachineParams, v: f64, f: f64, slip: f64) -> (f64, f64, f64) {
    let mut plant = Plant::new(PlantParams {
        machine: m,
        mechanics: Mechanics::FixedSpeed,
        ..PlantParams::PAPER
    })
    .unwrap();
    let w = TAU * f;
    plant.set_speed((1.0 - slip) * w / m.n_p as f64).unwrap();
    let exc = Excitation::Grid {
        amplitude: v,
        omega: w,
        phase: 0.0,
    };
    let h = 2.5e-5;
    plant.integrate(&exc, 1.5, h);
    let n = (1.0 / f / h).round() as usize;
    let (mut t, mut i_max, mut psi_m) = (0.0, 0.0f64, 0.0);
    for _ in 0..n {
        plant.integrate(&exc, h, h);
        t += plant.torque();
        i_max = i_max.max(norm(plant.currents().i_s));
        psi_m += norm(plant.machine().magnetizing_flux(&plant.fluxes()));
    }
    (t / n as f64, i_max, psi_m / n as f64)
}

#[test]
fn steady_state_matches_the_circuit_with_the_secant_l_m() {
    let v380 = 380.0 * (2.0f64 / 3.0).sqrt();
    let v400 = 400.0 * (2.0f64 / 3.0).sqrt();
    for (name, m, v, f, slip) in [
        ("T form", t_form(), v380, 50.0, 0.03),
        ("T form, locked", t_form(), v380 * 0.2, 10.0, 1.0),
        ("Γ form", gamma_form(), v400, 50.0, 0.04),
    ] {
        let (t, i, psi_m) = fixed_speed_steady_state(m, v, f, slip);
        let op = EquivalentCircuit::new(m).at_slip(v, TAU * f, slip);
        let linear = EquivalentCircuit::new(MachineParams {
            saturation: None,
            ..m
        })
        .at_slip(v, TAU * f, slip);
        eprintln!(
            "{name}: T {t:.4} vs {:.4} N·m, I {i:.4} vs {:.4} A, ψ_m {psi_m:.5} vs {:.5} Wb, \
             L_m {:.4} of {:.4} H (unsaturated circuit: I {:.3} A)",
            op.torque, op.i_s, op.psi_m, op.l_m, m.l_m, linear.i_s
        );
        assert!(rel(t, op.torque) < 2e-4, "{name}: torque");
        assert!(rel(i, op.i_s) < 2e-4, "{name}: current");
        assert!(rel(psi_m, op.psi_m) < 1e-4, "{name}: flux");
        // The secant L_m of the point is what the curve gives at its flux.
        let curve = m.saturation.unwrap();
        assert!(rel(op.l_m, curve.secant(m.l_m, op.psi_m)) < 1e-12);
        // And the point is far from the unsaturated one (the test can fail).
        if slip < 1.0 {
            assert!(rel(linear.i_s, op.i_s) > 0.05, "{name}: saturation matters");
        }
    }
}

#[test]
fn incremental_and_secant_inductances_of_the_flux_current_map() {
    // i_r = 0: the stator current is the magnetizing current. A small change
    // along the flux sees L_ls + L_inc, one across it L_ls + L_sec, with
    // L_sec = L_m0/(1 + (βψ)^S) and L_inc = L_m0/(1 + (S + 1)(βψ)^S).
    let m = t_form();
    let machine = m.try_build().unwrap();
    let (beta, s) = (0.85, 7.0);
    let l_ls = m.l_s - m.l_m;
    for i0 in [1.0, 5.0, 7.0, 10.0] {
        let x = machine.fluxes_of([i0, 0.0], [0.0, 0.0]);
        let psi = x.psi_r[0];
        let back = machine.currents(&x);
        assert!((back.i_s[0] - i0).abs() < 1e-12 * i0 && back.i_r[0].abs() < 1e-12);
        let e = (beta * psi).powf(s);
        let sec = m.l_m / (1.0 + e);
        let inc = m.l_m / (1.0 + (s + 1.0) * e);
        assert!(rel(psi, sec * i0) < 1e-12, "{i0}: the secant relation");
        let d = 1e-5 * i0;
        let up = machine.fluxes_of([i0 + d, 0.0], [0.0, 0.0]);
        let dn = machine.fluxes_of([i0 - d, 0.0], [0.0, 0.0]);
        let l_along = (up.psi_s[0] - dn.psi_s[0]) / (2.0 * d);
        let side = machine.fluxes_of([i0, d], [0.0, 0.0]);
        let l_across = side.psi_s[1] / d;
        eprintln!(
            "i = {i0} A: ψ = {psi:.4} Wb, L_sec {sec:.5} H, L_inc {inc:.5} H; \
             along {l_along:.5}, across {l_across:.5}"
        );
        assert!(rel(l_along, l_ls + inc) < 1e-6, "{i0}: along");
        assert!(rel(l_across, l_ls + sec) < 1e-6, "{i0}: across");
        assert_eq!(machine.secant_l_m(psi), sec);
        assert!(rel(machine.incremental_l_m(psi), inc) < 1e-14);
    }
}

#[test]
fn energy_balances_with_saturation() {
    // A DOL start at 380 V with a load: input = copper + shaft + ΔW_mag, with
    // W_mag's magnetizing part ∫ i_m dψ_m of the curve.
    let params = PlantParams {
        machine: t_form(),
        load: LoadTorque::constant(5.0),
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(params).unwrap();
    let exc = Excitation::Grid {
        amplitude: 380.0 * (2.0f64 / 3.0).sqrt(),
        omega: TAU * 50.0,
        phase: 0.3,
    };
    let w0 = plant.magnetic_energy();
    plant.integrate(&exc, 0.5, 1e-5);
    let e = plant.energy();
    let dw = plant.magnetic_energy() - w0;
    let elec = e.input - (e.copper + e.electromechanical + dw);
    eprintln!(
        "E_in {:.3} J, copper {:.3}, shaft {:.3}, ΔW_mag {dw:.4}; residual {elec:.2e}",
        e.input, e.copper, e.electromechanical
    );
    assert!(e.input > 100.0 && dw > 1.0);
    assert!(elec.abs() < 1e-6 * e.input, "residual {elec}");
}

#[test]
fn a_vanishing_curve_is_the_linear_machine() {
    // β → 0: the saturated code path (Newton on the branch) must give the
    // linear machine's DOL start.
    let run = |m: MachineParams| {
        let mut p = Plant::new(PlantParams {
            machine: m,
            load: LoadTorque::constant(5.0),
            ..PlantParams::PAPER
        })
        .unwrap();
        let exc = Excitation::Grid {
            amplitude: 310.27,
            omega: TAU * 50.0,
            phase: 0.0,
        };
        p.integrate(&exc, 0.3, 2e-5);
        (p.currents().i_s, p.speed())
    };
    let lin = run(MachineParams::PAPER);
    let sat = run(MachineParams {
        saturation: Some(Saturation { beta: 1e-6, s: 7.0 }),
        ..MachineParams::PAPER
    });
    assert!((lin.0[0] - sat.0[0]).abs() < 1e-9 && (lin.0[1] - sat.0[1]).abs() < 1e-9);
    assert!((lin.1 - sat.1).abs() < 1e-9, "{} vs {}", lin.1, sat.1);
}

#[test]
fn open_stator_and_open_phase_keep_their_constraints() {
    for m in [t_form(), gamma_form()] {
        let mut plant = Plant::new(PlantParams {
            machine: m,
            mechanics: Mechanics::Free(MechanicsParams { j: 0.02, f_v: 0.0 }),
            ..PlantParams::PAPER
        })
        .unwrap();
        let f = plant.machine().magnetized(1.1);
        plant.set_fluxes(f);
        plant.set_speed(100.0).unwrap();
        // The stator opens: i_s = 0 and the rotor flux decays.
        plant.open_stator();
        assert!(norm(plant.currents().i_s) < 1e-9);
        let psi0 = norm(plant.fluxes().psi_r);
        plant.integrate(&Excitation::Open, 0.05, 2e-4);
        assert!(norm(plant.currents().i_s) < 1e-9);
        assert!(norm(plant.fluxes().psi_r) < psi0);
        // Phase b open under a three-phase excitation: its current stays 0.
        let mut plant = Plant::new(PlantParams {
            machine: m,
            ..PlantParams::PAPER
        })
        .unwrap();
        plant.set_open_phase(Some(1));
        let exc = Excitation::Grid {
            amplitude: 300.0,
            omega: TAU * 50.0,
            phase: 0.0,
        };
        let mut i_peak = 0.0f64;
        for _ in 0..2000 {
            plant.integrate(&exc, 1e-4, 1e-4);
            let ip = plant.phase_currents();
            assert!(ip[1].abs() < 1e-9, "i_b = {}", ip[1]);
            i_peak = i_peak.max(ip[0].abs());
        }
        assert!(i_peak > 1.0, "the other phases carry current");
    }
}
