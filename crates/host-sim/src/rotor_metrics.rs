//! Metrics of the rotor-resistance adaptation: the estimate against the
//! plant's R_r at the end of each loaded segment, its drift over the
//! segments without load or at standstill, and the flux once the estimator
//! had time to work.

use erl_core::adapt::MrasGate;
use serde::Serialize;

use crate::scenario::Scenario;
use crate::sim::{DriveRun, Row};

/// What a stretch of a run between two changes of the reference or the
/// load is.
#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentKind {
    /// A load torque is applied.
    Loaded,
    /// No load, the reference not zero.
    NoLoad,
    /// No load and a zero reference.
    Standstill,
}

/// The estimate over one segment.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EstimateSegment {
    /// Start and end (s).
    pub t0: f64,
    /// End (s).
    pub t1: f64,
    /// What the segment is.
    pub kind: SegmentKind,
    /// The estimate where the freeze is measured from (s after `t0`: 0.2 s,
    /// past the transient of the change that opened the segment) (Ω).
    pub r_r_est_start: f64,
    /// The estimate at the end (Ω).
    pub r_r_est_end: f64,
    /// The plant's R_r at the end (Ω).
    pub r_r_plant_end: f64,
    /// (R̂_r − R_r)/R_r at the end (%).
    pub error_pct: f64,
    /// (R̂_r(end) − R̂_r(start))/R̂_r(start) (%).
    pub drift_pct: f64,
}

/// The flux over a window.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct FluxWindow {
    /// From (s); the window runs to the end.
    pub from: f64,
    /// Largest |(|ψ_r| − ψ_r*)/ψ_r*| (%).
    pub max_error_pct: f64,
    /// Largest |ψ_rq| (Wb).
    pub max_abs_flux_rq: f64,
}

/// The adaptation's gate over the loaded running (closed loop, load on).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct GateShare {
    /// The share of those periods with the estimate frozen (neither
    /// adapting nor settling).
    pub frozen_share: f64,
    /// The share of those periods in which every condition held but the
    /// filters were still settling (the estimate did not move either): a
    /// gate that closes for a sample every few milliseconds keeps the
    /// estimate here with a small frozen share.
    pub settling_share: f64,
    /// The most frequent reason it was frozen (erl-core's `MrasGate`
    /// name), if it was.
    pub main_reason: Option<&'static str>,
}

/// The gates of `rows` in closed loop with a load.
pub fn gate_share(rows: &[Row]) -> Option<GateShare> {
    let mut counts = [0usize; 9];
    let mut n = 0usize;
    for r in rows {
        if (r.mode == 3 || r.mode == 4) && r.load_torque != 0.0 {
            n += 1;
            if let Some(c) = counts.get_mut(usize::from(r.r_r_gate)) {
                *c += 1;
            }
        }
    }
    if n == 0 {
        return None;
    }
    let running = counts[MrasGate::Adapting as usize] + counts[MrasGate::Settling as usize];
    let main_reason = (0..9u8)
        .filter_map(MrasGate::from_code)
        .filter(|g| !matches!(g, MrasGate::Adapting | MrasGate::Settling))
        .filter(|g| counts[*g as usize] > 0)
        .max_by_key(|g| counts[*g as usize])
        .map(MrasGate::name);
    Some(GateShare {
        frozen_share: (n - running) as f64 / n as f64,
        settling_share: counts[MrasGate::Settling as usize] as f64 / n as f64,
        main_reason,
    })
}

/// The adaptation's metrics.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RotorMetrics {
    /// Per segment between changes of the reference or the load.
    pub segments: Vec<EstimateSegment>,
    /// Largest |error_pct| at the end of a loaded segment (%).
    pub worst_loaded_error_pct: f64,
    /// Largest |drift_pct| of a segment without load or at standstill (%).
    pub worst_frozen_drift_pct: f64,
    /// The flux from 0.3 s after the last change of the plant's machine,
    /// if there is one.
    pub flux_after_event: Option<FluxWindow>,
    /// The flux from the time the drive has had 1 s of loaded running in
    /// closed loop, if it has.
    pub flux_after_loaded_second: Option<FluxWindow>,
    /// The adaptation's gate over the loaded running, if there was any.
    pub gates_loaded: Option<GateShare>,
}

/// The plant's R_r at `t` (Ω): the last event at or before `t`. For a
/// controller in the inverse-Γ form (its `l_m` equal to its `l_r`, as
/// commissioning identifies it) the inverse-Γ R_R = (L_m/L_r)²·R_r, with the
/// plant's unsaturated L_m (its saturated secant at the rated flux when it
/// has a curve: the operating point the drive's estimate is for).
pub fn plant_r_r(sc: &Scenario, t: f64) -> f64 {
    let m = sc
        .case
        .events
        .iter()
        .rev()
        .find(|e| e.at <= t)
        .map_or(sc.case.plant.machine, |e| e.machine);
    let c = &sc.case.drive.motor;
    let l_lr = m.l_r - m.l_m;
    if c.l_m != c.l_r || l_lr <= 0.0 {
        return m.r_r;
    }
    let l_m = match m.saturation {
        Some(sat) => sat.secant(m.l_m, f64::from(c.psi_r_ref)),
        None => m.l_m,
    };
    (l_m / (l_m + l_lr)).powi(2) * m.r_r
}

/// The flux from `from` (s) to the end of `rows`, against ψ_r* (Wb).
pub fn flux_window(rows: &[Row], t_s: f64, from: f64, psi_ref: f64) -> FluxWindow {
    let k = ((from / t_s).round() as usize).min(rows.len());
    let rows = &rows[k..];
    FluxWindow {
        from,
        max_error_pct: rows
            .iter()
            .map(|r| 100.0 * (r.flux_rd.hypot(r.flux_rq) - psi_ref).abs() / psi_ref)
            .fold(0.0, f64::max),
        max_abs_flux_rq: rows.iter().map(|r| r.flux_rq.abs()).fold(0.0, f64::max),
    }
}

/// Computes the adaptation's metrics of `run` of `sc`.
pub fn compute(sc: &Scenario, run: &DriveRun) -> RotorMetrics {
    let rows = &run.rows;
    let t_end = sc.meta.duration;
    let at = |t: f64| ((t / run.t_s).round() as usize).min(rows.len().saturating_sub(1));
    let value_at =
        |steps: &[[f64; 2]], t: f64| steps.iter().rev().find(|s| s[0] <= t).map_or(0.0, |s| s[1]);
    let mut cuts: Vec<f64> = sc
        .meta
        .reference_steps
        .iter()
        .chain(sc.meta.load_steps.iter())
        .map(|s| s[0])
        .filter(|&t| t > 0.0 && t < t_end)
        .collect();
    cuts.push(0.0);
    cuts.push(t_end);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut segments = Vec::new();
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if rows.is_empty() || t1 - t0 < 0.25 {
            continue;
        }
        let load = value_at(&sc.meta.load_steps, t0);
        let reference = value_at(&sc.meta.reference_steps, t0);
        let kind = if load != 0.0 {
            SegmentKind::Loaded
        } else if reference != 0.0 {
            SegmentKind::NoLoad
        } else {
            SegmentKind::Standstill
        };
        let start = rows[at(t0 + 0.2)].r_r_est;
        let end = rows[at(t1).saturating_sub(1)].r_r_est;
        let plant = plant_r_r(sc, t1 - 1e-9);
        segments.push(EstimateSegment {
            t0,
            t1,
            kind,
            r_r_est_start: start,
            r_r_est_end: end,
            r_r_plant_end: plant,
            error_pct: 100.0 * (end - plant) / plant,
            drift_pct: 100.0 * (end - start) / start,
        });
    }
    let worst_loaded_error_pct = segments
        .iter()
        .filter(|s| s.kind == SegmentKind::Loaded)
        .map(|s| s.error_pct.abs())
        .fold(0.0, f64::max);
    let worst_frozen_drift_pct = segments
        .iter()
        .filter(|s| s.kind != SegmentKind::Loaded)
        .map(|s| s.drift_pct.abs())
        .fold(0.0, f64::max);
    let psi_ref = sc.case.drive.motor.psi_r_ref as f64;
    let flux_after_event = sc
        .case
        .events
        .iter()
        .filter(|e| e.at > 0.0)
        .map(|e| e.at)
        .fold(None, |a: Option<f64>, t| Some(a.map_or(t, |a| a.max(t))))
        .filter(|t| t + 0.3 < t_end)
        .map(|t| flux_window(rows, run.t_s, t + 0.3, psi_ref));
    let mut loaded = 0.0;
    let mut after = None;
    for r in rows.iter() {
        if (r.mode == 3 || r.mode == 4) && r.load_torque != 0.0 {
            loaded += run.t_s;
            if loaded >= 1.0 {
                after = Some(r.t);
                break;
            }
        }
    }
    let flux_after_loaded_second = after.map(|t| flux_window(rows, run.t_s, t, psi_ref));
    RotorMetrics {
        segments,
        worst_loaded_error_pct,
        worst_frozen_drift_pct,
        flux_after_event,
        flux_after_loaded_second,
        gates_loaded: gate_share(rows),
    }
}

/// The metrics as text lines for the run's summary.
pub fn lines(m: &RotorMetrics) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  R_r estimate: worst error at the end of a loaded segment {:.2} %, worst drift without load or at standstill {:.2} %",
        m.worst_loaded_error_pct, m.worst_frozen_drift_pct
    );
    if let Some(g) = &m.gates_loaded {
        let _ = writeln!(
            s,
            "  R_r estimate frozen {:.1} % of the loaded running{}, settling {:.1} %",
            100.0 * g.frozen_share,
            g.main_reason
                .map_or(String::new(), |r| format!(", mostly {r}")),
            100.0 * g.settling_share
        );
    }
    for (name, w) in [
        ("0.3 s after the last plant change", &m.flux_after_event),
        ("after 1 s of loaded running", &m.flux_after_loaded_second),
    ] {
        if let Some(w) = w {
            let _ = writeln!(
                s,
                "  flux {name} (from {:.3} s): within {:.2} %, |ψ_rq| ≤ {:.4} Wb",
                w.from, w.max_error_pct, w.max_abs_flux_rq
            );
        }
    }
    s
}
