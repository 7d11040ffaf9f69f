//! Field-weakening metrics of a drive run (docs/field-weakening.md): per
//! settled stretch, how well the speed is held, where the flux reference,
//! the controller's estimate and the plant's flux lie, and how much of the
//! bus the voltage uses; over the run, the orientation error and the peak
//! phase current against the limit.

use serde::Serialize;

use crate::scenario::Scenario;
use crate::sim::{DriveRun, Row};

/// The stretch at the end of each settled interval that is measured (s).
pub const WINDOW: f64 = 0.2;

/// One settled stretch: the last [`WINDOW`] before the next reference,
/// load or bus change (or the end), in intervals of at least 0.4 s.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Stretch {
    /// Start and end of the window (s).
    pub t: [f64; 2],
    /// The speed reference at its end (rad/s).
    pub speed_ref: f64,
    /// max |Ω − Ω*| over the window (rad/s).
    pub held: f64,
    /// Mean bus voltage (V).
    pub u_dc: f64,
    /// Mean flux reference ψ_r* = L_m·i_sd* (Wb): the flux i_sd* sets in
    /// steady state.
    pub psi_ref: f64,
    /// Mean flux estimate ψ̂_rd of the controller (Wb).
    pub psi_est: f64,
    /// Mean plant rotor flux magnitude (Wb).
    pub psi_plant: f64,
    /// Mean |u_dq| / (u_dc/√3): the fraction of the linear range used.
    pub voltage_use: f64,
}

/// The field-weakening metrics.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct WeakeningMetrics {
    /// Smallest i_sd* of the run (A), against rated.
    pub i_sd_ref_min: f64,
    /// Rated i_sd* = ψ_r*/L_m (A).
    pub i_sd_rated: f64,
    /// The settled stretches.
    pub stretches: Vec<Stretch>,
    /// max |ψ_rq| of the plant in the controller's frame (Wb), after 50 ms.
    pub max_abs_flux_rq: f64,
    /// Peak phase current of the plant (A).
    pub peak_phase_current: f64,
    /// The overcurrent limit `controller.limits.i_phase_max` (A).
    pub i_phase_max: f64,
    /// Peak |i_dq*| (A) against the current circle √(i_sd,rated² +
    /// i_sq,max²) of the speed controller.
    pub peak_current_ref: f64,
    /// The current circle (A).
    pub current_circle: f64,
}

/// The metrics of `run`, or `None` when the field was never weakened (the
/// run stays below base speed).
pub fn compute(sc: &Scenario, run: &DriveRun) -> Option<WeakeningMetrics> {
    let d = &sc.case.drive;
    let l_m = d.motor.l_m as f64;
    let rated = d.motor.psi_r_ref as f64 / l_m;
    let rows = &run.rows;
    let control = |r: &&Row| r.mode == 3 || r.mode == 4;
    let i_sd_ref_min = rows
        .iter()
        .filter(control)
        .map(|r| r.i_sd_ref)
        .fold(f64::MAX, f64::min);
    if i_sd_ref_min >= rated * (1.0 - 1e-6) {
        return None;
    }
    let meta = &sc.meta;
    let mut cuts: Vec<f64> = meta
        .reference_steps
        .iter()
        .chain(meta.load_steps.iter())
        .map(|s| s[0])
        .chain(sc.case.events.iter().map(|e| e.at))
        .chain([0.0, meta.duration])
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut stretches = Vec::new();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a < 0.4 {
            continue;
        }
        let win: Vec<&Row> = rows
            .iter()
            .filter(|r| r.t >= b - WINDOW && r.t < b)
            .collect();
        if win.is_empty() {
            continue;
        }
        let n = win.len() as f64;
        let mean = |f: &dyn Fn(&Row) -> f64| win.iter().map(|r| f(r)).sum::<f64>() / n;
        stretches.push(Stretch {
            t: [b - WINDOW, b],
            speed_ref: win[win.len() - 1].speed_ref,
            held: win
                .iter()
                .map(|r| (r.speed - r.speed_ref).abs())
                .fold(0.0, f64::max),
            u_dc: mean(&|r| r.u_dc),
            psi_ref: l_m * mean(&|r| r.i_sd_ref),
            psi_est: mean(&|r| r.flux_est),
            psi_plant: mean(&|r| r.flux_rd.hypot(r.flux_rq)),
            voltage_use: mean(&|r| r.u_sd.hypot(r.u_sq) / (r.u_dc / 3f64.sqrt())),
        });
    }
    let after = |r: &&Row| r.t >= 0.05 && control(r);
    let i_sq_max = d.speed.i_sq_max as f64;
    Some(WeakeningMetrics {
        i_sd_ref_min,
        i_sd_rated: rated,
        stretches,
        max_abs_flux_rq: rows
            .iter()
            .filter(after)
            .map(|r| r.flux_rq.abs())
            .fold(0.0, f64::max),
        peak_phase_current: rows
            .iter()
            .flat_map(|r| r.i_abc.iter())
            .map(|i| i.abs())
            .fold(0.0, f64::max),
        i_phase_max: d.limits.i_phase_max as f64,
        peak_current_ref: rows
            .iter()
            .filter(control)
            .map(|r| r.i_sd_ref.hypot(r.i_sq_ref))
            .fold(0.0, f64::max),
        current_circle: rated.hypot(i_sq_max),
    })
}

/// The metrics as a table for the terminal.
pub fn table(m: &WeakeningMetrics) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  field weakening: i_sd* ≥ {:.3} A (rated {:.3} A); |ψ_rq| ≤ {:.4} Wb; \
         peak phase current {:.2} A (limit {:.1} A); |i_dq*| ≤ {:.2} A (circle {:.2} A)",
        m.i_sd_ref_min,
        m.i_sd_rated,
        m.max_abs_flux_rq,
        m.peak_phase_current,
        m.i_phase_max,
        m.peak_current_ref,
        m.current_circle
    );
    let _ = writeln!(
        s,
        "  {:>13} {:>9} {:>10} {:>7} {:>8} {:>8} {:>8} {:>8}",
        "window [s]", "Ω* rad/s", "held rad/s", "u_dc V", "ψ* Wb", "ψ̂ Wb", "ψ Wb", "|u|/lin"
    );
    for st in &m.stretches {
        let _ = writeln!(
            s,
            "  {:>6.2}-{:<6.2} {:>9.1} {:>10.3} {:>7.1} {:>8.4} {:>8.4} {:>8.4} {:>8.3}",
            st.t[0],
            st.t[1],
            st.speed_ref,
            st.held,
            st.u_dc,
            st.psi_ref,
            st.psi_est,
            st.psi_plant,
            st.voltage_use
        );
    }
    s
}
