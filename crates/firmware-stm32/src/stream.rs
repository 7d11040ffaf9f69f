//! The binary telemetry stream: one [`Record`] per control period (or every
//! n-th), postcard-encoded, CRC-protected and COBS-framed, beside the text
//! lines on the same UART.
//!
//! # Frame layout
//! ```text
//! 0x00 | COBS( tag | postcard(Record) | CRC-16 (little-endian) ) | 0x00
//! ```
//! - `tag` is [`TAG_RECORD`] (one byte; other values are reserved).
//! - The CRC is CRC-16/IBM-3740 (a.k.a. CCITT-FALSE: polynomial 0x1021,
//!   initial value 0xFFFF, no reflection, no final XOR) over `tag` and the
//!   postcard bytes.
//! - COBS (Cheshire & Baker's consistent-overhead byte stuffing) removes
//!   every zero byte, so a zero only ever delimits a frame. Each frame is
//!   opened *and* closed by a zero: a text line never contains one, so a
//!   receiver tells frames from text lines byte by byte ([`Demux`]), and a
//!   lost or corrupted byte costs at most the frame it is in (and, if it
//!   was a delimiter, the next one).
//!
//! Everything here is `no_std` and allocation-free: the firmware encodes
//! with it, the host tool decodes with it.

use serde::{Deserialize, Serialize};

/// The tag of a [`Record`] frame.
pub const TAG_RECORD: u8 = 0x01;

/// The longest encoded record (tag, postcard bytes with the varint of `k`
/// at its longest, CRC), before COBS.
pub const MAX_PAYLOAD: usize = 1 + 5 + 1 + 1 + 16 * 4 + 2;

/// The longest frame on the wire: COBS adds one byte per 254 (one here),
/// plus the two delimiters.
pub const MAX_FRAME: usize = MAX_PAYLOAD + 1 + 2;

/// One control period, as the stream carries it (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Control periods since boot; the record's time is `k · t_s` (the
    /// reply to the `b` request gives t_s). Consecutive records differ by
    /// the decimation exactly: a gap is a lost frame.
    pub k: u32,
    /// The drive's mode code (erl-core's `Mode::code`).
    pub mode: u8,
    /// The rotor-resistance adaptation's gate (erl-core's `MrasGate` code:
    /// 0 adapting, else why R̂_r is frozen).
    pub r_r_gate: u8,
    /// Ω used by the controllers (rad/s).
    pub omega: f32,
    /// Ω* (rad/s).
    pub omega_ref: f32,
    /// θ, mechanical, unwrapped (rad).
    pub theta: f32,
    /// θ* (rad).
    pub theta_ref: f32,
    /// i_sd (A).
    pub i_sd: f32,
    /// i_sq (A).
    pub i_sq: f32,
    /// i_sd* (A).
    pub i_sd_ref: f32,
    /// i_sq* (A).
    pub i_sq_ref: f32,
    /// Phase current a, offsets removed (A).
    pub i_a: f32,
    /// Phase current b (A); i_c = −i_a − i_b.
    pub i_b: f32,
    /// Realized u_sd (V).
    pub u_sd: f32,
    /// Realized u_sq (V).
    pub u_sq: f32,
    /// ψ̂_rd (Wb).
    pub psi_rd_est: f32,
    /// DC bus (V).
    pub u_dc: f32,
    /// T̂_L, the observer's load torque (N·m).
    pub t_l_est: f32,
    /// R̂_r, the rotor-resistance estimate (Ω).
    pub r_r_est: f32,
}

impl Record {
    /// The record of period `k` from the drive's telemetry.
    pub fn from_telemetry(k: u32, t: &erl_core::Telemetry) -> Self {
        Self {
            k,
            mode: t.mode,
            r_r_gate: t.r_r_gate,
            omega: t.omega,
            omega_ref: t.omega_ref,
            theta: t.theta,
            theta_ref: t.theta_ref,
            i_sd: t.i_dq.d,
            i_sq: t.i_dq.q,
            i_sd_ref: t.i_dq_ref.d,
            i_sq_ref: t.i_dq_ref.q,
            i_a: t.i_abc[0],
            i_b: t.i_abc[1],
            u_sd: t.u_dq.d,
            u_sq: t.u_dq.q,
            psi_rd_est: t.psi_rd_est,
            u_dc: t.u_dc,
            t_l_est: t.t_l_est,
            r_r_est: t.r_r_est,
        }
    }
}

/// The CRC of each 4-bit value in the top nibble: 32 B of flash, where a
/// byte-wide table would take 512 B of the image's budget, for two lookups
/// per byte instead of one (the stream runs in a task, not the interrupt).
const fn crc_nibbles() -> [u16; 16] {
    let mut table = [0u16; 16];
    let mut i = 0;
    while i < 16 {
        let mut c = (i as u16) << 12;
        let mut bit = 0;
        while bit < 4 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ 0x1021
            } else {
                c << 1
            };
            bit += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

static CRC_NIBBLES: [u16; 16] = crc_nibbles();

/// CRC-16/IBM-3740 of `bytes` (check value of `"123456789"`: 0x29B1).
pub fn crc16(bytes: &[u8]) -> u16 {
    let step =
        |c: u16, nibble: u8| (c << 4) ^ CRC_NIBBLES[usize::from((c >> 12) as u8 ^ nibble) & 0xF];
    bytes
        .iter()
        .fold(0xFFFF, |c, &b| step(step(c, b >> 4), b & 0xF))
}

/// COBS-encodes `src` into `dst`; the encoded length, or `None` if `dst` is
/// too short (it needs `src.len() + src.len() / 254 + 1` bytes).
pub fn cobs_encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let mut code_at = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    *dst.get_mut(code_at)? = 0;
    for &b in src {
        if b == 0 {
            *dst.get_mut(code_at)? = code;
            code_at = out;
            *dst.get_mut(code_at)? = 0;
            out += 1;
            code = 1;
        } else {
            *dst.get_mut(out)? = b;
            out += 1;
            code += 1;
            if code == 0xFF {
                *dst.get_mut(code_at)? = code;
                code_at = out;
                *dst.get_mut(code_at)? = 0;
                out += 1;
                code = 1;
            }
        }
    }
    *dst.get_mut(code_at)? = code;
    Some(out)
}

/// Decodes COBS `buf` in place; the decoded length, or `None` if it is not
/// valid COBS (a zero byte, or a code that runs past the end).
pub fn cobs_decode_in_place(buf: &mut [u8]) -> Option<usize> {
    let mut read = 0;
    let mut write = 0;
    while read < buf.len() {
        let code = usize::from(buf[read]);
        if code == 0 || read + code > buf.len() {
            return None;
        }
        read += 1;
        for _ in 1..code {
            let b = buf[read];
            if b == 0 {
                return None;
            }
            buf[write] = b;
            write += 1;
            read += 1;
        }
        if code != 0xFF && read != buf.len() {
            buf[write] = 0;
            write += 1;
        }
    }
    Some(write)
}

/// Why a frame was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// Longer than [`MAX_FRAME`].
    TooLong,
    /// Not valid COBS.
    Cobs,
    /// Too short to hold a tag and a CRC.
    Short,
    /// The CRC does not match.
    Crc,
    /// An unknown tag.
    Tag,
    /// The CRC matched but the bytes are not a record (postcard).
    Decode,
}

/// Writes the frame of `rec` (both delimiters included) into `out`; the
/// frame's length, at most [`MAX_FRAME`].
pub fn encode(rec: &Record, out: &mut [u8; MAX_FRAME]) -> usize {
    let mut payload = [0u8; MAX_PAYLOAD];
    payload[0] = TAG_RECORD;
    // A record always fits MAX_PAYLOAD (its size is bounded by its fields);
    // if it ever did not, no frame is sent: never a wrong one.
    let n = match postcard::to_slice(rec, &mut payload[1..MAX_PAYLOAD - 2]) {
        Ok(used) => used.len(),
        Err(_) => return 0,
    };
    let crc = crc16(&payload[..1 + n]);
    payload[1 + n..3 + n].copy_from_slice(&crc.to_le_bytes());
    out[0] = 0;
    match cobs_encode(&payload[..3 + n], &mut out[1..MAX_FRAME - 1]) {
        Some(m) => {
            out[1 + m] = 0;
            m + 2
        }
        None => 0,
    }
}

/// Checks and decodes the COBS body of one frame (without delimiters),
/// in place.
pub fn decode_frame(body: &mut [u8]) -> Result<Record, FrameError> {
    let n = cobs_decode_in_place(body).ok_or(FrameError::Cobs)?;
    if n < 3 {
        return Err(FrameError::Short);
    }
    let (data, crc) = body[..n].split_at(n - 2);
    if crc16(data) != u16::from_le_bytes([crc[0], crc[1]]) {
        return Err(FrameError::Crc);
    }
    if data[0] != TAG_RECORD {
        return Err(FrameError::Tag);
    }
    postcard::from_bytes(&data[1..]).map_err(|_| FrameError::Decode)
}

/// What [`Demux::push`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Item<'a> {
    /// A text line, without its terminator.
    Line(&'a [u8]),
    /// A checked record.
    Record(Record),
    /// A frame that failed its checks (dropped; the stream goes on).
    BadFrame(FrameError),
}

/// Separates text lines and frames in one byte stream.
///
/// A zero byte opens a frame; the next zero closes it. An empty frame
/// (two zeros in a row) is the gap between two frames, so the receiver
/// stays in step whichever zero it started on. Outside a frame, bytes
/// collect into a line up to `\n` (a `\r` is dropped).
pub struct Demux {
    buf: [u8; 256],
    len: usize,
    in_frame: bool,
    overflow: bool,
}

impl Default for Demux {
    fn default() -> Self {
        Self::new()
    }
}

impl Demux {
    /// An empty demultiplexer, outside any frame.
    pub const fn new() -> Self {
        Self {
            buf: [0; 256],
            len: 0,
            in_frame: false,
            overflow: false,
        }
    }

    /// Feeds one byte; what it completed, if anything.
    pub fn push(&mut self, b: u8) -> Option<Item<'_>> {
        if self.in_frame {
            if b == 0 {
                if self.len == 0 && !self.overflow {
                    // Two zeros: this one opens the next frame.
                    return None;
                }
                self.in_frame = false;
                let n = core::mem::replace(&mut self.len, 0);
                if core::mem::replace(&mut self.overflow, false) || n > MAX_FRAME - 2 {
                    return Some(Item::BadFrame(FrameError::TooLong));
                }
                return Some(match decode_frame(&mut self.buf[..n]) {
                    Ok(r) => Item::Record(r),
                    Err(e) => Item::BadFrame(e),
                });
            }
            self.put(b);
            return None;
        }
        match b {
            0 => {
                // A frame starts; a partial line before it is dropped.
                self.in_frame = true;
                self.len = 0;
                self.overflow = false;
                None
            }
            b'\n' => {
                let n = core::mem::replace(&mut self.len, 0);
                if core::mem::replace(&mut self.overflow, false) {
                    return None;
                }
                Some(Item::Line(&self.buf[..n]))
            }
            b'\r' => None,
            _ => {
                self.put(b);
                None
            }
        }
    }

    fn put(&mut self, b: u8) {
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = b;
                self.len += 1;
            }
            None => self.overflow = true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    fn record(k: u32) -> Record {
        Record {
            k,
            mode: 3,
            r_r_gate: 5,
            omega: 100.25,
            omega_ref: 100.0,
            theta: -1.5,
            theta_ref: 0.0,
            i_sd: 4.1,
            i_sq: -2.0,
            i_sd_ref: 4.0,
            i_sq_ref: 0.0,
            i_a: 1.0,
            i_b: -0.5,
            u_sd: 20.0,
            u_sq: 150.0,
            psi_rd_est: 1.2,
            u_dc: 300.0,
            t_l_est: 0.0,
            r_r_est: 1.84,
        }
    }

    fn frame(rec: &Record) -> Vec<u8> {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(rec, &mut out);
        out[..n].to_vec()
    }

    fn demux_all(bytes: &[u8]) -> (Vec<Record>, Vec<Vec<u8>>, usize) {
        let mut d = Demux::new();
        let (mut recs, mut lines, mut bad) = (Vec::new(), Vec::new(), 0);
        for &b in bytes {
            match d.push(b) {
                Some(Item::Record(r)) => recs.push(r),
                Some(Item::Line(l)) => lines.push(l.to_vec()),
                Some(Item::BadFrame(_)) => bad += 1,
                None => {}
            }
        }
        (recs, lines, bad)
    }

    #[test]
    fn crc_has_its_check_value() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
        assert_eq!(crc16(b""), 0xFFFF);
    }

    #[test]
    fn cobs_round_trips_and_removes_zeros() {
        let cases: [&[u8]; 6] = [
            &[],
            &[0],
            &[0, 0],
            &[1, 2, 0, 3],
            &[0x11; 300],
            &[0x11, 0, 0x22, 0, 0],
        ];
        for src in cases {
            let mut enc = [0u8; 400];
            let n = cobs_encode(src, &mut enc).unwrap();
            assert!(!enc[..n].contains(&0), "{src:?}");
            assert!(n <= src.len() + src.len() / 254 + 1);
            let mut buf = enc[..n].to_vec();
            let m = cobs_decode_in_place(&mut buf).unwrap();
            assert_eq!(&buf[..m], src);
        }
        assert_eq!(cobs_decode_in_place(&mut [3, 1]), None, "runs past the end");
        assert_eq!(cobs_decode_in_place(&mut [2, 0]), None, "a zero inside");
        assert_eq!(cobs_encode(&[1, 2, 3], &mut [0u8; 3]), None, "too short");
    }

    #[test]
    fn a_record_frame_round_trips_within_its_bound() {
        for k in [0, 1, 127, 128, 1 << 20, u32::MAX] {
            let f = frame(&record(k));
            assert!(f.len() <= MAX_FRAME, "{}", f.len());
            assert_eq!(f[0], 0);
            assert_eq!(*f.last().unwrap(), 0);
            assert!(!f[1..f.len() - 1].contains(&0));
            let mut body = f[1..f.len() - 1].to_vec();
            assert_eq!(decode_frame(&mut body), Ok(record(k)));
        }
        assert_eq!(
            frame(&record(u32::MAX)).len(),
            MAX_FRAME,
            "the bound is tight"
        );
    }

    #[test]
    fn every_single_bit_flip_is_rejected_and_the_stream_goes_on() {
        let good = frame(&record(1000));
        let body_len = good.len() - 2;
        for byte in 1..=body_len {
            for bit in 0..8 {
                let mut bytes = frame(&record(999));
                let mut hit = good.clone();
                hit[byte] ^= 1 << bit;
                bytes.extend_from_slice(&hit);
                bytes.extend_from_slice(&frame(&record(1001)));
                let (recs, _, bad) = demux_all(&bytes);
                // A flip may turn a byte into a zero: the frame splits in
                // two bad frames, never into a wrong record.
                assert!(bad >= 1, "byte {byte} bit {bit}");
                assert_eq!(
                    recs.iter().map(|r| r.k).collect::<Vec<_>>(),
                    [999, 1001],
                    "byte {byte} bit {bit}"
                );
                assert!(recs.iter().all(|r| *r == record(r.k)));
            }
        }
    }

    #[test]
    fn truncated_frames_are_rejected_and_the_stream_goes_on() {
        let good = frame(&record(7));
        for cut in 1..good.len() - 1 {
            let mut bytes = frame(&record(6));
            // The frame loses its tail, including the closing zero: the
            // next frame's opening zero closes it.
            bytes.extend_from_slice(&good[..cut]);
            bytes.extend_from_slice(&frame(&record(8)));
            bytes.extend_from_slice(&frame(&record(9)));
            let (recs, _, bad) = demux_all(&bytes);
            let ks: Vec<u32> = recs.iter().map(|r| r.k).collect();
            assert!(bad >= 1 || cut == 1, "cut {cut}");
            // Losing the closing zero costs the next frame at most.
            assert!(
                ks.starts_with(&[6]) && ks.ends_with(&[9]),
                "cut {cut}: {ks:?}"
            );
            assert!(!ks.contains(&7), "cut {cut}");
            assert!(recs.iter().all(|r| *r == record(r.k)));
        }
    }

    #[test]
    fn text_lines_and_frames_interleave() {
        let mut bytes = b"ok 2e-4 *12\r\n".to_vec();
        bytes.extend_from_slice(&frame(&record(1)));
        bytes.extend_from_slice(b"fault DcOvervoltage\r\n");
        bytes.extend_from_slice(&frame(&record(2)));
        bytes.extend_from_slice(&[0x55; 300]); // an overlong garbage line
        bytes.extend_from_slice(b"\nok\r\n");
        let (recs, lines, bad) = demux_all(&bytes);
        assert_eq!(recs.len(), 2);
        assert_eq!(bad, 0);
        assert_eq!(
            lines,
            [
                b"ok 2e-4 *12".to_vec(),
                b"fault DcOvervoltage".to_vec(),
                b"ok".to_vec()
            ]
        );
        // An overlong frame is dropped as such.
        let mut long = std::vec![0u8];
        long.extend_from_slice(&[7u8; 400]);
        long.push(0);
        long.extend_from_slice(&frame(&record(3)));
        let (recs, _, bad) = demux_all(&long);
        assert_eq!((recs.len(), bad), (1, 1));
    }
}
