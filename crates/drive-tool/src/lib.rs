//! `erl-drive`, the host tool for the drive: the protocol client, the
//! binary stream's receiver, recordings and the live dashboard, as a
//! library so that tests drive it against the virtual board.
//!
//! - [`client`]: checksummed requests and their replies, retries, timeouts;
//! - [`feed`]: samples from the binary stream or the text telemetry;
//!   [`feed::record`];
//! - [`csv`]: recordings in host-sim's column names, and its figure;
//! - [`watch`]: the terminal dashboard;
//! - [`commission`]: commissioning through the board, followed to its end;
//! - [`commands`]: the CLI's commands over a [`client::Client`].
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod client;
pub mod commands;
pub mod commission;
pub mod csv;
pub mod feed;
pub mod watch;
