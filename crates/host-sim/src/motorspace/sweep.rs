//! `host-sim commission-sweep`: generated motors commissioned on their
//! scaled boards, each designed drive checked, in parallel.
//!
//! Per motor: commissioning from the nameplate (every stage, the board's
//! protection on); the identified set against the plant's
//! ([`crate::commission::report`]); the largest measured phase current
//! against the test current I_max; then the written drive on the speed
//! steps (+2/3, +1/2, −2/3 rated speed, 2/3 rated torque) and on the ±240°
//! square wave under the same load, against the bounds of [`Bounds`].
//! With [`Checks::All`] the drive also runs the adaptation and weakening
//! duties of [`super::duties`]. A motor that fails anything is written out
//! as its commission scenario, which `host-sim commission` reproduces
//! alone, with each check run beside it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use erl_core::commission::Stage;
use rayon::prelude::*;

use super::board::{self, BoardSpec};
use super::duties::{self, DutyFigures};
use super::{Motor, motor};
use crate::commission::{self, report::Report};
use crate::metrics::{self, Metrics};
use crate::scenario::Scenario;
use crate::sim::run_drive;

/// The bounds every generated motor's designed drive must meet.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    /// Largest measured phase current during commissioning over I_max.
    pub i_peak_ratio: f64,
    /// Speed steps: overshoot over the step.
    pub overshoot: f64,
    /// Speed steps: steady-state error over rated speed.
    pub steady_state: f64,
    /// Rotor flux error (%).
    pub flux_pct: f64,
    /// Position square wave: overshoot (rad).
    pub position_overshoot: f64,
    /// Position square wave: final error (rad).
    pub position_error: f64,
}

impl Bounds {
    /// The bounds of the commissioning issue.
    pub const DEFAULT: Self = Self {
        i_peak_ratio: 1.1,
        overshoot: 0.02,
        steady_state: 0.005,
        flux_pct: 3.0,
        position_overshoot: core::f64::consts::PI / 180.0,
        position_error: 0.5 * core::f64::consts::PI / 180.0,
    };
}

/// Which runs follow commissioning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Checks {
    /// The speed steps and the position square wave.
    Commission,
    /// Those, and the warming, cold-start and weakening duties.
    All,
}

/// How a motor came out.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Commissioned, and its drive met every bound.
    Pass,
    /// Refused before the inverter turned on (the reason).
    Refused(String),
    /// Commissioning stopped (the error).
    Stopped(String),
    /// Commissioned, but a bound failed (which).
    Failed(String),
}

/// One motor's result.
#[derive(Clone, Debug)]
pub struct MotorResult {
    /// Its index in the sample.
    pub index: u64,
    /// The motor.
    pub motor: Motor,
    /// Its board.
    pub board: BoardSpec,
    /// The verdict.
    pub verdict: Verdict,
    /// Commissioning's simulated duration (s) and per stage.
    pub seconds: f64,
    /// Per stage (s).
    pub stage_seconds: Vec<(Stage, f64)>,
    /// The largest measured phase current over I_max, and where.
    pub i_peak_ratio: (f64, Stage),
    /// When it was seen (s from the start of commissioning).
    pub i_peak_time: f64,
    /// Identification errors (relative): r_s, l_sigma, r_R, l_M, j.
    pub errors: [Option<f64>; 5],
    /// Speed check: worst overshoot over its step, worst steady-state
    /// error over rated speed, worst flux error (%).
    pub speed: Option<(f64, f64, f64)>,
    /// Position check: worst overshoot and final error (rad).
    pub position: Option<(f64, f64)>,
    /// The duties' figures (with [`Checks::All`], once commissioned).
    pub duties: Option<DutyFigures>,
    /// The checks' scenarios (the written drive, and the position square
    /// wave on it), once commissioned.
    pub checks: Option<(toml::Table, toml::Table)>,
}

/// The names of [`MotorResult::errors`].
pub const ERROR_NAMES: [&str; 5] = ["r_s", "l_sigma", "r_R", "l_M", "j"];

/// The commission scenario of motor `i` of the sample `seed`.
pub fn scenario_of(seed: u64, i: u64) -> (Motor, BoardSpec, toml::Table) {
    let m = motor(seed, i).motor;
    let b = BoardSpec::for_motor(&m);
    let name = format!("motor-{seed}-{i}");
    let tree = board::scenario(&name, &m, &b, board::noise_seed(seed, i));
    (m, b, tree)
}

fn speed_metrics(m: &Metrics, omega_rated: f64) -> (f64, f64, f64) {
    let over = m
        .steps
        .iter()
        .map(|s| s.overshoot / (s.to - s.from).abs().max(1e-9))
        .fold(0.0, f64::max);
    let sse = m
        .steps
        .iter()
        .map(|s| s.steady_state_error / omega_rated)
        .fold(0.0, f64::max);
    (over, sse, m.flux.max_error_pct)
}

fn position_tree(drive: &toml::Table, m: &Motor) -> toml::Table {
    let (duration, steps, load) = board::position_check(m);
    let mut t = drive.clone();
    let name = format!(
        "{}-position",
        t.get("name").and_then(|v| v.as_str()).unwrap_or("motor")
    );
    t.insert("name".into(), toml::Value::String(name));
    t.insert("duration".into(), toml::Value::Float(duration));
    let pairs = |p: &[(f64, f64)]| {
        toml::Value::Array(
            p.iter()
                .map(|&(a, b)| toml::Value::Array(vec![a.into(), b.into()]))
                .collect(),
        )
    };
    let mut r = toml::Table::new();
    r.insert("kind".into(), toml::Value::String("position".into()));
    r.insert("steps".into(), pairs(&steps));
    t.insert("reference".into(), toml::Value::Table(r));
    let mut l = toml::Table::new();
    l.insert("steps".into(), pairs(&load));
    t.insert("load".into(), toml::Value::Table(l));
    t
}

/// Runs a check scenario built from `tree` and computes its metrics.
fn run_check(name: String, tree: toml::Table) -> Result<Metrics, String> {
    let sc = Scenario::from_tree(name, tree).map_err(|e| e.to_string())?;
    let r = run_drive(&sc).map_err(|e| e.to_string())?;
    Ok(metrics::compute(&sc, &r))
}

/// Commissions the commission scenario `tree` of `m` and checks its drive.
pub fn check(
    index: u64,
    m: Motor,
    b: BoardSpec,
    tree: toml::Table,
    bounds: &Bounds,
    checks: Checks,
) -> MotorResult {
    let mut res = MotorResult {
        index,
        motor: m,
        board: b,
        verdict: Verdict::Pass,
        seconds: 0.0,
        stage_seconds: Vec::new(),
        i_peak_ratio: (0.0, Stage::DcLevels),
        i_peak_time: 0.0,
        errors: [None; 5],
        speed: None,
        position: None,
        duties: None,
        checks: None,
    };
    let name = tree
        .get("name")
        .and_then(|v| v.as_str())
        .unwrap_or("motor")
        .to_string();
    let sc = match Scenario::from_tree(name.clone(), tree) {
        Ok(sc) => sc,
        Err(e) => {
            res.verdict = Verdict::Refused(e.to_string());
            return res;
        }
    };
    let run = match commission::run(&sc) {
        Ok(r) => r,
        Err(e) => {
            res.verdict = Verdict::Refused(e.to_string());
            return res;
        }
    };
    res.seconds = run.seconds;
    res.stage_seconds = run.stage_seconds.clone();
    let i_max = f64::from(
        run.board
            .i_max
            .min(run.nameplate.current * core::f32::consts::SQRT_2),
    );
    res.i_peak_ratio = (f64::from(run.i_peak.0) / i_max, run.i_peak.1);
    res.i_peak_time = run.i_peak.2;
    let rep = Report::new(&sc, &run);
    for (k, n) in ERROR_NAMES.iter().enumerate() {
        res.errors[k] = rep
            .parameters
            .iter()
            .find(|p| p.name == *n)
            .and_then(|p| p.error_rel);
    }
    let c = match &run.outcome {
        Ok(c) => c,
        Err(e) => {
            res.verdict = Verdict::Stopped(e.to_string());
            return res;
        }
    };
    let mut failures = Vec::new();
    if res.i_peak_ratio.0 > bounds.i_peak_ratio {
        failures.push(format!(
            "commissioning current {:.3} × I_max in {} at {:.3} s",
            res.i_peak_ratio.0,
            res.i_peak_ratio.1.name(),
            res.i_peak_time
        ));
    }
    let drive = commission::files::drive_tree(&sc, &run, c);
    let position = position_tree(&drive, &m);
    res.checks = Some((drive.clone(), position.clone()));
    let omega_rated = m.rated.omega;
    match run_check(format!("{name}-commissioned"), drive) {
        Err(e) => failures.push(format!("speed check: {e}")),
        Ok(mt) => {
            let s = speed_metrics(&mt, omega_rated);
            res.speed = Some(s);
            if let Some(f) = mt.fault {
                failures.push(format!("speed check: fault {f}"));
            }
            if s.0 > bounds.overshoot {
                failures.push(format!("speed overshoot {:.2} % of the step", 100.0 * s.0));
            }
            if s.1 > bounds.steady_state {
                failures.push(format!(
                    "speed steady-state error {:.3} % of rated",
                    100.0 * s.1
                ));
            }
            if s.2.abs() > bounds.flux_pct {
                failures.push(format!("flux {:+.2} %", s.2));
            }
        }
    }
    match run_check(format!("{name}-position"), position) {
        Err(e) => failures.push(format!("position check: {e}")),
        Ok(mt) => {
            let moves = mt.steps.iter().filter(|s| s.from != s.to);
            let over = moves.clone().map(|s| s.overshoot).fold(0.0, f64::max);
            let err = moves.map(|s| s.steady_state_error).fold(0.0, f64::max);
            res.position = Some((over, err));
            if let Some(f) = mt.fault {
                failures.push(format!("position check: fault {f}"));
            }
            if over > bounds.position_overshoot {
                failures.push(format!("position overshoot {:.3}°", over.to_degrees()));
            }
            if err > bounds.position_error {
                failures.push(format!("position final error {:.3}°", err.to_degrees()));
            }
        }
    }
    if checks == Checks::All {
        let (figures, failed) = duties::check(&res.checks.as_ref().expect("set above").0, &m);
        res.duties = Some(figures);
        failures.extend(failed);
    }
    if !failures.is_empty() {
        res.verdict = Verdict::Failed(failures.join("; "));
    }
    res
}

/// Options of a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Motors.
    pub count: u64,
    /// The sample's seed.
    pub seed: u64,
    /// First index (a sample's slice).
    pub first: u64,
    /// Where failures are written (`None`: nowhere).
    pub out: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
    /// The runs after commissioning.
    pub checks: Checks,
}

/// Runs the sweep.
pub fn run(opts: &SweepOptions) -> Vec<MotorResult> {
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(opts.count);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} motors, eta {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<MotorResult> = (opts.first..opts.first + opts.count)
        .into_par_iter()
        .map(|i| {
            let (m, b, tree) = scenario_of(opts.seed, i);
            let r = check(i, m, b, tree.clone(), &Bounds::DEFAULT, opts.checks);
            if r.verdict != Verdict::Pass {
                let n = failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if let Some(dir) = &opts.out {
                    let _ = write_failure(dir, &r, &tree);
                }
                if let Some(bar) = &bar {
                    bar.set_message(format!("{n} failed"));
                }
            }
            if let Some(bar) = &bar {
                bar.inc(1);
            }
            r
        })
        .collect();
    if let Some(bar) = bar {
        bar.finish();
    }
    results.sort_by_key(|r| r.index);
    results
}

/// Writes a failed motor's commission scenario (with the verdict in its
/// header) into `dir/failures/`.
pub fn write_failure(dir: &Path, r: &MotorResult, tree: &toml::Table) -> Result<PathBuf, String> {
    let d = dir.join("failures");
    std::fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
    let name = tree.get("name").and_then(|v| v.as_str()).unwrap_or("motor");
    let p = d.join(format!("{name}.toml"));
    let verdict = match &r.verdict {
        Verdict::Pass => "pass".to_string(),
        Verdict::Refused(e) => format!("refused: {e}"),
        Verdict::Stopped(e) => format!("stopped: {e}"),
        Verdict::Failed(e) => format!("failed: {e}"),
    };
    let text = format!(
        "# A generated motor that failed `host-sim commission-sweep`: {verdict}\n\
         # Reproduce: host-sim commission {} --out DIR, then host-sim run DIR/drive.toml\n{}",
        p.display(),
        toml::to_string(tree).map_err(|e| e.to_string())?
    );
    std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    if let Some((drive, position)) = &r.checks {
        let mut runs = vec![("drive", drive.clone()), ("position", position.clone())];
        if r.duties.is_some() {
            runs.extend(duties::trees(drive, &r.motor));
        }
        for (suffix, t) in &runs {
            let q = d.join(format!("{name}-{suffix}.toml"));
            let text = format!(
                "# The {suffix} check of {name} with its commissioned drive: host-sim run {}\n{}",
                q.display(),
                toml::to_string(t).map_err(|e| e.to_string())?
            );
            std::fs::write(&q, text).map_err(|e| format!("{}: {e}", q.display()))?;
        }
    }
    Ok(p)
}

fn decade(p: f64) -> &'static str {
    match p {
        p if p < 1e3 => "0.1–1 kW",
        p if p < 1e4 => "1–10 kW",
        p if p < 1e5 => "10–100 kW",
        p if p < 1e6 => "0.1–1 MW",
        _ => "1–2 MW",
    }
}

fn class(v: f64) -> &'static str {
    match v {
        v if v < 300.0 => "200–240 V",
        v if v < 500.0 => "380–480 V",
        v if v < 1000.0 => "575–690 V",
        _ => "2.3–4.16 kV",
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[k]
}

/// The sweep's report: pass rates by power decade and voltage class, the
/// worst identification error per parameter, the commissioning current's
/// peak, the durations, and each motor that did not pass.
pub fn table(results: &[MotorResult]) -> String {
    let mut out = String::new();
    let n = results.len();
    let pass = results
        .iter()
        .filter(|r| r.verdict == Verdict::Pass)
        .count();
    let refused = results
        .iter()
        .filter(|r| matches!(r.verdict, Verdict::Refused(_)))
        .count();
    out += &format!(
        "{n} motors: {pass} pass ({:.1} %), {refused} refused before the inverter turned on, {} failed\n\n",
        100.0 * pass as f64 / n.max(1) as f64,
        n - pass - refused
    );
    let classes = ["200–240 V", "380–480 V", "575–690 V", "2.3–4.16 kV"];
    let decades = ["0.1–1 kW", "1–10 kW", "10–100 kW", "0.1–1 MW", "1–2 MW"];
    let mut cells: BTreeMap<(&str, &str), (usize, usize)> = BTreeMap::new();
    for r in results {
        let e = cells
            .entry((decade(r.motor.plate.power), class(r.motor.plate.voltage)))
            .or_default();
        e.1 += 1;
        if r.verdict == Verdict::Pass {
            e.0 += 1;
        }
    }
    out += "| power | ";
    out += &classes.join(" | ");
    out += " | all |\n|---|";
    out += &"---|".repeat(classes.len() + 1);
    out += "\n";
    for d in decades {
        out += &format!("| {d} |");
        let (mut p, mut t) = (0, 0);
        for c in classes {
            match cells.get(&(d, c)) {
                Some(&(a, b)) => {
                    out += &format!(" {a}/{b} |");
                    p += a;
                    t += b;
                }
                None => out += " – |",
            }
        }
        out += &format!(" {p}/{t} |\n");
    }
    out += "\nworst identification error (commissioned motors):\n";
    for (k, name) in ERROR_NAMES.iter().enumerate() {
        let worst = results
            .iter()
            .filter_map(|r| r.errors[k].map(|e| (e, r.index)))
            .fold(None, |acc: Option<(f64, u64)>, (e, i)| match acc {
                Some((a, _)) if a.abs() >= e.abs() => acc,
                _ => Some((e, i)),
            });
        if let Some((e, i)) = worst {
            out += &format!("  {name:<8} {:+7.2} %  (motor {i})\n", 100.0 * e);
        }
    }
    if let Some(w) = results
        .iter()
        .filter(|r| r.seconds > 0.0)
        .max_by(|a, b| a.i_peak_ratio.0.total_cmp(&b.i_peak_ratio.0))
    {
        out += &format!(
            "\nlargest measured phase current during commissioning: {:.3} × I_max (motor {}, {})\n",
            w.i_peak_ratio.0,
            w.index,
            w.i_peak_ratio.1.name()
        );
    }
    let mut secs: Vec<f64> = results
        .iter()
        .filter(|r| matches!(r.verdict, Verdict::Pass | Verdict::Failed(_)))
        .map(|r| r.seconds)
        .collect();
    secs.sort_by(f64::total_cmp);
    out += &format!(
        "commissioning duration (simulated s): median {:.1}, 90 % {:.1}, max {:.1}\n",
        percentile(&secs, 0.5),
        percentile(&secs, 0.9),
        percentile(&secs, 1.0)
    );
    let mut by_tau: Vec<(f64, f64)> = results
        .iter()
        .filter(|r| matches!(r.verdict, Verdict::Pass | Verdict::Failed(_)))
        .map(|r| (r.motor.tau_r(), r.seconds))
        .collect();
    by_tau.sort_by(|a, b| a.0.total_cmp(&b.0));
    let short: Vec<f64> = by_tau.iter().filter(|p| p.0 <= 0.5).map(|p| p.1).collect();
    if let Some(m) = short.iter().copied().reduce(f64::max) {
        out += &format!("  τ_r ≤ 0.5 s: longest {m:.1} s\n");
    }
    if let Some(m) = by_tau.iter().map(|p| p.1).reduce(f64::max) {
        out += &format!(
            "  all (τ_r up to {:.2} s): longest {m:.1} s\n",
            by_tau.last().map(|p| p.0).unwrap_or(0.0)
        );
    }
    if results.iter().any(|r| r.duties.is_some()) {
        out += &duty_table(results, &decades);
    }
    let bad: Vec<&MotorResult> = results
        .iter()
        .filter(|r| r.verdict != Verdict::Pass)
        .collect();
    if !bad.is_empty() {
        out += "\nnot passed:\n";
        for r in bad {
            let p = &r.motor.plate;
            out += &format!(
                "  motor {:>5}: {:>9.1} W {:>5} V {:>2} Hz {} poles τ_r {:.3} s: {:?}\n",
                r.index,
                p.power,
                p.voltage,
                p.frequency,
                2 * r.motor.n_p(),
                r.motor.tau_r(),
                r.verdict
            );
        }
    }
    out
}

/// The duties' worst figures per power decade: the flux in the warming and
/// cold-start runs, the weakened speed's error and the phase current.
fn duty_table(results: &[MotorResult], decades: &[&str]) -> String {
    let mut out = String::from(
        "\nadaptation and weakening duties (worst per power decade; bounds: flux ±3 %, \
         held 1 %, current 1.1 × the continuous limit):\n\n\
         | power | motors run | pass | warming 1/3 flux | warming 2/3 flux | cold flux | weakened held | weakened current |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    let worst = |v: &mut dyn Iterator<Item = Option<f64>>| {
        v.flatten()
            .fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.max(x))))
    };
    let cell = |x: Option<f64>, scale: f64, unit: &str| {
        x.map(|x| format!("{:.2}{unit}", scale * x))
            .unwrap_or_else(|| "–".into())
    };
    for d in decades {
        let rows: Vec<&MotorResult> = results
            .iter()
            .filter(|r| decade(r.motor.plate.power) == *d)
            .filter(|r| r.duties.is_some())
            .collect();
        if rows.is_empty() {
            continue;
        }
        let pass = rows.iter().filter(|r| r.verdict == Verdict::Pass).count();
        let f = |g: &dyn Fn(&DutyFigures) -> Option<f64>| {
            worst(&mut rows.iter().map(|r| r.duties.as_ref().and_then(g)))
        };
        out += &format!(
            "| {d} | {} | {pass} | {} | {} | {} | {} | {} |\n",
            rows.len(),
            cell(f(&|x| x.warming[0]), 1.0, " %"),
            cell(f(&|x| x.warming[1]), 1.0, " %"),
            cell(f(&|x| x.cold), 1.0, " %"),
            cell(f(&|x| x.weakening.map(|w| w.0)), 100.0, " %"),
            cell(f(&|x| x.weakening.map(|w| w.1)), 1.0, " ×"),
        );
    }
    out
}

/// One row per motor: the rating, τ_r, J, the verdict, the duration, the
/// current peak, the identification errors and the checks' figures.
pub fn csv(results: &[MotorResult]) -> String {
    let mut out = String::from(
        "index,power_w,voltage_v,frequency_hz,poles,current_a,speed_rpm,tau_r_s,j_kgm2,verdict,\
         seconds,dc_levels_s,encoder_s,mechanics_s,i_peak_ratio,i_peak_stage,e_r_s,e_l_sigma,e_r_r,e_l_m,e_j,\
         speed_overshoot,speed_sse,flux_pct,pos_overshoot_rad,pos_error_rad,\
         warming_33_flux_pct,warming_67_flux_pct,cold_flux_pct,weakened_held,weakened_i_ratio,reason\n",
    );
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
    for r in results {
        let p = &r.motor.plate;
        let (verdict, reason) = match &r.verdict {
            Verdict::Pass => ("pass", String::new()),
            Verdict::Refused(e) => ("refused", e.clone()),
            Verdict::Stopped(e) => ("stopped", e.clone()),
            Verdict::Failed(e) => ("failed", e.clone()),
        };
        let d = r.duties.as_ref();
        let stage_s = |st: Stage| -> f64 {
            r.stage_seconds
                .iter()
                .filter(|(s, _)| *s == st)
                .map(|(_, t)| t)
                .sum()
        };
        out += &format!(
            "{},{:.1},{},{},{},{},{},{:.4},{:.6e},{},{:.2},{:.2},{:.2},{:.2},{:.4},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n",
            r.index,
            p.power,
            p.voltage,
            p.frequency,
            2 * r.motor.n_p(),
            p.current,
            p.speed,
            r.motor.tau_r(),
            r.motor.j,
            verdict,
            r.seconds,
            stage_s(Stage::DcLevels),
            stage_s(Stage::Encoder),
            stage_s(Stage::Mechanics),
            r.i_peak_ratio.0,
            r.i_peak_ratio.1.name(),
            opt(r.errors[0]),
            opt(r.errors[1]),
            opt(r.errors[2]),
            opt(r.errors[3]),
            opt(r.errors[4]),
            opt(r.speed.map(|s| s.0)),
            opt(r.speed.map(|s| s.1)),
            opt(r.speed.map(|s| s.2)),
            opt(r.position.map(|s| s.0)),
            opt(r.position.map(|s| s.1)),
            opt(d.and_then(|d| d.warming[0])),
            opt(d.and_then(|d| d.warming[1])),
            opt(d.and_then(|d| d.cold)),
            opt(d.and_then(|d| d.weakening.map(|w| w.0))),
            opt(d.and_then(|d| d.weakening.map(|w| w.1))),
            reason.replace('"', "'")
        );
    }
    out
}
