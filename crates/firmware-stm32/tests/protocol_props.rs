//! Property tests of the UART protocol and the console: the parser never
//! panics, every request round-trips through its printed form, and a line
//! that gets an error reply changes nothing.
//!
//! `PROPTEST_CASES=1000000 cargo test -p firmware-stm32 --release --test protocol_props`
//! runs the million-input campaign of the fault-handling issue.

use erl_core::{Drive, DriveSettings};
use firmware_stm32::console::Console;
use firmware_stm32::fmt;
use firmware_stm32::params::{NameplateField, ParamId};
use firmware_stm32::profile::STEVAL_IHM023V3 as DEFAULT;
use firmware_stm32::protocol::{self, MAX_LINE, ModeArg, OutLine, Request};
use firmware_stm32::store::format::board_id;
use firmware_stm32::store::model::ModelFlash;
use firmware_stm32::store::{SettingsStore, Store};
use proptest::prelude::*;

mod common;

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn request() -> impl Strategy<Value = Request> {
    let param = prop::sample::select(ParamId::ALL.to_vec());
    let mode = prop::sample::select(vec![
        ModeArg::Idle,
        ModeArg::Speed,
        ModeArg::Position,
        ModeArg::Calibrate,
        ModeArg::Commission,
    ]);
    let field = prop::sample::select(NameplateField::ALL.to_vec());
    let finite = prop::num::f32::NORMAL | prop::num::f32::ZERO | prop::num::f32::SUBNORMAL;
    prop_oneof![
        Just(Request::Info),
        Just(Request::Stop),
        Just(Request::FaultStatus),
        Just(Request::FaultClear),
        Just(Request::Load),
        Just(Request::Save),
        Just(Request::Recall),
        Just(Request::Defaults),
        mode.prop_map(Request::Mode),
        finite.prop_map(Request::SpeedRef),
        finite.prop_map(Request::PositionRef),
        param.clone().prop_map(Request::Get),
        (param, finite).prop_map(|(p, v)| Request::Set(p, v)),
        field.clone().prop_map(Request::GetNameplate),
        (field, finite).prop_map(|(f, v)| Request::SetNameplate(f, v)),
        (0u16..=protocol::MAX_TELEMETRY_HZ).prop_map(Request::Telemetry),
    ]
}

/// Lines that look like requests: real words, numbers and junk mixed.
fn near_miss() -> impl Strategy<Value = Vec<u8>> {
    let words = prop::sample::select(common::NEAR_MISS_WORDS.to_vec());
    prop::collection::vec(words, 0..6).prop_map(|w| w.join(" ").into_bytes())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(20_000)))]

    /// Arbitrary bytes: no panic, and a line beyond the limit is refused.
    #[test]
    fn the_parser_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..2 * MAX_LINE)) {
        let r = protocol::parse(&bytes);
        if bytes.len() > MAX_LINE {
            prop_assert_eq!(r, Err(protocol::ProtoError::TooLong));
        }
    }

    #[test]
    fn near_misses_never_panic(line in near_miss()) {
        let _ = protocol::parse(&line);
    }

    /// Every request reads back from its printed form, with or without a
    /// checksum.
    #[test]
    fn requests_round_trip(req in request(), sealed in any::<bool>()) {
        let mut text = OutLine::new();
        use core::fmt::Write;
        write!(text, "{req}").unwrap();
        protocol::seal(&mut text, sealed);
        let line = protocol::parse(text.as_bytes()).unwrap();
        prop_assert_eq!(line.request, req);
        prop_assert_eq!(line.checksummed, sealed);
    }

    /// A line that gets `err …` leaves the settings, the drive's
    /// configuration, its references and its mode as they were.
    #[test]
    fn an_error_reply_changes_nothing(lines in prop::collection::vec(
        prop_oneof![near_miss(), prop::collection::vec(any::<u8>(), 0..40)], 1..8)) {
        let settings: DriveSettings = DEFAULT.drive_settings();
        let mut drive = Drive::new(settings.try_build().unwrap());
        let mut console = Console::new(&DEFAULT, settings);
        let mut out = OutLine::new();
        for line in lines {
            let before = (*console.settings(), *drive.config(), drive.speed_reference(),
                drive.position_reference(), drive.mode(), console.telemetry_hz());
            console.handle_line(&line, &mut drive, &mut out);
            prop_assert!(out.starts_with("ok") || out.starts_with("err"), "{}", out);
            if out.starts_with("err") {
                let after = (*console.settings(), *drive.config(), drive.speed_reference(),
                    drive.position_reference(), drive.mode(), console.telemetry_hz());
                prop_assert_eq!(before, after, "line {:?} -> {}", String::from_utf8_lossy(&line), out);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(5_000)))]

    /// With the settings store: an `err` reply also leaves the flash as it
    /// was (`save`, `load` and `defaults` among the words, the drive
    /// sometimes running), and an `ok` to `save` is what a reboot loads.
    #[test]
    fn with_a_store_an_error_reply_changes_nothing(lines in prop::collection::vec(prop_oneof![
        near_miss(),
        prop::sample::select(vec!["save", "load", "defaults", "m speed", "m calibrate", "x",
            "s speed.k_omega -300", "s motor.r_s 0.5", "s limits.u_dc_min 1000"])
            .prop_map(|l| l.as_bytes().to_vec()),
    ], 1..12)) {
        let settings: DriveSettings = DEFAULT.drive_settings();
        let mut drive = Drive::new(settings.try_build().unwrap());
        let mut console = Console::new(&DEFAULT, settings);
        let mut st = Store::new(ModelFlash::new(3), board_id(&DEFAULT), firmware_stm32::store::Pages::Usable);
        let mut out = OutLine::new();
        for line in lines {
            let before = (*console.settings(), *drive.config(), drive.mode(),
                st.flash().page_mut(0).to_vec(), st.flash().page_mut(1).to_vec());
            console.handle_line_with(&line, &mut drive, Some(&mut st as &mut dyn SettingsStore), &mut out);
            prop_assert!(out.starts_with("ok") || out.starts_with("err"), "{}", out);
            if out.starts_with("err") {
                let after = (*console.settings(), *drive.config(), drive.mode(),
                    st.flash().page_mut(0).to_vec(), st.flash().page_mut(1).to_vec());
                prop_assert_eq!(before, after, "line {:?} -> {}", String::from_utf8_lossy(&line), out);
            } else if out.starts_with("ok saved") {
                prop_assert_eq!(st.load().settings, Some(*console.settings()));
            }
        }
    }
}

/// A finite `f32` from any bit pattern.
fn any_finite() -> impl Strategy<Value = f32> {
    any::<u32>()
        .prop_map(f32::from_bits)
        .prop_filter("finite", |v| v.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(20_000)))]

    /// The firmware's own number printer and parser (used instead of
    /// `core`'s, for flash) round-trip every finite `f32` and read what
    /// `core` prints exactly.
    #[test]
    fn numbers_round_trip(v in any_finite()) {
        let mut mine = String::new();
        fmt::write_sci(&mut mine, v).unwrap();
        prop_assert_eq!(fmt::parse_f32(mine.as_bytes()).map(f32::to_bits), Some(v.to_bits()), "{}", mine);
        let core_sci = format!("{v:e}");
        prop_assert_eq!(fmt::parse_f32(core_sci.as_bytes()).map(f32::to_bits), Some(v.to_bits()), "{}", core_sci);
        let core_plain = format!("{v}");
        prop_assert_eq!(fmt::parse_f32(core_plain.as_bytes()).map(f32::to_bits), Some(v.to_bits()), "{}", core_plain);
        // Shortest: never more than one digit longer than core's
        // shortest-digit form, and most often the same text.
        prop_assert!(mine.len() <= core_sci.len() + 1, "{} vs {}", mine, core_sci);
    }

    /// Arbitrary decimal text parses like `core` parses it: the same `f32`,
    /// or (only near a tie between two `f32`s) its neighbour.
    #[test]
    fn decimals_parse_like_core(
        neg in any::<bool>(),
        int in "[0-9]{1,12}",
        frac in "[0-9]{0,12}",
        exp in prop::option::of(-60i32..60),
    ) {
        let mut text = String::new();
        if neg { text.push('-'); }
        text.push_str(&int);
        if !frac.is_empty() { text.push('.'); text.push_str(&frac); }
        if let Some(e) = exp { text.push_str(&format!("e{e}")); }
        let want: f32 = text.parse().unwrap();
        let got = fmt::parse_f32(text.as_bytes()).unwrap();
        let ulps = (got.to_bits() as i64 - want.to_bits() as i64).abs();
        prop_assert!(ulps <= 1, "{}: {} vs core {}", text, got, want);
    }

    /// Fixed-point output is within half a unit of the last digit.
    #[test]
    fn fixed_point_is_rounded(v in -1e9f32..1e9, d in 0u32..7) {
        let mut text = String::new();
        fmt::write_fixed(&mut text, v, d).unwrap();
        let back: f64 = text.parse().unwrap();
        let half = 0.5 * 10f64.powi(-(d as i32));
        // (plus the f64 error of reading `text` back)
        prop_assert!((back - v as f64).abs() <= half + 1e-15 * (v as f64).abs(), "{} -> {}", v, text);
        let dot = text.find('.');
        prop_assert_eq!(dot.map_or(0, |i| text.len() - i - 1), d as usize, "{}", text);
    }
}
