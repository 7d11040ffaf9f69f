//! `erl-core`: the control step of an induction-motor drive with sliding-mode
//! controllers and Fallaha's exponential reaching law, after Rezgui and
//! Benalla, "High performance controllers for speed and position induction
//! motor drive using new reaching law". Equation numbers "(n)" refer to that
//! paper.
//!
//! Everything the drive computes between one current sample and the next PWM
//! duties lives here, as a `no_std`, allocation-free, `unsafe`-free library
//! that builds for `thumbv7em-none-eabihf` and for the host. The firmware and
//! host-sim run the very same [`Drive::step`](drive::Drive::step).
//!
//! # Layers, bottom up
//! - [`math`]: fast `f32` sin/cos, exp and square root with tested error
//!   bounds (libm's are slow on the Cortex-M4F).
//! - [`transforms`]: amplitude-invariant Clarke, Park and inverses.
//! - [`reaching`]: the reaching laws, constant-rate (9) and the ERL
//!   (11)–(13), with sign or boundary-layer saturation (36), and their
//!   reaching times (10) and (15).
//! - [`motor`]: the controller's motor parameters and derived constants.
//! - [`speed`], [`position`], [`current`]: the sliding-mode controllers
//!   (17)–(25), (37)–(42), (26)–(35); [`control`]: the step shape they and
//!   the PIs share (`output`, then `update` with the realized output).
//! - [`irfoc`]: the rotor-flux current model, slip (5)/(7) and angle (8);
//!   [`adapt`]: the online rotor-resistance estimate that feeds them.
//! - [`observer`]: speed and load torque from the encoder, for f₁ = T_L/J.
//! - [`pi`]: the PI cascade the sliding-mode controllers are compared with.
//! - [`svm`]: space-vector modulation with angle-keeping overmodulation.
//! - [`design`]: every gain from the motor, its nameplate and the board.
//! - [`weakening`]: field weakening on the voltage reserve, and the
//!   torque-current limits of the weakened field.
//! - [`drive`]: modes, the cascade, fault checks; [`fault`]: what can go
//!   wrong; [`time`]: time as an explicit input.
//! - [`hal`]: the hardware traits the firmware and host-sim implement, and
//!   [`hal::control_period`], the body of the current-loop interrupt.
//!
//! # Three tiers
//! Settings in physical units (`…Settings`) are validated by `try_build`,
//! which returns a runtime object or a [`ParamError`] naming the parameter;
//! the runtime object's methods take `&self`, the state and the inputs. The
//! step never validates and never divides by a configuration value.
//!
//! # Features
//! - `serde`: serialize and deserialize the settings.
//! - `sim`: [`Drive::start_magnetized`](drive::Drive::start_magnetized), the
//!   simulation's shortcut to the magnetized steady state with the offsets
//!   taken as zero. The firmware does not enable it.
//!
//! # Notation and units
//! SI units everywhere: A, V, Wb, Ω, H, s, rad, rad/s, N·m, kg·m². "Speed" Ω
//! and "position" θ are mechanical; electrical angles and speeds (θ_s, ω_s,
//! ω) are n_p times larger. Names follow motulator's: `i_s` stator current,
//! `psi_r` rotor flux, `_ref` for references, `_est` for estimates, `t_s` the
//! sample period, `n_p` the pole pairs, `omega` for mechanical speed and
//! `omega_e`/`omega_s` for electrical ones. Errors follow the paper:
//! e_Ω = Ω − Ω* (20), e_θ = θ − θ* (37), current surfaces S = i* − i
//! (26)–(27); every switching sign is chosen so that S·dS/dt < 0.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// `!(x <= limit)` is deliberate throughout: it is true for NaN, so a NaN
// measurement trips the check instead of slipping through it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

#[cfg(test)]
extern crate std;

pub mod adapt;
pub mod commission;
pub mod control;
pub mod current;
pub mod design;
pub mod drive;
pub mod error;
pub mod fault;
pub mod hal;
pub mod irfoc;
pub mod magnetizing;
pub mod math;
pub mod motor;
pub mod observer;
pub mod pi;
pub mod position;
pub mod reaching;
pub mod sensing;
pub mod speed;
pub mod svm;
pub mod time;
pub mod transforms;
pub mod weakening;

pub use drive::{
    CLEAR_QUIET_PERIODS, Command, CommandError, CommissionDone, CommissionStage, ComputationDelay,
    ControlMode, CurrentCtl, CurrentLaw, CurrentSensing, Drive, DriveConfig, DriveSettings,
    InverterCompensation, LoadCompensation, Measurements, Mode, PositionReference, PwmCommand,
    ReconfigureError, ReferenceDerivative, SpeedCtl, SpeedLaw, SpeedReference, SpeedSource,
    Telemetry, VoltageLimit,
};
pub use error::{ParamError, ParamPath};
pub use fault::{Channel, Fault, FaultKind, FaultLimits, PHASE_OPEN_RATIO, Phase, Trip};
pub use time::Instant;
