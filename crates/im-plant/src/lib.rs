//! `im-plant`: the induction machine, inverter and sensors that the drive is
//! closed around, in `f64`, `no_std` with libm so that it also runs on the
//! emulated Cortex-M4F of the processor-in-the-loop test.
//!
//! # Layers
//! - [`machine`]: the T-model in the stationary αβ frame with flux states,
//!   torque (2), exact conversions to and from the Γ and inverse-Γ forms;
//!   [`saturation`]: the optional main-flux saturation curve.
//! - [`plant`]: the machine with its shaft (3), load, DC link and a running
//!   energy account, integrated by RK4 over segments of known excitation;
//!   parameters can change between steps with no jump in the states.
//! - [`inverter`]: averaged and switching-level center-aligned PWM with
//!   analytic switching instants, dead time and device drops.
//! - [`sensors`]: phase-current and DC-bus ADC channels, the incremental
//!   encoder with index; [`rng`]: the seeded noise source.
//! - [`steady_state`]: the equivalent circuit, for validation.
//!
//! # Conventions
//! SI units, amplitude-invariant Clarke transform (|x_αβ| is the phase peak,
//! powers carry 3/2), phase sequence a-b-c is positive rotation, mechanical
//! speed Ω and position θ (unwrapped), electrical speed ω = n_p Ω. The load
//! torque is positive against motoring.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// `!(x > 0.0)` is deliberate: it is true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

#[cfg(feature = "std")]
extern crate std;

pub mod error;
pub mod inverter;
pub mod machine;
pub mod plant;
pub mod rng;
pub mod saturation;
pub mod sensors;
pub mod steady_state;

pub use error::{PlantParamError, PlantParamPath};
pub use inverter::{Inverter, InverterModel, InverterParams};
pub use machine::{GammaParams, InverseGammaParams, Machine, MachineParams};
pub use plant::{DcLink, Excitation, LoadTorque, Mechanics, MechanicsParams, Plant, PlantParams};
pub use rng::Rng;
pub use saturation::Saturation;
pub use sensors::{AdcCode, BusSensorParams, CurrentSensorParams, EncoderParams};
