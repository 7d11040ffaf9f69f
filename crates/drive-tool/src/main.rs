//! `erl-drive`: the drive from a PC, over the ST-LINK's virtual COM port or
//! TCP (the virtual board). `erl-drive --help`.
#![forbid(unsafe_code)]

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use clap::{Parser, Subcommand};
use drive_tool::client::Client;
use drive_tool::commands::{self, StartMode};
use drive_tool::commission::{self, End, output, plate};
use drive_tool::feed::{self, Feed};
use drive_tool::{csv, watch};
use firmware_stm32::params::Path;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

#[derive(Parser)]
#[command(
    name = "erl-drive",
    version,
    about = "The host tool of the erl-drive induction-motor drive: parameters, start/stop, faults, recording, plots, a live dashboard"
)]
struct Cli {
    /// The board: a serial port (/dev/ttyACM0, COM3) or tcp:HOST:PORT.
    #[arg(
        long,
        short,
        env = "ERL_DRIVE_PORT",
        default_value = "tcp:127.0.0.1:7878",
        global = true
    )]
    port: String,
    /// Baud rate of a serial port.
    #[arg(long, default_value_t = 115_200, global = true)]
    baud: u32,
    /// Seconds to wait for a reply.
    #[arg(long, default_value_t = 2.0, global = true)]
    timeout: f64,
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Firmware, board and PWM frequency.
    Info,
    /// Read a parameter (`erl-drive params` lists them).
    Get {
        /// Parameter name, e.g. speed.k_omega.
        param: String,
    },
    /// Set a parameter (validated by the drive; a refused value changes nothing).
    Set {
        /// Parameter name.
        param: String,
        /// Value (SI units).
        #[arg(allow_negative_numbers = true)]
        value: f64,
    },
    /// Every parameter with its value and unit.
    Params,
    /// Start the drive; then show its state until Ctrl-C, which stops it.
    Start {
        /// What to run.
        mode: StartMode,
        /// Return at once and leave the drive running.
        #[arg(long)]
        detach: bool,
    },
    /// Set the reference: speed (rad/s) or, with --position, position (rad).
    Ref {
        /// The value.
        #[arg(allow_negative_numbers = true)]
        value: f64,
        /// A position reference.
        #[arg(long)]
        position: bool,
    },
    /// Stop now: inverter off, idle.
    Stop,
    /// The latched fault; `fault clear` clears it once its cause is gone.
    Fault {
        /// `clear`.
        action: Option<FaultAction>,
    },
    /// Identify the motor from its nameplate and design the drive, with a
    /// progress bar per stage
    ///
    /// Then the identified set as a table. The nameplate from --from and/or
    /// the flags (a flag overrides the file); with neither, the one the
    /// board holds. Ctrl-C aborts: inverter off, the settings in use before
    /// it kept. Exits non-zero, with the console's reason, on any refusal
    /// or stop.
    Commission {
        /// A motor.toml (as `host-sim commission` writes it) or a
        /// commission scenario: its [nameplate].
        #[arg(long)]
        from: Option<PathBuf>,
        /// Rated shaft power (W).
        #[arg(long)]
        power: Option<f64>,
        /// Rated voltage, line to line (V RMS).
        #[arg(long)]
        voltage: Option<f64>,
        /// Rated current (A RMS).
        #[arg(long)]
        current: Option<f64>,
        /// Rated frequency (Hz).
        #[arg(long)]
        frequency: Option<f64>,
        /// Rated speed (rpm).
        #[arg(long)]
        speed: Option<f64>,
        /// Write the result to the board's flash (`save`) when it succeeds.
        #[arg(long)]
        save: bool,
        /// Write commission.json (host-sim's format) here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Record the stream into this folder: commission.csv and a figure
        /// per stage.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Stream every n-th control period (default: what the link carries).
        #[arg(long)]
        every: Option<u16>,
    },
    /// Write the parameters to the board's flash.
    Save,
    /// Bring back the parameters saved in the board's flash (`load`).
    Recall,
    /// The current loop's load (CPU cycles).
    Load,
    /// Record telemetry to CSV (host-sim's column names).
    Record {
        /// Seconds of board time.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// The CSV file.
        #[arg(long, default_value = "run.csv")]
        out: PathBuf,
        /// Stream every n-th control period (default: what the link carries).
        #[arg(long)]
        every: Option<u16>,
    },
    /// host-sim's figure of a recording (or of a host-sim CSV).
    Plot {
        /// The CSV file.
        csv: PathBuf,
        /// The PNG (default: the CSV's name with .png).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// A live dashboard: speed, currents, flux, mode, fault, loop load.
    Watch {
        /// Stream every n-th control period (default: what the link carries).
        #[arg(long)]
        every: Option<u16>,
        /// Seconds shown in the plots.
        #[arg(long, default_value_t = 5.0)]
        window: f64,
    },
    /// Count the binary stream's records for a while: lost and corrupt
    /// frames (a link check).
    StreamCheck {
        /// Seconds of board time.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Stream every n-th control period.
        #[arg(long)]
        every: Option<u16>,
    },
    /// Send one raw request (its checksum is added) and print the reply.
    Raw {
        /// The request, e.g. "g motor.j".
        request: Vec<String>,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum FaultAction {
    /// Clear the latched fault.
    Clear,
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("erl-drive: {e}");
            ExitCode::FAILURE
        }
    }
}

fn param(name: &str) -> Result<Path, String> {
    Path::from_name(name.as_bytes()).ok_or_else(|| {
        format!("unknown parameter `{name}` (erl-drive params lists them; no request was sent)")
    })
}

fn baud_of(port: &str, baud: u32) -> Option<u32> {
    (!port.starts_with("tcp:")).then_some(baud)
}

/// The plate of `--from` and the flags (a flag overrides the file), and
/// where it came from; `None` when neither is given (the board's own).
fn nameplate(
    from: Option<&std::path::Path>,
    flags: [Option<f64>; 5],
) -> Result<(Option<plate::Plate>, String), String> {
    let base = from.map(plate::from_file).transpose()?;
    let source = from.map_or("the command line".to_string(), |p| p.display().to_string());
    if base.is_none() && flags.iter().all(Option::is_none) {
        return Ok((None, "the board's nameplate".into()));
    }
    let mut v = base.map(|p| p.values()).unwrap_or([f64::NAN; 5]);
    for (k, f) in flags.iter().enumerate() {
        if let Some(x) = f {
            v[k] = *x;
        }
    }
    if let Some(k) = v.iter().position(|x| x.is_nan()) {
        return Err(format!(
            "--{} missing: give all five of --power --voltage --current --frequency --speed, or --from a motor.toml",
            plate::FIELDS[k]
        ));
    }
    let p = plate::Plate::from_values(v);
    p.validate()?;
    Ok((Some(p), source))
}

fn run_commission(
    c: &mut Client,
    opts: &commission::Options,
    save: bool,
    json: Option<&std::path::Path>,
    record: Option<&std::path::Path>,
) -> Result<(), String> {
    let mut progress = output::Progress::new(opts.plate);
    eprintln!("commissioning from {} (Ctrl-C aborts)", opts.source);
    let run = commission::run(c, opts, &INTERRUPTED, &mut |e| progress.show(e))?;
    print!("{}", output::table(&run));
    if let Some(path) = json {
        output::write_json(path, &output::report(&run, &opts.source))?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = record {
        for f in output::record(&run, dir)? {
            println!("wrote {f}");
        }
    }
    match &run.followed.end {
        End::Done(_) if save => {
            println!("{}", commands::save(c)?);
            Ok(())
        }
        End::Done(_) => {
            println!("the designed settings are in use, not saved (erl-drive save keeps them)");
            Ok(())
        }
        end => end.error().map_or(Ok(()), Err),
    }
}

fn real_main() -> Result<(), String> {
    let cli = Cli::parse();
    if let Cmd::Plot { csv: path, out } = &cli.command {
        let png = out.clone().unwrap_or_else(|| path.with_extension("png"));
        csv::plot(path, &png)?;
        println!("wrote {}", png.display());
        return Ok(());
    }
    if !(cli.timeout.is_finite() && cli.timeout > 0.0) {
        return Err(format!("--timeout {}: must be > 0", cli.timeout));
    }
    ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed))
        .map_err(|e| format!("cannot catch Ctrl-C: {e}"))?;
    let mut client = Client::connect(&cli.port, cli.baud).map_err(|e| e.to_string())?;
    client.timeout = Duration::from_secs_f64(cli.timeout);
    let c = &mut client;
    let say = |r: Result<String, drive_tool::client::ClientError>| -> Result<(), String> {
        let r = r.map_err(|e| e.to_string())?;
        println!("{}", r.strip_prefix("ok ").unwrap_or(&r));
        Ok(())
    };
    let baud = baud_of(&cli.port, cli.baud);
    let result = match cli.command {
        Cmd::Plot { .. } => unreachable!("handled above"),
        Cmd::Info => say(c.request("i")),
        Cmd::Get { param: p } => say(c.request(&format!("g {}", param(&p)?.name()))),
        Cmd::Set { param: p, value } => say(c.request(&format!("s {} {value}", param(&p)?.name()))),
        Cmd::Params => {
            for p in Path::all() {
                let v = c
                    .request(&format!("g {}", p.name()))
                    .map_err(|e| e.to_string())?;
                println!(
                    "{:<36} {:>12} {}",
                    p.name(),
                    v.strip_prefix("ok ").unwrap_or(&v),
                    p.unit()
                );
            }
            Ok(())
        }
        Cmd::Start {
            mode: StartMode::Commission,
            detach: false,
        } => commands::start_commission(c, baud, &INTERRUPTED),
        Cmd::Start { mode, detach } => {
            let r = commands::start(c, mode)?;
            println!("{r}");
            if detach {
                Ok(())
            } else {
                commands::hold(c, &INTERRUPTED)
            }
        }
        Cmd::Commission {
            from,
            power,
            voltage,
            current,
            frequency,
            speed,
            save,
            json,
            record,
            every,
        } => {
            let flags = [power, voltage, current, frequency, speed];
            let (plate, source) = nameplate(from.as_deref(), flags)?;
            let opts = commission::Options {
                plate,
                source,
                every,
                baud,
                keep: record.is_some(),
            };
            run_commission(c, &opts, save, json.as_deref(), record.as_deref())
        }
        Cmd::Ref { value, position } => {
            let kind = if position { "p" } else { "s" };
            say(c.request(&format!("r {kind} {value}")))
        }
        Cmd::Stop => say(c.request("x")),
        Cmd::Fault { action: None } => say(c.request("f")),
        Cmd::Fault {
            action: Some(FaultAction::Clear),
        } => say(c.request("f clear")),
        Cmd::Save => commands::save(c).map(|r| println!("{r}")),
        Cmd::Recall => say(c.request("load")),
        Cmd::Load => say(c.request("l")),
        Cmd::Record {
            seconds,
            out,
            every,
        } => {
            if !(seconds.is_finite() && seconds > 0.0) {
                return Err(format!("--seconds {seconds}: must be > 0"));
            }
            let rec =
                feed::record(c, seconds, every, baud, &INTERRUPTED).map_err(|e| e.to_string())?;
            csv::write(&out, &rec.samples)?;
            let how = match rec.feed {
                Feed::Stream { t_s, every } => format!(
                    "binary stream, {:.0} records/s, {} lost, {} bad frames",
                    1.0 / (t_s * every as f64),
                    rec.lost,
                    rec.bad_frames
                ),
                Feed::Text { hz } => format!("text telemetry at {hz} Hz"),
            };
            println!(
                "wrote {} ({} samples; {how})",
                out.display(),
                rec.samples.len()
            );
            if rec.interrupted {
                commands::stop_after_interrupt(c)
            } else {
                Ok(())
            }
        }
        Cmd::Watch { every, window } => watch::run(c, every, baud, window),
        Cmd::StreamCheck { seconds, every } => {
            let rec =
                feed::record(c, seconds, every, baud, &INTERRUPTED).map_err(|e| e.to_string())?;
            let Feed::Stream { t_s, every } = rec.feed else {
                return Err("this firmware has no binary stream".into());
            };
            println!(
                "{} records over {seconds} s ({:.0} records/s): {} lost, {} bad frames",
                rec.samples.len(),
                1.0 / (t_s * every as f64),
                rec.lost,
                rec.bad_frames
            );
            if rec.lost > 0 || rec.bad_frames > 0 {
                Err("the stream lost or corrupted frames".into())
            } else {
                Ok(())
            }
        }
        Cmd::Raw { request } => say(c.request(&request.join(" "))),
    };
    if INTERRUPTED.load(Ordering::Relaxed) && result.is_ok() {
        // A Ctrl-C during any other command: the drive is stopped too.
        let _ = c.request("x");
    }
    result
}
