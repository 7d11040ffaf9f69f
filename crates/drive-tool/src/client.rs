//! The protocol client: checksummed requests, replies told apart from
//! unsolicited lines (`fault …`, `T …`, `commission …`) and from binary
//! stream frames.

use std::collections::VecDeque;
use std::fmt;
use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use firmware_stm32::protocol::checksum;
use firmware_stm32::stream::{Demux, Item, Record};

/// How many times a request refused with `err bad-checksum` (or answered
/// with a corrupted reply) is sent again.
pub const RETRIES: u32 = 3;

/// The default wait for a reply.
pub const TIMEOUT: Duration = Duration::from_secs(2);

/// Where the board is.
pub enum Link {
    /// A TCP connection (the virtual board).
    Tcp(TcpStream),
    /// A serial port (the NUCLEO's ST-LINK virtual COM port).
    Serial(Box<dyn serialport::SerialPort>),
}

impl Link {
    /// Opens `tcp:HOST:PORT` or a serial port path at `baud`.
    pub fn open(target: &str, baud: u32) -> Result<Self, ClientError> {
        let poll = Duration::from_millis(20);
        if let Some(addr) = target.strip_prefix("tcp:") {
            let s = TcpStream::connect(addr).map_err(|e| ClientError::Open {
                target: target.to_string(),
                reason: e.to_string(),
            })?;
            s.set_nodelay(true).map_err(ClientError::Io)?;
            s.set_read_timeout(Some(poll)).map_err(ClientError::Io)?;
            return Ok(Link::Tcp(s));
        }
        let port = serialport::new(target, baud)
            .timeout(poll)
            .open()
            .map_err(|e| ClientError::Open {
                target: target.to_string(),
                reason: e.to_string(),
            })?;
        Ok(Link::Serial(port))
    }

    /// Reads what has arrived, waiting at most the poll interval; 0 when
    /// nothing did.
    fn read_some(&mut self, buf: &mut [u8]) -> Result<usize, ClientError> {
        let r = match self {
            Link::Tcp(s) => match s.read(buf) {
                Ok(0) => return Err(ClientError::Closed),
                r => r,
            },
            Link::Serial(p) => p.read(buf),
        };
        match r {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(0)
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(ClientError::Io(e)),
        }
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<(), ClientError> {
        match self {
            Link::Tcp(s) => s.write_all(bytes),
            Link::Serial(p) => p.write_all(bytes).and_then(|_| p.flush()),
        }
        .map_err(ClientError::Io)
    }
}

/// What went wrong talking to the board.
#[derive(Debug)]
pub enum ClientError {
    /// The port or address could not be opened.
    Open {
        /// What was asked for.
        target: String,
        /// Why.
        reason: String,
    },
    /// No reply line within the timeout.
    Timeout {
        /// The request (without its checksum).
        request: String,
        /// The wait.
        after: Duration,
    },
    /// The board answered `err …`.
    Refused {
        /// The request.
        request: String,
        /// The reason after `err `.
        reason: String,
    },
    /// Still `err bad-checksum` or a corrupted reply after [`RETRIES`].
    Corrupted {
        /// The request.
        request: String,
    },
    /// The other end closed the connection.
    Closed,
    /// A reply that does not have the expected form.
    Unexpected {
        /// The request.
        request: String,
        /// The reply.
        reply: String,
    },
    /// An I/O error.
    Io(io::Error),
}

impl fmt::Display for ClientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { target, reason } => write!(f, "cannot open {target}: {reason}"),
            Self::Timeout { request, after } => write!(
                f,
                "no reply to `{request}` within {:.1} s: is the board powered and connected, \
                 and the baud rate right?",
                after.as_secs_f64()
            ),
            Self::Refused { request, reason } => write!(f, "`{request}` refused: {reason}"),
            Self::Corrupted { request } => write!(
                f,
                "`{request}`: checksum errors on {} tries in a row: the link is corrupting bytes",
                RETRIES + 1
            ),
            Self::Closed => f.write_str("the board closed the connection"),
            Self::Unexpected { request, reply } => {
                write!(f, "`{request}`: unexpected reply `{reply}`")
            }
            Self::Io(e) => write!(f, "I/O error: {e}"),
        }
    }
}

impl std::error::Error for ClientError {}

/// A request's body with its checksum suffix: `body *n`.
pub fn sealed(body: &str) -> String {
    format!("{body} *{}", checksum(body.as_bytes()))
}

/// Checks and strips the ` *n` suffix of a reply; `None` if it is missing
/// or wrong.
pub fn unseal(line: &str) -> Option<&str> {
    let (body, n) = line.rsplit_once(" *")?;
    (n.parse::<u8>().ok()? == checksum(body.as_bytes())).then_some(body)
}

/// Counters of what the client saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Requests sent again after `err bad-checksum` or a corrupted reply.
    pub retries: u32,
    /// Stream frames that failed their checks.
    pub bad_frames: u64,
    /// Lines that were neither replies, fault reports nor telemetry.
    pub stray_lines: u64,
}

/// A connection to a board.
pub struct Client {
    link: Link,
    demux: Demux,
    replies: VecDeque<String>,
    /// `fault …` lines, oldest first.
    pub faults: VecDeque<String>,
    /// `T …` telemetry lines, oldest first.
    pub telemetry: VecDeque<String>,
    /// Stream records, oldest first.
    pub records: VecDeque<Record>,
    /// `commission …` lines (a commissioning's stages, result or stop),
    /// oldest first, each with the number of stream records received
    /// before it (where it falls in the stream).
    pub commission: VecDeque<(String, u64)>,
    /// Stream records received since the client connected.
    pub records_received: u64,
    /// The wait for a reply.
    pub timeout: Duration,
    counters: Counters,
    corrupt_next: bool,
}

impl Client {
    /// A client on `link`.
    pub fn new(link: Link) -> Self {
        Self {
            link,
            demux: Demux::new(),
            replies: VecDeque::new(),
            faults: VecDeque::new(),
            telemetry: VecDeque::new(),
            records: VecDeque::new(),
            commission: VecDeque::new(),
            records_received: 0,
            timeout: TIMEOUT,
            counters: Counters::default(),
            corrupt_next: false,
        }
    }

    /// Connects to `target` (`tcp:HOST:PORT` or a serial port).
    pub fn connect(target: &str, baud: u32) -> Result<Self, ClientError> {
        Ok(Self::new(Link::open(target, baud)?))
    }

    /// What the client counted so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Sends the next request once with a wrong checksum (to exercise the
    /// retry; tests and `--self-test` use it).
    pub fn corrupt_next_request(&mut self) {
        self.corrupt_next = true;
    }

    /// Reads what has arrived (waiting at most one poll interval) and sorts
    /// it into replies, fault reports, telemetry and records.
    pub fn pump(&mut self) -> Result<(), ClientError> {
        let mut buf = [0u8; 4096];
        let n = self.link.read_some(&mut buf)?;
        for &b in &buf[..n] {
            match self.demux.push(b) {
                Some(Item::Line(l)) => {
                    let line = String::from_utf8_lossy(l).into_owned();
                    let plain = unseal(&line).unwrap_or(&line);
                    if plain.starts_with("fault ") {
                        self.faults.push_back(plain.to_string());
                    } else if plain.starts_with("T ") {
                        self.telemetry.push_back(line);
                    } else if plain.starts_with("commission ") {
                        self.commission
                            .push_back((plain.to_string(), self.records_received));
                    } else if plain == "ok" || plain.starts_with("ok ") || plain.starts_with("err")
                    {
                        self.replies.push_back(line);
                    } else {
                        self.counters.stray_lines += 1;
                    }
                }
                Some(Item::Record(r)) => {
                    self.records_received += 1;
                    self.records.push_back(r);
                }
                Some(Item::BadFrame(_)) => self.counters.bad_frames += 1,
                None => {}
            }
        }
        Ok(())
    }

    /// Sends `body` with its checksum and returns the reply's body (`ok …`
    /// without the checksum). `err bad-checksum` and corrupted replies are
    /// retried up to [`RETRIES`] times; `err <reason>` is
    /// [`ClientError::Refused`].
    pub fn request(&mut self, body: &str) -> Result<String, ClientError> {
        for attempt in 0..=RETRIES {
            if attempt > 0 {
                self.counters.retries += 1;
            }
            self.replies.clear();
            let mut line = sealed(body);
            if std::mem::take(&mut self.corrupt_next) {
                let n = checksum(body.as_bytes()) ^ 0x5A;
                line = format!("{body} *{n}");
            }
            line.push('\n');
            self.link.write_all(line.as_bytes())?;
            let reply = self.wait_reply(body)?;
            if reply == "err bad-checksum" {
                continue;
            }
            // A request the parser refused gets an unsealed `err` (the
            // board cannot trust the checksum of a line it could not read).
            let plain = match unseal(&reply) {
                Some(p) => p,
                None if reply.starts_with("err ") && !reply.contains(" *") => reply.as_str(),
                // A reply that lost its checksum or a byte: ask again.
                None => continue,
            };
            if let Some(reason) = plain.strip_prefix("err ") {
                return Err(ClientError::Refused {
                    request: body.to_string(),
                    reason: reason.to_string(),
                });
            }
            return Ok(plain.to_string());
        }
        Err(ClientError::Corrupted {
            request: body.to_string(),
        })
    }

    fn wait_reply(&mut self, body: &str) -> Result<String, ClientError> {
        let t0 = Instant::now();
        loop {
            if let Some(r) = self.replies.pop_front() {
                return Ok(r);
            }
            if t0.elapsed() > self.timeout {
                return Err(ClientError::Timeout {
                    request: body.to_string(),
                    after: self.timeout,
                });
            }
            self.pump()?;
        }
    }

    /// `ok <value>` of `body` as a number.
    pub fn request_value(&mut self, body: &str) -> Result<f64, ClientError> {
        let reply = self.request(body)?;
        reply
            .strip_prefix("ok ")
            .and_then(|v| v.trim().parse::<f64>().ok())
            .ok_or(ClientError::Unexpected {
                request: body.to_string(),
                reply,
            })
    }

    /// Starts the binary stream of every `every`-th period; the control
    /// period t_s (s) from the reply.
    pub fn start_stream(&mut self, every: u16) -> Result<f64, ClientError> {
        self.records.clear();
        self.request_value(&format!("b {every}"))
    }

    /// Stops the binary stream.
    pub fn stop_stream(&mut self) -> Result<(), ClientError> {
        self.request("b 0").map(|_| ())
    }
}

/// One sample of the drive, from a stream record or a text telemetry line
/// (the text line lacks some fields: NaN).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Board time (s).
    pub t: f64,
    /// Mode code.
    pub mode: u8,
    /// Ω (rad/s).
    pub omega: f64,
    /// Ω* (rad/s).
    pub omega_ref: f64,
    /// θ (rad).
    pub theta: f64,
    /// θ* (rad).
    pub theta_ref: f64,
    /// i_sd (A).
    pub i_sd: f64,
    /// i_sq (A).
    pub i_sq: f64,
    /// i_sd* (A).
    pub i_sd_ref: f64,
    /// i_sq* (A).
    pub i_sq_ref: f64,
    /// Phase currents (A).
    pub i_abc: [f64; 3],
    /// ψ̂_rd (Wb).
    pub flux_est: f64,
    /// u_sd (V).
    pub u_sd: f64,
    /// u_sq (V).
    pub u_sq: f64,
    /// DC bus (V).
    pub u_dc: f64,
    /// T̂_L (N·m).
    pub t_l_est: f64,
    /// R̂_r (Ω).
    pub r_r_est: f64,
    /// The adaptation's gate code (NaN from a text line).
    pub r_r_gate: f64,
}

impl Sample {
    /// The sample of a stream record (`t_s`: the control period, s).
    pub fn from_record(r: &Record, t_s: f64) -> Self {
        let f = |x: f32| x as f64;
        Self {
            t: r.k as f64 * t_s,
            mode: r.mode,
            omega: f(r.omega),
            omega_ref: f(r.omega_ref),
            theta: f(r.theta),
            theta_ref: f(r.theta_ref),
            i_sd: f(r.i_sd),
            i_sq: f(r.i_sq),
            i_sd_ref: f(r.i_sd_ref),
            i_sq_ref: f(r.i_sq_ref),
            i_abc: [f(r.i_a), f(r.i_b), -f(r.i_a) - f(r.i_b)],
            flux_est: f(r.psi_rd_est),
            u_sd: f(r.u_sd),
            u_sq: f(r.u_sq),
            u_dc: f(r.u_dc),
            t_l_est: f(r.t_l_est),
            r_r_est: f(r.r_r_est),
            r_r_gate: f64::from(r.r_r_gate),
        }
    }

    /// The sample of a text telemetry line `T t mode Ω Ω* θ i_sd i_sq i_sq*
    /// ψ̂ u_dc T̂_L R̂_r` (optionally checksummed; R̂_r is NaN from a
    /// firmware that does not send it).
    pub fn from_text(line: &str) -> Option<Self> {
        let line = unseal(line).unwrap_or(line);
        let mut w = line.split(' ');
        if w.next()? != "T" {
            return None;
        }
        let v: Vec<f64> = w.map(|x| x.parse::<f64>()).collect::<Result<_, _>>().ok()?;
        if v.len() != 11 && v.len() != 12 {
            return None;
        }
        let nan = f64::NAN;
        Some(Self {
            t: v[0],
            mode: v[1] as u8,
            omega: v[2],
            omega_ref: v[3],
            theta: v[4],
            theta_ref: nan,
            i_sd: v[5],
            i_sq: v[6],
            i_sd_ref: nan,
            i_sq_ref: v[7],
            i_abc: [nan; 3],
            flux_est: v[8],
            u_sd: nan,
            u_sq: nan,
            u_dc: v[9],
            t_l_est: v[10],
            r_r_est: v.get(11).copied().unwrap_or(nan),
            r_r_gate: nan,
        })
    }
}

/// The name of a mode code.
pub fn mode_name(code: u8) -> &'static str {
    match code {
        0 => "idle",
        1 => "calibrating",
        2 => "magnetizing",
        3 => "speed",
        4 => "position",
        5 => "fault",
        6 => "commissioning",
        _ => "?",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seal_and_unseal_agree() {
        let s = sealed("g motor.j");
        assert_eq!(unseal(&s), Some("g motor.j"));
        assert_eq!(unseal("ok 1 *0"), None);
        assert_eq!(unseal("ok 1"), None);
    }

    #[test]
    fn a_text_telemetry_line_is_a_sample() {
        let s =
            Sample::from_text("T 1.500 3 99.50 100.00 12.0000 4.000 1.250 1.300 1.1500 300.0 0.00")
                .unwrap();
        assert_eq!((s.t, s.mode, s.omega, s.omega_ref), (1.5, 3, 99.5, 100.0));
        assert_eq!((s.i_sq_ref, s.flux_est, s.u_dc), (1.3, 1.15, 300.0));
        assert!(s.i_abc[0].is_nan());
        assert_eq!(Sample::from_text("T 1 2"), None);
        assert_eq!(Sample::from_text("ok 1"), None);
    }
}
