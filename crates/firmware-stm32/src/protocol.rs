//! The line protocol on the UART: typable by a person, checkable by a
//! program.
//!
//! # Grammar
//! One request per line (`\n` or `\r\n`), ASCII, at most [`MAX_LINE`] bytes,
//! words separated by spaces:
//!
//! | request | meaning |
//! |---|---|
//! | `i` | identify: firmware, board profile, PWM frequency |
//! | `m idle` / `m speed` / `m position` / `m calibrate` | drive mode |
//! | `m commission` | identify the motor from its nameplate and design the drive (see [`crate::console`]) |
//! | `x` | stop now (inverter off, idle; aborts a commissioning) |
//! | `r s <rad/s>` / `r p <rad>` | speed or position reference |
//! | `g <param>` / `s <param> <value>` | get or set a parameter (see [`crate::params`]) |
//! | `g nameplate.<f>` / `s nameplate.<f> <value>` | the motor's nameplate: `power` (W), `voltage` (V), `current` (A), `frequency` (Hz), `speed` (rpm) |
//! | `f` / `f clear` | fault status / clear the latched fault |
//! | `t <Hz>` | telemetry rate, 0 to 100 (0: off; what 115 200 Bd carries) |
//! | `l` | current-loop load: last and longest run, budget (CPU cycles) |
//! | `save` | write the settings in use to flash (drive idle or faulted, inverter off; see [`crate::store`]) |
//! | `load` | apply the settings saved in flash (drive idle or faulted) |
//! | `defaults` | apply the built-in settings (drive idle or faulted; `save` keeps them) |
//! | `b <n>` / `b 0` | binary stream of every n-th control period's record (see [`crate::stream`]); 0: off. Reply `ok <t_s>`: the control period (s), the records' time base |
//!
//! A request may end with ` *<n>`: n is the XOR of all bytes before the
//! space, in decimal (like ODrive's ASCII protocol). A request with a wrong
//! checksum is refused; a request with one gets a reply with one.
//!
//! Replies: `ok`, `ok <value>`, or `err <reason>`; unsolicited lines start
//! with `fault`, `T` (telemetry) and `commission` (its progress, its result
//! and its stop, `commission failed <stage>: …`), never with `ok` or `err`.
//! A refused request changes nothing.

use core::fmt;

use crate::fmt::Sci;
use crate::params::{NameplateField, ParamId, Path};

/// Longest accepted line, without its terminator.
pub const MAX_LINE: usize = 96;

/// Highest telemetry rate (Hz).
pub const MAX_TELEMETRY_HZ: u16 = 100;

/// Largest decimation of the binary stream (`b <n>`).
pub const MAX_STREAM_DECIMATION: u16 = 10_000;

/// A drive mode request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeArg {
    /// Inverter off.
    Idle,
    /// Speed control (calibrates and magnetizes first if needed).
    Speed,
    /// Position control.
    Position,
    /// Measure the current-sensor offsets (from idle).
    Calibrate,
    /// The commissioning sequence (from idle, the nameplate set).
    Commission,
}

impl ModeArg {
    const ALL: [(ModeArg, &'static str); 5] = [
        (ModeArg::Idle, "idle"),
        (ModeArg::Speed, "speed"),
        (ModeArg::Position, "position"),
        (ModeArg::Calibrate, "calibrate"),
        (ModeArg::Commission, "commission"),
    ];

    /// The word of the mode.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(m, _)| *m == self)
            .map_or("idle", |(_, n)| n)
    }
}

/// A parsed request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// `i`.
    Info,
    /// `m <mode>`.
    Mode(ModeArg),
    /// `x`.
    Stop,
    /// `r s <value>` (rad/s).
    SpeedRef(f32),
    /// `r p <value>` (rad).
    PositionRef(f32),
    /// `g <param>`.
    Get(ParamId),
    /// `s <param> <value>`.
    Set(ParamId, f32),
    /// `g nameplate.<field>`.
    GetNameplate(NameplateField),
    /// `s nameplate.<field> <value>`.
    SetNameplate(NameplateField, f32),
    /// `f`.
    FaultStatus,
    /// `f clear`.
    FaultClear,
    /// `t <Hz>`.
    Telemetry(u16),
    /// `l`.
    Load,
    /// `b <n>`: the binary stream, every n-th period (0: off).
    Stream(u16),
    /// `save`: the settings in use to flash.
    Save,
    /// `load`: the settings saved in flash.
    Recall,
    /// `defaults`: the built-in settings.
    Defaults,
}

/// A request and whether it carried a checksum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// The request.
    pub request: Request,
    /// The request had a valid ` *<n>` suffix.
    pub checksummed: bool,
}

/// Why a line was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProtoError {
    /// Nothing but spaces.
    Empty,
    /// Longer than [`MAX_LINE`].
    TooLong,
    /// A byte outside printable ASCII.
    NotAscii,
    /// The first word is not a command.
    UnknownCommand,
    /// An argument is missing.
    MissingArgument,
    /// Too many arguments.
    ExtraArgument,
    /// A word that should be a number or keyword is not.
    BadArgument,
    /// A number that is NaN or infinite.
    NonFinite,
    /// A number outside what the command accepts.
    OutOfRange,
    /// Not a parameter name.
    UnknownParam,
    /// The checksum does not match.
    BadChecksum,
}

impl ProtoError {
    /// The reason word of the `err` reply.
    pub fn name(self) -> &'static str {
        match self {
            Self::Empty => "empty",
            Self::TooLong => "too-long",
            Self::NotAscii => "not-ascii",
            Self::UnknownCommand => "unknown-command",
            Self::MissingArgument => "missing-argument",
            Self::ExtraArgument => "extra-argument",
            Self::BadArgument => "bad-argument",
            Self::NonFinite => "non-finite",
            Self::OutOfRange => "out-of-range",
            Self::UnknownParam => "unknown-param",
            Self::BadChecksum => "bad-checksum",
        }
    }
}

/// XOR of the bytes.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, b| a ^ b)
}

/// Splits off a valid checksum suffix (` *<n>`, the last one in the line).
///
/// The parser works on bytes throughout: no `str` slicing, so no
/// char-boundary checks and none of their panic paths in the image.
fn split_checksum(line: &[u8]) -> Result<(&[u8], bool), ProtoError> {
    let Some(at) = line.windows(2).rposition(|w| w == b" *") else {
        return Ok((line, false));
    };
    let (body, tail) = line.split_at(at);
    let digits = tail.get(2..).unwrap_or(&[]);
    if digits.is_empty() || digits.len() > 3 || !digits.iter().all(u8::is_ascii_digit) {
        return Err(ProtoError::BadChecksum);
    }
    let n = digits.iter().fold(0u16, |n, d| n * 10 + (d - b'0') as u16);
    if n != checksum(body) as u16 {
        return Err(ProtoError::BadChecksum);
    }
    Ok((body, true))
}

fn number(word: Option<&[u8]>) -> Result<f32, ProtoError> {
    let w = word.ok_or(ProtoError::MissingArgument)?;
    // Plain decimal or exponent notation only; "inf"/"nan" are words, not
    // numbers. `parse_f32` checks the rest of the grammar.
    let v = crate::fmt::parse_f32(w).ok_or(ProtoError::BadArgument)?;
    if !v.is_finite() {
        return Err(ProtoError::NonFinite);
    }
    Ok(v)
}

fn no_more<'a>(mut words: impl Iterator<Item = &'a [u8]>) -> Result<(), ProtoError> {
    match words.next() {
        None => Ok(()),
        Some(_) => Err(ProtoError::ExtraArgument),
    }
}

/// Parses one line (without its terminator). Never panics.
pub fn parse(line: &[u8]) -> Result<Line, ProtoError> {
    if line.len() > MAX_LINE {
        return Err(ProtoError::TooLong);
    }
    if !line.iter().all(|b| (0x20..0x7f).contains(b)) {
        return Err(ProtoError::NotAscii);
    }
    let (body, checksummed) = split_checksum(line)?;
    let mut words = body.split(|&b| b == b' ').filter(|w| !w.is_empty());
    let cmd = words.next().ok_or(ProtoError::Empty)?;
    let request = match cmd {
        b"i" => Request::Info,
        b"x" => Request::Stop,
        b"l" => Request::Load,
        b"save" => Request::Save,
        b"load" => Request::Recall,
        b"defaults" => Request::Defaults,
        b"m" => {
            let w = words.next().ok_or(ProtoError::MissingArgument)?;
            let m = ModeArg::ALL
                .iter()
                .find(|(_, n)| n.as_bytes() == w)
                .map(|(m, _)| *m)
                .ok_or(ProtoError::BadArgument)?;
            Request::Mode(m)
        }
        b"r" => match words.next().ok_or(ProtoError::MissingArgument)? {
            b"s" => Request::SpeedRef(number(words.next())?),
            b"p" => Request::PositionRef(number(words.next())?),
            _ => return Err(ProtoError::BadArgument),
        },
        b"g" => {
            let w = words.next().ok_or(ProtoError::MissingArgument)?;
            match Path::from_name(w).ok_or(ProtoError::UnknownParam)? {
                Path::Setting(p) => Request::Get(p),
                Path::Nameplate(f) => Request::GetNameplate(f),
            }
        }
        b"s" => {
            let w = words.next().ok_or(ProtoError::MissingArgument)?;
            match Path::from_name(w).ok_or(ProtoError::UnknownParam)? {
                Path::Setting(p) => Request::Set(p, number(words.next())?),
                Path::Nameplate(f) => Request::SetNameplate(f, number(words.next())?),
            }
        }
        b"f" => match words.next() {
            None => Request::FaultStatus,
            Some(b"clear") => Request::FaultClear,
            Some(_) => return Err(ProtoError::BadArgument),
        },
        b"t" => {
            let v = number(words.next())?;
            if !(0.0..=MAX_TELEMETRY_HZ as f32).contains(&v) || v != (v as u16) as f32 {
                return Err(ProtoError::OutOfRange);
            }
            Request::Telemetry(v as u16)
        }
        b"b" => {
            let v = number(words.next())?;
            if !(0.0..=MAX_STREAM_DECIMATION as f32).contains(&v) || v != (v as u16) as f32 {
                return Err(ProtoError::OutOfRange);
            }
            Request::Stream(v as u16)
        }
        _ => return Err(ProtoError::UnknownCommand),
    };
    no_more(words)?;
    Ok(Line {
        request,
        checksummed,
    })
}

impl fmt::Display for Request {
    /// The request's canonical printed form, which [`parse`] reads back to
    /// the same request.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Info => f.write_str("i"),
            Self::Mode(m) => write!(f, "m {}", m.name()),
            Self::Stop => f.write_str("x"),
            Self::SpeedRef(v) => write!(f, "r s {}", Sci(v)),
            Self::PositionRef(v) => write!(f, "r p {}", Sci(v)),
            Self::Get(p) => write!(f, "g {}", p.name()),
            Self::Set(p, v) => write!(f, "s {} {}", p.name(), Sci(v)),
            Self::GetNameplate(n) => write!(f, "g {}", n.name()),
            Self::SetNameplate(n, v) => write!(f, "s {} {}", n.name(), Sci(v)),
            Self::FaultStatus => f.write_str("f"),
            Self::FaultClear => f.write_str("f clear"),
            Self::Telemetry(hz) => write!(f, "t {hz}"),
            Self::Load => f.write_str("l"),
            Self::Stream(n) => write!(f, "b {n}"),
            Self::Save => f.write_str("save"),
            Self::Recall => f.write_str("load"),
            Self::Defaults => f.write_str("defaults"),
        }
    }
}

/// An outgoing line, with room for the longest reply.
pub type OutLine = heapless::String<160>;

/// Appends ` *<n>` (XOR of the line so far) when `checksummed`.
pub fn seal(line: &mut OutLine, checksummed: bool) {
    if checksummed {
        let n = checksum(line.as_bytes());
        // A 160-byte buffer leaves room for " *255" after any reply we write;
        // if it ever did not, the reply stays without a checksum and the
        // host refuses it: never a wrong one.
        crate::put!(line, " *", n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn requests_parse() {
        let cases: [(&[u8], Request); 15] = [
            (b"i", Request::Info),
            (b"m speed", Request::Mode(ModeArg::Speed)),
            (b"  m   position ", Request::Mode(ModeArg::Position)),
            (b"r s 100", Request::SpeedRef(100.0)),
            (b"r p -4.1887902", Request::PositionRef(-4.188_790_2)),
            (
                b"s speed.k_omega -300",
                Request::Set(ParamId::SpeedKOmega, -300.0),
            ),
            (
                b"g observer.bandwidth",
                Request::Get(ParamId::ObserverBandwidth),
            ),
            (b"f clear", Request::FaultClear),
            (b"t 50", Request::Telemetry(50)),
            (b"save", Request::Save),
            (b" load", Request::Recall),
            (b"defaults", Request::Defaults),
            (b"m commission", Request::Mode(ModeArg::Commission)),
            (
                b"s nameplate.speed 1710",
                Request::SetNameplate(NameplateField::Speed, 1710.0),
            ),
            (
                b"g nameplate.power",
                Request::GetNameplate(NameplateField::Power),
            ),
        ];
        for (text, req) in cases {
            let line = parse(text).unwrap();
            assert_eq!(line.request, req);
            assert!(!line.checksummed);
        }
    }

    #[test]
    fn malformed_lines_are_refused_with_a_reason() {
        let cases: [(&[u8], ProtoError); 12] = [
            (b"", ProtoError::Empty),
            (b"   ", ProtoError::Empty),
            (b"q", ProtoError::UnknownCommand),
            (b"m", ProtoError::MissingArgument),
            (b"m fast", ProtoError::BadArgument),
            (b"r s", ProtoError::MissingArgument),
            (b"r s ten", ProtoError::BadArgument),
            (b"r s nan", ProtoError::BadArgument),
            (b"r s 1e39", ProtoError::NonFinite),
            (b"i now", ProtoError::ExtraArgument),
            (b"t 2000", ProtoError::OutOfRange),
            (b"s no.such 1", ProtoError::UnknownParam),
        ];
        for (text, e) in cases {
            assert_eq!(parse(text), Err(e), "{:?}", core::str::from_utf8(text));
        }
        assert_eq!(parse(&[b'i'; MAX_LINE + 1]), Err(ProtoError::TooLong));
        assert_eq!(parse(b"r s \xff"), Err(ProtoError::NotAscii));
        assert_eq!(parse(b"t 1.5"), Err(ProtoError::OutOfRange));
        assert_eq!(parse(b"b 10001"), Err(ProtoError::OutOfRange));
        assert_eq!(parse(b"b -1"), Err(ProtoError::OutOfRange));
        assert_eq!(parse(b"b"), Err(ProtoError::MissingArgument));
        assert_eq!(parse(b"b 5").unwrap().request, Request::Stream(5));
        assert_eq!(Request::Stream(0).to_string(), "b 0");
    }

    #[test]
    fn checksums_are_checked() {
        let body = "r s 50";
        let n = checksum(body.as_bytes());
        let good = std::format!("{body} *{n}");
        let line = parse(good.as_bytes()).unwrap();
        assert!(line.checksummed);
        assert_eq!(line.request, Request::SpeedRef(50.0));
        let bad = std::format!("{body} *{}", n ^ 1);
        assert_eq!(parse(bad.as_bytes()), Err(ProtoError::BadChecksum));
        assert_eq!(parse(b"i *"), Err(ProtoError::BadChecksum));
        assert_eq!(parse(b"i *1234"), Err(ProtoError::BadChecksum));
    }

    #[test]
    fn replies_are_sealed() {
        let mut out = OutLine::new();
        out.push_str("ok 1").unwrap();
        seal(&mut out, true);
        let (body, n) = out.rsplit_once(" *").unwrap();
        assert_eq!(n.parse::<u8>().unwrap(), checksum(body.as_bytes()));
        assert_eq!(Request::Telemetry(5).to_string(), "t 5");
    }
}
