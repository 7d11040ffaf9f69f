//! The dynamic machine model against the steady-state equivalent circuit,
//! the energy balance, the equivalence of the T, Γ and inverse-Γ forms, and
//! the order of the integrator.

use std::f64::consts::{PI, TAU};

use im_plant::machine::MachineParams;
use im_plant::plant::{
    DcLink, Excitation, LoadTorque, Mechanics, MechanicsParams, Plant, PlantParams,
};
use im_plant::steady_state::EquivalentCircuit;

/// 380 V line-to-line, 50 Hz: phase peak 380·√2/√3 = 310.27 V.
const V_PEAK: f64 = 310.269_2;
const OMEGA_GRID: f64 = TAU * 50.0;

fn grid() -> Excitation {
    Excitation::Grid {
        amplitude: V_PEAK,
        omega: OMEGA_GRID,
        phase: 0.0,
    }
}

/// Runs the plant at a fixed speed until steady, then returns the mean
/// torque and the stator-current amplitude over the last grid cycle.
fn locked_speed_steady_state(slip: f64) -> (f64, f64) {
    let params = PlantParams {
        mechanics: Mechanics::FixedSpeed,
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(params).unwrap();
    plant.set_speed((1.0 - slip) * OMEGA_GRID / 2.0).unwrap();
    let h = 2e-5;
    let exc = grid();
    // 2 s: the slowest transient (≈ the rotor time constant) has decayed
    // by more than e^-20.
    plant.integrate(&exc, 2.0, h);
    let n = (0.02 / h).round() as usize;
    let (mut t_sum, mut i_max) = (0.0, 0.0f64);
    for _ in 0..n {
        plant.integrate(&exc, h, h);
        t_sum += plant.torque();
        let i = plant.currents().i_s;
        i_max = i_max.max((i[0] * i[0] + i[1] * i[1]).sqrt());
    }
    (t_sum / n as f64, i_max)
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn torque_slip_curve_matches_the_equivalent_circuit() {
    let ec = EquivalentCircuit::new(MachineParams::PAPER);
    let bd = ec.breakdown(V_PEAK, OMEGA_GRID);
    let start = ec.at_slip(V_PEAK, OMEGA_GRID, 1.0);
    eprintln!(
        "breakdown: s = {:.4}, T = {:.2} N·m; start: T = {:.2} N·m, I = {:.2} A peak",
        bd.slip, bd.torque, start.torque, start.i_s
    );
    // Sanity of the circuit itself for this 3 kW, 20 N·m motor.
    assert!(bd.torque > 2.0 * 20.25 && bd.torque < 5.0 * 20.25);
    assert!(start.i_s > 3.0 * 9.76);
    for s in [1.0, bd.slip, 0.1, 0.05, 0.02] {
        let (t, i) = locked_speed_steady_state(s);
        let op = ec.at_slip(V_PEAK, OMEGA_GRID, s);
        eprintln!(
            "s = {s:.4}: T {t:.4} vs {:.4}, I {i:.4} vs {:.4}",
            op.torque, op.i_s
        );
        assert!(
            rel(t, op.torque) < 1e-4,
            "torque at s = {s}: {t} vs {}",
            op.torque
        );
        assert!(
            rel(i, op.i_s) < 1e-4,
            "current at s = {s}: {i} vs {}",
            op.i_s
        );
    }
}

/// The `dol` scenario: direct-on-line start at rest with zero flux, f_v = 0,
/// 10 N·m from 0.6 s, end 1.0 s.
#[test]
fn dol_start_reaches_the_circuits_operating_points() {
    let params = PlantParams {
        mechanics: Mechanics::Free(MechanicsParams {
            j: 0.0154,
            f_v: 0.0,
        }),
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(params).unwrap();
    let h = 1e-5;
    let exc = grid();
    let mut peak = 0.0f64;
    let mut w_060 = 0.0;
    while plant.time() < 1.0 - 1e-12 {
        if plant.time() >= 0.6 - 1e-12 && plant.params().load.t0 == 0.0 {
            w_060 = plant.speed();
            plant.set_load(LoadTorque::constant(10.0)).unwrap();
        }
        plant.integrate(&exc, h, h);
        if plant.time() < 0.05 {
            let i = plant.phase_currents();
            peak = peak.max(i[0].abs()).max(i[1].abs()).max(i[2].abs());
        }
    }
    let ec = EquivalentCircuit::new(MachineParams::PAPER);
    let locked = ec.at_slip(V_PEAK, OMEGA_GRID, 1.0);
    let loaded = ec.operating_point(V_PEAK, OMEGA_GRID, |_| 10.0).unwrap();
    eprintln!(
        "peak {peak:.2} A (locked rotor {:.2} A); Ω(0.6 s) = {w_060:.3}; Ω(1.0 s) = {:.3} vs {:.3}; T = {:.3}",
        locked.i_s,
        plant.speed(),
        loaded.omega_m,
        plant.torque()
    );
    // The switch-on transient adds at most a decaying DC component to the
    // locked-rotor current: between one and two times its amplitude.
    assert!(peak > locked.i_s && peak < 2.0 * locked.i_s, "peak {peak}");
    // No load, no friction: synchronous speed.
    assert!(
        (w_060 - OMEGA_GRID / 2.0).abs() < 0.05,
        "no-load speed {w_060}"
    );
    // 10 N·m: the circuit's slip, and the torque balances the load.
    assert!(
        (plant.speed() - loaded.omega_m).abs() < 0.05,
        "loaded speed {}",
        plant.speed()
    );
    assert!(
        (plant.torque() - 10.0).abs() < 0.1,
        "torque {}",
        plant.torque()
    );
}

#[test]
fn energy_balances_to_1e_6() {
    // A DOL start with a load and friction through the switching inverter on
    // a finite DC link: electrical input = copper + shaft + stored magnetic;
    // shaft = load + friction + kinetic.
    let params = PlantParams {
        load: LoadTorque {
            t0: 5.0,
            k1: 0.01,
            k2: 1e-4,
        },
        dc_link: DcLink::Capacitor {
            c: 1e-3,
            u_source: 540.0,
            r_source: 0.5,
        },
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(params).unwrap();
    let inv = im_plant::InverterParams {
        dead_time: 2e-6,
        v_device: 1.5,
        ..im_plant::InverterParams::IDEAL_SWITCHING
    }
    .try_build()
    .unwrap();
    let t_s = 2e-4;
    let w0 = plant.magnetic_energy();
    for k in 0..2500 {
        // Open-loop V/f at 25 Hz, 0.45 modulation.
        let th = TAU * 25.0 * k as f64 * t_s;
        let d = [0.0, 1.0, 2.0].map(|x: f64| 0.5 + 0.45 * (th - x * 2.0 * PI / 3.0).cos());
        inv.run_period(&mut plant, Some(d), t_s);
    }
    let e = plant.energy();
    let dw = plant.magnetic_energy() - w0;
    let elec = e.input - (e.copper + e.electromechanical + dw);
    let mech = e.electromechanical - (e.load + e.friction + plant.kinetic_energy());
    eprintln!(
        "E_in {:.3} J, copper {:.3}, shaft {:.3}, ΔW_mag {dw:.4}; residuals {elec:.2e} {mech:.2e}",
        e.input, e.copper, e.electromechanical
    );
    assert!(e.input > 100.0);
    assert!(elec.abs() < 1e-6 * e.input, "electrical residual {elec}");
    assert!(
        mech.abs() < 1e-6 * e.electromechanical.abs(),
        "mechanical residual {mech}"
    );
}

/// Simulates a DOL start for 0.3 s with the given machine and returns
/// (t, i_sα, i_sβ, T_e, Ω) every millisecond.
fn dol_trace(machine: MachineParams) -> Vec<[f64; 5]> {
    let params = PlantParams {
        machine,
        load: LoadTorque::constant(5.0),
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(params).unwrap();
    let exc = grid();
    let mut out = Vec::new();
    for _ in 0..300 {
        plant.integrate(&exc, 1e-3, 1e-5);
        let i = plant.currents().i_s;
        out.push([plant.time(), i[0], i[1], plant.torque(), plant.speed()]);
    }
    out
}

#[test]
fn t_gamma_and_inverse_gamma_forms_behave_the_same_at_the_terminals() {
    let t = MachineParams::PAPER;
    let g = t.to_gamma();
    let ig = t.to_inverse_gamma();
    // Back to T-models with other turns ratios: Γ with no stator leakage
    // (L_m = L_M), inverse-Γ with no rotor leakage (L_m = L_M).
    let from_g = MachineParams::from_gamma(&g, g.l_m).unwrap();
    let from_ig = MachineParams::from_inverse_gamma(&ig, ig.l_m).unwrap();
    assert!(
        (from_g.l_s - from_g.l_m).abs() < 1e-15,
        "Γ: no stator leakage"
    );
    assert!(
        (from_ig.l_r - from_ig.l_m).abs() < 1e-15,
        "inverse Γ: no rotor leakage"
    );
    let a = dol_trace(t);
    for other in [from_g, from_ig] {
        let b = dol_trace(other);
        let mut worst = 0.0f64;
        for (x, y) in a.iter().zip(b.iter()) {
            for k in 1..5 {
                worst = worst.max((x[k] - y[k]).abs() / (1.0 + x[k].abs()));
            }
        }
        assert!(worst < 1e-9, "terminal behaviour differs by {worst:e}");
    }
}

#[test]
fn rk4_converges_at_fourth_order() {
    // 20 ms of a DOL start (fast electrical transient): errors against a
    // reference with h/16 of the finest step.
    let run = |h: f64| {
        let mut plant = Plant::new(PlantParams::PAPER).unwrap();
        plant.integrate(&grid(), 0.02, h);
        let i = plant.currents().i_s;
        [i[0], i[1], plant.speed()]
    };
    let reference = run(1e-4 / 128.0);
    let err = |x: [f64; 3]| {
        x.iter()
            .zip(reference.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let e: Vec<f64> = [1e-4, 5e-5, 2.5e-5].iter().map(|&h| err(run(h))).collect();
    let r1 = e[0] / e[1];
    let r2 = e[1] / e[2];
    eprintln!("errors {e:?}, ratios {r1:.2} {r2:.2}");
    assert!(
        (12.0..20.0).contains(&r1) && (12.0..20.0).contains(&r2),
        "ratios {r1} {r2}"
    );
}

#[test]
fn parameter_changes_keep_the_states_continuous() {
    let mut plant = Plant::new(PlantParams::PAPER).unwrap();
    plant.integrate(&grid(), 0.2, 1e-5);
    let before = *plant.state();
    let i_before = plant.currents();
    let mut p = MachineParams::PAPER;
    p.r_r *= 1.7;
    plant.set_machine(p).unwrap();
    plant
        .set_mechanics(Mechanics::Free(MechanicsParams {
            j: 0.077,
            f_v: 0.002,
        }))
        .unwrap();
    assert_eq!(*plant.state(), before, "no state jumps");
    assert_eq!(
        plant.currents(),
        i_before,
        "inductances unchanged: currents too"
    );
    // Invalid changes are refused and change nothing.
    let mut bad = MachineParams::PAPER;
    bad.l_m = 1.0;
    assert_eq!(plant.set_machine(bad).unwrap_err().path, "machine.l_m");
    assert_eq!(plant.params().machine, p);
    let err = plant
        .set_mechanics(Mechanics::Free(MechanicsParams { j: -1.0, f_v: 0.0 }))
        .unwrap_err();
    assert_eq!(err.path, "mechanics.j");
}

#[test]
fn an_open_phase_carries_no_current_and_energy_still_balances() {
    // V/f at 25 Hz through the switching inverter, then phase a is
    // disconnected: its current is zero from then on, b and c carry opposite
    // currents (the two windings in series), and the energy account closes
    // once the magnetic energy of the extinguished current is counted.
    let params = PlantParams {
        load: LoadTorque::constant(2.0),
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(params).unwrap();
    let inv = im_plant::InverterParams::IDEAL_SWITCHING
        .try_build()
        .unwrap();
    let t_s = 2e-4;
    let duty = |k: usize| {
        let th = TAU * 25.0 * k as f64 * t_s;
        [0.0, 1.0, 2.0].map(|x: f64| 0.5 + 0.45 * (th - x * 2.0 * PI / 3.0).cos())
    };
    let w0 = plant.magnetic_energy();
    for k in 0..1500 {
        inv.run_period(&mut plant, Some(duty(k)), t_s);
    }
    let before = plant.phase_currents();
    assert!(before[0].abs() > 0.5, "phase a carried current: {before:?}");
    let w_before = plant.magnetic_energy();
    plant.set_open_phase(Some(0));
    let extinguished = w_before - plant.magnetic_energy();
    assert!(extinguished >= 0.0);
    let mut peak_b: f64 = 0.0;
    for k in 1500..3000 {
        inv.run_period(&mut plant, Some(duty(k)), t_s);
        let i = plant.phase_currents();
        assert!(i[0].abs() < 1e-9, "open phase current {}", i[0]);
        assert!((i[1] + i[2]).abs() < 1e-9, "b and c in series: {i:?}");
        peak_b = peak_b.max(i[1].abs());
    }
    assert!(
        peak_b > 1.0,
        "the connected windings still carry current: {peak_b}"
    );
    let e = plant.energy();
    let dw = plant.magnetic_energy() - w0;
    let elec = e.input - (e.copper + e.electromechanical + dw + extinguished);
    assert!(
        elec.abs() < 1e-6 * e.input,
        "electrical residual {elec} of {}",
        e.input
    );
    // Reconnected, all three phases carry current again.
    plant.set_open_phase(None);
    for k in 3000..3500 {
        inv.run_period(&mut plant, Some(duty(k)), t_s);
    }
    assert!(plant.phase_currents()[0].abs() > 1e-3);
}
