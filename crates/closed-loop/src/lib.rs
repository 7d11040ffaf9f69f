//! The closed loop without std: erl-core's `Drive` against im-plant through
//! the same hardware traits the firmware implements.
//!
//! host-sim runs [`run::run`] on the PC; the processor-in-the-loop image
//! (crate `pil-image`, built for `thumbv7em-none-eabihf`) runs it, unchanged,
//! on QEMU's emulated Cortex-M4F (`mps2-an386`), reading its [`case::Case`]
//! and writing its rows and per-step instruction counts over semihosting.
//! `cargo xtask pil` builds and runs it and compares it with host-sim.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod board;
pub mod case;
pub mod faulty;
pub mod row;
pub mod run;

pub use board::HostBoard;
pub use case::Case;
pub use row::{COLUMNS, Row};
