//! A run reduced to numbers.
//!
//! # Definitions
//! For each step of the reference (a change of the piecewise-constant value):
//! - **rise time**: from 10 % to 90 % of the step;
//! - **overshoot**: the largest excursion beyond the new value, in the
//!   reference's unit and in % of the step;
//! - **settling time**: after the step, the time from which the error stays
//!   within the band max(2 % of the step, `band_floor`) until the segment ends;
//! - **steady-state error**: the mean |e| over the last 20 % of the segment
//!   (at most 50 ms), and its largest |e| there.
//!
//! A segment ends at the next change of the reference, or at a load change
//! that finds the response settled.
//!
//! For each step of the load that finds the response settled: the **dip**
//! (the largest |e| after it within its segment) and the **recovery time**
//! (from the load step until |e| stays within the band).
//!
//! Flux: the plant's true rotor flux |ψ_r| against ψ_r* (error in % of ψ_r*)
//! and the orientation error ψ_rq (the flux the controller's frame misses),
//! after the first 50 ms. Chattering: total variation per second of u_sq and
//! of i_sq*, Σ|Δx|/T; torque ripple: the RMS of T_e minus its centred 10 ms
//! moving average. Reaching time of each surface after each reference step:
//! the first time |S| falls within its band (ε of a boundary layer, else 1 %
//! of the largest |S| of the segment).

use serde::Serialize;

use erl_core::Fault;

use crate::scenario::{ReachingSection, ReferenceKind, Scenario, SwitchingKind};
use crate::sim::{DriveRun, Row};

/// Metrics of one reference step.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct StepMetrics {
    /// When the reference changed (s).
    pub t: f64,
    /// Old and new values.
    pub from: f64,
    /// New value.
    pub to: f64,
    /// 10–90 % rise time (s); `None` if never reached.
    pub rise_time: Option<f64>,
    /// Overshoot beyond the new value (reference unit).
    pub overshoot: f64,
    /// Overshoot in % of the step.
    pub overshoot_pct: f64,
    /// Settling time (s); `None` if it never settles.
    pub settling_time: Option<f64>,
    /// Mean |e| at the end of the segment.
    pub steady_state_error: f64,
    /// Largest |e| at the end of the segment.
    pub steady_state_error_max: f64,
    /// Reaching time of the outer surface (s).
    pub reaching_outer: Option<f64>,
    /// Reaching time of S_d (s).
    pub reaching_d: Option<f64>,
    /// Reaching time of S_q (s).
    pub reaching_q: Option<f64>,
}

/// Metrics of one load step.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LoadStepMetrics {
    /// When (s).
    pub t: f64,
    /// The torque step (N·m).
    pub torque_step: f64,
    /// Largest |e| after it (reference unit).
    pub dip: f64,
    /// Time to get back within the band for good (s).
    pub recovery_time: Option<f64>,
}

/// Flux and orientation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct FluxMetrics {
    /// Largest |ψ_r| − ψ_r* in % of ψ_r*, signed by the larger excursion.
    pub max_error_pct: f64,
    /// Smallest and largest |ψ_r| (Wb).
    pub min: f64,
    /// Largest |ψ_r| (Wb).
    pub max: f64,
    /// RMS of |ψ_r| − ψ_r* (Wb).
    pub rms_error: f64,
    /// Largest |ψ_rq| (Wb).
    pub max_abs_flux_rq: f64,
    /// RMS of ψ_rq (Wb).
    pub rms_flux_rq: f64,
    /// Largest |ψ̂_rd − |ψ_r|| (Wb).
    pub max_estimate_error: f64,
}

/// Chattering.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ChatteringMetrics {
    /// Total variation of u_sq per second (V/s).
    pub tv_u_sq: f64,
    /// Total variation of i_sq* per second (A/s).
    pub tv_i_sq_ref: f64,
    /// RMS of T_e minus its 10 ms moving average (N·m).
    pub torque_ripple_rms: f64,
}

/// All metrics of a run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// `speed` or `position`.
    pub kind: ReferenceKind,
    /// The first fault, if any (written as its message).
    #[serde(serialize_with = "fault_text")]
    pub fault: Option<Fault>,
    /// Per reference step.
    pub steps: Vec<StepMetrics>,
    /// Per load step.
    pub load_steps: Vec<LoadStepMetrics>,
    /// Flux.
    pub flux: FluxMetrics,
    /// Chattering.
    pub chattering: ChatteringMetrics,
    /// Largest |e| over all end-of-segment windows.
    pub worst_steady_state_error: f64,
    /// Largest overshoot over all steps (reference unit).
    pub worst_overshoot: f64,
    /// Field weakening, if the field was weakened.
    pub weakening: Option<crate::weakening::WeakeningMetrics>,
    /// The rotor-resistance estimate and the flux it keeps.
    pub rotor: crate::rotor_metrics::RotorMetrics,
}

fn fault_text<S: serde::Serializer>(f: &Option<Fault>, s: S) -> Result<S::Ok, S::Error> {
    match f {
        Some(f) => s.collect_str(f),
        None => s.serialize_none(),
    }
}

/// Error of a row against its reference.
fn error(kind: ReferenceKind, r: &Row) -> f64 {
    match kind {
        ReferenceKind::Speed => r.speed - r.speed_ref,
        ReferenceKind::Position => r.pos - r.pos_ref,
    }
}

fn value(kind: ReferenceKind, r: &Row) -> f64 {
    match kind {
        ReferenceKind::Speed => r.speed,
        ReferenceKind::Position => r.pos,
    }
}

fn band_floor(kind: ReferenceKind) -> f64 {
    match kind {
        ReferenceKind::Speed => 0.2,
        ReferenceKind::Position => 0.01,
    }
}

/// The boundary-layer width of a law, or `None` for sign switching.
fn layer(r: &ReachingSection) -> Option<f64> {
    (r.switching == SwitchingKind::Sat).then_some(r.epsilon as f64)
}

/// Computes the metrics of `run` of `sc`.
pub fn compute(sc: &Scenario, run: &DriveRun) -> Metrics {
    let meta = &sc.meta;
    let kind = run.kind;
    let rows = &run.rows;
    let t_end = meta.duration;
    let index = |t: f64| ((t / run.t_s).round() as usize).min(rows.len());
    let laws = &meta.laws;
    let outer_layer = layer(&laws.outer);
    let (d_layer, q_layer) = (layer(&laws.d), layer(&laws.q));

    // Reference steps. The plant starts at standstill at θ = 0: a first
    // value other than 0 is a step from there.
    let mut ref_steps = meta.reference_steps.clone();
    if ref_steps.first().is_some_and(|s| s[1] != 0.0) {
        ref_steps.insert(0, [0.0, 0.0]);
    }
    let ref_steps = &ref_steps;
    let mut steps = Vec::new();
    for w in 1..ref_steps.len() {
        let [t0, to] = ref_steps[w];
        let from = ref_steps[w - 1][1];
        if to == from {
            continue;
        }
        // The segment ends at the next reference change, or at a load change
        // that finds the response settled (one during the transient is part
        // of the response).
        let t_next = ref_steps.get(w + 1).map_or(t_end, |s| s[0]);
        let band = (0.02 * (to - from).abs()).max(band_floor(kind));
        let t1 = meta
            .load_steps
            .iter()
            .map(|s| s[0])
            .filter(|&t| t > t0 && t < t_next && settled_at(rows, index(t), band, kind))
            .fold(t_next, f64::min);
        let seg = &rows[index(t0).min(rows.len())..index(t1)];
        if seg.is_empty() {
            continue;
        }
        let step = to - from;
        let frac = |r: &Row| (value(kind, r) - from) / step;
        let t10 = seg.iter().find(|r| frac(r) >= 0.1).map(|r| r.t);
        let t90 = seg.iter().find(|r| frac(r) >= 0.9).map(|r| r.t);
        let rise_time = match (t10, t90) {
            (Some(a), Some(b)) => Some(b - a),
            _ => None,
        };
        let overshoot = seg
            .iter()
            .map(|r| (value(kind, r) - to) * step.signum())
            .fold(0.0f64, f64::max);
        let band = (0.02 * step.abs()).max(band_floor(kind));
        let settling_time = settle(seg, band, |r| error(kind, r)).map(|t| t - t0);
        let tail_len = ((0.2 * (t1 - t0)).min(0.05) / run.t_s).round() as usize;
        let tail = &seg[seg.len().saturating_sub(tail_len.max(1))..];
        let abs_e: Vec<f64> = tail.iter().map(|r| error(kind, r).abs()).collect();
        let reach = |s: fn(&Row) -> f64, layer: Option<f64>| {
            let peak = seg.iter().map(|r| s(r).abs()).fold(0.0, f64::max);
            let band = layer.unwrap_or(0.01 * peak).max(1e-9);
            seg.iter().find(|r| s(r).abs() <= band).map(|r| r.t - t0)
        };
        let s_outer: fn(&Row) -> f64 = match kind {
            ReferenceKind::Speed => |r| r.s_speed,
            ReferenceKind::Position => |r| r.s_pos,
        };
        steps.push(StepMetrics {
            t: t0,
            from,
            to,
            rise_time,
            overshoot,
            overshoot_pct: 100.0 * overshoot / step.abs(),
            settling_time,
            steady_state_error: abs_e.iter().sum::<f64>() / abs_e.len() as f64,
            steady_state_error_max: abs_e.iter().cloned().fold(0.0, f64::max),
            reaching_outer: reach(s_outer, outer_layer),
            reaching_d: reach(|r| r.s_d, d_layer),
            reaching_q: reach(|r| r.s_q, q_layer),
        });
    }

    // Load steps.
    let mut load_steps = Vec::new();
    let ls = &meta.load_steps;
    for w in 1..ls.len() {
        let [t0, tl] = ls[w];
        let dt = tl - ls[w - 1][1];
        if dt == 0.0 {
            continue;
        }
        // The segment ends at the next load or reference change.
        let t1 = ls
            .get(w + 1)
            .map(|s| s[0])
            .into_iter()
            .chain(ref_steps.iter().map(|s| s[0]).filter(|&t| t > t0))
            .fold(t_end, f64::min);
        let seg = &rows[index(t0)..index(t1)];
        if seg.is_empty() || !settled_at(rows, index(t0), band_floor(kind), kind) {
            // A load step during a transient has no dip of its own.
            continue;
        }
        let dip = seg.iter().map(|r| error(kind, r).abs()).fold(0.0, f64::max);
        let band = band_floor(kind);
        load_steps.push(LoadStepMetrics {
            t: t0,
            torque_step: dt,
            dip,
            recovery_time: settle(seg, band, |r| error(kind, r)).map(|t| t - t0),
        });
    }

    // Flux, after the first 50 ms (a magnetizing start has no flux yet:
    // from the first closed-loop row).
    let psi_ref = sc.case.drive.motor.psi_r_ref as f64;
    let start = rows
        .iter()
        .position(|r| r.mode == 3 || r.mode == 4)
        .unwrap_or(0)
        .max(index(0.05));
    let flux_rows = &rows[start.min(rows.len())..];
    let mags: Vec<f64> = flux_rows
        .iter()
        .map(|r| r.flux_rd.hypot(r.flux_rq))
        .collect();
    let (min, max) = mags
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), m| (lo.min(*m), hi.max(*m)));
    let n = mags.len().max(1) as f64;
    let max_error_pct = if (max - psi_ref).abs() > (psi_ref - min).abs() {
        100.0 * (max - psi_ref) / psi_ref
    } else {
        100.0 * (min - psi_ref) / psi_ref
    };
    let flux = FluxMetrics {
        max_error_pct: if mags.is_empty() { 0.0 } else { max_error_pct },
        min: if mags.is_empty() { 0.0 } else { min },
        max: if mags.is_empty() { 0.0 } else { max },
        rms_error: (mags.iter().map(|m| (m - psi_ref).powi(2)).sum::<f64>() / n).sqrt(),
        max_abs_flux_rq: flux_rows
            .iter()
            .map(|r| r.flux_rq.abs())
            .fold(0.0, f64::max),
        rms_flux_rq: (flux_rows.iter().map(|r| r.flux_rq.powi(2)).sum::<f64>() / n).sqrt(),
        max_estimate_error: flux_rows
            .iter()
            .zip(mags.iter())
            .map(|(r, m)| (r.flux_est - m).abs())
            .fold(0.0, f64::max),
    };

    // Chattering.
    let duration = rows.len() as f64 * run.t_s;
    let tv = |g: fn(&Row) -> f64| {
        rows.windows(2)
            .map(|w| (g(&w[1]) - g(&w[0])).abs())
            .sum::<f64>()
            / duration
    };
    let window = ((0.01 / run.t_s).round() as usize).max(1);
    let torque: Vec<f64> = rows.iter().map(|r| r.torque).collect();
    let chattering = ChatteringMetrics {
        tv_u_sq: tv(|r| r.u_sq),
        tv_i_sq_ref: tv(|r| r.i_sq_ref),
        torque_ripple_rms: ripple_rms(&torque, window),
    };

    let worst_steady_state_error = steps
        .iter()
        .map(|s| s.steady_state_error_max)
        .fold(0.0, f64::max);
    let worst_overshoot = steps.iter().map(|s| s.overshoot).fold(0.0, f64::max);
    Metrics {
        scenario: meta.name.clone(),
        kind,
        fault: run.fault,
        steps,
        load_steps,
        flux,
        chattering,
        worst_steady_state_error,
        worst_overshoot,
        weakening: crate::weakening::compute(sc, run),
        rotor: crate::rotor_metrics::compute(sc, run),
    }
}

/// Whether the error is within `band` at row `i` (and the 10 ms before it).
fn settled_at(rows: &[Row], i: usize, band: f64, kind: ReferenceKind) -> bool {
    let lo = i.saturating_sub(50);
    let hi = i.min(rows.len());
    lo < hi && rows[lo..hi].iter().all(|r| error(kind, r).abs() <= band)
}

/// The time from which |e(row)| stays within `band` to the segment's end.
fn settle(seg: &[Row], band: f64, e: impl Fn(&Row) -> f64) -> Option<f64> {
    let last_out = seg.iter().rposition(|r| e(r).abs() > band);
    match last_out {
        None => seg.first().map(|r| r.t),
        Some(i) if i + 1 < seg.len() => Some(seg[i + 1].t),
        Some(_) => None,
    }
}

/// RMS of x minus its centred moving average over `window` samples.
pub fn ripple_rms(x: &[f64], window: usize) -> f64 {
    if x.len() <= window {
        return 0.0;
    }
    let mut prefix = Vec::with_capacity(x.len() + 1);
    let mut acc = 0.0;
    prefix.push(acc);
    for v in x {
        acc += v;
        prefix.push(acc);
    }
    let half = window / 2;
    let mut sum = 0.0;
    let mut n = 0usize;
    for i in half..x.len() - half {
        let lo = i - half;
        let hi = (lo + window).min(x.len());
        let avg = (prefix[hi] - prefix[lo]) / (hi - lo) as f64;
        sum += (x[i] - avg).powi(2);
        n += 1;
    }
    (sum / n.max(1) as f64).sqrt()
}

/// A table for the terminal.
pub fn table(m: &Metrics) -> String {
    use std::fmt::Write;
    let unit = match m.kind {
        ReferenceKind::Speed => "rad/s",
        ReferenceKind::Position => "rad",
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} ({} control){}",
        m.scenario,
        m.kind,
        m.fault
            .as_ref()
            .map_or(String::new(), |f| format!("  FAULT: {f}"))
    );
    let _ = writeln!(
        s,
        "  {:>7} {:>9} {:>9} {:>10} {:>11} {:>10} {:>12} {:>10} {:>10} {:>10}",
        "t [s]",
        "from",
        "to",
        "rise [ms]",
        "overshoot",
        "settle[ms]",
        "ss err",
        "reach S",
        "reach Sd",
        "reach Sq"
    );
    let ms = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{:.1}", v * 1e3));
    for st in &m.steps {
        let _ = writeln!(
            s,
            "  {:>7.3} {:>9.3} {:>9.3} {:>10} {:>8.3} {unit:<3}{:>9} {:>9.2e} {unit:<3}{:>7} {:>10} {:>10}",
            st.t,
            st.from,
            st.to,
            ms(st.rise_time),
            st.overshoot,
            ms(st.settling_time),
            st.steady_state_error,
            ms(st.reaching_outer),
            ms(st.reaching_d),
            ms(st.reaching_q)
        );
    }
    for l in &m.load_steps {
        let _ = writeln!(
            s,
            "  load step {:+.1} N·m at {:.3} s: dip {:.4} {unit}, recovery {} ms",
            l.torque_step,
            l.t,
            l.dip,
            ms(l.recovery_time)
        );
    }
    let fx = &m.flux;
    let _ = writeln!(
        s,
        "  rotor flux {:.4}..{:.4} Wb (worst {:+.2} %), |ψ_rq| ≤ {:.4} Wb (RMS {:.4}), estimate error ≤ {:.4} Wb",
        fx.min, fx.max, fx.max_error_pct, fx.max_abs_flux_rq, fx.rms_flux_rq, fx.max_estimate_error
    );
    s.push_str(&crate::rotor_metrics::lines(&m.rotor));
    let c = &m.chattering;
    let _ = writeln!(
        s,
        "  chattering: TV(u_sq) {:.3e} V/s, TV(i_sq*) {:.3e} A/s, torque ripple {:.4} N·m RMS",
        c.tv_u_sq, c.tv_i_sq_ref, c.torque_ripple_rms
    );
    if let Some(w) = &m.weakening {
        s.push_str(&crate::weakening::table(w));
    }
    s
}

#[cfg(test)]
mod tests {
    //! The definitions on synthetic traces whose answers are known in
    //! closed form. The rows are sampled at T_s = 200 µs; a time found by
    //! the first sample past a threshold is exact to within one period.

    use super::*;

    const T_S: f64 = 2e-4;

    fn scenario(duration: f64, reference: &str, load: &str) -> Scenario {
        let set = |k: &str, v: &str| (k.to_string(), v.to_string());
        Scenario::load(
            "speed-steps",
            &[
                set("duration", &duration.to_string()),
                set("reference.steps", reference),
                set("load.steps", load),
            ],
        )
        .unwrap()
    }

    /// `duration / T_S` rows of the speed `speed(t)` against the reference
    /// `reference(t)`, with S_Ω = Ω* − Ω.
    fn run(duration: f64, reference: impl Fn(f64) -> f64, speed: impl Fn(f64) -> f64) -> DriveRun {
        let n = (duration / T_S).round() as usize;
        let rows = (0..n)
            .map(|k| {
                let t = k as f64 * T_S;
                Row {
                    t,
                    speed_ref: reference(t),
                    speed: speed(t),
                    s_speed: reference(t) - speed(t),
                    mode: 3,
                    ..Row::default()
                }
            })
            .collect();
        DriveRun {
            rows,
            fault: None,
            t_s: T_S,
            kind: ReferenceKind::Speed,
        }
    }

    fn step_at(t0: f64, v: f64) -> impl Fn(f64) -> f64 {
        move |t| if t >= t0 - 1e-12 { v } else { 0.0 }
    }

    #[test]
    fn a_first_order_step_rises_in_tau_ln9_and_settles_in_tau_ln50() {
        let (t0, tau) = (0.1, 0.02);
        let sc = scenario(1.0, "[[0.0, 0.0], [0.1, 100.0]]", "[[0.0, 0.0]]");
        let r = run(1.0, step_at(t0, 100.0), |t| {
            if t < t0 {
                0.0
            } else {
                100.0 * (1.0 - (-(t - t0) / tau).exp())
            }
        });
        let m = compute(&sc, &r);
        let s = &m.steps[0];
        assert_eq!((s.t, s.from, s.to), (0.1, 0.0, 100.0));
        let rise = s.rise_time.unwrap();
        assert!((rise - tau * 9f64.ln()).abs() <= T_S, "{rise}");
        // Band: 2 % of the step (2 rad/s) → 100 e^(−x/τ) = 2.
        let settle = s.settling_time.unwrap();
        assert!(
            settle >= tau * 50f64.ln() && settle <= tau * 50f64.ln() + T_S,
            "{settle}"
        );
        assert_eq!(s.overshoot, 0.0);
        assert!(s.steady_state_error < 1e-12, "{}", s.steady_state_error);
        // speed-steps' speed law has the boundary layer ε = 1 rad/s:
        // |S| = 100 e^(−x/τ) = 1.
        let reach = s.reaching_outer.unwrap();
        assert!(
            reach >= tau * 100f64.ln() && reach <= tau * 100f64.ln() + T_S,
            "{reach}"
        );
        assert_eq!(m.kind, ReferenceKind::Speed);
        assert_eq!(m.worst_overshoot, 0.0);
    }

    #[test]
    fn a_second_order_response_overshoots_by_exp_of_minus_pi_zeta_over_sqrt() {
        let (t0, zeta, w) = (0.05, 0.5f64, 50.0f64);
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let phi = zeta.acos();
        let sc = scenario(1.0, "[[0.0, 0.0], [0.05, 100.0]]", "[[0.0, 0.0]]");
        let r = run(1.0, step_at(t0, 100.0), |t| {
            let x = t - t0;
            if x < 0.0 {
                0.0
            } else {
                100.0
                    * (1.0
                        - (-zeta * w * x).exp() / (1.0 - zeta * zeta).sqrt() * (wd * x + phi).sin())
            }
        });
        let m = compute(&sc, &r);
        let expected = 100.0 * (-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        let s = &m.steps[0];
        // 16.3 %; the sampled peak is within (w_d T_s)²/2 of the true one.
        assert!((expected - 16.303).abs() < 1e-3, "{expected}");
        assert!(
            s.overshoot <= expected && s.overshoot > expected - 0.01,
            "{}",
            s.overshoot
        );
        assert!((s.overshoot_pct - s.overshoot).abs() < 1e-12);
        assert_eq!(m.worst_overshoot, s.overshoot);
    }

    #[test]
    fn a_square_wave_has_the_total_variation_of_its_edges() {
        let sc = scenario(1.0, "[[0.0, 0.0]]", "[[0.0, 0.0]]");
        let mut r = run(1.0, |_| 0.0, |_| 0.0);
        // ±5 V, 50 samples per period: 199 edges of 10 V in 1 s.
        for (k, row) in r.rows.iter_mut().enumerate() {
            row.u_sq = if (k / 25) % 2 == 0 { 5.0 } else { -5.0 };
            row.i_sq_ref = 2.0;
        }
        let m = compute(&sc, &r);
        assert!(
            (m.chattering.tv_u_sq - 1990.0).abs() < 1e-9,
            "{}",
            m.chattering.tv_u_sq
        );
        assert_eq!(m.chattering.tv_i_sq_ref, 0.0);
        assert!(m.steps.is_empty());
    }

    #[test]
    fn a_load_dip_is_its_peak_and_recovers_when_it_is_back_in_the_band() {
        // e(x) = −D (x/τ) e^(1 − x/τ): the peak D at x = τ.
        let (t_load, d, tau) = (0.5, 3.0, 0.01);
        let dip = move |x: f64| d * (x / tau) * (1.0 - x / tau).exp();
        let sc = scenario(
            1.0,
            "[[0.0, 0.0], [0.05, 100.0]]",
            "[[0.0, 0.0], [0.5, 10.0]]",
        );
        let r = run(1.0, step_at(0.05, 100.0), move |t| {
            if t < 0.05 {
                0.0
            } else if t < t_load {
                100.0
            } else {
                100.0 - dip(t - t_load)
            }
        });
        let m = compute(&sc, &r);
        assert_eq!(m.load_steps.len(), 1);
        let l = &m.load_steps[0];
        assert_eq!((l.t, l.torque_step), (0.5, 10.0));
        assert!(l.dip <= d && l.dip > d * (1.0 - 1e-3), "{}", l.dip);
        // Back within the 0.2 rad/s band: the root of dip(x) = 0.2 past τ.
        let (mut lo, mut hi) = (tau, 20.0 * tau);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if dip(mid) > 0.2 { lo = mid } else { hi = mid }
        }
        let rec = l.recovery_time.unwrap();
        assert!(rec >= lo - 1e-9 && rec <= lo + T_S, "{rec} vs {lo}");
        // The reference step's segment ended at the settled load step.
        assert_eq!(m.steps[0].rise_time, Some(0.0));
        assert_eq!(m.steps[0].settling_time, Some(0.0));
    }

    #[test]
    fn a_load_step_during_a_transient_has_no_dip_of_its_own() {
        let sc = scenario(
            1.0,
            "[[0.0, 0.0], [0.05, 100.0]]",
            "[[0.0, 0.0], [0.06, 10.0]]",
        );
        let r = run(1.0, step_at(0.05, 100.0), |t| {
            if t < 0.05 {
                0.0
            } else {
                100.0 * (1.0 - (-(t - 0.05) / 0.02).exp())
            }
        });
        let m = compute(&sc, &r);
        assert!(m.load_steps.is_empty());
    }
}
