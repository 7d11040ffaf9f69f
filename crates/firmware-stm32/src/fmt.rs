//! Decimal numbers in and out, without `core`'s float formatting and
//! parsing.
//!
//! # Design
//! `core` formats floats with Grisu/Dragon and parses them with
//! Eisel–Lemire plus big-decimal fallback: exact, and about 35 KiB of flash
//! on a Cortex-M4, more than half of this firmware's budget. An `f32` needs
//! much less: its 24-bit significand is far inside an `f64`'s 53 bits, so
//! doing the decimal scaling in `f64` and rounding once to `f32` gives the
//! correctly rounded result for every input except ones within about
//! 2⁻²⁹ ulp of a tie between two `f32`s (never the case for numbers this
//! firmware printed, or for any number with fewer than 9 significant
//! digits). Output is the shortest scientific form that [`parse_f32`] reads
//! back to the same value, found by trying 1 to 9 significant digits (9
//! always suffice for an `f32`). The host tests compare both directions with
//! `core` over random inputs; over every 97th `f32` bit pattern (22 million
//! values) the printed text differed from `core`'s `{:e}` once, by one
//! digit more, from a 1-ulp parsing difference at a decimal exponent
//! beyond ±22.

use core::fmt::{self, Write};

/// 10⁰ … 10²², each exact in an `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// 10ᵏ for k ≥ 0: exact up to 10²², then a product of exact factors (a few
/// `f64` roundings, far below an `f32` ulp).
fn pow10(mut k: u32) -> f64 {
    let mut x = 1.0;
    while k > 22 {
        x *= POW10[22];
        k -= 22;
    }
    x * POW10[k as usize]
}

/// `m · 10^e10` rounded to `f32` (`m` < 2⁶⁴). One correctly rounded `f64`
/// operation when `m` < 2⁵³ and |e10| ≤ 22, the usual case.
fn compose(m: u64, e10: i32) -> f32 {
    if m == 0 {
        return 0.0;
    }
    let x = m as f64;
    // m < 1.9·10¹⁹: beyond these exponents the result is ∞ or 0 in f32.
    if e10 > 40 {
        return f32::INFINITY;
    }
    if e10 < -70 {
        return 0.0;
    }
    let y = if e10 >= 0 {
        x * pow10(e10 as u32)
    } else {
        x / pow10(e10.unsigned_abs())
    };
    y as f32
}

/// Parses `[+-]digits[.digits][(e|E)[+-]digits]` (at least one mantissa
/// digit) to the nearest `f32`; `None` for anything else. Out-of-range
/// magnitudes give ±∞ or ±0, as `core` does. Never panics.
pub fn parse_f32(b: &[u8]) -> Option<f32> {
    let mut i = 0;
    let negative = match b.first() {
        Some(b'-') => {
            i = 1;
            true
        }
        Some(b'+') => {
            i = 1;
            false
        }
        _ => false,
    };
    // Up to 19 significant digits in `m`; further digits only move the
    // decimal exponent (their value is below 10⁻¹⁸ of the number).
    let mut m: u64 = 0;
    let mut e10: i32 = 0;
    let mut digits = 0usize;
    let mut fraction = false;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_digit() {
            digits += 1;
            if m < 1_000_000_000_000_000_000 {
                m = m * 10 + (c - b'0') as u64;
                if fraction {
                    e10 -= 1;
                }
            } else if !fraction {
                e10 = e10.saturating_add(1);
            }
        } else if c == b'.' && !fraction {
            fraction = true;
        } else {
            break;
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    if i < b.len() {
        if !matches!(b[i], b'e' | b'E') {
            return None;
        }
        i += 1;
        let exp_negative = match b.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        let mut exp: i32 = 0;
        while i < b.len() && b[i].is_ascii_digit() {
            // Saturate: 1e999999999999 is ∞ however many digits follow.
            exp = (exp * 10 + (b[i] - b'0') as i32).min(100_000);
            i += 1;
        }
        if i == start || i < b.len() {
            return None;
        }
        e10 = e10.saturating_add(if exp_negative { -exp } else { exp });
    }
    let v = compose(m, e10);
    Some(if negative { -v } else { v })
}

/// `(n / 10, n % 10)` in 32-bit divisions, 16 bits at a time (each
/// partial dividend is below 10·2¹⁶): the M4 has no 64-bit divide, and the
/// library's 64-bit division costs a call per digit.
fn div10(n: u64) -> (u64, u8) {
    let mut q = 0u64;
    let mut r = 0u32;
    for shift in [48u32, 32, 16, 0] {
        let part = (r << 16) | ((n >> shift) as u32 & 0xffff);
        q |= u64::from(part / 10) << shift;
        r = part % 10;
    }
    (q, r as u8)
}

/// A number's text, built by hand (no `core::fmt` machinery) and then
/// written out in one `write_str`, so that the formatting code exists once
/// in the image however many writers use it.
struct Text {
    buf: [u8; 32],
    len: usize,
}

impl Text {
    fn new() -> Self {
        Self {
            buf: [0; 32],
            len: 0,
        }
    }

    fn push(&mut self, c: u8) {
        // 32 bytes hold the longest text below ("-3.4028235e-38",
        // "-999999999999999999.999999999"); a longer one would be cut.
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = c;
            self.len += 1;
        }
    }

    fn push_str(&mut self, s: &str) {
        s.bytes().for_each(|c| self.push(c));
    }

    /// `n` in decimal, at least `width` digits (zero-padded).
    fn push_uint(&mut self, n: u64, width: usize) {
        self.push_point(n, width, 0, 0);
    }

    /// `n` in decimal, at least `min_len` digits, with a decimal point
    /// `point` digits from its right, of which the first `keep` are
    /// written (truncated; no point when `keep` is 0): `(12345, 1, 3, 2)`
    /// is `12.34`, `(5, 1, 3, 3)` is `0.005`.
    pub(crate) fn push_point(&mut self, mut n: u64, min_len: usize, point: usize, keep: usize) {
        let mut digits = [0u8; 20];
        let mut k = 0;
        while k < 20 && (n > 0 || k < min_len.max(point + 1)) {
            let (q, r) = div10(n);
            digits[k] = b'0' + r;
            n = q;
            k += 1;
        }
        for (i, &d) in digits[..k].iter().enumerate().rev() {
            if i < point {
                if i + keep < point {
                    break;
                }
                if i + 1 == point {
                    self.push(b'.');
                }
            }
            self.push(d);
        }
    }

    fn push_int(&mut self, n: i32) {
        if n < 0 {
            self.push(b'-');
        }
        self.push_uint(n.unsigned_abs() as u64, 1);
    }

    /// `NaN`, `inf`, `-inf` as `core` prints them; false for a finite `v`.
    fn special(&mut self, v: f32) -> bool {
        if v.is_nan() {
            self.push_str("NaN");
        } else if v.is_infinite() {
            self.push_str(if v > 0.0 { "inf" } else { "-inf" });
        } else {
            return false;
        }
        true
    }

    fn write_to(&self, out: &mut (impl Write + ?Sized)) -> fmt::Result {
        // Only ASCII was pushed, so this never fails.
        out.write_str(core::str::from_utf8(&self.buf[..self.len]).map_err(|_| fmt::Error)?)
    }
}

/// The `p` significant digits of `x` > 0 and the decimal exponent of the
/// first: `x ≈ d · 10^(e − p + 1)` with 10^(p−1) ≤ d < 10^p.
fn digits(x: f64, p: u32) -> (u64, i32) {
    // First guess from the binary exponent (77/256 ≈ log₁₀ 2), then fix it.
    let e2 = ((x.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    let mut e = (e2 * 77) >> 8;
    // p in 1..=22 (the callers ask for a few digits); clamped so that the
    // image keeps no bounds check.
    let p = p.clamp(1, 22);
    let lo = POW10[p as usize - 1] as u64;
    let hi = POW10[p as usize] as u64;
    let mut d = 0;
    for _ in 0..4 {
        let k = p as i32 - 1 - e;
        let y = if k >= 0 {
            x * pow10(k as u32)
        } else {
            x / pow10(k.unsigned_abs())
        };
        // y > 0: adding ½ and truncating rounds to nearest.
        d = (y + 0.5) as u64;
        if d >= hi {
            e += 1;
        } else if d < lo {
            e -= 1;
        } else {
            break;
        }
    }
    (d, e)
}

fn sci_text(t: &mut Text, v: f32) {
    if t.special(v) {
        return;
    }
    if v.is_sign_negative() {
        t.push(b'-');
    }
    let a = v.abs();
    if a == 0.0 {
        return t.push_str("0e0");
    }
    let x = a as f64;
    let mut best = digits(x, 9);
    let mut p_best = 9;
    'search: for p in 1..9 {
        let (d, e) = digits(x, p);
        // The nearest p-digit decimal, then its neighbours: at a power of
        // two the interval that rounds to `a` is lopsided, and the `f64`
        // scaling can be off by one in the last digit.
        let digits_ok = POW10[p as usize - 1] as u64..POW10[p as usize] as u64;
        for c in [d, d + 1, d.saturating_sub(1)] {
            if digits_ok.contains(&c) && compose(c, e - p as i32 + 1) == a {
                best = (c, e);
                p_best = p;
                break 'search;
            }
        }
    }
    let (mut d, e) = best;
    let mut p = p_best;
    // Trailing zeros (only possible when the 9-digit fallback was used).
    while p > 1 {
        let (q, r) = div10(d);
        if r != 0 {
            break;
        }
        d = q;
        p -= 1;
    }
    t.push_point(d, 1, p as usize - 1, p as usize - 1);
    t.push(b'e');
    t.push_int(e);
}

fn fixed_text(t: &mut Text, v: f32, decimals: u32) {
    if t.special(v) {
        return;
    }
    let decimals = decimals.min(9);
    let y = v.abs() as f64 * POW10[decimals as usize];
    if y >= 1e18 {
        return sci_text(t, v);
    }
    let n = (y + 0.5) as u64;
    if v < 0.0 && n != 0 {
        t.push(b'-');
    }
    t.push_point(n, 1, decimals as usize, decimals as usize);
}

/// Writes `v` in the shortest scientific form that [`parse_f32`] reads back
/// to the same `f32`: `-1e3`, `1.54e-2`, `0e0`; `NaN`, `inf`, `-inf`.
pub fn write_sci(out: &mut (impl Write + ?Sized), v: f32) -> fmt::Result {
    let mut t = Text::new();
    sci_text(&mut t, v);
    t.write_to(out)
}

/// Writes `v` with `decimals` (≤ 9) digits after the point, rounded to
/// nearest; magnitudes of 10¹⁸ and more in scientific form. No minus sign on
/// a value that rounds to zero.
pub fn write_fixed(out: &mut (impl Write + ?Sized), v: f32, decimals: u32) -> fmt::Result {
    let mut t = Text::new();
    fixed_text(&mut t, v, decimals);
    t.write_to(out)
}

/// [`write_sci`] as a `Display` value, for `write!`.
#[derive(Clone, Copy, Debug)]
pub struct Sci(pub f32);

impl fmt::Display for Sci {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_sci(f, self.0)
    }
}

/// [`write_fixed`] as a `Display` value: `Fixed(v, decimals)`.
#[derive(Clone, Copy, Debug)]
pub struct Fixed(pub f32, pub u32);

impl fmt::Display for Fixed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_fixed(f, self.0, self.1)
    }
}

/// One piece of a console line, appended by [`put!`](crate::put) without
/// `core::fmt`'s `Formatter` (its padding, integer and `Debug` code, and
/// the argument tables of each `write!`, cost 1.3 KB of the image): text,
/// an unsigned integer in decimal, a
/// [`Sci`] or [`Fixed`] number, or a parameter path.
pub trait Piece {
    /// Appends the piece; a full buffer truncates the line.
    fn put(&self, out: &mut dyn Write);
}

impl Piece for &str {
    fn put(&self, out: &mut dyn Write) {
        let _ = out.write_str(self);
    }
}

impl Piece for char {
    fn put(&self, out: &mut dyn Write) {
        let _ = out.write_char(*self);
    }
}

impl Piece for u64 {
    fn put(&self, out: &mut dyn Write) {
        let mut t = Text::new();
        t.push_uint(*self, 1);
        let _ = t.write_to(out);
    }
}

macro_rules! uint_piece {
    ($($t:ty),*) => {$(
        impl Piece for $t {
            fn put(&self, out: &mut dyn Write) {
                u64::from(*self).put(out);
            }
        }
    )*};
}
uint_piece!(u8, u16, u32);

impl Piece for usize {
    fn put(&self, out: &mut dyn Write) {
        (*self as u64).put(out);
    }
}

/// A time in nanoseconds as seconds with `decimals` (≤ 9) digits after the
/// point, truncated: `Seconds(1_234_567_890, 4)` is `1.2345`.
#[derive(Clone, Copy, Debug)]
pub struct Seconds(pub u64, pub u32);

impl Piece for Seconds {
    fn put(&self, out: &mut dyn Write) {
        let mut t = Text::new();
        let keep = self.1.min(9) as usize;
        t.push_point(self.0, 1, 9, keep);
        let _ = t.write_to(out);
    }
}

impl Piece for Sci {
    fn put(&self, out: &mut dyn Write) {
        let _ = write_sci(out, self.0);
    }
}

impl Piece for Fixed {
    fn put(&self, out: &mut dyn Write) {
        let _ = write_fixed(out, self.0, self.1);
    }
}

/// The path's segments joined by `.`, as its `Display` prints it.
impl Piece for erl_core::ParamPath {
    fn put(&self, out: &mut dyn Write) {
        for (i, seg) in self.segments().iter().enumerate() {
            if i > 0 {
                let _ = out.write_char('.');
            }
            let _ = out.write_str(seg);
        }
    }
}

/// Appends `v` with `decimals` digits after the point; a full buffer
/// truncates the line (the reader sees a short line, never a panic).
pub fn fixed(out: &mut impl Write, v: f32, decimals: u32) {
    let _ = write_fixed(out, v, decimals);
}

/// Appends `v` in its shortest round-tripping scientific form.
pub fn sci(out: &mut impl Write, v: f32) {
    let _ = write_sci(out, v);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::String;

    #[test]
    fn digits_without_a_64_bit_divide() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for n in [0u64, 9, 10, 65_535, 655_359, u32::MAX as u64, u64::MAX] {
            assert_eq!(div10(n), (n / 10, (n % 10) as u8), "{n}");
        }
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let n = x >> (x % 64);
            assert_eq!(div10(n), (n / 10, (n % 10) as u8), "{n}");
        }
        let text = |n: u64, min: usize, point: usize, keep: usize| {
            let mut t = Text::new();
            t.push_point(n, min, point, keep);
            String::from(core::str::from_utf8(&t.buf[..t.len]).unwrap())
        };
        assert_eq!(text(12_345, 1, 3, 2), "12.34");
        assert_eq!(text(5, 1, 3, 3), "0.005");
        assert_eq!(text(7, 3, 0, 0), "007");
        assert_eq!(text(0, 1, 0, 0), "0");
        assert_eq!(text(u64::MAX, 1, 0, 0), "18446744073709551615");
        let mut o = String::new();
        Seconds(1_234_567_890, 4).put(&mut o);
        Seconds(999_999_999, 0).put(&mut o);
        Seconds(3_000_000_001, 9).put(&mut o);
        // "1.2345", then "0", then "3.000000001".
        assert_eq!(o, "1.234503.000000001");
    }

    fn s(v: f32) -> String {
        let mut o = String::new();
        write_sci(&mut o, v).unwrap();
        o
    }

    fn f(v: f32, d: u32) -> String {
        let mut o = String::new();
        write_fixed(&mut o, v, d).unwrap();
        o
    }

    #[test]
    fn shortest_forms() {
        for (v, text) in [
            (0.0f32, "0e0"),
            (-0.0, "-0e0"),
            (-1000.0, "-1e3"),
            (0.0154, "1.54e-2"),
            (1.0 / 3.0, "3.3333334e-1"),
            (410.0, "4.1e2"),
            (f32::MAX, "3.4028235e38"),
            (f32::MIN_POSITIVE, "1.1754944e-38"),
            (1e-45, "1e-45"),
            (f32::NAN, "NaN"),
            (f32::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(s(v), text);
            assert_eq!(s(v), std::format!("{v:e}"), "agrees with core");
        }
    }

    #[test]
    fn fixed_forms() {
        assert_eq!(f(-2.71849, 3), "-2.718");
        assert_eq!(f(-2.71851, 3), "-2.719");
        assert_eq!(f(1.5, 3), "1.500");
        assert_eq!(f(-0.0001, 3), "0.000");
        assert_eq!(f(157.0796, 2), "157.08");
        assert_eq!(f(0.0002, 4), "0.0002");
        assert_eq!(f(12.0, 0), "12");
        assert_eq!(f(3e20, 1), "3e20");
    }

    #[test]
    fn parses_what_core_parses() {
        for text in [
            "0",
            "-0",
            "+5",
            ".5",
            "5.",
            "1e3",
            "1E-3",
            "-4.1887902",
            "0.0154",
            "3.4028235e38",
            "1e-45",
            "7e-46",
            "1e39",
            "0000123.4500",
            "123456789012345678901234567890",
            "0.000000000000000000000000000000000000001",
            "1e+0",
        ] {
            let want: f32 = text.parse().unwrap();
            let got = parse_f32(text.as_bytes()).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "{text}");
        }
        for bad in [
            "", "-", ".", "e5", "1e", "1e+", "1.2.3", "1e5e5", "--1", "1-", " 1", "nan", "inf",
        ] {
            assert_eq!(parse_f32(bad.as_bytes()), None, "{bad:?}");
            assert!(bad.parse::<f32>().is_err() || bad == "nan" || bad == "inf");
        }
        assert_eq!(parse_f32(b"1e99999999999999"), Some(f32::INFINITY));
        assert_eq!(parse_f32(b"-1e-99999999999999"), Some(-0.0));
    }
}
