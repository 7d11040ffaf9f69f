//! The generated blocks' sources: the fault table, the board pin maps, the
//! PIL budget and counts, the benchmark table.

use super::*;

/// The `faults` block: `host-sim faults`'s own `faults.md`.
pub(super) fn faults_block(root: &Path) -> Result<String, String> {
    run_status(
        cargo()
            .args(["build", "-p", "host-sim", "--release"])
            .current_dir(root),
        "cargo build -p host-sim --release",
    )?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let exe = target.join("release/host-sim");
    let out = target.join("xtask-docs/faults");
    let _ = fs::remove_dir_all(&out);
    let run = Command::new(&exe)
        .arg("faults")
        .arg("--out")
        .arg(&out)
        .current_dir(root)
        .output()
        .map_err(|e| format!("{}: cannot start: {e}", exe.display()))?;
    if !run.status.success() {
        return Err(format!(
            "`host-sim faults` failed ({}), so the fault table is not written:\n{}{}",
            run.status,
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
        ));
    }
    let path = out.join("faults.md");
    let table = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(ensure_newline(table))
}

/// The `board-pins` block: every signal and its MCU pin in each board
/// profile (`BoardProfile::pins`, the map the firmware configures).
pub(super) fn board_pins_block() -> String {
    use firmware_stm32::profile::ALL;
    let mut out = String::from("| signal |");
    for p in ALL {
        out.push_str(&format!(" `{}` |", p.id));
    }
    out.push_str("\n|---|");
    for _ in ALL {
        out.push_str("---|");
    }
    out.push('\n');
    let first = ALL[0].pins.signals();
    for (k, (signal, _)) in first.iter().enumerate() {
        out.push_str(&format!("| `{signal}` |"));
        for p in ALL {
            out.push_str(&format!(" {} |", p.pins.signals()[k].1));
        }
        out.push('\n');
    }
    out
}

/// Writes `n` with thousands separators.
pub(super) fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The `pil-budget` block, from `crates/pil-image/budget.toml`.
pub(super) fn pil_budget_block(root: &Path) -> Result<String, String> {
    let path = root.join("crates/pil-image/budget.toml");
    let text = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let b: Budget = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut s = String::from(
        "| mode (scenario) | committed maximum | `cargo xtask pil` fails above | target |\n\
         |---|---|---|---|\n",
    );
    for (what, max) in [
        ("speed (`speed-steps`)", b.speed_max),
        ("position (`position-square`)", b.position_max),
    ] {
        let limit = (f64::from(max) * BUDGET_SLACK).floor() as u64;
        s += &format!(
            "| {what} | {} instructions | {} | ≤ 500: {} |\n",
            thousands(u64::from(max)),
            thousands(limit),
            if max <= 500 { "met" } else { "**not met**" }
        );
    }
    Ok(s)
}

/// The `pil-counts` block, from the last `cargo xtask pil` run; `None`
/// when there is none.
pub(super) fn pil_counts_block(root: &Path) -> Result<Option<String>, String> {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let mut s = String::from("| mode (scenario) | steps | median | max |\n|---|---|---|---|\n");
    for (name, mode) in RUNS {
        let path = target.join("pil").join(name).join("cost.bin");
        if !path.exists() {
            return Ok(None);
        }
        let st = stats(costs(&path, mode)?)
            .ok_or_else(|| format!("{}: no step in {mode:?} mode", path.display()))?;
        s += &format!(
            "| {} (`{name}`) | {} | {} instructions | {} |\n",
            format!("{mode:?}").to_lowercase(),
            thousands(st.n as u64),
            thousands(u64::from(st.median)),
            thousands(u64::from(st.max))
        );
    }
    Ok(Some(s))
}

/// The benchmark IDs the benches define, in their order, from
/// `cargo bench -- --list` (which builds the benches but runs none).
pub(super) fn bench_ids(root: &Path) -> Result<Vec<String>, String> {
    let mut cmd = cargo();
    cmd.arg("bench");
    for p in BENCH_PACKAGES {
        cmd.args(["-p", p]);
    }
    let out = cmd
        .args(["--benches", "--", "--list"])
        .current_dir(root)
        .output()
        .map_err(|e| format!("cargo bench -- --list: cannot start: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo bench -- --list failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let ids: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.strip_suffix(": benchmark"))
        .map(str::to_string)
        .collect();
    if ids.is_empty() {
        return Err("cargo bench -- --list listed no benchmark".into());
    }
    Ok(ids)
}

/// The IDs in a benchmark table's first column (`` `group/name` ``).
pub(super) fn table_ids(body: &str) -> Vec<String> {
    body.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`'))
        .map(|(id, _)| id.to_string())
        .collect()
}

#[derive(Deserialize)]
pub(super) struct Interval {
    lower_bound: f64,
    upper_bound: f64,
}

#[derive(Deserialize)]
pub(super) struct Estimate {
    point_estimate: f64,
    confidence_interval: Interval,
}

#[derive(Deserialize)]
pub(super) struct Estimates {
    median: Estimate,
}

/// A time in nanoseconds with three significant digits and its unit.
pub(super) fn time(ns: f64) -> String {
    let (v, unit) = if ns < 1e3 {
        (ns, "ns")
    } else if ns < 1e6 {
        (ns / 1e3, "µs")
    } else if ns < 1e9 {
        (ns / 1e6, "ms")
    } else {
        (ns / 1e9, "s")
    };
    let digits = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.digits$} {unit}")
}

/// The first line of `/proc/cpuinfo`'s `model name`, and the core count.
pub(super) fn machine() -> String {
    let cpu = fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown processor".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let load = fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|t| t.split_whitespace().next().map(str::to_string))
        .map_or(String::new(), |l| {
            format!(", load average {l} at the start")
        });
    format!("{cpu}, {cores} cores{load}")
}

/// The UTC date and time, from `date -u`.
pub(super) fn now_utc() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown date".into())
}

/// Runs every benchmark and writes the `benchmarks` block.
pub(super) fn benchmarks_block(root: &Path) -> Result<String, String> {
    let ids = bench_ids(root)?;
    let machine = machine();
    let date = now_utc();
    let mut cmd = cargo();
    cmd.arg("bench");
    for p in BENCH_PACKAGES {
        cmd.args(["-p", p]);
    }
    run_status(cmd.arg("--benches").current_dir(root), "cargo bench")?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let mut s = format!(
        "Measured by `cargo xtask docs --bench` on {date}: {machine}.\n\n\
         | benchmark | median | 95 % interval |\n|---|---|---|\n"
    );
    for id in &ids {
        let path = target.join("criterion").join(id).join("new/estimates.json");
        let text = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let e: Estimates =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        s += &format!(
            "| `{id}` | {} | {} – {} |\n",
            time(e.median.point_estimate),
            time(e.median.confidence_interval.lower_bound),
            time(e.median.confidence_interval.upper_bound)
        );
    }
    Ok(s)
}

pub(super) fn ensure_newline(mut s: String) -> String {
    if !s.ends_with('\n') {
        s.push('\n');
    }
    s
}
