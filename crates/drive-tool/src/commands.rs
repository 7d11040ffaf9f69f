//! The CLI's commands, over a connected client.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::client::{Client, ClientError, mode_name};

/// What `start` starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StartMode {
    /// Speed control (the drive calibrates and magnetizes first).
    Speed,
    /// Position control.
    Position,
    /// Commissioning: the motor's parameters measured by the drive.
    Commission,
}

/// Sends the mode request of `mode`. A firmware without commissioning
/// refuses `m commission`; that is said in plain words.
pub fn start(client: &mut Client, mode: StartMode) -> Result<String, String> {
    let req = match mode {
        StartMode::Speed => "m speed",
        StartMode::Position => "m position",
        StartMode::Commission => "m commission",
    };
    match client.request(req) {
        Ok(r) => Ok(r),
        Err(ClientError::Refused { reason, .. })
            if mode == StartMode::Commission
                && matches!(reason.as_str(), "bad-argument" | "unknown-command") =>
        {
            Err(format!(
                "this firmware has no commissioning yet (`{req}` answered `err {reason}`)"
            ))
        }
        Err(e) => Err(e.to_string()),
    }
}

/// `save`: writes the settings in use (and the nameplate) to the board's
/// flash (`save`; refused while the inverter is on). A firmware without a
/// settings store answers `err unknown-command`; that is said in plain
/// words.
pub fn save(client: &mut Client) -> Result<String, String> {
    match client.request("save") {
        Ok(r) => Ok(r),
        Err(ClientError::Refused { reason, .. }) if reason == "unknown-command" => Err(
            "this firmware cannot save parameters (`save` answered `err unknown-command`); \
             the parameters set stay in effect until the board resets"
                .into(),
        ),
        Err(e) => Err(e.to_string()),
    }
}

/// After `start`: prints the mode and speed every second until Ctrl-C,
/// then stops the drive (`x`) before returning.
pub fn hold(client: &mut Client, interrupted: &AtomicBool) -> Result<(), String> {
    let mut last = Instant::now() - Duration::from_secs(2);
    client.request("t 10").map_err(|e| e.to_string())?;
    eprintln!("running; Ctrl-C stops the drive");
    while !interrupted.load(Ordering::Relaxed) {
        client.pump().map_err(|e| e.to_string())?;
        while let Some(f) = client.faults.pop_front() {
            println!("{f}");
        }
        if last.elapsed() >= Duration::from_secs(1) {
            if let Some(s) = client
                .telemetry
                .back()
                .and_then(|l| crate::client::Sample::from_text(l))
            {
                println!(
                    "t={:.1} s mode={} Ω={:.2} rad/s Ω*={:.2} rad/s",
                    s.t,
                    mode_name(s.mode),
                    s.omega,
                    s.omega_ref
                );
            }
            client.telemetry.clear();
            last = Instant::now();
        }
    }
    stop_after_interrupt(client)
}

/// Ctrl-C: the drive is stopped first, then telemetry.
pub fn stop_after_interrupt(client: &mut Client) -> Result<(), String> {
    let r = client.request("x").map_err(|e| e.to_string());
    let _ = client.request("t 0");
    match r {
        Ok(_) => {
            println!("interrupted: drive stopped (x)");
            Ok(())
        }
        Err(e) => Err(format!("interrupted, and the stop request failed: {e}")),
    }
}

/// `start commission`: starts a commissioning with the nameplate the board
/// holds and passes the console's `commission …` and `fault …` lines
/// through as they come, until it ends; a stop or Ctrl-C (which aborts it)
/// is an error. `erl-drive commission` is the same with the nameplate,
/// progress bars and the result's table.
pub fn start_commission(
    client: &mut Client,
    baud: Option<u32>,
    interrupted: &AtomicBool,
) -> Result<(), String> {
    let opts = crate::commission::Options {
        baud,
        ..Default::default()
    };
    let run = crate::commission::run(client, &opts, interrupted, &mut |e| {
        if let crate::commission::Event::Line(l) = e {
            println!("{l}");
        }
    })?;
    run.followed.end.error().map_or(Ok(()), Err)
}
