//! The standstill identification against the plant: the switching inverter
//! with 1 µs dead time and 1.5 V device drops, the 12-bit ADC with noise, one
//! period of computation delay.

use closed_loop::board::{HostBoard, SimBoard};
use closed_loop::run::{board, initial_plant};
use erl_core::Instant;
use erl_core::commission::standstill::{Output, StandstillSettings};
use erl_core::commission::{IdError, Reason, Stage, rated_flux};
use erl_core::hal::{ThreePhasePwm, read_measurements};
use erl_core::svm::SvmSettings;
use erl_core::transforms::AlphaBeta;
use host_sim::scenario::Scenario;

struct Run {
    result: Result<erl_core::commission::standstill::StandstillResult, IdError>,
    seconds: f64,
}

fn identify(sets: &[(&str, &str)], i_max: f32, z_base: f32, omega: f32) -> Run {
    identify_on(sets, i_max, z_base, omega, |_| {})
}

fn identify_on(
    sets: &[(&str, &str)],
    i_max: f32,
    z_base: f32,
    omega: f32,
    prep: impl FnOnce(&mut HostBoard),
) -> Run {
    let mut set: Vec<(String, String)> = vec![
        ("plant.initial".into(), "rest".into()),
        ("plant.inverter.dead_time".into(), "1e-6".into()),
        ("plant.inverter.v_device".into(), "1.5".into()),
    ];
    set.extend(sets.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    let sc = Scenario::load("speed-steps", &set).unwrap_or_else(|e| panic!("{e}"));
    let case = &sc.case;
    let t_s = case.t_s;
    let mut b = board(case, initial_plant(case).unwrap()).unwrap();
    prep(&mut b);
    let svm = SvmSettings::default().try_build().unwrap();
    let u_dc = b.plant.u_dc() as f32;
    let plan = StandstillSettings {
        t_s: t_s as f32,
        i_max,
        z_base,
        omega_rated: omega,
        levels: 6,
        level_timeout: 10.0,
        v_max: 0.9 * svm.linear_limit(u_dc),
    }
    .try_build()
    .unwrap();
    let mut id = erl_core::commission::standstill::Standstill::new(plan);
    // The voltage realized by the command of the last two steps: with one
    // period of delay, the older one was applied over the period ending now.
    let mut realized = [AlphaBeta::default(); 2];
    for k in 0..(200.0 / t_s) as usize {
        let now = Instant::from_nanos((k as f64 * t_s * 1e9).round() as u64);
        b.now = now;
        let m = read_measurements(&mut b, now);
        let i_abc = m.i_abc.unwrap();
        let applied = realized[1];
        match id.step(i_abc, applied) {
            Ok(Output::Voltage(v)) => {
                let out = svm.modulate(v, m.u_dc.unwrap());
                b.set_duties(out.duties);
                b.enable();
                realized = [out.v_realized, realized[0]];
            }
            Ok(Output::Done(r)) => {
                return Run {
                    result: r.result(),
                    seconds: k as f64 * t_s,
                };
            }
            Err(e) => {
                return Run {
                    result: Err(e),
                    seconds: k as f64 * t_s,
                };
            }
        }
        b.advance(t_s);
    }
    panic!("did not finish");
}

fn rel(a: f32, b: f64) -> f64 {
    (a as f64 - b) / b
}

#[test]
fn the_paper_motor_at_standstill() {
    // The paper's motor: 380 V, 50 Hz, rated ≈ 6.9 A RMS.
    let (r_s, r_r, l_s, l_r, l_m) = (1.84, 1.84, 0.17, 0.17, 0.16);
    let run = identify(&[], 9.8, 220.0 / 6.9, 314.16);
    let r = run.result.unwrap_or_else(|e| panic!("{e} ({})", e.value));
    let l_sigma = l_s - l_m * l_m / l_r;
    let r_rr = (l_m / l_r) * (l_m / l_r) * r_r;
    let l_mm = l_m * l_m / l_r;
    eprintln!("{r:#?} in {} s", run.seconds);
    let rf = rated_flux(&r, 220.0 * 2f32.sqrt(), 314.16).unwrap();
    eprintln!("{rf:?}");
    assert!(rel(r.r_s, r_s).abs() < 0.03, "r_s {}", r.r_s);
    assert!(
        rel(r.l_sigma, l_sigma).abs() < 0.05,
        "l_sigma {}",
        r.l_sigma
    );
    assert!(rel(r.r_r, r_rr).abs() < 0.05, "r_R {}", r.r_r);
    assert!(rel(rf.l_m, l_mm).abs() < 0.05, "l_M {}", rf.l_m);
}

/// Krause's 3 hp machine (Analysis of Electric Machinery, 220 V, 60 Hz,
/// 4 poles) on a 325 V bus.
#[test]
fn a_3_hp_motor_at_standstill() {
    let (r_s, r_r, l_ls, l_lr, l_m) = (0.435, 0.816, 2.0e-3, 2.0e-3, 69.3e-3);
    let (l_s, l_r) = (l_ls + l_m, l_lr + l_m);
    let sets = [
        ("plant.machine.r_s", "0.435"),
        ("plant.machine.r_r", "0.816"),
        ("plant.machine.l_s", "0.0713"),
        ("plant.machine.l_r", "0.0713"),
        ("plant.machine.l_m", "0.0693"),
        ("plant.mechanics.j", "0.089"),
        ("plant.dc_link.u_dc", "325"),
    ];
    let run = identify(&sets, 12.0, 127.0 / 8.5, 376.99);
    let r = run.result.unwrap_or_else(|e| panic!("{e} ({})", e.value));
    eprintln!("{r:#?} in {} s", run.seconds);
    let rf = rated_flux(&r, 127.0 * 2f32.sqrt(), 376.99).unwrap();
    eprintln!("{rf:?}");
    let l_sigma = l_s - l_m * l_m / l_r;
    let r_rr = (l_m / l_r) * (l_m / l_r) * r_r;
    let l_mm = l_m * l_m / l_r;
    assert!(rel(r.r_s, r_s).abs() < 0.03, "r_s {}", r.r_s);
    assert!(
        rel(r.l_sigma, l_sigma).abs() < 0.05,
        "l_sigma {} vs {l_sigma}",
        r.l_sigma
    );
    assert!(rel(r.r_r, r_rr).abs() < 0.05, "r_R {} vs {r_rr}", r.r_r);
    assert!(rel(rf.l_m, l_mm).abs() < 0.05, "l_M {} vs {l_mm}", rf.l_m);
}

#[test]
fn an_open_phase_a_or_no_motor_stops_the_levels_with_no_current() {
    let run = identify_on(&[], 9.8, 220.0 / 6.9, 314.16, |b| {
        b.plant.set_open_phase(Some(0))
    });
    let e = run.result.unwrap_err();
    assert_eq!(
        (e.stage, e.reason),
        (Stage::DcLevels, Reason::NoCurrent),
        "{e}"
    );
    assert!(run.seconds < 2.0, "{}", run.seconds);
}

#[test]
fn an_open_phase_b_or_c_is_named() {
    for k in [1, 2] {
        let run = identify_on(&[], 9.8, 220.0 / 6.9, 314.16, |b| {
            b.plant.set_open_phase(Some(k))
        });
        let e = run.result.unwrap_err();
        assert_eq!(
            (e.stage, e.reason),
            (Stage::DcLevels, Reason::PhaseUnbalanced),
            "phase {k}: {e}"
        );
    }
}

/// Qu et al.'s 2.2 kW machine with its measured saturation (the Γ model:
/// no stator leakage), 400 V, 50 Hz, 5 A, on 540 V. L_M is compared at the
/// plant's own no-load point at rated voltage and frequency.
#[test]
fn a_saturated_2_2_kw_motor_at_standstill() {
    use im_plant::machine::MachineParams;
    use im_plant::saturation::Saturation;
    use im_plant::steady_state::EquivalentCircuit;
    let sets = [
        ("plant.machine.r_s", "3.7"),
        ("plant.machine.r_r", "2.5"),
        ("plant.machine.l_s", "0.34"),
        ("plant.machine.l_r", "0.363"),
        ("plant.machine.l_m", "0.34"),
        ("plant.machine.saturation.beta", "0.84"),
        ("plant.machine.saturation.s", "7.0"),
        ("plant.mechanics.j", "0.015"),
    ];
    let v_peak = 400.0 / 3f64.sqrt() * 2f64.sqrt();
    let omega = std::f64::consts::TAU * 50.0;
    let run = identify(&sets, 7.07, 230.9 / 5.0, omega as f32);
    let r = run.result.unwrap_or_else(|e| panic!("{e} ({})", e.value));
    let rf = rated_flux(&r, v_peak as f32, omega as f32).unwrap();
    eprintln!("{r:#?} {rf:?} in {} s", run.seconds);
    // The truth at the no-load point, with the saturated L_m there.
    let m = MachineParams {
        r_s: 3.7,
        r_r: 2.5,
        l_s: 0.34,
        l_r: 0.363,
        l_m: 0.34,
        saturation: Some(Saturation { beta: 0.84, s: 7.0 }),
        ..MachineParams::PAPER
    };
    let p = EquivalentCircuit::new(m).at_slip(v_peak, omega, 1e-9);
    let (l_m, l_lr) = (p.l_m, 0.363 - 0.34);
    let l_mm = l_m * l_m / (l_m + l_lr);
    let r_rr = (l_m / (l_m + l_lr)).powi(2) * 2.5;
    eprintln!("true: L_m {l_m} L_M {l_mm} R_R {r_rr} psi_m {}", p.psi_m);
    assert!(rel(r.r_s, 3.7).abs() < 0.03, "r_s {}", r.r_s);
    assert!(rel(rf.l_m, l_mm).abs() < 0.05, "l_M {} vs {l_mm}", rf.l_m);
    // R_R at the rated flux: the chords referred through the T model.
    assert!(rel(rf.r_r, r_rr).abs() < 0.05, "r_R {} vs {r_rr}", rf.r_r);
}
