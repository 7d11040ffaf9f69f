//! `host-sim`: run the paper's scenarios, compare controllers, sweep
//! parameters. `cargo run -p host-sim --release -- --help`.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::{Parser, Subcommand};
use host_sim::scenario::{self, Scenario};
use host_sim::{compare, metrics, sweep};

#[derive(Parser)]
#[command(
    name = "host-sim",
    version,
    about = "Software-in-the-loop simulation of the ERL sliding-mode induction-motor drive"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the built-in scenarios.
    List,
    /// Print every board profile as one JSON object per line.
    Boards,
    /// Run a scenario (a built-in name or a TOML file).
    Run {
        /// Scenario name or path.
        scenario: String,
        /// Output folder (default: out/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a key: --set controller.speed.k_omega=-300 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Simulate a named board (`host-sim boards`): the same as
        /// `--set board=NAME`.
        #[arg(long, value_name = "NAME")]
        board: Option<String>,
    },
    /// Run a scenario under several controllers.
    Compare {
        /// Scenario name or path.
        scenario: String,
        /// Variants (default: all of them, in this order).
        #[arg(long, value_delimiter = ',', num_args = 1..)]
        variants: Vec<compare::Variant>,
        /// Output folder (default: out/<name>-compare).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Inject every fault of docs/design.md §7 and check detection, safe state,
    /// latching, refusal and restart; non-zero exit if any case fails.
    Faults {
        /// Output folder (default: out/faults).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// A virtual board: the firmware's console and the drive against the
    /// plant, in real time, on a TCP port or a pseudo-terminal.
    Board {
        /// Scenario name or path (plant, controller, load).
        #[arg(default_value = "startup")]
        scenario: String,
        /// Listen on this address (port 0: any free port).
        #[arg(long, default_value = "127.0.0.1:7878", conflicts_with = "pty")]
        listen: String,
        /// Open a pseudo-terminal instead and print its path.
        #[arg(long)]
        pty: bool,
        /// Run this many times faster than real time.
        #[arg(long, default_value_t = 1.0)]
        speed_up: f64,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Commission the scenario's motor from its [nameplate]: identify it,
    /// design the drive, write commission.json, motor.toml, drive.toml and
    /// the stages' figures.
    Commission {
        /// Scenario name or path (the plant, the board, a [nameplate]).
        scenario: String,
        /// Output folder (default: out/<name>-commission).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a key (repeatable): --set commission.inject=open-phase-b.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Commission generated motors (host_sim::motorspace) on boards scaled
    /// to them, check each designed drive, print the pass-rate table and
    /// write each failure as a commission scenario.
    CommissionSweep {
        /// Number of motors.
        #[arg(long, default_value_t = 100)]
        count: u64,
        /// The sample's seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// First motor index (to run a slice of a sample).
        #[arg(long, default_value_t = 0)]
        first: u64,
        /// Output folder (default: out/commission-sweep-<seed>): the table
        /// (`sweep.md`), one row per motor (`sweep.csv`), `failures/`.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Write the commission scenario of one motor (`--first`) and stop.
        #[arg(long)]
        write_scenario: Option<PathBuf>,
        /// List the motors of the sample (rating, circuit, rated point)
        /// without running them.
        #[arg(long)]
        list: bool,
        /// The runs after commissioning: `commission` (the speed steps and
        /// the position square wave) or `all` (and the rotor warming at 1/3
        /// and 2/3 rated speed, the cold start and the field weakening).
        #[arg(long, value_enum, default_value = "all")]
        checks: host_sim::motorspace::sweep::Checks,
    },
    /// Run a parameter grid or a Monte Carlo sweep in parallel.
    Sweep {
        /// The sweep file.
        file: String,
        /// Output folder (default: out/<sweep name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
}

/// Why a command failed.
enum Failure {
    /// Bad input (a scenario, a sweep file, a `--set`): exit status 2.
    Input(String),
    /// The run itself failed (a file could not be written, a fault case
    /// failed): exit status 1.
    Run(String),
}

impl From<String> for Failure {
    fn from(e: String) -> Self {
        Self::Run(e)
    }
}

impl From<scenario::ScenarioError> for Failure {
    fn from(e: scenario::ScenarioError) -> Self {
        Self::Input(e.to_string())
    }
}

fn parse_sets(set: &[String]) -> Result<Vec<(String, String)>, Failure> {
    set.iter()
        .map(|s| {
            s.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| Failure::Input(format!("--set {s}: expected KEY=VALUE")))
        })
        .collect()
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Run(e)) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn real_main() -> Result<(), Failure> {
    let cli = Cli::parse();
    match cli.command {
        Cmd::Boards => {
            for line in host_sim::board_profile::boards_lines() {
                println!("{line}");
            }
            Ok(())
        }
        Cmd::List => {
            for (name, desc) in scenario::list() {
                println!("{name:<26} {desc}");
            }
            Ok(())
        }
        Cmd::Run {
            scenario,
            out,
            set,
            board,
        } => {
            let mut sets = parse_sets(&set)?;
            if let Some(b) = board {
                sets.push(("board".to_string(), b));
            }
            let sc = Scenario::load(&scenario, &sets)?;
            let dir = out.unwrap_or_else(|| host_sim::default_out(&sc.meta.name));
            let t0 = Instant::now();
            let done = host_sim::run_scenario(&sc, &dir)?;
            report(&done);
            println!(
                "wrote {} in {:.2} s",
                dir.display(),
                t0.elapsed().as_secs_f64()
            );
            Ok(())
        }
        Cmd::Compare {
            scenario,
            variants,
            out,
            set,
        } => {
            let sc = Scenario::load(&scenario, &parse_sets(&set)?)?;
            let names: Vec<compare::Variant> = if variants.is_empty() {
                compare::VARIANTS.to_vec()
            } else {
                variants
            };
            let dir =
                out.unwrap_or_else(|| host_sim::default_out(&format!("{}-compare", sc.meta.name)));
            let done = host_sim::compare(&sc, &names, &dir)?;
            report(&done);
            println!("wrote {}", dir.display());
            Ok(())
        }
        Cmd::Faults { out } => {
            let dir = out.unwrap_or_else(|| host_sim::default_out("faults"));
            Ok(host_sim::faults::run_and_report(&dir)?)
        }
        Cmd::Board {
            scenario,
            listen,
            pty,
            speed_up,
            set,
        } => {
            let sc = Scenario::load(&scenario, &parse_sets(&set)?)?;
            Ok(host_sim::virtual_board::run_cli(
                &sc, &listen, pty, speed_up,
            )?)
        }
        Cmd::Commission { scenario, out, set } => {
            let sc = match Scenario::load(&scenario, &parse_sets(&set)?) {
                Ok(sc) => sc,
                Err(e) if e.key.starts_with("nameplate") => {
                    return Err(Failure::Input(format!(
                        "commissioning stopped at stage nameplate: {e}; nothing written"
                    )));
                }
                Err(e) => return Err(e.into()),
            };
            let dir = out
                .unwrap_or_else(|| host_sim::default_out(&format!("{}-commission", sc.meta.name)));
            let t0 = Instant::now();
            let (run, rep) = host_sim::commission::run_and_write(&sc, &dir)
                .map_err(|e| Failure::Input(format!("{e}; nothing written")))?;
            print!("{}", rep.table());
            println!(
                "{} s simulated in {:.1} s; wrote {}",
                run.seconds,
                t0.elapsed().as_secs_f64(),
                dir.display()
            );
            match run.outcome {
                Ok(_) => Ok(()),
                Err(e) => Err(Failure::Run(format!(
                    "commissioning stopped: {e}; the inverter is off (mode {:?}), \
                     nothing saved (no motor.toml, no drive.toml)",
                    run.final_mode
                ))),
            }
        }
        Cmd::CommissionSweep {
            count,
            seed,
            first,
            out,
            threads,
            write_scenario,
            list,
            checks,
        } => {
            use host_sim::motorspace::sweep as ms;
            if list {
                print!("{}", host_sim::motorspace::listing(seed, first, count));
                return Ok(());
            }
            if let Some(path) = write_scenario {
                let (_, _, tree) = ms::scenario_of(seed, first);
                let text = toml::to_string(&tree).map_err(|e| e.to_string())?;
                std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
                println!("wrote {}", path.display());
                return Ok(());
            }
            if let Some(n) = threads {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build_global()
                    .map_err(|e| e.to_string())?;
            }
            let dir =
                out.unwrap_or_else(|| host_sim::default_out(&format!("commission-sweep-{seed}")));
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let t0 = Instant::now();
            let results = ms::run(&ms::SweepOptions {
                count,
                seed,
                first,
                out: Some(dir.clone()),
                progress: true,
                checks,
            });
            let table = ms::table(&results);
            print!("{table}");
            std::fs::write(dir.join("sweep.md"), &table).map_err(|e| e.to_string())?;
            std::fs::write(dir.join("sweep.csv"), ms::csv(&results)).map_err(|e| e.to_string())?;
            println!(
                "{} motors in {:.0} s; wrote {}",
                results.len(),
                t0.elapsed().as_secs_f64(),
                dir.display()
            );
            if results.iter().all(|r| r.verdict == ms::Verdict::Pass) {
                Ok(())
            } else {
                Err(Failure::Run(
                    "some motors did not pass (the table above)".into(),
                ))
            }
        }
        Cmd::Sweep { file, out, threads } => {
            if let Some(n) = threads {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build_global()
                    .map_err(|e| e.to_string())?;
            }
            let (sf, scenarios) = sweep::load(&file)?;
            let dir = out.unwrap_or_else(|| host_sim::default_out(&sf.name));
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let n = scenarios.len();
            let bar = indicatif::ProgressBar::new(n as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} runs, {elapsed} (eta {eta})",
                )
                .map_err(|e| e.to_string())?,
            );
            let count = AtomicUsize::new(0);
            let t0 = Instant::now();
            let rows = sweep::run(scenarios, 5e-3, || {
                count.fetch_add(1, Ordering::Relaxed);
                bar.inc(1);
            })?;
            bar.finish();
            let secs = t0.elapsed().as_secs_f64();
            host_sim::write_sweep(&dir, &sf, &rows)?;
            let faults = rows.iter().filter(|r| r.metrics.fault.is_some()).count();
            let worst = rows
                .iter()
                .map(|r| r.metrics.worst_steady_state_error)
                .fold(0.0, f64::max);
            println!(
                "{n} runs in {secs:.2} s ({} threads): {faults} faulted; worst steady-state error {worst:.4}",
                rayon::current_num_threads()
            );
            println!("wrote {}", dir.display());
            Ok(())
        }
    }
}

fn report(done: &[host_sim::Finished]) {
    for f in done {
        if let Some(m) = &f.metrics {
            if done.len() > 1 {
                println!("[{}]", f.name);
            }
            print!("{}", metrics::table(m));
        }
    }
}
