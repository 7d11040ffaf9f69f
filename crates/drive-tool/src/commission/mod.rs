//! `erl-drive commission` and `erl-drive start commission`: the motor
//! identified through the board from its nameplate, followed to its end.
//!
//! The flow: the nameplate sent field by field (`s nameplate.<field>`;
//! skipped when the board already holds a complete one and none is given),
//! the stream opened (every period over TCP, what the link carries on a
//! serial port, text telemetry on a firmware without the stream), `m
//! commission`, then [`follow`]: every `commission …` line the console
//! sends, in stream order, until `commission done` or `commission failed
//! <stage>: <reason>`. Ctrl-C sends `x` at once: the console aborts with
//! the inverter off and the settings in use before it back in the drive.
//! Any refusal, stop, fault or silence of the board ends with an error that
//! quotes the console.
//!
//! - [`plate`]: the nameplate from flags or files; the stages' expected
//!   durations;
//! - [`output`]: the progress bars, the result's table, `commission.json`
//!   in host-sim's format, the recording and its figures.

pub mod output;
pub mod plate;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::client::{Client, ClientError, Sample};
use crate::feed::{self, Feed};
use plate::{FIELDS, Plate};

/// What the console reported of an identified motor (`commission motor …`
/// and `commission mechanics …`), in SI units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Identified {
    /// R_s (Ω).
    pub r_s: f64,
    /// σL_s (H).
    pub l_sigma: f64,
    /// R_R (Ω), the controller's r_r.
    pub r_r: f64,
    /// L_M (H), the controller's l_m.
    pub l_m: f64,
    /// The designed rotor-flux reference (Wb).
    pub psi_r: f64,
    /// Pole pairs.
    pub n_p: u32,
    /// J (kg·m²).
    pub j: f64,
    /// Viscous friction (N·m·s/rad).
    pub f_v: f64,
    /// Encoder counts per revolution.
    pub counts: u32,
    /// Encoder direction against the phase sequence (±1).
    pub direction: i8,
    /// Passes of the mechanical stage.
    pub passes: u32,
}

/// One stage as the board ran it.
#[derive(Clone, Debug, PartialEq)]
pub struct StageRun {
    /// The console's name of the stage.
    pub name: String,
    /// Board time at its start and at its end (s).
    pub t0: f64,
    /// See `t0`.
    pub t1: f64,
    /// Wall time it took.
    pub wall: Duration,
}

/// How a commissioning ended.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// `commission done`: the designed settings are in use.
    Done(Identified),
    /// `commission failed <stage>: <reason>`.
    Failed {
        /// The stage.
        stage: String,
        /// The console's reason.
        reason: String,
    },
    /// Ctrl-C: `x` sent, the reply.
    Aborted {
        /// The stage running when it was aborted.
        stage: String,
        /// The reply to `x`.
        reply: String,
    },
}

/// A followed commissioning.
#[derive(Clone, Debug)]
pub struct Followed {
    /// How it ended.
    pub end: End,
    /// The stages, in order.
    pub stages: Vec<StageRun>,
    /// Samples (when kept), each with the index of its stage in `stages`
    /// (`None` before the first stage line).
    pub samples: Vec<(Sample, Option<usize>)>,
    /// The largest phase current of the samples (A) and its stage.
    pub i_peak: (f64, Option<usize>),
    /// `fault …` lines seen.
    pub faults: Vec<String>,
    /// Board time from the start to the end (s).
    pub seconds: f64,
    /// Stream records lost (gaps in the period counter).
    pub lost: u64,
}

/// What [`follow`] reports while it runs.
pub enum Event<'a> {
    /// A line the console sent (`commission …` or `fault …`), as sent.
    Line(&'a str),
    /// A stage started.
    StageStarted(&'a StageRun),
    /// A stage ended (its `t1` and `wall` are final).
    StageDone(&'a StageRun),
    /// The running stage and its board time so far.
    Tick {
        /// The stage.
        stage: &'a StageRun,
        /// Board time since it started (s).
        board: f64,
    },
}

/// The board sent nothing for this long (wall time): it is taken as gone.
pub const SILENCE: Duration = Duration::from_secs(15);

/// `key=<number><unit>` of a result line.
pub fn field(line: &str, key: &str) -> Option<f64> {
    let w = line
        .split(' ')
        .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))?;
    let n: String = w
        .chars()
        .take_while(|c| c.is_ascii_digit() || "+-.e".contains(*c))
        .collect();
    n.parse().ok()
}

fn parse_motor(line: &str, id: &mut Identified) -> Option<()> {
    id.r_s = field(line, "r_s")?;
    id.l_sigma = field(line, "l_sigma")?;
    id.r_r = field(line, "r_r")?;
    id.l_m = field(line, "l_m")?;
    id.psi_r = field(line, "psi_r")?;
    id.n_p = field(line, "n_p")? as u32;
    Some(())
}

fn parse_mechanics(line: &str, id: &mut Identified) -> Option<()> {
    id.j = field(line, "j")?;
    id.f_v = field(line, "f_v")?;
    id.counts = field(line, "counts")? as u32;
    id.direction = if field(line, "direction")? < 0.0 {
        -1
    } else {
        1
    };
    id.passes = field(line, "passes")? as u32;
    Some(())
}

/// Follows a commissioning the board has accepted (`ok commission …`
/// received, `feed` open) until it ends. `interrupted` (Ctrl-C) sends `x`
/// and ends it as [`End::Aborted`]. Samples are kept when `keep` holds.
pub fn follow(
    client: &mut Client,
    feed: Feed,
    interrupted: &AtomicBool,
    keep: bool,
    on: &mut dyn FnMut(Event<'_>),
) -> Result<Followed, String> {
    let mut f = Followed {
        end: End::Aborted {
            stage: String::new(),
            reply: String::new(),
        },
        stages: Vec::new(),
        samples: Vec::new(),
        i_peak: (0.0, None),
        faults: Vec::new(),
        seconds: 0.0,
        lost: 0,
    };
    let mut id = Identified::default();
    let mut have = (false, false);
    // Records already queued when following starts are counted as not yet
    // taken.
    let queued = client.records.len() as u64;
    let (mut taken, mut last_k) = (client.records_received - queued, None);
    let mut t_first: Option<f64> = None;
    let mut t_now = 0.0;
    let mut heard = Instant::now();
    let mut ticked = Instant::now();
    let mut wall0 = Instant::now();
    let mut batch = Vec::new();
    let end = loop {
        if interrupted.load(Ordering::Relaxed) {
            let reply = client
                .request("x")
                .map_err(|e| format!("interrupted, and `x` failed: {e}"))?;
            let stage = f.stages.last().map_or(String::new(), |s| s.name.clone());
            break End::Aborted { stage, reply };
        }
        let before = (client.records_received, client.telemetry.len());
        client.pump().map_err(|e| e.to_string())?;
        if before != (client.records_received, client.telemetry.len())
            || !client.commission.is_empty()
        {
            heard = Instant::now();
        } else if heard.elapsed() > SILENCE {
            let _ = client.request("x");
            return Err(format!(
                "the board sent nothing for {} s during commissioning (x sent)",
                SILENCE.as_secs()
            ));
        }
        let mut ended = None;
        // Lines in stream order: the records that came before each one
        // belong to the stage before it.
        loop {
            let upto = client
                .commission
                .front()
                .map_or(u64::MAX, |(_, n)| *n)
                .min(client.records_received);
            batch.clear();
            let max = usize::try_from(upto.saturating_sub(taken)).unwrap_or(usize::MAX);
            feed::drain_at_most(client, feed, &mut last_k, &mut f.lost, &mut batch, max);
            if let Feed::Stream { .. } = feed {
                taken += batch.len() as u64;
            }
            let at = f.stages.len().checked_sub(1);
            for s in &batch {
                t_first.get_or_insert(s.t);
                t_now = s.t;
                let peak = s.i_abc.iter().fold(0.0f64, |m, i| m.max(i.abs()));
                if peak > f.i_peak.0 {
                    f.i_peak = (peak, at);
                }
                if keep {
                    f.samples.push((*s, at));
                }
            }
            let Some((line, _)) = client
                .commission
                .front()
                .filter(|(_, n)| *n <= taken || !matches!(feed, Feed::Stream { .. }))
                .cloned()
            else {
                break;
            };
            client.commission.pop_front();
            on(Event::Line(&line));
            if let Some(name) = line.strip_prefix("commission stage ") {
                if let Some(prev) = f.stages.last_mut() {
                    prev.t1 = t_now;
                    prev.wall = wall0.elapsed();
                    on(Event::StageDone(prev));
                }
                wall0 = Instant::now();
                f.stages.push(StageRun {
                    name: name.trim().to_string(),
                    t0: t_now,
                    t1: t_now,
                    wall: Duration::ZERO,
                });
                if let Some(new) = f.stages.last() {
                    on(Event::StageStarted(new));
                }
            } else if line.starts_with("commission motor ") {
                have.0 = parse_motor(&line, &mut id).is_some();
            } else if line.starts_with("commission mechanics ") {
                have.1 = parse_mechanics(&line, &mut id).is_some();
            } else if line.starts_with("commission done") {
                if have != (true, true) {
                    return Err(format!(
                        "the board ended the commissioning without its result lines: {line}"
                    ));
                }
                ended = Some(End::Done(id));
            } else if let Some(rest) = line.strip_prefix("commission failed ") {
                let (stage, reason) = rest.split_once(": ").unwrap_or((rest, ""));
                ended = Some(End::Failed {
                    stage: stage.to_string(),
                    reason: reason.to_string(),
                });
            }
        }
        while let Some(l) = client.faults.pop_front() {
            on(Event::Line(&l));
            f.faults.push(l);
        }
        if let Some(e) = ended {
            break e;
        }
        if let Some(s) = f.stages.last()
            && ticked.elapsed() >= Duration::from_millis(100)
        {
            ticked = Instant::now();
            on(Event::Tick {
                stage: s,
                board: t_now - s.t0,
            });
        }
    };
    if let Some(prev) = f.stages.last_mut() {
        prev.t1 = t_now;
        prev.wall = wall0.elapsed();
        on(Event::StageDone(prev));
    }
    f.seconds = t_first.map_or(0.0, |t| t_now - t);
    f.end = end;
    Ok(f)
}

impl End {
    /// The error a stop or an abort ends the command with (`None` when
    /// done).
    pub fn error(&self) -> Option<String> {
        match self {
            End::Done(_) => None,
            End::Failed { stage, reason } => Some(format!(
                "commissioning stopped in {stage}: {reason} (inverter off, the previous settings in use)"
            )),
            End::Aborted { stage, .. } => Some(format!(
                "interrupted in {stage}: commissioning aborted (x), inverter off, the previous settings in use"
            )),
        }
    }
}

/// What `erl-drive commission` does besides following.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// The nameplate to send; `None`: the board's own (all five set).
    pub plate: Option<Plate>,
    /// Where the plate came from (the report's `scenario` field).
    pub source: String,
    /// Stream every n-th period (default: what the link carries).
    pub every: Option<u16>,
    /// The serial port's baud rate (`None` on TCP).
    pub baud: Option<u32>,
    /// Keep the samples (for `--record`).
    pub keep: bool,
}

/// A commissioning started and followed: the plate used, `i_max` and
/// `u_dc` from the board's acceptance, and what [`follow`] saw.
pub struct Commissioning {
    /// The nameplate the board used.
    pub plate: Plate,
    /// The continuous current limit the stages keep below (A).
    pub i_max: f64,
    /// The bus at the start (V).
    pub u_dc: f64,
    /// The run.
    pub followed: Followed,
}

fn refused(e: ClientError) -> String {
    match e {
        ClientError::Refused { request, reason } => {
            format!("the board refused `{request}`: {reason}")
        }
        e => e.to_string(),
    }
}

/// Sends the plate (or reads the board's), starts the commissioning and
/// follows it. A refusal before the start ends with the console's reason
/// and nothing running.
pub fn run(
    client: &mut Client,
    opts: &Options,
    interrupted: &AtomicBool,
    on: &mut dyn FnMut(Event<'_>),
) -> Result<Commissioning, String> {
    let fault = client.request("f").map_err(refused)?;
    if fault != "ok none" {
        return Err(format!(
            "the drive has a latched fault ({}): `erl-drive fault clear` first",
            fault.strip_prefix("ok ").unwrap_or(&fault)
        ));
    }
    let plate = match opts.plate {
        Some(p) => {
            for (name, v) in FIELDS.iter().zip(p.values()) {
                client
                    .request(&format!("s nameplate.{name} {v}"))
                    .map_err(refused)?;
            }
            p
        }
        None => {
            let mut v = [0.0; 5];
            for (k, name) in FIELDS.iter().enumerate() {
                v[k] = client
                    .request_value(&format!("g nameplate.{name}"))
                    .map_err(refused)?;
                if v[k] == 0.0 {
                    return Err(format!(
                        "nameplate.{name} not set on the board (erl-drive set nameplate.{name} …, \
                         or erl-drive commission --{name} … or --from a motor.toml)"
                    ));
                }
            }
            Plate::from_values(v)
        }
    };
    let feed = feed::open(client, opts.every, opts.baud).map_err(refused)?;
    let accepted = match client.request("m commission") {
        Ok(r) => r,
        Err(e) => {
            let _ = feed::close(client, feed);
            return Err(match e {
                ClientError::Refused { reason, .. }
                    if matches!(reason.as_str(), "bad-argument" | "unknown-command") =>
                {
                    format!(
                        "this firmware has no commissioning (`m commission` answered `err {reason}`): flash the commissioning image"
                    )
                }
                e => refused(e),
            });
        }
    };
    on(Event::Line(&accepted));
    let i_max = field(&accepted, "i_max").unwrap_or(f64::NAN);
    let u_dc = field(&accepted, "u_dc").unwrap_or(f64::NAN);
    let followed = follow(client, feed, interrupted, opts.keep, on);
    let closed = feed::close(client, feed);
    let followed = followed?;
    closed.map_err(refused)?;
    Ok(Commissioning {
        plate,
        i_max,
        u_dc,
        followed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn result_lines_parse_into_the_identified_set() {
        let mut id = Identified::default();
        parse_motor(
            "commission motor r_s=4.3499556e-1ohm l_sigma=3.880908e-3H r_r=7.5752443e-1ohm l_m=6.630746e-2H psi_r=4.5007458e-1Wb n_p=2",
            &mut id,
        )
        .unwrap();
        parse_mechanics(
            "commission mechanics j=8.7403566e-2kg_m2 f_v=0e0N_m_s encoder counts=10000 direction=-1 passes=2",
            &mut id,
        )
        .unwrap();
        assert_eq!(
            (id.r_s, id.l_sigma, id.r_r, id.l_m, id.psi_r),
            (
                4.3499556e-1,
                3.880908e-3,
                7.5752443e-1,
                6.630746e-2,
                4.5007458e-1
            )
        );
        assert_eq!((id.n_p, id.j, id.f_v), (2, 8.7403566e-2, 0.0));
        assert_eq!((id.counts, id.direction, id.passes), (10000, -1, 2));
        assert_eq!(parse_motor("commission motor r_s=1ohm", &mut id), None);
        assert_eq!(
            field("ok commission u_dc=325.0V i_max=13.33A", "i_max"),
            Some(13.33)
        );
    }
}
