//! The adaptation and weakening runs of a commissioned motor's designed
//! drive: the rotor warming at 1/3 and 2/3 rated speed, a cold start, and
//! the field weakened to 1.8 and 1.3 × rated speed (docs/adaptation.md,
//! docs/field-weakening.md).
//!
//! Each run is the written `drive.toml` with its references, load and
//! plant events replaced:
//!
//! - **warming** at a fraction f of rated speed: Ω* = f·Ω_n from the first
//!   step, 2/3 rated torque from [`first_step`] + 1·[`time_scale`] (the
//!   speed settled), then the plant's R_r × 1.0414 ten times, one per second
//!   from 0.5 s after the load (×1.50 over 9 s), and 1.5 s more;
//! - **cold start**: the plant's R_r at 0.7 of the motor's from t = 0,
//!   1/3 rated speed, the same load, then 2/3 rated speed;
//! - **weakening**: `controller.limits.omega_max` at 2.3 × Ω_n, 1.8 × Ω_n
//!   without load, then 1.3 × Ω_n, and 1/3 rated torque once it has
//!   settled. Each segment lasts 1 s plus the time the torque limit needs
//!   for its speed change (a few mechanical time constants, the torque
//!   falling as 1/Ω above base speed).
//!
//! The bounds: in the adaptation runs the rotor flux within ±[`FLUX_PCT`]
//! of its reference from 1 s of loaded running on; in the weakening run
//! each settled stretch within [`HELD`] of its reference and the measured
//! phase current below [`I_PEAK`] × the board's continuous limit (the
//! design's I_max, the trip over 1.5); no fault in any.

use super::Motor;
use super::board::{first_step, time_scale};
use crate::scenario::Scenario;
use crate::sim::run_drive;
use crate::{rotor_metrics, weakening};

/// Rotor flux bound of the adaptation runs (%).
pub const FLUX_PCT: f64 = 3.0;
/// Speed held within this fraction of the reference, weakened.
pub const HELD: f64 = 0.01;
/// Largest phase current over the continuous limit, weakened.
pub const I_PEAK: f64 = 1.1;
/// R_r step of the warming (1.0414¹⁰ = 1.50).
pub const WARMING_STEP: f64 = 1.0414;
/// The cold rotor's R_r over the motor's.
pub const COLD: f64 = 0.7;

/// The figures of the runs (`None`: not run, or the run failed to build).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DutyFigures {
    /// Warming at 1/3 and 2/3 rated speed: worst flux error (%) from 1 s of
    /// loaded running.
    pub warming: [Option<f64>; 2],
    /// Cold start: the same.
    pub cold: Option<f64>,
    /// Weakening: worst settled |Ω − Ω*|/|Ω*|, and the peak phase current
    /// over the continuous limit.
    pub weakening: Option<(f64, f64)>,
}

fn pairs(p: &[(f64, f64)]) -> toml::Value {
    toml::Value::Array(
        p.iter()
            .map(|&(a, b)| toml::Value::Array(vec![a.into(), b.into()]))
            .collect(),
    )
}

fn section<'a>(t: &'a mut toml::Table, key: &str) -> &'a mut toml::Table {
    let v = t
        .entry(key.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !v.is_table() {
        *v = toml::Value::Table(toml::Table::new());
    }
    v.as_table_mut().expect("a table")
}

/// `drive` with `suffix` on its name, and the run's duration, references
/// and load.
fn with_run(
    drive: &toml::Table,
    suffix: &str,
    duration: f64,
    reference: &[(f64, f64)],
    load: &[(f64, f64)],
) -> toml::Table {
    let mut t = drive.clone();
    let name = format!(
        "{}-{suffix}",
        t.get("name").and_then(|v| v.as_str()).unwrap_or("motor")
    );
    t.insert("name".into(), toml::Value::String(name));
    t.insert("duration".into(), duration.into());
    let r = section(&mut t, "reference");
    r.insert("kind".into(), toml::Value::String("speed".into()));
    r.insert("steps".into(), pairs(reference));
    section(&mut t, "load").insert("steps".into(), pairs(load));
    t.remove("events");
    t
}

/// The load's start in the adaptation runs (s).
fn t_load(m: &Motor) -> f64 {
    first_step(m) + time_scale(m)
}

/// The warming run at `fraction` of rated speed.
pub fn warming_tree(drive: &toml::Table, m: &Motor, fraction: f64) -> toml::Table {
    let tl = t_load(m);
    let w = fraction * m.rated.omega;
    let mut t = with_run(
        drive,
        &format!("warming-{:.0}", 100.0 * fraction),
        tl + 11.0,
        &[(0.0, 0.0), (first_step(m), w)],
        &[(0.0, 0.0), (tl, 2.0 / 3.0 * m.rated.torque)],
    );
    let events = (0..10)
        .map(|k| {
            let mut scale = toml::Table::new();
            scale.insert("r_r".into(), WARMING_STEP.into());
            let mut e = toml::Table::new();
            e.insert("at".into(), (tl + 0.5 + f64::from(k)).into());
            e.insert("machine_scale".into(), toml::Value::Table(scale));
            toml::Value::Table(e)
        })
        .collect();
    t.insert("events".into(), toml::Value::Array(events));
    t
}

/// The cold-start run.
pub fn cold_tree(drive: &toml::Table, m: &Motor) -> toml::Table {
    let tl = t_load(m);
    let u = time_scale(m);
    let w = m.rated.omega;
    let mut t = with_run(
        drive,
        "cold",
        tl + 4.0 * u,
        &[
            (0.0, 0.0),
            (first_step(m), w / 3.0),
            (tl + 2.0 * u, 2.0 / 3.0 * w),
        ],
        &[(0.0, 0.0), (tl, 2.0 / 3.0 * m.rated.torque)],
    );
    let machine = section(section(&mut t, "plant"), "machine");
    let r_r = machine
        .get("r_r")
        .and_then(|v| v.as_float())
        .unwrap_or(m.machine.r_r);
    machine.insert("r_r".into(), (COLD * r_r).into());
    t
}

/// The weakening run.
pub fn weakening_tree(drive: &toml::Table, m: &Motor) -> toml::Table {
    let w = m.rated.omega;
    let tm = m.t_mech();
    let t0 = first_step(m);
    // Up to 1.8 Ω_n at about rated torque, which falls as 1/Ω above base.
    let t1 = t0 + 1.0 + 3.0 * tm;
    let t_l = t1 + 1.0 + 1.0 * tm;
    let end = t_l + 1.0 + 0.5 * time_scale(m);
    let mut t = with_run(
        drive,
        "weakening",
        end,
        &[(0.0, 0.0), (t0, 1.8 * w), (t1, 1.3 * w)],
        &[(0.0, 0.0), (t_l, m.rated.torque / 3.0)],
    );
    section(section(&mut t, "controller"), "limits").insert("omega_max".into(), (2.3 * w).into());
    t
}

fn scenario(tree: toml::Table) -> Result<Scenario, String> {
    let name = tree
        .get("name")
        .and_then(|v| v.as_str())
        .unwrap_or("motor")
        .to_string();
    Scenario::from_tree(name, tree).map_err(|e| e.to_string())
}

/// Runs an adaptation tree: the worst flux error from 1 s of loaded
/// running (%) and what held the estimate over the loaded running (for the
/// failure's words), or the failure.
fn adaptation(tree: toml::Table) -> Result<(f64, String), String> {
    let sc = scenario(tree)?;
    let run = run_drive(&sc).map_err(|e| e.to_string())?;
    if let Some(f) = run.fault {
        return Err(format!("fault {f:?}"));
    }
    let rm = rotor_metrics::compute(&sc, &run);
    let gates = rm.gates_loaded.map_or(String::new(), |g| {
        format!(
            " (estimate frozen {:.0} % of the loaded time{}, settling {:.0} %)",
            100.0 * g.frozen_share,
            g.main_reason
                .map_or(String::new(), |r| format!(", mostly {r}")),
            100.0 * g.settling_share
        )
    });
    rm.flux_after_loaded_second
        .map(|w| (w.max_error_pct, gates))
        .ok_or_else(|| "never ran 1 s loaded".to_string())
}

/// Runs the weakening tree: (worst held ratio, peak phase current over the
/// continuous limit `i_cont` (A)), or the failure.
fn weakened(tree: toml::Table, i_cont: f64) -> Result<(f64, f64), String> {
    let sc = scenario(tree)?;
    let run = run_drive(&sc).map_err(|e| e.to_string())?;
    if let Some(f) = run.fault {
        return Err(format!("fault {f:?}"));
    }
    let wm = weakening::compute(&sc, &run).ok_or("the field was never weakened")?;
    let held = wm
        .stretches
        .iter()
        .filter(|s| s.speed_ref != 0.0)
        .map(|s| s.held / s.speed_ref.abs())
        .fold(0.0, f64::max);
    Ok((held, wm.peak_phase_current / i_cont))
}

/// The board's continuous limit in `drive` (A): `controller.design.i_max`,
/// else the trip over 1.5.
fn continuous_limit(drive: &toml::Table) -> f64 {
    let c = drive.get("controller").and_then(|v| v.as_table());
    let get = |s: &str, k: &str| {
        c.and_then(|c| c.get(s))
            .and_then(|v| v.get(k))
            .and_then(|v| v.as_float())
    };
    get("design", "i_max")
        .or_else(|| get("limits", "i_phase_max").map(|i| i / 1.5))
        .unwrap_or(f64::INFINITY)
}

/// Runs every duty of `m` on its written `drive`; returns the figures and
/// the failed bounds.
pub fn check(drive: &toml::Table, m: &Motor) -> (DutyFigures, Vec<String>) {
    let mut f = DutyFigures::default();
    let mut failures = Vec::new();
    for (k, fraction) in [1.0 / 3.0, 2.0 / 3.0].into_iter().enumerate() {
        let label = format!("warming at {:.0} % speed", 100.0 * fraction);
        match adaptation(warming_tree(drive, m, fraction)) {
            Ok((e, gates)) => {
                f.warming[k] = Some(e);
                if e > FLUX_PCT {
                    failures.push(format!("{label}: flux {e:.2} %{gates}"));
                }
            }
            Err(e) => failures.push(format!("{label}: {e}")),
        }
    }
    match adaptation(cold_tree(drive, m)) {
        Ok((e, gates)) => {
            f.cold = Some(e);
            if e > FLUX_PCT {
                failures.push(format!("cold start: flux {e:.2} %{gates}"));
            }
        }
        Err(e) => failures.push(format!("cold start: {e}")),
    }
    match weakened(weakening_tree(drive, m), continuous_limit(drive)) {
        Ok((held, peak)) => {
            f.weakening = Some((held, peak));
            if held > HELD {
                failures.push(format!("weakened: held {:.2} % off", 100.0 * held));
            }
            if peak > I_PEAK {
                failures.push(format!(
                    "weakened: phase current {peak:.3} × the continuous limit"
                ));
            }
        }
        Err(e) => failures.push(format!("weakened: {e}")),
    }
    (f, failures)
}

/// The duties' trees of `drive` (for writing a failure out).
pub fn trees(drive: &toml::Table, m: &Motor) -> Vec<(&'static str, toml::Table)> {
    vec![
        ("warming-33", warming_tree(drive, m, 1.0 / 3.0)),
        ("warming-67", warming_tree(drive, m, 2.0 / 3.0)),
        ("cold", cold_tree(drive, m)),
        ("weakening", weakening_tree(drive, m)),
    ]
}
