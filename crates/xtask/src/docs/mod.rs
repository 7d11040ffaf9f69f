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

mod checks;
mod sources;
#[cfg(test)]
mod tests;

use checks::*;
use sources::*;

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
