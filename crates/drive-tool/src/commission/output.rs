//! What `erl-drive commission` shows and writes: a progress bar per stage,
//! the identified set as a table, `commission.json` in host-sim's format
//! (`host_sim::commission::report::Report`; the plant's true values, which
//! a board cannot know, are null), and with `--record` the stream as CSV
//! and a figure per stage, as `host-sim commission` draws them.

use std::io::{IsTerminal, Write};
use std::path::Path;

use erl_core::commission::Stage;
use host_sim::commission::report::{Parameter, Quality, Report, StageTime};
use host_sim::plot::{Panel, Series, render};

use super::plate::{self, Plate};
use super::{Commissioning, End, Event, Followed, StageRun};
use crate::client::Sample;

/// Width of the bar (characters).
const BAR: usize = 24;

/// The progress display on stderr: on a terminal one line per stage,
/// redrawn in place; otherwise a line when a stage starts and one when it
/// ends.
pub struct Progress {
    plate: Option<Plate>,
    tty: bool,
    drawn: bool,
}

impl Progress {
    /// A display for a motor of `plate` (the expected times come from it).
    pub fn new(plate: Option<Plate>) -> Self {
        Self {
            plate,
            tty: std::io::stderr().is_terminal(),
            drawn: false,
        }
    }

    /// The line of `stage` after `board` seconds of board time.
    pub fn bar(&self, stage: &StageRun, board: f64, done: bool) -> String {
        let expected = self
            .plate
            .and_then(|p| plate::expected_seconds(&stage.name, &p));
        let filled = match (done, expected) {
            (true, _) => BAR,
            (false, Some(e)) if e > 0.0 => ((board / e).min(0.97) * BAR as f64) as usize,
            _ => 0,
        };
        let bar: String = "#".repeat(filled) + &".".repeat(BAR - filled);
        let tail = match (done, expected) {
            (true, _) => format!(
                "{board:6.1} s  done ({:.1} s wall)",
                stage.wall.as_secs_f64()
            ),
            (false, Some(e)) => format!("{board:6.1} s  of about {e:.0} s"),
            (false, None) => format!("{board:6.1} s"),
        };
        format!("  {:<10} [{bar}] {tail}", stage.name)
    }

    /// Shows an event of [`super::follow`]. `commission …` result lines
    /// are not echoed (the table follows); fault reports are.
    pub fn show(&mut self, e: Event<'_>) {
        let mut err = std::io::stderr();
        match e {
            Event::Tick { stage, board } if self.tty => {
                let _ = write!(err, "\r{}\x1b[K", self.bar(stage, board, false));
                self.drawn = true;
            }
            Event::Tick { .. } => {}
            Event::Line(l) if l.starts_with("ok commission ") => {
                let board = l.trim_start_matches("ok commission ");
                let _ = writeln!(
                    err,
                    "accepted: {board} (the bus now, the continuous current limit)"
                );
            }
            Event::Line(l) if l.starts_with("fault ") => {
                self.end_line();
                let _ = writeln!(err, "{l}");
            }
            Event::Line(_) => {}
            Event::StageStarted(s) => self.stage_started(s),
            Event::StageDone(s) => self.stage_done(s),
        }
    }

    /// A stage ended: its final line (board time, wall time).
    fn stage_done(&mut self, stage: &StageRun) {
        let line = self.bar(stage, stage.t1 - stage.t0, true);
        if self.tty {
            let _ = writeln!(std::io::stderr(), "\r{line}\x1b[K");
        } else {
            let _ = writeln!(std::io::stderr(), "{line}");
        }
        self.drawn = false;
    }

    /// A stage started (off a terminal: one line; on one the bar shows it).
    fn stage_started(&mut self, stage: &StageRun) {
        if !self.tty {
            let expected = self
                .plate
                .and_then(|p| plate::expected_seconds(&stage.name, &p))
                .map_or(String::new(), |e| {
                    format!(" (about {e:.0} s of board time)")
                });
            let _ = writeln!(std::io::stderr(), "  {} started{expected}", stage.name);
        }
    }

    fn end_line(&mut self) {
        if self.drawn {
            let _ = writeln!(std::io::stderr());
            self.drawn = false;
        }
    }
}

/// The identified set and the run's figures, as printed.
pub fn table(c: &Commissioning) -> String {
    let f = &c.followed;
    let mut s = String::new();
    if let End::Done(id) = &f.end {
        s += "identified (inverse-Γ model at rated flux; the controller's motor.*):\n";
        let rows: [(&str, String, &str); 9] = [
            ("R_s", format!("{:.6e}", id.r_s), "Ω"),
            ("σL_s", format!("{:.6e}", id.l_sigma), "H"),
            ("R_R (motor.r_r)", format!("{:.6e}", id.r_r), "Ω"),
            ("L_M (motor.l_m)", format!("{:.6e}", id.l_m), "H"),
            ("ψ_r* (designed)", format!("{:.6e}", id.psi_r), "Wb"),
            ("pole pairs", id.n_p.to_string(), ""),
            ("J", format!("{:.6e}", id.j), "kg·m²"),
            ("f_v", format!("{:.6e}", id.f_v), "N·m·s/rad"),
            (
                "encoder",
                format!("{} counts/rev, direction {:+}", id.counts, id.direction),
                "",
            ),
        ];
        for (name, v, unit) in rows {
            s += &format!("  {name:<18} {v:>16}  {unit}\n");
        }
    }
    let stages: Vec<String> = f
        .stages
        .iter()
        .map(|st| format!("{} {:.1} s", st.name, st.t1 - st.t0))
        .collect();
    s += &format!(
        "stages: {} (total {:.1} s of board time); largest phase current {:.3} × I_max ({}){}\n",
        stages.join(", "),
        f.seconds,
        f.i_peak.0 / i_max_of(c),
        stage_name(f, f.i_peak.1),
        if f.lost > 0 {
            format!("; {} stream records lost", f.lost)
        } else {
            String::new()
        }
    );
    s
}

/// The test current host-sim divides the peak by: the board's continuous
/// limit, at most √2 × the rated current.
fn i_max_of(c: &Commissioning) -> f64 {
    c.i_max.min(std::f64::consts::SQRT_2 * c.plate.current)
}

fn stage_name(f: &Followed, at: Option<usize>) -> &str {
    at.and_then(|k| f.stages.get(k))
        .map_or("before the first stage", |s| s.name.as_str())
}

/// A stage's name as erl-core spells it (`'static` for the report).
fn stage_static(name: &str) -> &'static str {
    [
        Stage::Nameplate,
        Stage::DcLevels,
        Stage::Inductance,
        Stage::Encoder,
        Stage::Mechanics,
    ]
    .into_iter()
    .map(Stage::name)
    .find(|s| *s == name)
    .unwrap_or("unknown")
}

fn param(name: &'static str, unit: &'static str, v: f64) -> Parameter {
    Parameter {
        name,
        unit,
        identified: v,
        truth: None,
        error_rel: None,
    }
}

/// `commission.json` of a commissioning, in host-sim's format: the same
/// parameter names where they mean the same (`r_s`, `l_sigma`, `r_R`,
/// `l_M`, `j`, `f_v`, `encoder_counts`, `encoder_direction`) and the
/// designed `psi_r_ref` and `n_p`; the stages' board-time durations; the
/// largest streamed phase current. What only host-sim's run knows (the
/// plant's values, the standstill's quality figures, the curve) is absent.
pub fn report(c: &Commissioning, source: &str) -> Report {
    let f = &c.followed;
    let (status, stopped_at, error, parameters, quality) = match &f.end {
        End::Done(id) => (
            "done",
            None,
            None,
            vec![
                param("r_s", "Ω", id.r_s),
                param("l_sigma", "H", id.l_sigma),
                param("r_R", "Ω", id.r_r),
                param("l_M", "H", id.l_m),
                param("j", "kg·m²", id.j),
                param("f_v", "N·m·s/rad", id.f_v),
                param("encoder_counts", "1/rev", id.counts.into()),
                param("encoder_direction", "", id.direction.into()),
                param("psi_r_ref", "Wb", id.psi_r),
                param("n_p", "", id.n_p.into()),
            ],
            vec![Quality {
                stage: "mechanics",
                name: "passes",
                value: id.passes.into(),
                unit: "",
            }],
        ),
        End::Failed { stage, reason } => (
            "stopped",
            Some(stage_static(stage)),
            Some(format!("{stage}: {reason}")),
            Vec::new(),
            Vec::new(),
        ),
        End::Aborted { stage, .. } => (
            "stopped",
            Some(stage_static(stage)),
            Some(format!("{stage}: aborted (x)")),
            Vec::new(),
            Vec::new(),
        ),
    };
    Report {
        scenario: source.to_string(),
        status,
        stopped_at,
        error,
        parameters,
        quality,
        seconds: f.seconds,
        stage_seconds: f
            .stages
            .iter()
            .map(|s| StageTime {
                stage: stage_static(&s.name),
                seconds: s.t1 - s.t0,
            })
            .collect(),
        i_peak_over_i_max: f.i_peak.0 / i_max_of(c),
        i_peak_stage: f
            .i_peak
            .1
            .and_then(|k| f.stages.get(k))
            .map_or("nameplate", |s| stage_static(&s.name)),
        curve: None,
    }
}

/// Writes `report` to `path` (pretty JSON).
pub fn write_json(path: &Path, report: &Report) -> Result<(), String> {
    let json = serde_json::to_string_pretty(report).map_err(|e| e.to_string())?;
    std::fs::write(path, json).map_err(|e| format!("{}: {e}", path.display()))
}

fn series(label: &str, k: usize, points: Vec<(f64, f64)>) -> Series {
    Series::line(label, k, points)
}

fn panel(title: &str, y: &str, series: Vec<Series>) -> Panel {
    Panel::new(title, y, series)
}

/// `--record DIR`: `commission.csv` (the stream, erl-drive's recording
/// columns) and a figure per stage the board ran: `standstill.png`,
/// `encoder.png`, `mechanics.png`. Returns the files written.
pub fn record(c: &Commissioning, dir: &Path) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let f = &c.followed;
    let all: Vec<Sample> = f.samples.iter().map(|s| s.0).collect();
    let mut written = Vec::new();
    let csv = dir.join("commission.csv");
    crate::csv::write(&csv, &all)?;
    written.push(csv.display().to_string());
    let of = |name: &str| -> Vec<Sample> {
        f.samples
            .iter()
            .filter(|(_, k)| {
                k.and_then(|k| f.stages.get(k))
                    .is_some_and(|s| s.name == name)
            })
            .map(|s| s.0)
            .collect()
    };
    let pts = |v: &[Sample], g: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        v.iter().map(|s| (s.t, g(s))).collect()
    };
    let currents = |v: &[Sample]| -> Vec<Series> {
        (0..3)
            .map(|k| series(["i_a", "i_b", "i_c"][k], k, pts(v, &|s| s.i_abc[k])))
            .collect()
    };
    let mut figure = |file: &str, title: &str, panels: &[Panel]| -> Result<(), String> {
        let path = dir.join(file);
        render(&path, title, "t (s, board time)", panels)?;
        written.push(path.display().to_string());
        Ok(())
    };
    let st = of("dc-levels");
    if !st.is_empty() {
        figure(
            "standstill.png",
            "standstill: DC levels along phase a",
            &[
                panel("measured phase currents", "A", currents(&st)),
                panel(
                    "realized voltage, stationary frame (α along phase a)",
                    "V",
                    vec![
                        series("u_α", 0, pts(&st, &|s| s.u_sd)),
                        series("u_β", 1, pts(&st, &|s| s.u_sq)),
                    ],
                ),
            ],
        )?;
    }
    let en = of("encoder");
    if !en.is_empty() {
        figure(
            "encoder.png",
            "encoder check: the field turned at a tenth of rated frequency",
            &[
                panel(
                    "speed from the encoder",
                    "rad/s",
                    vec![series("Ω", 0, pts(&en, &|s| s.omega))],
                ),
                panel("measured phase currents", "A", currents(&en)),
            ],
        )?;
    }
    let me = of("mechanics");
    if !me.is_empty() {
        figure(
            "mechanics.png",
            "mechanics: speed-controlled holds and ramps",
            &[
                panel(
                    "speed",
                    "rad/s",
                    vec![
                        series("reference", 6, pts(&me, &|s| s.omega_ref)),
                        series("measured", 0, pts(&me, &|s| s.omega)),
                    ],
                ),
                panel(
                    "torque-producing current",
                    "A",
                    vec![
                        series("i_sq*", 6, pts(&me, &|s| s.i_sq_ref)),
                        series("i_sq", 1, pts(&me, &|s| s.i_sq)),
                    ],
                ),
            ],
        )?;
    }
    Ok(written)
}
