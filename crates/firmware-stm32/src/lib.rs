//! firmware-stm32: erl-core's `Drive` on a NUCLEO-G474RE with an inverter
//! on ST's motor-control connector.
//!
//! The logic of the firmware builds for the host too, so `cargo test`
//! covers it:
//! - [`protocol`]: the UART line protocol, `no_std` and allocation-free;
//! - [`params`]: the parameters a user can get and set, by name;
//! - [`profile`]: a board's scaling, limits and pin map as data, and the
//!   motor-versus-board check;
//! - [`bridge`]: the bridge's safe state (every exception handler's first
//!   act), the bootstrap pre-charge before each switching run, and the
//!   crash record reported on the next boot;
//! - [`inrush`]: the inrush limiter and the bus check that gates a start;
//! - [`console`]: requests applied to the drive, replies, fault reports,
//!   telemetry;
//! - [`commission`]: the commissioning sequence between the console and a
//!   periodic context, with the drive's lock held only for its short part;
//! - [`stream`]: the binary telemetry stream (postcard records, CRC-16,
//!   COBS frames) and the receiver that separates it from the text lines;
//! - [`store`]: the settings in two alternating flash slots (record format,
//!   CRC, the power-cut-safe save and the boot load).
//!
//! The board support (`hardware`, clocks, TIM1, the ADCs, the encoder timer,
//! the UART, the watchdog) is compiled only for the target
//! (`target_os = "none"`); the RTIC application is `src/main.rs`.
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(not(target_os = "none"), forbid(unsafe_code))]

#[cfg(test)]
extern crate std;

/// Appends pieces ([`fmt::Piece`]) to a line: `put!(out, "err ", reason)`.
/// `write!` would do the same through `core::fmt`'s `Formatter`, which the
/// image then links (docs/firmware.md, "Image budget").
#[macro_export]
macro_rules! put {
    ($out:expr $(, $piece:expr)* $(,)?) => {{
        let out: &mut dyn core::fmt::Write = $out;
        $( $crate::fmt::Piece::put(&$piece, out); )*
    }};
}

pub mod bridge;
pub mod commission;
pub mod console;
pub mod fmt;
pub mod inrush;
pub mod params;
pub mod profile;
pub mod protocol;
pub mod store;
pub mod stream;

#[cfg(target_os = "none")]
pub mod hardware;
