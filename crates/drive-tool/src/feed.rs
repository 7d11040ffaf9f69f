//! Samples from the board: the binary stream when the firmware has it,
//! the text telemetry lines otherwise.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use firmware_stm32::protocol::MAX_TELEMETRY_HZ;
use firmware_stm32::stream::MAX_FRAME;

use crate::client::{Client, ClientError, Sample};

/// The share of a serial link the stream may use (the rest is for replies
/// and fault reports).
pub const LINK_SHARE: f64 = 0.8;

/// Where samples come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Feed {
    /// Binary records, every `every`-th period of `t_s` seconds.
    Stream {
        /// Control period (s).
        t_s: f64,
        /// Decimation.
        every: u16,
    },
    /// Text telemetry lines at `hz`.
    Text {
        /// Rate (Hz).
        hz: u16,
    },
}

/// The decimation that keeps the stream within [`LINK_SHARE`] of a UART at
/// `baud` (8N1: 10 bits a byte) with worst-case frames.
pub fn decimation_for(baud: u32, t_s: f64) -> u16 {
    let frames_per_s = LINK_SHARE * baud as f64 / 10.0 / MAX_FRAME as f64;
    let every = (1.0 / (t_s * frames_per_s)).ceil();
    every.clamp(1.0, 10_000.0) as u16
}

/// The control period (s) as `b 0` reports it, or `None` when the firmware
/// has no binary stream.
pub fn stream_period(client: &mut Client) -> Result<Option<f64>, ClientError> {
    match client.request_value("b 0") {
        Ok(t_s) => Ok(Some(t_s)),
        Err(ClientError::Refused { reason, .. }) if reason == "unknown-command" => Ok(None),
        Err(e) => Err(e),
    }
}

/// Opens the feed: the stream at `every` (or the rate `baud` carries, or
/// every period on TCP), else text telemetry at its highest rate.
pub fn open(
    client: &mut Client,
    every: Option<u16>,
    baud: Option<u32>,
) -> Result<Feed, ClientError> {
    client.telemetry.clear();
    client.records.clear();
    match stream_period(client)? {
        Some(t_s) => {
            let every = every.unwrap_or_else(|| baud.map_or(1, |b| decimation_for(b, t_s)));
            let t_s = client.start_stream(every)?;
            Ok(Feed::Stream { t_s, every })
        }
        None => {
            client.request(&format!("t {MAX_TELEMETRY_HZ}"))?;
            Ok(Feed::Text {
                hz: MAX_TELEMETRY_HZ,
            })
        }
    }
}

/// Stops the feed.
pub fn close(client: &mut Client, feed: Feed) -> Result<(), ClientError> {
    match feed {
        Feed::Stream { .. } => client.stop_stream(),
        Feed::Text { .. } => client.request("t 0").map(|_| ()),
    }
}

/// What arrived, as samples; counts the stream's lost records into `lost`
/// (a gap in the period counter beyond the decimation).
pub fn drain(
    client: &mut Client,
    feed: Feed,
    last_k: &mut Option<u32>,
    lost: &mut u64,
    out: &mut Vec<Sample>,
) {
    drain_at_most(client, feed, last_k, lost, out, usize::MAX);
}

/// [`drain`], taking at most `max` stream records (text lines: all).
pub fn drain_at_most(
    client: &mut Client,
    feed: Feed,
    last_k: &mut Option<u32>,
    lost: &mut u64,
    out: &mut Vec<Sample>,
    max: usize,
) {
    match feed {
        Feed::Stream { t_s, every } => {
            for _ in 0..max {
                let Some(r) = client.records.pop_front() else {
                    break;
                };
                if let Some(prev) = *last_k {
                    let gap = r.k.wrapping_sub(prev) / u32::from(every);
                    *lost += u64::from(gap.saturating_sub(1));
                }
                *last_k = Some(r.k);
                out.push(Sample::from_record(&r, t_s));
            }
        }
        Feed::Text { .. } => {
            while let Some(l) = client.telemetry.pop_front() {
                if let Some(s) = Sample::from_text(&l) {
                    out.push(s);
                }
            }
        }
    }
}

/// A recording.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The samples, in time order.
    pub samples: Vec<Sample>,
    /// The feed used.
    pub feed: Feed,
    /// Stream records lost (gaps in the period counter).
    pub lost: u64,
    /// Frames that failed their checks.
    pub bad_frames: u64,
    /// Interrupted by Ctrl-C before the end.
    pub interrupted: bool,
}

/// Records `seconds` of board time (by the samples' own clock). Gives up
/// with [`ClientError::Timeout`] if the board's time does not advance that
/// far within `seconds · 4 + 10` s of wall time.
pub fn record(
    client: &mut Client,
    seconds: f64,
    every: Option<u16>,
    baud: Option<u32>,
    interrupted: &AtomicBool,
) -> Result<Recording, ClientError> {
    let feed = open(client, every, baud)?;
    let bad0 = client.counters().bad_frames;
    let limit = Duration::from_secs_f64(seconds * 4.0 + 10.0);
    let t0 = Instant::now();
    let mut samples = Vec::new();
    let (mut last_k, mut lost) = (None, 0);
    let mut stopped = false;
    loop {
        client.pump()?;
        drain(client, feed, &mut last_k, &mut lost, &mut samples);
        if let (Some(a), Some(b)) = (samples.first(), samples.last())
            && b.t - a.t >= seconds
        {
            break;
        }
        if interrupted.load(Ordering::Relaxed) {
            stopped = true;
            break;
        }
        if t0.elapsed() > limit {
            let _ = close(client, feed);
            return Err(ClientError::Timeout {
                request: format!("record {seconds} s ({} samples so far)", samples.len()),
                after: limit,
            });
        }
    }
    close(client, feed)?;
    // What arrived before the stream stopped.
    drain(client, feed, &mut last_k, &mut lost, &mut samples);
    if let Some(first) = samples.first().map(|s| s.t) {
        samples.retain(|s| s.t - first <= seconds + 1e-9);
    }
    Ok(Recording {
        samples,
        feed,
        lost,
        bad_frames: client.counters().bad_frames - bad0,
        interrupted: stopped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_stream_within_the_link() {
        // 5 kHz control, worst-case 77-byte frames.
        assert_eq!(MAX_FRAME, 77);
        assert_eq!(decimation_for(115_200, 2e-4), 42); // 119 records/s
        assert_eq!(decimation_for(921_600, 2e-4), 6); // 833 records/s
        assert_eq!(decimation_for(2_000_000, 2e-4), 3); // 1667 records/s
        for baud in [115_200, 921_600, 2_000_000] {
            let every = decimation_for(baud, 2e-4) as f64;
            let bytes_per_s = 5000.0 / every * MAX_FRAME as f64;
            assert!(bytes_per_s <= LINK_SHARE * baud as f64 / 10.0, "{baud}");
        }
    }
}
