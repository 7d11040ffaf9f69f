//! Project tasks. `cargo xtask docs` is in `docs.rs`, `cargo xtask
//! pil-profile` in `profile.rs`; `cargo xtask pil`, the processor-in-the-loop
//! run, is here:
//!
//! 1. Builds `crates/pil-image` for the Cortex-M4F: the PIL image and the
//!    `panic-never` step, whose link fails if any panic is reachable from the
//!    control step.
//! 2. For `speed-steps` and `position-square`: resolves the scenario with
//!    host-sim, writes the case as postcard bytes, runs the image on QEMU's
//!    `mps2-an386` with `-icount shift=10`, and reads back the rows and the
//!    instructions of every `Drive::step`.
//! 3. Runs the host test `tests/pil_vs_host.rs`, which compares the emulated
//!    runs with host-sim's, step by step and by their metrics.
//! 4. Checks the instruction counts against `crates/pil-image/budget.toml` (more
//!    than 10 % over the committed maximum fails); `--update-budget` writes
//!    the measured maxima instead.
//!
//! The last line of its output reads
//! `instructions per step: speed median=N max=M; position median=N max=M`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use erl_core::Mode;
use serde::{Deserialize, Serialize};

mod docs;
mod profile;

/// The scenarios the PIL runs, and the drive mode whose steps count.
pub(crate) const RUNS: [(&str, Mode); 2] = [
    ("speed-steps", Mode::Speed),
    ("position-square", Mode::Position),
];

/// How long one emulated run may take (wall time).
const QEMU_TIMEOUT: Duration = Duration::from_secs(900);

/// A change may cost at most this much more than the committed budget.
pub(crate) const BUDGET_SLACK: f64 = 1.10;

/// `crates/pil-image/budget.toml`.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct Budget {
    /// Instructions of the longest `Drive::step` in speed control.
    pub(crate) speed_max: u32,
    /// Instructions of the longest `Drive::step` in position control.
    pub(crate) position_max: u32,
}

/// Median and maximum.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stats {
    pub(crate) median: u32,
    pub(crate) max: u32,
    pub(crate) n: usize,
}

pub(crate) fn stats(mut v: Vec<u32>) -> Option<Stats> {
    if v.is_empty() {
        return None;
    }
    v.sort_unstable();
    Some(Stats {
        median: v[v.len() / 2],
        max: v[v.len() - 1],
        n: v.len(),
    })
}

pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("crates/xtask is two levels below the root")
        .to_path_buf()
}

pub(crate) fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

pub(crate) fn run_status(cmd: &mut Command, what: &str) -> Result<(), String> {
    let status = cmd
        .status()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{what}: failed ({status})"))
    }
}

/// QEMU's mps2-an386 (Cortex-M4F) with semihosting and exact instruction
/// counting, running in `dir`; the caller adds `-kernel`.
pub(crate) fn qemu_command(dir: &Path) -> Command {
    let mut cmd = Command::new("qemu-system-arm");
    cmd.args(["-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic"])
        .args(["-monitor", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-icount", "shift=10,align=off"])
        .current_dir(dir);
    cmd
}

/// Runs the image on QEMU in `dir`; its semihosting output.
fn qemu(elf: &Path, dir: &Path) -> Result<String, String> {
    let mut child = qemu_command(dir)
        .arg("-kernel")
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            format!(
                "cannot start qemu-system-arm ({e}); install it: `apt-get install qemu-system-arm` \
                 (Debian/Ubuntu), QEMU 7.2 or later"
            )
        })?;
    let start = Instant::now();
    loop {
        match child.try_wait().map_err(|e| e.to_string())? {
            Some(_) => break,
            None if start.elapsed() > QEMU_TIMEOUT => {
                let _ = child.kill();
                return Err(format!("QEMU ran over {} s", QEMU_TIMEOUT.as_secs()));
            }
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    }
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(format!("the PIL image failed ({}):\n{text}", out.status));
    }
    Ok(text)
}

/// Reads `cost.bin`: the instructions of the steps that ended in `mode`.
pub(crate) fn costs(path: &Path, mode: Mode) -> Result<Vec<u32>, String> {
    let bytes = fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.len() % 8 != 0 {
        return Err(format!("{}: not whole records", path.display()));
    }
    Ok(bytes
        .chunks_exact(8)
        .filter_map(|r| {
            let n = u32::from_le_bytes([r[0], r[1], r[2], r[3]]);
            let m = u32::from_le_bytes([r[4], r[5], r[6], r[7]]);
            (m == mode as u32).then_some(n)
        })
        .collect())
}

fn pil(update_budget: bool) -> Result<(), String> {
    let root = root();
    let pil_dir = root.join("crates/pil-image");

    println!(
        "==> building the PIL image and the panic-never step (crates/pil-image, thumbv7em-none-eabihf)"
    );
    run_status(
        cargo()
            .args(["build", "--release", "--bins"])
            .current_dir(&pil_dir),
        "cargo build (crates/pil-image)",
    )?;
    println!(
        "panic-never: linked; no panic is reachable from `control_period` and the drive's commands"
    );
    let elf = root.join("target/thumbv7em-none-eabihf/release/pil");

    let out_root = root.join("target/pil");
    let mut results = Vec::new();
    for (name, mode) in RUNS {
        let sc = host_sim::scenario::Scenario::load(name, &[]).map_err(|e| e.to_string())?;
        let case = sc.case.to_fixed().map_err(|e| format!("{name}: {e}"))?;
        let mut buf = vec![0u8; closed_loop::case::MAX_ENCODED];
        let bytes = case.encode(&mut buf).map_err(|e| format!("{name}: {e}"))?;
        let dir = out_root.join(name);
        fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        fs::write(dir.join("case.bin"), &*bytes).map_err(|e| e.to_string())?;
        println!("==> {name} on QEMU mps2-an386 ({} periods)", case.periods);
        let t0 = Instant::now();
        let log = qemu(&elf, &dir)?;
        print!("{log}");
        println!("    {:.1} s wall time", t0.elapsed().as_secs_f64());
        let s = stats(costs(&dir.join("cost.bin"), mode)?)
            .ok_or_else(|| format!("{name}: no step in {mode:?} mode"))?;
        println!(
            "    Drive::step in {mode:?} mode: median {} max {} instructions over {} steps",
            s.median, s.max, s.n
        );
        results.push(s);
    }

    println!("==> the emulated runs against host-sim (tests/pil_vs_host.rs)");
    run_status(
        cargo()
            .args([
                "test",
                "--test",
                "pil_vs_host",
                "--",
                "--ignored",
                "--nocapture",
            ])
            .env("PIL_OUT", &out_root)
            .current_dir(&root),
        "cargo test --test pil_vs_host",
    )?;

    let budget_path = pil_dir.join("budget.toml");
    let measured = Budget {
        speed_max: results[0].max,
        position_max: results[1].max,
    };
    if update_budget {
        let text = format!(
            "# The longest Drive::step on the emulated Cortex-M4F, in instructions\n\
             # (`cargo xtask pil`). CI fails if a change makes one more than 10 % longer;\n\
             # `cargo xtask pil --update-budget` rewrites this file.\n{}",
            toml::to_string(&measured).map_err(|e| e.to_string())?
        );
        fs::write(&budget_path, text).map_err(|e| e.to_string())?;
        println!("budget: wrote {}", budget_path.display());
    } else {
        let text = fs::read_to_string(&budget_path)
            .map_err(|e| format!("{}: {e}", budget_path.display()))?;
        let budget: Budget =
            toml::from_str(&text).map_err(|e| format!("{}: {e}", budget_path.display()))?;
        let mut over = Vec::new();
        for (what, got, allowed) in [
            ("speed", measured.speed_max, budget.speed_max),
            ("position", measured.position_max, budget.position_max),
        ] {
            let limit = (allowed as f64 * BUDGET_SLACK).floor() as u32;
            println!("budget: {what} max {got} instructions (committed {allowed}, limit {limit})");
            if got > limit {
                over.push(format!("{what}: {got} > {limit}"));
            }
        }
        if !over.is_empty() {
            return Err(format!(
                "over the instruction budget ({}): {}",
                budget_path.display(),
                over.join(", ")
            ));
        }
    }
    println!(
        "instructions per step: speed median={} max={}; position median={} max={}",
        results[0].median, results[0].max, results[1].median, results[1].max
    );
    Ok(())
}

const USAGE: &str = "usage: cargo xtask pil [--update-budget] | cargo xtask pil-profile [PERIODS] \
                     | cargo xtask docs [--check | --bench]";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("pil") => match &args[1..] {
            [] => pil(false),
            [flag] if flag == "--update-budget" => pil(true),
            other => Err(format!("pil: unknown arguments {other:?}; {USAGE}")),
        },
        Some("pil-profile") => match &args[1..] {
            [] => profile::run(600),
            [n] => n
                .parse()
                .map_err(|_| format!("pil-profile: {n:?} is not a number of periods; {USAGE}"))
                .and_then(profile::run),
            other => Err(format!("pil-profile: unknown arguments {other:?}; {USAGE}")),
        },
        Some("docs") => docs::run(&args[1..]),
        _ => Err(USAGE.into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
