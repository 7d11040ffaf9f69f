//! `cargo xtask pil-profile [PERIODS]`: where the instructions of
//! `Drive::step` go on the emulated Cortex-M4F.
//!
//! Runs the first PERIODS periods of `speed-steps` in the PIL image with
//! QEMU's `-d in_asm,exec,nochain` log restricted (`-dfilter`) to
//! `closed_loop::run::step`, the out-of-line wrapper of `Drive::step`: `in_asm`
//! gives each translation block's instructions, `exec` every execution of a
//! block. Each executed instruction is then attributed, through the DWARF
//! inline frames that `addr2line -i` reports, to the component of the step
//! it belongs to (the stage inlined into `Drive::stages`, with its call
//! line) and to the innermost function. Needs `addr2line` (GNU binutils or
//! LLVM's) on the PATH. Functions the step calls out of line are not in the
//! filter; the table says how many instructions it saw against the count
//! of the normal run.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

use erl_core::Mode;

use crate::{cargo, qemu_command, root, run_status};

/// `[start, end)` of a symbol whose demangled name contains `needle`.
fn symbol_range(elf: &Path, needle: &str) -> Result<(u64, u64), String> {
    let sysroot = String::from_utf8(
        Command::new("rustc")
            .args(["--print", "sysroot"])
            .output()
            .map_err(|e| e.to_string())?
            .stdout,
    )
    .map_err(|e| e.to_string())?;
    let vv = String::from_utf8(
        Command::new("rustc")
            .arg("-vV")
            .output()
            .map_err(|e| e.to_string())?
            .stdout,
    )
    .map_err(|e| e.to_string())?;
    let host = vv
        .lines()
        .find_map(|l| l.strip_prefix("host: "))
        .ok_or("rustc -vV names no host")?;
    let nm = Path::new(sysroot.trim()).join(format!("lib/rustlib/{host}/bin/llvm-nm"));
    let out = Command::new(&nm)
        .args(["-S", "-C"])
        .arg(elf)
        .output()
        .map_err(|e| format!("{} ({e}): add the llvm-tools component", nm.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    for line in text.lines() {
        let mut f = line.split_whitespace();
        if let (Some(a), Some(s), Some(_), Some(name)) = (f.next(), f.next(), f.next(), f.next())
            && name.contains(needle)
        {
            let a = u64::from_str_radix(a, 16).map_err(|e| e.to_string())?;
            let s = u64::from_str_radix(s, 16).map_err(|e| e.to_string())?;
            return Ok((a, a + s));
        }
    }
    Err(format!("no symbol {needle} in {}", elf.display()))
}

/// Executions of every instruction address in the log.
fn instruction_counts(log: &Path) -> Result<HashMap<u64, u64>, String> {
    let file = fs::File::open(log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut blocks: HashMap<u64, Vec<u64>> = HashMap::new();
    let mut execs: HashMap<u64, u64> = HashMap::new();
    let mut current: Option<Vec<u64>> = None;
    let mut counts: HashMap<u64, u64> = HashMap::new();
    for line in BufReader::new(file).lines() {
        let line = line.map_err(|e| e.to_string())?;
        if line.starts_with("IN:") {
            current = Some(Vec::new());
            continue;
        }
        if let Some(block) = current.as_mut() {
            if let Some(addr) = line
                .strip_prefix("0x")
                .and_then(|l| l.split(':').next())
                .and_then(|h| u64::from_str_radix(h, 16).ok())
            {
                block.push(addr);
                continue;
            }
            if let Some(block) = current.take()
                && let Some(&first) = block.first()
            {
                // A block translated again replaces the old one; count what
                // ran under the old definition first.
                if let (Some(old), Some(n)) = (blocks.get(&first), execs.remove(&first)) {
                    for a in old {
                        *counts.entry(*a).or_default() += n;
                    }
                }
                blocks.insert(first, block);
            }
        }
        if line.starts_with("Trace") {
            // Trace 0: 0x7f… [00800408/<pc>/<flags>/…] symbol
            let pc = line
                .split('[')
                .nth(1)
                .and_then(|r| r.split('/').nth(1))
                .and_then(|h| u64::from_str_radix(h, 16).ok());
            if let Some(pc) = pc {
                *execs.entry(pc).or_default() += 1;
            }
        }
    }
    for (pc, n) in execs {
        if let Some(block) = blocks.get(&pc) {
            for a in block {
                *counts.entry(*a).or_default() += n;
            }
        }
    }
    Ok(counts)
}

/// The inline frames of each address, innermost first: (function, file:line).
fn frames(elf: &Path, addrs: &[u64]) -> Result<HashMap<u64, Vec<(String, String)>>, String> {
    let mut child = Command::new("addr2line")
        .args(["-i", "-f", "-C", "-a", "-e"])
        .arg(elf)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("addr2line ({e}): install binutils or llvm"))?;
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().ok_or("addr2line stdin")?;
        for a in addrs {
            writeln!(stdin, "{a:#x}").map_err(|e| e.to_string())?;
        }
    }
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut map: HashMap<u64, Vec<(String, String)>> = HashMap::new();
    let mut cur = None;
    let mut pending: Option<String> = None;
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("0x") {
            cur = u64::from_str_radix(h, 16).ok();
            pending = None;
            continue;
        }
        let Some(a) = cur else { continue };
        match pending.take() {
            None => pending = Some(strip_hash(line)),
            Some(func) => {
                let file = line.rsplit('/').next().unwrap_or(line).to_string();
                map.entry(a).or_default().push((func, file));
            }
        }
    }
    Ok(map)
}

/// `name::h0123…` → `name`.
fn strip_hash(name: &str) -> String {
    match name.rsplit_once("::h") {
        Some((head, hash)) if hash.len() == 16 && hash.bytes().all(|b| b.is_ascii_hexdigit()) => {
            head.to_string()
        }
        _ => name.to_string(),
    }
}

fn table(title: &str, rows: BTreeMap<String, u64>, periods: u64, top: usize) {
    let mut v: Vec<_> = rows.into_iter().collect();
    v.sort_by_key(|r| std::cmp::Reverse(r.1));
    println!("{title}");
    for (k, n) in v.into_iter().take(top) {
        println!("{:8.1}  {k}", n as f64 / periods as f64);
    }
}

pub fn run(periods: u32) -> Result<(), String> {
    let root = root();
    let pil_dir = root.join("crates/pil-image");
    run_status(
        cargo()
            .args(["build", "--release", "--bin", "pil"])
            .current_dir(&pil_dir),
        "cargo build (crates/pil-image)",
    )?;
    let elf = root.join("target/thumbv7em-none-eabihf/release/pil");
    let sc = host_sim::scenario::Scenario::load("speed-steps", &[]).map_err(|e| e.to_string())?;
    let mut case = sc.case.to_fixed().map_err(|e| e.to_string())?;
    case.periods = periods.min(case.periods);
    let dir = root.join("target/pil/profile");
    fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let mut buf = vec![0u8; closed_loop::case::MAX_ENCODED];
    let bytes = case.encode(&mut buf).map_err(|e| e.to_string())?;
    fs::write(dir.join("case.bin"), &*bytes).map_err(|e| e.to_string())?;
    let (lo, hi) = symbol_range(&elf, "closed_loop::run::step")?;
    let log = dir.join("exec.log");
    println!(
        "==> speed-steps, {} periods, tracing closed_loop::run::step ({lo:#x}..{hi:#x})",
        case.periods
    );
    let status = qemu_command(&dir)
        .args(["-d", "in_asm,exec,nochain", "-dfilter"])
        .arg(format!("{lo:#x}..{hi:#x}"))
        .arg("-D")
        .arg(&log)
        .arg("-kernel")
        .arg(&elf)
        .stdin(Stdio::null())
        .status()
        .map_err(|e| format!("qemu-system-arm: {e}"))?;
    if !status.success() {
        return Err(format!("QEMU: {status}"));
    }
    let counts = instruction_counts(&log)?;
    let _ = fs::remove_file(&log);
    let mut addrs: Vec<u64> = counts.keys().copied().collect();
    addrs.sort_unstable();
    let frames = frames(&elf, &addrs)?;
    let p = case.periods as u64;
    let mut components: BTreeMap<String, u64> = BTreeMap::new();
    let mut innermost: BTreeMap<String, u64> = BTreeMap::new();
    let mut total = 0;
    for (a, n) in &counts {
        total += n;
        let fr = frames.get(a).map(Vec::as_slice).unwrap_or(&[]);
        let key = match fr.iter().position(|(f, _)| f.contains("Drive::stages")) {
            Some(0) => format!(
                "Drive::stages itself ({})",
                fr[0].1.split(':').next().unwrap_or("")
            ),
            Some(i) => format!("{} @ {}", fr[i - 1].0, fr[i].1),
            None => fr.last().map_or("?".into(), |f| f.0.clone()),
        };
        *components.entry(key).or_default() += n;
        let inner = fr.first().map_or("?".into(), |f| f.0.clone());
        *innermost.entry(inner).or_default() += n;
    }
    let measured: Vec<u32> = fs::read(dir.join("cost.bin"))
        .map_err(|e| e.to_string())?
        .chunks_exact(8)
        .filter(|r| u32::from_le_bytes([r[4], r[5], r[6], r[7]]) == Mode::Speed as u32)
        .map(|r| u32::from_le_bytes([r[0], r[1], r[2], r[3]]))
        .collect();
    let mean = measured.iter().map(|&n| n as f64).sum::<f64>() / measured.len().max(1) as f64;
    println!(
        "traced {:.1} instructions per period inside closed_loop::run::step; the meter counted {:.1} per \
         speed-mode step (the rest: out-of-line callees and the barriers around the call)",
        total as f64 / p as f64,
        mean
    );
    table(
        "--- by component (the stage function inlined into Drive::stages, at its call line)",
        components,
        p,
        30,
    );
    table("--- by innermost function", innermost, p, 25);
    Ok(())
}
