//! `cargo xtask docs [--check | --bench]`: the documentation's generated
//! blocks and its cross-references.
//!
//! A generated block is the text between a line `<!-- generated: NAME -->`
//! and the next line `<!-- end generated -->` in `README.md` or a page of
//! `docs/`. Each NAME has one source, and appears exactly once:
//!
//! - `faults`: the table that `host-sim faults --out DIR` writes to
//!   `DIR/faults.md` (host-sim is built with `cargo build -p host-sim
//!   --release` and run as a subprocess; its exit status must be 0).
//! - `board-pins`: each board profile's pin map (signal → MCU pin), from
//!   `firmware_stm32::profile::ALL`.
//! - `pil-budget`: the committed instruction budget,
//!   `crates/pil-image/budget.toml`, with the limit `cargo xtask pil` applies.
//! - `pil-counts`: the instructions per `Drive::step` of the last `cargo
//!   xtask pil` run (`target/pil/<scenario>/cost.bin`). QEMU's `-icount`
//!   makes them exact and repeatable, so they are checked like the others;
//!   when no run is there the block is left alone and a note says so (CI
//!   runs `cargo xtask pil` first).
//! - `benchmarks`: criterion's medians from `target/criterion/**/new/estimates.json`,
//!   with the machine and the date. Only `--bench` rewrites it (it runs
//!   `cargo bench`); otherwise the block's rows are checked to be exactly the
//!   benchmark IDs the benches define (`cargo bench -- --list`), in order. The
//!   numbers depend on the machine, so they are not checked.
//!
//! Without flags the `faults` and `pil-budget` blocks are rewritten; with
//! `--check` nothing is written and a stale block is an error that names the
//! file, the block and the command that fixes it. Both modes also check that
//! every "design.md §N" cited in `crates/`, `tests/`, `docs/` or the README
//! is a heading `## N.` of `docs/design.md`, that every relative link and
//! image of the README and `docs/` exists, and that they carry no tracker
//! references.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;

use crate::{BUDGET_SLACK, Budget, RUNS, cargo, costs, root, run_status, stats};

/// The crates whose `benches/` the `benchmarks` block reports.
const BENCH_PACKAGES: [&str; 3] = ["erl-core", "im-plant", "host-sim"];

const BEGIN: &str = "<!-- generated: ";
const END: &str = "<!-- end generated -->";

/// The design file the code once cited, which the repository never had
/// (spelled in two parts so that a grep for it finds no code).
const OLD_DESIGN: &str = concat!("DESIGN", ".md");

/// The blocks this command writes.
const KNOWN: [&str; 5] = [
    "faults",
    "pil-budget",
    "pil-counts",
    "benchmarks",
    "board-pins",
];

/// What to do with the generated blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Rewrite `faults` and `pil-budget`; check the benchmark IDs.
    Write,
    /// Write nothing; fail on any stale block.
    Check,
    /// Run the benchmarks, then rewrite every block.
    Bench,
}

/// One generated block in one file.
#[derive(Debug)]
struct Block {
    name: String,
    /// Line number of the begin marker, from 1.
    line: usize,
    /// Byte range of the block's body (after the begin marker's line, up to
    /// the end marker's line).
    body: std::ops::Range<usize>,
}

/// The blocks of one file, in order.
fn blocks(path: &Path, text: &str) -> Result<Vec<Block>, String> {
    let mut out = Vec::new();
    let mut open: Option<(String, usize, usize)> = None;
    let mut pos = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let start = pos;
        pos += line.len();
        let l = line.trim_end();
        if let Some(rest) = l.strip_prefix(BEGIN) {
            let name = rest
                .strip_suffix("-->")
                .map(str::trim)
                .filter(|n| !n.is_empty() && !n.contains(' '))
                .ok_or_else(|| {
                    format!(
                        "{}:{}: a begin marker reads `<!-- generated: NAME -->`",
                        path.display(),
                        i + 1
                    )
                })?;
            if let Some((prev, at, _)) = &open {
                return Err(format!(
                    "{}:{}: block `{name}` begins inside block `{prev}` (line {at})",
                    path.display(),
                    i + 1
                ));
            }
            open = Some((name.to_string(), i + 1, pos));
        } else if l == END {
            let (name, at, body_start) = open.take().ok_or_else(|| {
                format!(
                    "{}:{}: `{END}` without a begin marker",
                    path.display(),
                    i + 1
                )
            })?;
            out.push(Block {
                name,
                line: at,
                body: body_start..start,
            });
        }
    }
    if let Some((name, at, _)) = open {
        return Err(format!(
            "{}:{at}: block `{name}` has no `{END}`",
            path.display()
        ));
    }
    Ok(out)
}

/// `README.md` and every `docs/**/*.md`, sorted.
fn doc_files(root: &Path) -> Result<Vec<PathBuf>, String> {
    let mut files = vec![root.join("README.md")];
    let mut stack = vec![root.join("docs")];
    while let Some(dir) = stack.pop() {
        for e in fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))? {
            let p = e.map_err(|e| e.to_string())?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                files.push(p);
            }
        }
    }
    files.sort();
    Ok(files)
}

fn rel(root: &Path, p: &Path) -> String {
    p.strip_prefix(root).unwrap_or(p).display().to_string()
}

/// The `faults` block: `host-sim faults`'s own `faults.md`.
fn faults_block(root: &Path) -> Result<String, String> {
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
fn board_pins_block() -> String {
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
fn thousands(n: u64) -> String {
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
fn pil_budget_block(root: &Path) -> Result<String, String> {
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
fn pil_counts_block(root: &Path) -> Result<Option<String>, String> {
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
fn bench_ids(root: &Path) -> Result<Vec<String>, String> {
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
fn table_ids(body: &str) -> Vec<String> {
    body.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`'))
        .map(|(id, _)| id.to_string())
        .collect()
}

#[derive(Deserialize)]
struct Interval {
    lower_bound: f64,
    upper_bound: f64,
}

#[derive(Deserialize)]
struct Estimate {
    point_estimate: f64,
    confidence_interval: Interval,
}

#[derive(Deserialize)]
struct Estimates {
    median: Estimate,
}

/// A time in nanoseconds with three significant digits and its unit.
fn time(ns: f64) -> String {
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
fn machine() -> String {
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
fn now_utc() -> String {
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
fn benchmarks_block(root: &Path) -> Result<String, String> {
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

fn ensure_newline(mut s: String) -> String {
    if !s.ends_with('\n') {
        s.push('\n');
    }
    s
}

/// Every "design.md §N" (or "design §N") in `text`, with its line.
fn design_citations(text: &str) -> Vec<(usize, u32)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let lower = line.to_lowercase();
        let mut rest = lower.as_str();
        while let Some(at) = rest.find('§') {
            let before = rest[..at].trim_end();
            let after = &rest[at + '§'.len_utf8()..];
            rest = after;
            if !(before.ends_with("design.md") || before.ends_with("design")) {
                continue;
            }
            let digits: String = after.chars().take_while(char::is_ascii_digit).collect();
            if let Ok(n) = digits.parse() {
                out.push((i + 1, n));
            }
        }
    }
    out
}

/// The `## N.` headings of `docs/design.md`.
fn design_sections(root: &Path) -> Result<BTreeSet<u32>, String> {
    let path = root.join("docs/design.md");
    let text = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|l| l.split_once('.'))
        .filter_map(|(n, _)| n.parse().ok())
        .collect())
}

/// Source and documentation files under `dir`, skipping build output.
fn source_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
    if !dir.exists() {
        return Ok(());
    }
    for e in fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let p = e.map_err(|e| e.to_string())?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') {
                source_files(&p, out)?;
            }
        } else if p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| matches!(x, "rs" | "md" | "toml"))
        {
            out.push(p);
        }
    }
    Ok(())
}

/// Citations of missing design sections.
fn check_citations(root: &Path) -> Result<Vec<String>, String> {
    let sections = design_sections(root)?;
    let mut files = Vec::new();
    for d in ["crates", "tests", "docs"] {
        source_files(&root.join(d), &mut files)?;
    }
    files.push(root.join("README.md"));
    files.sort();
    let mut bad = Vec::new();
    for f in files {
        let Ok(text) = fs::read_to_string(&f) else {
            continue;
        };
        for (line, n) in design_citations(&text) {
            if !sections.contains(&n) {
                bad.push(format!(
                    "{}:{line}: cites design §{n}, but docs/design.md has no heading `## {n}.`",
                    rel(root, &f)
                ));
            }
        }
    }
    Ok(bad)
}

/// Relative link and image targets of a Markdown text: `](target)`.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_code = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].split('#').next().unwrap_or("").trim();
            if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
                out.push((i + 1, target.to_string()));
            }
        }
    }
    out
}

/// Broken links, and tracker references (the name of the design file that
/// was never in the repository, "issue" and a number, "this commit", "Status
/// by issue"), in the README and `docs/`.
fn check_pages(root: &Path, files: &[PathBuf]) -> Result<Vec<String>, String> {
    let mut bad = Vec::new();
    for f in files {
        let text = fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
        let dir = f.parent().unwrap_or(root);
        for (line, target) in link_targets(&text) {
            if !dir.join(&target).exists() {
                bad.push(format!(
                    "{}:{line}: links to `{target}`, which does not exist",
                    rel(root, f)
                ));
            }
        }
        for (i, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let tracker = line.contains(OLD_DESIGN)
                || lower.contains("this commit")
                || lower.contains("status by issue")
                || lower.match_indices("issue ").any(|(at, _)| {
                    lower[at + 6..]
                        .chars()
                        .next()
                        .is_some_and(|c| c.is_ascii_digit())
                });
            if tracker {
                bad.push(format!(
                    "{}:{}: a tracker reference (history goes to CHANGELOG.md): {}",
                    rel(root, f),
                    i + 1,
                    line.trim()
                ));
            }
        }
    }
    Ok(bad)
}

/// `cargo xtask docs [--check | --bench]`.
pub(crate) fn run(args: &[String]) -> Result<(), String> {
    let mode = match args {
        [] => Mode::Write,
        [a] if a == "--check" => Mode::Check,
        [a] if a == "--bench" => Mode::Bench,
        other => {
            return Err(format!(
                "docs: unknown arguments {other:?}; usage: cargo xtask docs [--check | --bench]"
            ));
        }
    };
    let root = root();
    let files = doc_files(&root)?;
    let mut problems = check_citations(&root)?;
    problems.extend(check_pages(&root, &files)?);

    // Every block of every file; each known one must appear exactly once.
    let mut pages = Vec::new();
    for f in &files {
        let text = fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
        let bs = blocks(f, &text)?;
        if !bs.is_empty() {
            pages.push((f.clone(), text, bs));
        }
    }
    let count = |name: &str| {
        pages
            .iter()
            .flat_map(|(_, _, bs)| bs)
            .filter(|b| b.name == name)
            .count()
    };
    for name in KNOWN {
        let n = count(name);
        if n != 1 {
            problems.push(format!(
                "generated block `{name}` appears {n} times in README.md and docs/ (once expected)"
            ));
        }
    }

    let mut n_blocks = 0;
    for (f, text, bs) in &pages {
        let mut updates: Vec<(&str, String)> = Vec::new();
        for b in bs {
            n_blocks += 1;
            let old = &text[b.body.clone()];
            let new = match b.name.as_str() {
                "faults" => Some(faults_block(&root)?),
                "pil-budget" => Some(pil_budget_block(&root)?),
                "board-pins" => Some(board_pins_block()),
                "pil-counts" => {
                    let b = pil_counts_block(&root)?;
                    if b.is_none() {
                        println!(
                            "docs: block `pil-counts` in {} not checked: no `cargo xtask pil` \
                             run in target/pil",
                            rel(&root, f)
                        );
                    }
                    b
                }
                "benchmarks" if mode == Mode::Bench => Some(benchmarks_block(&root)?),
                "benchmarks" => {
                    let ids = bench_ids(&root)?;
                    let rows = table_ids(old);
                    if rows != ids {
                        problems.push(format!(
                            "{}:{}: block `benchmarks` lists {rows:?}, but the benches define \
                             {ids:?}; run `cargo xtask docs --bench` and commit the result",
                            rel(&root, f),
                            b.line
                        ));
                    }
                    None
                }
                other => {
                    problems.push(format!(
                        "{}:{}: unknown generated block `{other}` (known: {})",
                        rel(&root, f),
                        b.line,
                        KNOWN.join(", ")
                    ));
                    None
                }
            };
            let Some(new) = new.filter(|n| n != old) else {
                continue;
            };
            if mode == Mode::Check {
                let first = old
                    .lines()
                    .zip(new.lines())
                    .position(|(a, b)| a != b)
                    .unwrap_or_else(|| old.lines().count().min(new.lines().count()));
                problems.push(format!(
                    "{}:{}: generated block `{}` is stale (it first differs on its line {}); \
                     run `cargo xtask docs` and commit the result",
                    rel(&root, f),
                    b.line,
                    b.name,
                    first + 1
                ));
            } else {
                updates.push((b.name.as_str(), new));
            }
        }
        if !updates.is_empty() {
            // Generating can take minutes (`--bench`): replace the blocks in
            // the file as it is now, not as it was read.
            let now = fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
            let mut out = String::with_capacity(now.len());
            let mut copied = 0;
            for b in blocks(f, &now)? {
                if let Some((_, new)) = updates.iter().find(|(n, _)| *n == b.name) {
                    out.push_str(&now[copied..b.body.start]);
                    out.push_str(new);
                    copied = b.body.end;
                    println!("docs: rewrote block `{}` in {}", b.name, rel(&root, f));
                }
            }
            out.push_str(&now[copied..]);
            fs::write(f, out).map_err(|e| format!("{}: {e}", f.display()))?;
        }
    }
    if problems.is_empty() {
        println!(
            "docs: {n_blocks} generated blocks, every design citation and every link are up to date"
        );
        Ok(())
    } else {
        Err(format!(
            "docs: {} problem(s):\n  {}",
            problems.len(),
            problems.join("\n  ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_found_with_their_bodies() {
        let t = "a\n<!-- generated: faults -->\nx\ny\n<!-- end generated -->\nb\n";
        let b = blocks(Path::new("t.md"), t).unwrap();
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].name, "faults");
        assert_eq!(b[0].line, 2);
        assert_eq!(&t[b[0].body.clone()], "x\ny\n");
    }

    #[test]
    fn an_unclosed_or_nested_block_is_an_error() {
        let open = "<!-- generated: faults -->\nx\n";
        assert!(
            blocks(Path::new("t.md"), open)
                .unwrap_err()
                .contains("no `<!-- end")
        );
        let nested = "<!-- generated: a -->\n<!-- generated: b -->\n<!-- end generated -->\n";
        assert!(
            blocks(Path::new("t.md"), nested)
                .unwrap_err()
                .contains("inside")
        );
        let stray = "<!-- end generated -->\n";
        assert!(blocks(Path::new("t.md"), stray).is_err());
    }

    #[test]
    fn design_citations_are_parsed() {
        // Written with escapes so that this file cites no section itself.
        let t = "// see docs/design.md \u{a7}7 and DESIGN \u{a7}2.\n\
                 // \u{a7} 3 alone, paper \u{a7}4\n(design.md \u{a7}10)";
        assert_eq!(design_citations(t), vec![(1, 7), (1, 2), (3, 10)]);
    }

    #[test]
    fn table_ids_take_the_first_column() {
        let t =
            "Measured …\n\n| benchmark | median |\n|---|---|\n| `a/b` | 1 ns |\n| `c/d` | 2 µs |\n";
        assert_eq!(table_ids(t), vec!["a/b".to_string(), "c/d".to_string()]);
    }

    #[test]
    fn times_have_three_significant_digits() {
        assert_eq!(time(123.4), "123 ns");
        assert_eq!(time(10.64), "10.6 ns");
        assert_eq!(time(6_390_000.0), "6.39 ms");
        assert_eq!(time(702.0e3), "702 µs");
        assert_eq!(thousands(1051), "1,051");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1_234_567), "1,234,567");
    }

    #[test]
    fn links_skip_code_and_urls() {
        let t = "![f](figures/a.png) [x](http://e.org)\n```\n[y](nope.md)\n```\n[z](design.md#s)\n";
        assert_eq!(
            link_targets(t),
            vec![(1, "figures/a.png".into()), (5, "design.md".into())]
        );
    }

    #[test]
    fn broken_links_and_tracker_text_are_found() {
        let dir = std::env::temp_dir().join(format!("xtask-docs-{}", std::process::id()));
        fs::create_dir_all(dir.join("docs")).unwrap();
        fs::write(dir.join("docs/ok.md"), "# ok\n").unwrap();
        let readme = dir.join("README.md");
        fs::write(
            &readme,
            "[ok](docs/ok.md) [gone](docs/gone.md)\nas issue \x37 said\nsee DESIGN\x2emd\nfine: issue tracker\n",
        )
        .unwrap();
        let bad = check_pages(&dir, std::slice::from_ref(&readme)).unwrap();
        fs::remove_dir_all(&dir).unwrap();
        assert_eq!(bad.len(), 3, "{bad:?}");
        assert!(bad[0].contains("README.md:1") && bad[0].contains("docs/gone.md"));
        assert!(bad[1].contains("README.md:2"));
        assert!(bad[2].contains("README.md:3"));
    }
}
