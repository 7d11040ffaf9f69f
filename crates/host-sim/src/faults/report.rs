//! The fault table as text: the console lines, `faults.md` and `faults.csv`.

use std::fmt::Write as _;
use std::path::Path;

use erl_core::{CommandError, FaultKind, Mode};

use super::catalogue::T_S;
use super::harness::run_all;
use super::verdict::FaultCaseResult;

fn reaction(r: &FaultCaseResult) -> String {
    let f = &r.finding;
    let mut s = String::new();
    s.push_str(if f.off { "inverter off" } else { "INVERTER ON" });
    s.push_str(if f.latched {
        ", latched"
    } else {
        ", NOT LATCHED"
    });
    match f.restart_refused {
        Some(true) => s.push_str(", restart refused"),
        _ => s.push_str(", RESTART NOT REFUSED"),
    }
    if r.visible_when_off {
        match f.clear_while_active {
            Some(Err(CommandError::CauseActive)) => s.push_str(", clear refused while present"),
            other => {
                let _ = write!(s, ", CLEAR WHILE PRESENT: {other:?}");
            }
        }
    }
    match (f.cleared_at, f.after_restart) {
        (Some(_), None) if f.mode_after_restart == Some(Mode::Speed) => {
            s.push_str(", cleared and restarted once removed")
        }
        _ => s.push_str(", NO CLEAN RESTART"),
    }
    s
}

fn report(r: &FaultCaseResult) -> String {
    match r.finding.detected {
        // The break input carries no value.
        Some((_, f)) if f.kind == FaultKind::HardwareOvercurrent => {
            "HardwareOvercurrent (break input)".into()
        }
        Some((_, f)) => format!(
            "{:?} value={} limit={}",
            f.kind,
            fmt_num(f.value),
            fmt_num(f.limit)
        ),
        None => "none".into(),
    }
}

/// Four significant digits, plain for ordinary magnitudes.
fn fmt_num(v: f32) -> String {
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if v.abs() >= 1e-2 && v.abs() < 1e5 {
        format!("{}", (v as f64 * 1e4).round() / 1e4)
    } else {
        format!("{v:.3e}")
    }
}

fn detection_text(r: &FaultCaseResult) -> String {
    match r.detection {
        Some(d) => format!("{:.2} ms ({} periods)", d * 1e3, (d / T_S).round() as i64),
        None => "—".into(),
    }
}

/// The table as Markdown (`faults.md`).
pub fn markdown(rows: &[FaultCaseResult]) -> String {
    let mut s = String::from(
        "| fault | injection | reported (kind, value, limit) | detected after | bound | reaction | |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.fault,
            r.injection,
            report(r),
            detection_text(r),
            r.bound_text,
            reaction(r),
            if r.failures.is_empty() {
                "pass"
            } else {
                "**FAIL**"
            }
        );
    }
    s
}

/// The table as CSV.
pub fn csv(rows: &[FaultCaseResult]) -> String {
    let mut s = String::from(
        "fault,injection,expected,reported,value,limit,detection_s,bound_s,reaction,result\n",
    );
    for r in rows {
        let (kind, value, limit) = match r.finding.detected {
            Some((_, f)) => (format!("{:?}", f.kind), f.value, f.limit),
            None => ("none".into(), f32::NAN, f32::NAN),
        };
        let _ = writeln!(
            s,
            "\"{}\",\"{}\",\"{:?}\",\"{}\",{},{},{},{},\"{}\",{}",
            r.fault,
            r.injection,
            r.expected,
            kind,
            value,
            limit,
            r.detection.map_or(f64::NAN, |d| d),
            r.bound,
            reaction(r),
            if r.failures.is_empty() {
                "pass"
            } else {
                "fail"
            }
        );
    }
    s
}

/// Runs the table, prints it, writes `faults.csv` and `faults.md` to `dir`;
/// an error if any case failed.
pub fn run_and_report(dir: &Path) -> Result<(), String> {
    let rows = run_all()?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::write(dir.join("faults.csv"), csv(&rows)).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("faults.md"), markdown(&rows)).map_err(|e| e.to_string())?;
    let mut failed = 0;
    for r in &rows {
        println!(
            "{:<30} {:<40} {:<16} {}",
            r.fault,
            report(r),
            detection_text(r),
            if r.failures.is_empty() {
                "pass".to_string()
            } else {
                format!(
                    "FAIL: {}",
                    r.failures
                        .iter()
                        .map(ToString::to_string)
                        .collect::<Vec<_>>()
                        .join("; ")
                )
            }
        );
        if !r.failures.is_empty() {
            failed += 1;
        }
    }
    println!("wrote {}", dir.display());
    if failed > 0 {
        Err(format!("{failed} of {} fault cases failed", rows.len()))
    } else {
        println!(
            "all {} fault cases detected, safe, latched and cleared",
            rows.len()
        );
        Ok(())
    }
}
