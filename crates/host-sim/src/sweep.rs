//! Parameter sweeps: a grid or a seeded Monte Carlo over a base scenario, run
//! in parallel with rayon.
//!
//! ```toml
//! name = "robust-rr-mc"
//! base = "robust-rr"          # a scenario name or path
//! runs = 1000                 # Monte Carlo draws (ignored for a grid)
//! seed = 1
//! [monte_carlo]               # uniform relative spread around the base value
//! "plant.machine.r_r" = { spread = 0.2 }
//! "plant.machine.l_m" = { spread = 0.2, keep_leakage = true }
//! "plant.mechanics.j" = { spread = 0.2 }
//! # or, instead:
//! # [grid]
//! # "plant.mechanics.j" = [0.0077, 0.0154, 0.0308, 0.077]
//! ```
//!
//! `keep_leakage` changes L_s and L_r by the same amount as L_m, so that the
//! leakage inductances stay and L_m² < L_s L_r holds for any spread.

use std::collections::BTreeMap;
use std::path::Path;

use im_plant::Rng;
use rayon::prelude::*;
use serde::Deserialize;

use crate::metrics::{self, Metrics};
use crate::scenario::{Scenario, ScenarioError, set_value};
use crate::sim::run_drive;

/// The sweep file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Output folder name.
    pub name: String,
    /// Base scenario.
    pub base: String,
    /// Number of Monte Carlo draws.
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// Seed of the draws (and of each run's sensor noise, plus its index).
    #[serde(default)]
    pub seed: u64,
    /// Random spreads.
    #[serde(default)]
    pub monte_carlo: BTreeMap<String, Spread>,
    /// A grid: the runs are the Cartesian product.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<f64>>,
}

fn default_runs() -> usize {
    100
}

/// A uniform relative spread.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spread {
    /// ± this fraction of the base value.
    pub spread: f64,
    /// For `plant.machine.l_m`: move L_s and L_r with it.
    #[serde(default)]
    pub keep_leakage: bool,
}

/// One run's summary.
#[derive(Clone, Debug)]
pub struct SweepRow {
    /// Index.
    pub index: usize,
    /// Parameter values of this run.
    pub params: Vec<(String, f64)>,
    /// Its metrics.
    pub metrics: Metrics,
    /// Speed or position error sampled every `trace_dt` (for the envelope).
    pub error_trace: Vec<f32>,
}

/// The result of a sweep.
pub struct SweepResult {
    /// One row per run.
    pub rows: Vec<SweepRow>,
    /// The time step of the error traces (s).
    pub trace_dt: f64,
    /// The base scenario.
    pub base: Scenario,
}

/// The parameter values of one run, by key.
pub type ParamSet = Vec<(String, f64)>;

/// Reads and validates a sweep file and every one of its runs' scenarios
/// before running any.
pub fn load(path: &str) -> Result<(SweepFile, Vec<(ParamSet, Scenario)>), ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        source: path.into(),
        key: String::new(),
        reason: e.to_string(),
    })?;
    let value: toml::Value = toml::from_str(&text).map_err(|e| ScenarioError {
        source: path.into(),
        key: String::new(),
        reason: e.to_string(),
    })?;
    let file: SweepFile = serde_path_to_error::deserialize(value).map_err(|e| ScenarioError {
        source: path.into(),
        key: e.path().to_string(),
        reason: e.into_inner().to_string(),
    })?;
    let base_path = if crate::scenario::BUILTIN
        .iter()
        .any(|(n, _)| *n == file.base)
    {
        file.base.clone()
    } else {
        Path::new(path)
            .parent()
            .map(|d| d.join(&file.base).display().to_string())
            .unwrap_or(file.base.clone())
    };
    let base = Scenario::load(&base_path, &[])?;
    let err = |key: &str, reason: String| ScenarioError {
        source: path.into(),
        key: key.into(),
        reason,
    };
    if file.monte_carlo.is_empty() == file.grid.is_empty() {
        return Err(err(
            "monte_carlo",
            "give exactly one of [monte_carlo] and [grid]".into(),
        ));
    }
    if file.runs == 0 || file.runs > 1_000_000 {
        return Err(err(
            "runs",
            format!("{}: must be in 1..=1000000", file.runs),
        ));
    }
    for (k, s) in &file.monte_carlo {
        if !(s.spread >= 0.0 && s.spread < 1.0) {
            return Err(err(
                &format!("monte_carlo.{k}.spread"),
                format!("{}: must be in [0, 1)", s.spread),
            ));
        }
        if s.keep_leakage && k != "plant.machine.l_m" {
            return Err(err(
                &format!("monte_carlo.{k}.keep_leakage"),
                "only for plant.machine.l_m".into(),
            ));
        }
        base_value(&base, k).map_err(|r| err(&format!("monte_carlo.{k}"), r))?;
    }
    for (k, v) in &file.grid {
        if v.is_empty() {
            return Err(err(&format!("grid.{k}"), "needs at least one value".into()));
        }
        base_value(&base, k).map_err(|r| err(&format!("grid.{k}"), r))?;
    }
    // Every run's parameter set, validated up front.
    let sets = draws(&file, &base);
    let mut scenarios = Vec::with_capacity(sets.len());
    for (i, set) in sets.into_iter().enumerate() {
        let mut tree = base.tree.clone();
        tree.remove("variants");
        let seed = file.seed.wrapping_add(i as u64);
        set_value(&mut tree, "seed", toml::Value::Integer(seed as i64))
            .map_err(|r| err("seed", r))?;
        for (k, v) in &set {
            set_value(&mut tree, k, toml::Value::Float(*v)).map_err(|r| err(k, r))?;
        }
        let sc = Scenario::from_tree(format!("{path} (run {i})"), tree)?;
        scenarios.push((set, sc));
    }
    Ok((file, scenarios))
}

/// The base scenario's value at a dotted key (must be a number); keys the
/// file leaves at their defaults are read from the typed scenario.
fn base_value(base: &Scenario, key: &str) -> Result<f64, String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut table = &base.tree;
    for (i, part) in parts.iter().enumerate() {
        match table.get(*part) {
            Some(v) if i + 1 == parts.len() => {
                return v
                    .as_float()
                    .or_else(|| v.as_integer().map(|x| x as f64))
                    .ok_or_else(|| format!("`{key}` is not a number"));
            }
            Some(toml::Value::Table(t)) => table = t,
            _ => break,
        }
    }
    default_value(base, key).ok_or_else(|| format!("no such numeric key `{key}` in the base"))
}

/// Defaults of the plant keys a sweep may vary when the file leaves them out.
fn default_value(base: &Scenario, key: &str) -> Option<f64> {
    let m = &base.case.plant.machine;
    let mech = match base.case.plant.mechanics {
        im_plant::plant::Mechanics::Free(p) => Some(p),
        im_plant::plant::Mechanics::FixedSpeed => None,
    };
    Some(match key {
        "plant.machine.r_s" => m.r_s,
        "plant.machine.r_r" => m.r_r,
        "plant.machine.l_s" => m.l_s,
        "plant.machine.l_r" => m.l_r,
        "plant.machine.l_m" => m.l_m,
        "plant.mechanics.j" => mech?.j,
        "plant.mechanics.f_v" => mech?.f_v,
        _ => return None,
    })
}

/// The parameter sets of all runs.
fn draws(file: &SweepFile, base: &Scenario) -> Vec<ParamSet> {
    if !file.grid.is_empty() {
        let mut sets: Vec<ParamSet> = vec![vec![]];
        for (k, values) in &file.grid {
            let mut next = Vec::new();
            for s in &sets {
                for v in values {
                    let mut s2 = s.clone();
                    s2.push((k.clone(), *v));
                    next.push(s2);
                }
            }
            sets = next;
        }
        return sets;
    }
    let mut rng = Rng::new(file.seed);
    (0..file.runs)
        .map(|_| {
            let mut set = Vec::new();
            for (k, s) in &file.monte_carlo {
                let nominal = base_value(base, k).unwrap_or(0.0);
                let v = nominal * (1.0 + s.spread * (2.0 * rng.uniform() - 1.0));
                if s.keep_leakage {
                    let d = v - nominal;
                    set.push((
                        "plant.machine.l_s".to_string(),
                        base.case.plant.machine.l_s + d,
                    ));
                    set.push((
                        "plant.machine.l_r".to_string(),
                        base.case.plant.machine.l_r + d,
                    ));
                }
                set.push((k.clone(), v));
            }
            set
        })
        .collect()
}

/// Runs every scenario in parallel; `progress` is called after each run.
pub fn run(
    scenarios: Vec<(ParamSet, Scenario)>,
    trace_dt: f64,
    progress: impl Fn() + Sync,
) -> Result<Vec<SweepRow>, String> {
    let mut rows: Vec<SweepRow> = scenarios
        .into_par_iter()
        .enumerate()
        .map(|(index, (params, sc))| {
            let r = run_drive(&sc).map_err(|e| format!("{}: {e}", sc.source))?;
            let metrics = metrics::compute(&sc, &r);
            let every = ((trace_dt / r.t_s).round() as usize).max(1);
            let error_trace = r
                .rows
                .iter()
                .step_by(every)
                .map(|row| match r.kind {
                    crate::scenario::ReferenceKind::Speed => (row.speed - row.speed_ref) as f32,
                    crate::scenario::ReferenceKind::Position => (row.pos - row.pos_ref) as f32,
                })
                .collect();
            progress();
            Ok(SweepRow {
                index,
                params,
                metrics,
                error_trace,
            })
        })
        .collect::<Result<_, String>>()?;
    rows.sort_by_key(|r| r.index);
    Ok(rows)
}
