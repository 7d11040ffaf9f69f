//! One record: the layout of a settings set in a flash page.
//!
//! All integers little-endian; the record starts at the page's first byte
//! and is programmed in [`UNIT`]-byte units (the STM32G4's double word):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `ERLS` |
//! | 4 | 2 | format version ([`VERSION`]) |
//! | 6 | 2 | payload length `n` (bytes) |
//! | 8 | 4 | sequence number (wraps) |
//! | 12 | 4 | board id ([`board_id`]: the image's board profile) |
//! | 16 | `n`, zero-padded to a multiple of 8 | payload: [`DriveSettings`] and `Option<`[`Nameplate`]`>` in the fixed layout of [`codec`](super::codec) |
//! | 16 + pad(n) | 4 | CRC-32 of bytes `0 .. 16 + pad(n)` (header, payload, padding) |
//! | 20 + pad(n) | 4 | the CRC's complement |
//!
//! The header layout (the first 16 bytes) and the commit unit are fixed for
//! every version: a reader of any version finds the CRC. The last unit, the
//! CRC and its complement, is the commit: it is programmed after everything
//! else, so a record whose save was cut short has no matching commit. An
//! erased unit (all ones) is not a commit: the complement of `0xFFFF_FFFF`
//! is 0.
//!
//! [`VERSION`] describes the payload. Version 3 added the motor's nameplate
//! (the input of `m commission`) after the settings; version 4 replaced
//! postcard's encoding by the fixed layout of [`codec`](super::codec) and
//! added the designed drive's d-axis disturbance estimate, speed lead,
//! magnetizing boost and the MRAS's filtered gate; version 5 the current
//! references' slew; version 6 the position surface's braking branch;
//! version 7 the speed integral's anti-windup, version 8 the flux model's
//! magnetizing curve. Any
//! change to `DriveSettings`, `Nameplate` or a type inside them changes the
//! layout: bump [`VERSION`] with it (the test
//! `the_payload_layout_is_pinned` fails until then), so that a record of the
//! old layout is reported as `version` and never decoded as the new.

use erl_core::DriveSettings;
use erl_core::design::Nameplate;

use crate::profile::BoardProfile;

/// The magic at offset 0.
pub const MAGIC: u32 = u32::from_le_bytes(*b"ERLS");
/// The format version this firmware writes and reads.
pub const VERSION: u16 = 8;
/// The programming unit (bytes): one double word (RM0440, "Flash program
/// and erase operations": main memory is programmed 64 bits at a time, with
/// 8 ECC bits).
pub const UNIT: usize = 8;
/// Header bytes before the payload.
pub const HEADER: usize = 16;
/// The longest payload the record buffer holds (bytes).
pub const MAX_PAYLOAD: usize = 1000;
/// The longest record (bytes): header, padded payload, commit unit.
pub const MAX_RECORD: usize = HEADER + padded(MAX_PAYLOAD) + UNIT;

/// `n` rounded up to a whole number of units.
pub const fn padded(n: usize) -> usize {
    n.div_ceil(UNIT) * UNIT
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB8_8320, initial value
/// and final XOR all ones: the CRC of zlib and Ethernet). Bitwise, without
/// a table: a record is checked at boot and written on request, and the
/// table would cost 1 KiB of flash.
pub fn crc32(bytes: &[u8]) -> u32 {
    !crc32_update(!0, bytes)
}

/// The CRC register after `bytes` (no final XOR).
fn crc32_update(mut crc: u32, bytes: &[u8]) -> u32 {
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    crc
}

/// The board id of an image: the CRC-32 of its profile's name, PWM rate
/// and the data behind the settings the profile derives (current and bus
/// scaling, dead time, trips and limits, encoder lines). A record saved by
/// an image for another board, or for this board with other scaling or
/// period, is refused (`board`), not applied: its limits and sensing were
/// derived for other hardware.
pub fn board_id(p: &BoardProfile) -> u32 {
    let mut crc = crc32_update(!0, p.name.as_bytes());
    crc = crc32_update(crc, p.id.as_bytes());
    for v in [
        p.pwm_hz,
        p.dead_time_ns,
        p.encoder_lines,
        u32::from(p.adc_max),
        u32::from(p.sense_inverted),
        u32::from(p.low_side_active_low),
    ] {
        crc = crc32_update(crc, &v.to_le_bytes());
    }
    for v in [
        p.shunt,
        p.amp_gain,
        p.amp_bias,
        p.v_ref,
        p.bus_divider,
        p.i_hw_trip,
        p.i_phase_max,
        p.u_dc_max,
        p.u_dc_min,
        p.temperature_max,
    ] {
        crc = crc32_update(crc, &v.to_bits().to_le_bytes());
    }
    !crc
}

/// Why a record (or a slot) was not used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejected {
    /// The page is erased (never written, or the erase of a save was the
    /// last thing that happened).
    Empty,
    /// Not a record (no magic).
    Magic,
    /// The length field is beyond a page.
    Length,
    /// The CRC does not match: a save cut short, or a corrupted page.
    Crc,
    /// Written by another format version.
    Version(u16),
    /// Written by an image for another board profile or PWM rate.
    Board,
    /// The CRC matched but the payload is not this version's settings.
    Decode,
    /// The settings decode but are refused by `try_build`.
    Invalid(erl_core::ParamError),
    /// The flash reported an error reading the page (on the G4, a double
    /// ECC error in a unit whose programming was interrupted).
    Read,
}

impl Rejected {
    /// The reason word of the console's report.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Empty => "empty",
            Self::Magic => "magic",
            Self::Length => "length",
            Self::Crc => "crc",
            Self::Version(_) => "version",
            Self::Board => "board",
            Self::Decode => "decode",
            Self::Invalid(_) => "invalid-settings",
            Self::Read => "read-error",
        }
    }
}

/// The header fields of a record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Format version.
    pub version: u16,
    /// Payload length (bytes).
    pub len: u16,
    /// Sequence number.
    pub seq: u32,
    /// Board id.
    pub board: u32,
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

/// The little-endian word at `at` (0 past the end: the callers read
/// within their buffers, and the image keeps no panic path for it).
fn u32_at(b: &[u8], at: usize) -> u32 {
    b.get(at..at.wrapping_add(4))
        .and_then(|w| <[u8; 4]>::try_from(w).ok())
        .map_or(0, u32::from_le_bytes)
}

/// The header of `bytes` (at least [`HEADER`] long), or why it is none.
pub fn header(bytes: &[u8; HEADER]) -> Result<Header, Rejected> {
    if bytes.iter().all(|&b| b == 0xFF) {
        return Err(Rejected::Empty);
    }
    if u32_at(bytes, 0) != MAGIC {
        return Err(Rejected::Magic);
    }
    let h = Header {
        version: u16_at(bytes, 4),
        len: u16_at(bytes, 6),
        seq: u32_at(bytes, 8),
        board: u32_at(bytes, 12),
    };
    if usize::from(h.len) > MAX_PAYLOAD {
        return Err(Rejected::Length);
    }
    Ok(h)
}

/// The record's total length (bytes) for a payload of `len` bytes.
pub const fn record_len(len: usize) -> usize {
    HEADER + padded(len) + UNIT
}

/// Checks a whole record (`bytes` holds at least its [`record_len`]) and
/// returns its header and payload; validates nothing else.
pub fn check(bytes: &[u8]) -> Result<(Header, &[u8]), Rejected> {
    let mut head = [0u8; HEADER];
    head.copy_from_slice(bytes.get(..HEADER).ok_or(Rejected::Length)?);
    let h = header(&head)?;
    let n = usize::from(h.len);
    let at = HEADER + padded(n);
    let commit = bytes.get(at..at + UNIT).ok_or(Rejected::Length)?;
    let crc = crc32(&bytes[..at]);
    if u32_at(commit, 0) != crc || u32_at(commit, 4) != !crc {
        return Err(Rejected::Crc);
    }
    if h.version != VERSION {
        return Err(Rejected::Version(h.version));
    }
    Ok((h, &bytes[HEADER..HEADER + n]))
}

/// What a record holds.
pub type Contents = (DriveSettings, Option<Nameplate>);

/// Decodes and validates a checked record's payload for `board`: the
/// settings (which must build) and the nameplate, if one was saved.
pub fn settings(h: &Header, payload: &[u8], board: u32) -> Result<Contents, Rejected> {
    if h.board != board {
        return Err(Rejected::Board);
    }
    let (s, n): Contents = super::codec::decode(payload).ok_or(Rejected::Decode)?;
    s.try_build().map_err(Rejected::Invalid)?;
    Ok((s, n))
}

/// The payload is larger than [`MAX_PAYLOAD`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TooLarge;

/// Writes the record of `s` and `nameplate` into `out`; its length (a
/// multiple of [`UNIT`]). Validates nothing: the caller saves only settings
/// that build.
pub fn encode(
    s: &DriveSettings,
    nameplate: Option<&Nameplate>,
    seq: u32,
    board: u32,
    out: &mut [u8; MAX_RECORD],
) -> Result<usize, TooLarge> {
    out.fill(0);
    let n = super::codec::encode(s, nameplate, &mut out[HEADER..HEADER + MAX_PAYLOAD])
        .ok_or(TooLarge)?;
    out[0..4].copy_from_slice(&MAGIC.to_le_bytes());
    out[4..6].copy_from_slice(&VERSION.to_le_bytes());
    out[6..8].copy_from_slice(&(n as u16).to_le_bytes());
    out[8..12].copy_from_slice(&seq.to_le_bytes());
    out[12..16].copy_from_slice(&board.to_le_bytes());
    let at = HEADER + padded(n);
    let crc = crc32(&out[..at]);
    out[at..at + 4].copy_from_slice(&crc.to_le_bytes());
    out[at + 4..at + 8].copy_from_slice(&(!crc).to_le_bytes());
    Ok(record_len(n))
}

/// `a` is newer than `b` in sequence-number order, across the wrap: the
/// forward distance from `b` to `a` is below half the range (RFC 1982's
/// serial-number arithmetic).
pub fn newer(a: u32, b: u32) -> bool {
    (a.wrapping_sub(b) as i32) > 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::{STEVAL_IHM023V3, STEVAL_IPM15B};

    #[test]
    fn crc32_is_the_ieee_crc() {
        // The check value of CRC-32/ISO-HDLC (the catalogue's "123456789").
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn sequence_order_wraps() {
        assert!(newer(1, 0));
        assert!(!newer(0, 1));
        assert!(!newer(5, 5));
        assert!(newer(0, u32::MAX));
        assert!(newer(3, u32::MAX - 2));
        assert!(!newer(u32::MAX, 0));
    }

    #[test]
    fn boards_differ() {
        assert_ne!(board_id(&STEVAL_IHM023V3), board_id(&STEVAL_IPM15B));
        let mut p = STEVAL_IPM15B;
        assert_eq!(board_id(&p), board_id(&STEVAL_IPM15B));
        p.shunt *= 1.01;
        assert_ne!(board_id(&p), board_id(&STEVAL_IPM15B), "other scaling");
        let mut p = STEVAL_IPM15B;
        p.pwm_hz = 10_000;
        assert_ne!(board_id(&p), board_id(&STEVAL_IPM15B), "other period");
    }

    #[test]
    fn a_record_round_trips_and_fits_its_page() {
        let s = STEVAL_IPM15B.drive_settings();
        let mut buf = [0u8; MAX_RECORD];
        let plate = erl_core::design::Nameplate::PAPER;
        let n = encode(&s, Some(&plate), 7, 42, &mut buf).unwrap();
        assert_eq!(n % UNIT, 0);
        assert!(n <= super::super::PAGE);
        let (h, p) = check(&buf[..n]).unwrap();
        assert_eq!((h.seq, h.board, h.version), (7, 42, VERSION));
        assert_eq!(settings(&h, p, 42), Ok((s, Some(plate))));
        assert_eq!(settings(&h, p, 43), Err(Rejected::Board));
        // Any single flipped bit is caught (by the CRC, or before it by the
        // magic or the length).
        for bit in 0..n * 8 {
            let mut b = buf;
            b[bit / 8] ^= 1 << (bit % 8);
            assert!(
                check(&b[..n]).map(|(h, p)| settings(&h, p, 42)).is_err(),
                "bit {bit}"
            );
        }
    }

    /// The payload's bytes for the shipped default settings and the paper's
    /// nameplate: a change of `DriveSettings`' or `Nameplate`'s layout (or
    /// of the defaults) changes them. Then bump
    /// `VERSION` if the layout changed, and update the length and CRC here.
    #[test]
    fn the_payload_layout_is_pinned() {
        let s = crate::profile::STEVAL_IHM023V3.drive_settings();
        let mut buf = [0u8; MAX_PAYLOAD];
        let n = super::super::codec::encode(&s, Some(&Nameplate::PAPER), &mut buf).unwrap();
        let p = &buf[..n];
        assert_eq!(
            (VERSION, p.len(), crc32(p)),
            (8, 437, 0x85E9_B931),
            "the serialized form of DriveSettings or Nameplate changed: bump store::format::VERSION"
        );
    }
}
