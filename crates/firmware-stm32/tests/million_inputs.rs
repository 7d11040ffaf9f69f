//! A million generated lines through the console: random bytes,
//! near-miss requests built from the protocol's own words, and valid
//! requests with one byte flipped, inserted or deleted. None may panic;
//! every reply is `ok…` or `err…`; an `err` reply leaves the parameter set,
//! the drive's configuration, its references, its mode and the telemetry
//! rate exactly as they were. Deterministic (a fixed seed), so a failure
//! reproduces.

use erl_core::Drive;
use firmware_stm32::console::Console;
use firmware_stm32::params::ParamId;
use firmware_stm32::profile::STEVAL_IHM023V3 as DEFAULT;
use firmware_stm32::protocol::{MAX_LINE, OutLine};

mod common;

/// xorshift64*: small, fast, and enough to spread the inputs.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn line(g: &mut Gen) -> Vec<u8> {
    match g.below(4) {
        // Random bytes, sometimes past the limit.
        0 => (0..g.below(MAX_LINE + 24))
            .map(|_| g.next() as u8)
            .collect(),
        // Words of the protocol, parameter names and numbers, in any order.
        1 => {
            let mut s = String::new();
            for k in 0..g.below(6) {
                if k > 0 {
                    s.push(' ');
                }
                if g.below(3) == 0 {
                    s.push_str(ParamId::ALL[g.below(ParamId::ALL.len())].name());
                } else {
                    s.push_str(common::NEAR_MISS_WORDS[g.below(common::NEAR_MISS_WORDS.len())]);
                }
            }
            s.into_bytes()
        }
        // A valid request with one byte changed, inserted or deleted.
        _ => {
            let p = ParamId::ALL[g.below(ParamId::ALL.len())];
            let v = (g.next() as i64 % 2000) as f32 * 0.37;
            let base = match g.below(5) {
                0 => format!("s {} {v}", p.name()),
                1 => format!("g {}", p.name()),
                2 => format!("r s {v}"),
                3 => format!("r p {v}"),
                _ => format!("t {}", g.below(150)),
            };
            let mut b = base.into_bytes();
            let at = g.below(b.len() + 1);
            match g.below(3) {
                0 if at < b.len() => b[at] = g.next() as u8,
                1 => b.insert(at, g.next() as u8),
                _ if at < b.len() => {
                    b.remove(at);
                }
                _ => {}
            }
            b
        }
    }
}

#[test]
fn a_million_generated_lines_never_panic_and_errors_change_nothing() {
    let settings = DEFAULT.drive_settings();
    let mut drive = Drive::new(settings.try_build().unwrap());
    let mut console = Console::new(&DEFAULT, settings);
    let mut out = OutLine::new();
    let mut g = Gen(0x9e37_79b9_7f4a_7c15);
    let (mut oks, mut errs) = (0u32, 0u32);
    for n in 0..1_000_000u32 {
        let l = line(&mut g);
        let before = (
            *console.settings(),
            *drive.config(),
            drive.speed_reference(),
            drive.position_reference(),
            drive.mode(),
            console.telemetry_hz(),
        );
        console.handle_line(&l, &mut drive, &mut out);
        if out.starts_with("err") {
            errs += 1;
            let after = (
                *console.settings(),
                *drive.config(),
                drive.speed_reference(),
                drive.position_reference(),
                drive.mode(),
                console.telemetry_hz(),
            );
            assert_eq!(
                before,
                after,
                "line {n} {:?} -> {out}",
                String::from_utf8_lossy(&l)
            );
        } else {
            assert!(out.starts_with("ok"), "line {n}: reply {out}");
            oks += 1;
        }
    }
    eprintln!("{oks} ok, {errs} err");
    // The generator reaches both sides: not a million trivial refusals.
    assert!(oks > 50_000 && errs > 300_000, "{oks} ok, {errs} err");
}
