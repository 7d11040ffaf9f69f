//! `robust-rr` and `robust-inertia` (paper Fig. 5 and 6): stated bounds,
//! and the flux detuning of the R_r step measured against the theory.

mod common;
use common::{load, mean, run};
use erl_drive::sim::scenario::Scenario;

/// The controller keeps the nominal R_r.
const ADAPTATION_OFF: (&str, &str) = ("controller.rotor_adaptation.kind", "off");

#[test]
fn rr_step_keeps_speed_tracking_and_detunes_the_flux_as_theory_says() {
    // The paper's drive: the nominal R_r, no adaptation (tests/adaptation.rs
    // has the adapted drive).
    let sc = load("robust-rr", &[ADAPTATION_OFF]);
    let (r, m) = run(&sc);
    assert!(m.fault.is_none());
    // Speed tracking survives the +70 % R_r step.
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.1, "{s:?}");
    }
    // Detuned indirect FOC: the controller applies the slip
    // ω_sl = (L_m/T̂_r)·i_q/ψ̂_rd with T̂_r = 1.7·T_r, so in its frame the
    // plant's rotor flux settles at ψ_r = L_m (i_d + j i_q)/(1 + j x),
    // x = ω_sl T_r = L_m i_q/(1.7 ψ̂_rd). Check it at -100 rad/s under 10 N·m.
    let (t0, t1) = (1.2, 1.3);
    let i_d = mean(&r, t0, t1, |x| x.i_sd);
    let i_q = mean(&r, t0, t1, |x| x.i_sq);
    let psi_est = mean(&r, t0, t1, |x| x.flux_est);
    let x = 0.16 * i_q / (1.7 * psi_est);
    let l_m = 0.16;
    let psi_d = l_m * (i_d + i_q * x) / (1.0 + x * x);
    let psi_q = l_m * (i_q - i_d * x) / (1.0 + x * x);
    let meas_d = mean(&r, t0, t1, |x| x.flux_rd);
    let meas_q = mean(&r, t0, t1, |x| x.flux_rq);
    eprintln!(
        "detuned flux: ψ_rd {meas_d:.4} (theory {psi_d:.4}), ψ_rq {meas_q:.4} (theory {psi_q:.4}) Wb"
    );
    assert!(
        (meas_d - psi_d).abs() < 0.02 * psi_d,
        "ψ_rd {meas_d} vs {psi_d}"
    );
    assert!(
        (meas_q - psi_q).abs() < 0.02 * psi_d,
        "ψ_rq {meas_q} vs {psi_q}"
    );
    // The detuning is real and reported: the flux leaves the ±2 % band.
    assert!(
        m.flux.max_error_pct.abs() > 5.0 && m.flux.max_abs_flux_rq > 0.1,
        "{:?}",
        m.flux
    );
    // Before the step (nominal plant) the flux is in the band.
    let before = mean(&r, 0.6, 0.7, |x| x.flux_rd.hypot(x.flux_rq));
    assert!((before - 0.99).abs() < 0.02 * 0.99);
}

#[test]
fn rr_step_in_position_mode() {
    let (_, m) = run(&load("robust-rr-position", &[ADAPTATION_OFF]));
    assert!(m.fault.is_none());
    // The first move (before the step) is clean; after the R_r step the
    // detuned flux (up to +34 %) and orientation error make the -240° move
    // overshoot by 1.3 rad: the paper's "insensitive" does not hold for
    // this digital drive (docs/results.md). The end positions still hold.
    assert!(m.steps[0].overshoot < 0.01);
    assert!(
        m.steps[1].overshoot > 0.5 && m.steps[1].overshoot < 2.0,
        "{:?}",
        m.steps[1]
    );
    for s in &m.steps {
        assert!(s.steady_state_error_max < 0.1, "{s:?}");
    }
}

fn variants(name: &str) -> Vec<(String, erl_drive::sim::metrics::Metrics)> {
    let sc = load(name, &[]);
    sc.meta
        .variants
        .iter()
        .map(|v| {
            let vs: Scenario = sc.variant(v).unwrap();
            (v.name.clone(), run(&vs).1)
        })
        .collect()
}

#[test]
fn inertia_from_half_to_five_times() {
    let all = variants("robust-inertia");
    assert_eq!(all.len(), 4);
    let mut dips = Vec::new();
    for (name, m) in &all {
        assert!(m.fault.is_none(), "{name}");
        let j = 0.0154 * name.trim_start_matches("j-").parse::<f64>().unwrap();
        for s in &m.steps {
            // A torque-limited ramp needs J·|ΔΩ|/T_max; at 5J the 100 rad/s
            // step needs 0.39 s and the segment lasts 0.35 s: it cannot settle.
            // A torque-limited ramp takes J·|ΔΩ|/(T_max ± T_L): at 5J the
            // ramps need most of their segment (up to 0.59 s of 0.35 s). The
            // end-of-segment window must come after the settling.
            let seg = m
                .steps
                .iter()
                .map(|x| x.t)
                .find(|&t| t > s.t)
                .unwrap_or(1.3)
                - s.t;
            match s.settling_time {
                Some(t) if t + 0.05 <= seg => {}
                _ => {
                    assert!(j > 0.05, "{name} must settle: {s:?}");
                    continue;
                }
            }
            // Half the inertia shows twice the torque ripple as speed ripple;
            // at 5J the observer's and the speed loop's J_n is 5 times off
            // and the speed rings: mean |e| below 0.05 rad/s up to 2J and
            // 0.3 rad/s at 5J, peaks below 0.2 and 1 rad/s.
            let (mean_max, peak_max) = if j > 0.05 { (0.3, 1.0) } else { (0.05, 0.2) };
            assert!(
                s.steady_state_error < mean_max && s.steady_state_error_max < peak_max,
                "{name}: {s:?}"
            );
            // The speed loop is tuned for J_n: at 2J and 5J the saturated
            // ramps end with up to 1.85 rad/s of overshoot (2 % of 100 rad/s).
            assert!(s.overshoot < 2.0, "{name}: {s:?}");
        }
        assert!(m.flux.max_error_pct.abs() < 2.0, "{name}: {:?}", m.flux);
        dips.push(m.load_steps[0].dip);
    }
    // More inertia, smaller dip under the same load step.
    assert!(dips.windows(2).all(|w| w[1] < w[0]), "dips {dips:?}");
}

/// The overshoot of a ±D move under the position SMC when the torque is
/// limited: the rotor accelerates at a_a until it meets S_θ = 0 at
/// Ω_r = λ·e_r, then brakes at a_b; it overshoots by Ω_r²/(2a_b) − e_r
/// when that is positive.
fn torque_limited_overshoot(distance: f64, lambda: f64, a_a: f64, a_b: f64) -> f64 {
    // Ω = λ(D − Ω²/(2 a_a))  ⇒  (λ/(2a_a))Ω² + Ω − λD = 0.
    let a = lambda / (2.0 * a_a);
    let omega = (-1.0 + (1.0 + 4.0 * a * lambda * distance).sqrt()) / (2.0 * a);
    let e_r = omega / lambda;
    (omega * omega / (2.0 * a_b) - e_r).max(0.0)
}

#[test]
fn inertia_in_position_mode() {
    // T_max = K_t·7 A = 19.57 N·m; T_L = 10 N·m helps the move to -240° and
    // hinders its braking. With J ≥ 2J_n the braking torque (T_max − T_L)
    // cannot follow the surface λ = 13.85 and the move overshoots, by the
    // amount the kinematics predict; the paper's "insensitive" does not hold
    // there (docs/results.md).
    let (t_max, t_l, lambda, d) = (2.7953 * 7.0, 10.0, 13.85, 2.0 * 4.1887902);
    for (name, m) in variants("robust-inertia-position") {
        assert!(m.fault.is_none(), "{name}");
        assert!(m.flux.max_error_pct.abs() < 2.0, "{name}: {:?}", m.flux);
        let j = 0.0154
            * match name.as_str() {
                "j-0.5" => 0.5,
                "j-1" => 1.0,
                "j-2" => 2.0,
                _ => 5.0,
            };
        let predicted = torque_limited_overshoot(d, lambda, (t_max + t_l) / j, (t_max - t_l) / j);
        let measured = m.steps[1].overshoot;
        eprintln!(
            "{name}: overshoot of the -240° move {measured:.3} rad, kinematics {predicted:.3} rad"
        );
        if predicted < 0.01 {
            assert!(measured < 0.01, "{name}: {measured}");
        } else {
            assert!(
                (measured - predicted).abs() < 0.15 * predicted,
                "{name}: {measured} vs {predicted}"
            );
        }
        // The moves against the load brake with T_max + T_L: no overshoot.
        assert!(
            m.steps[0].overshoot < 0.01 && m.steps[2].overshoot < 0.01,
            "{name}"
        );
    }
}
