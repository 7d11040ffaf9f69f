//! The processor-in-the-loop runs against host-sim.
//!
//! `cargo xtask pil` runs `speed-steps` and `position-square` on QEMU's
//! emulated Cortex-M4F and then this test with `PIL_OUT` pointing at the
//! results (`target/pil/<scenario>/rows.bin`). It checks that the emulated
//! run is the host run: the same number of periods, the same drive mode in
//! every period, the control outputs (duties, the voltage and current
//! references, the sliding surfaces) within [`DUTY_TOL`] and [`VOLT_TOL`]
//! step by step, and metrics that meet the same bounds as
//! `tests/speed_and_position.rs` and agree with the host's.
//!
//! Both sides run the same code (`closed_loop::run`) on the same case; erl-core is
//! `f32` and im-plant `f64`, both IEEE 754 on either processor (the M4F's
//! double precision is software), and Rust contracts nothing into fused
//! multiply-adds, so the runs are expected to agree to the last bit. The
//! tolerances leave room only for a libm or compiler difference in the last
//! ulp; the test prints the largest differences it found.

mod common;

use std::path::PathBuf;

use erl_drive::sim::metrics;
use erl_drive::sim::sim::{DriveRun, Row, run_drive};

/// Duties: 1e-6 (0.2 ns of a 200 µs period).
const DUTY_TOL: f64 = 1e-6;
/// Voltages (V), currents (A), surfaces: 1e-4 of their unit.
const VOLT_TOL: f64 = 1e-4;

fn pil_rows(name: &str) -> Vec<Row> {
    let dir = PathBuf::from(
        std::env::var("PIL_OUT").expect("PIL_OUT: run this test through `cargo xtask pil`"),
    )
    .join(name);
    let bytes = std::fs::read(dir.join("rows.bin")).expect("rows.bin from the PIL run");
    const N: usize = erl_drive::sim::sim::COLUMNS.len();
    assert_eq!(bytes.len() % (N * 8), 0, "whole rows");
    bytes
        .chunks_exact(N * 8)
        .map(|r| {
            let mut v = [0.0f64; N];
            for (k, x) in v.iter_mut().enumerate() {
                let b: [u8; 8] = r[8 * k..8 * k + 8].try_into().unwrap();
                *x = f64::from_le_bytes(b);
            }
            Row::from_values(&v)
        })
        .collect()
}

/// Largest |a − b| of `f` over the paired rows.
fn max_diff(a: &[Row], b: &[Row], f: impl Fn(&Row) -> f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (f(x) - f(y)).abs())
        .fold(0.0, f64::max)
}

fn compare(name: &str) -> (metrics::Metrics, metrics::Metrics) {
    let sc = common::load(name, &[]);
    let host = run_drive(&sc).expect("the scenario runs");
    let pil = pil_rows(name);
    assert_eq!(pil.len(), host.rows.len(), "periods");
    let first_mode_change = pil
        .iter()
        .zip(&host.rows)
        .position(|(p, h)| p.mode != h.mode);
    assert_eq!(
        first_mode_change, None,
        "the drive's mode, period by period"
    );
    let duty = (0..3)
        .map(|k| max_diff(&pil, &host.rows, |r| r.duty[k]))
        .fold(0.0, f64::max);
    let volts = max_diff(&pil, &host.rows, |r| r.u_sd).max(max_diff(&pil, &host.rows, |r| r.u_sq));
    let i_ref =
        max_diff(&pil, &host.rows, |r| r.i_sd_ref).max(max_diff(&pil, &host.rows, |r| r.i_sq_ref));
    let surfaces = [
        max_diff(&pil, &host.rows, |r| r.s_speed),
        max_diff(&pil, &host.rows, |r| r.s_pos),
        max_diff(&pil, &host.rows, |r| r.s_d),
        max_diff(&pil, &host.rows, |r| r.s_q),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let plant = max_diff(&pil, &host.rows, |r| r.speed).max(max_diff(&pil, &host.rows, |r| r.pos));
    eprintln!(
        "{name}: {} periods; largest PIL − host difference: duty {duty:.3e}, u_dq {volts:.3e} V, \
         i_dq* {i_ref:.3e} A, surfaces {surfaces:.3e}, plant speed/position {plant:.3e}",
        pil.len()
    );
    assert!(duty <= DUTY_TOL, "duty {duty}");
    assert!(volts <= VOLT_TOL, "u_dq {volts}");
    assert!(i_ref <= VOLT_TOL, "i_dq* {i_ref}");
    assert!(surfaces <= VOLT_TOL, "surfaces {surfaces}");
    let emulated = DriveRun {
        rows: pil,
        fault: None,
        t_s: host.t_s,
        kind: host.kind,
    };
    let m_pil = metrics::compute(&sc, &emulated);
    let m_host = metrics::compute(&sc, &host);
    eprintln!("PIL:\n{}", metrics::table(&m_pil));
    assert!(m_host.fault.is_none());
    assert_eq!(m_pil.steps.len(), m_host.steps.len());
    for (p, h) in m_pil.steps.iter().zip(&m_host.steps) {
        assert!(
            (p.steady_state_error_max - h.steady_state_error_max).abs() < 1e-6
                && (p.overshoot - h.overshoot).abs() < 1e-6
                && p.rise_time == h.rise_time
                && p.settling_time == h.settling_time,
            "{p:?} vs {h:?}"
        );
    }
    (m_pil, m_host)
}

#[test]
#[ignore = "needs the PIL outputs: `cargo xtask pil` runs it"]
fn speed_steps_on_the_emulated_m4f_is_the_host_run() {
    let (m, _) = compare("speed-steps");
    // The bounds of tests/speed_and_position.rs, on the emulated run.
    common::assert_speed_steps_bounds(&m);
}

#[test]
#[ignore = "needs the PIL outputs: `cargo xtask pil` runs it"]
fn position_square_on_the_emulated_m4f_is_the_host_run() {
    let (m, _) = compare("position-square");
    for s in &m.steps {
        assert!(s.overshoot < 0.01, "{s:?}");
        assert!(s.steady_state_error_max < 0.05, "{s:?}");
    }
    assert!(m.flux.max_error_pct.abs() < 2.0, "{:?}", m.flux);
}
