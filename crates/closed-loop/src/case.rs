//! A closed-loop run as plain data: everything host-sim resolves from a
//! scenario file, in a form that needs no std and travels to the emulated
//! target as postcard bytes.
//!
//! # Design
//! host-sim reads, merges and validates the TOML; what comes out is a
//! [`Case`]: the drive's settings, the plant's parameters in their initial
//! state, the sensors, the reference and load profiles, and the parameter
//! events already resolved to the full machine and mechanics that apply from
//! each instant. The loop in [`crate::run`] needs nothing else, so host-sim
//! and the PIL image run the same code on the same data.

use erl_core::{ControlMode, DriveSettings, ParamError};
use im_plant::PlantParamError;
use im_plant::inverter::InverterParams;
use im_plant::machine::MachineParams;
use im_plant::plant::{MechanicsParams, PlantParams};
use im_plant::sensors::{BusSensorParams, CurrentSensorParams, EdgeRinging, EncoderParams};
use serde::{Deserialize, Serialize};

pub use crate::board::Sampling;

/// Most steps in a reference or load profile of a [`Case`] with fixed
/// capacity (the PIL image's).
pub const MAX_STEPS: usize = 32;
/// Most parameter events of a [`Case`] with fixed capacity.
pub const MAX_EVENTS: usize = 16;

/// The profile of a case with fixed capacity.
pub type Steps = heapless::Vec<Step, MAX_STEPS>;
/// The events of a case with fixed capacity.
pub type Events = heapless::Vec<Event, MAX_EVENTS>;
/// The largest encoded case (bytes).
pub const MAX_ENCODED: usize = 8192;

/// A piecewise-constant profile: `value` from `at` (s) on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Start (s).
    pub at: f64,
    /// Value (rad/s, rad or N·m).
    pub value: f64,
}

/// What changes in the plant at an instant, already resolved.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// When (s).
    pub at: f64,
    /// The machine from then on.
    pub machine: MachineParams,
    /// The free mechanics from then on, if they change.
    pub mechanics: Option<MechanicsParams>,
    /// The bus voltage from then on (V), if it changes: a stiff bus jumps to
    /// it, a capacitor's source changes to it.
    pub u_dc: Option<f64>,
}

/// How the run starts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Start {
    /// The plant magnetized to `psi_r0` (Wb), the drive running already.
    Magnetized {
        /// Rotor flux (Wb).
        psi_r0: f64,
    },
    /// At rest, unmagnetized: the drive calibrates and magnetizes first.
    Rest,
}

/// One closed-loop run.
///
/// The profiles and events are any slice-like storage: the PIL image holds
/// them in fixed-capacity [`heapless::Vec`]s (the default parameters), the
/// host in `std` vectors of any length. Both encode to the same postcard
/// bytes (a length, then the elements).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case<S = Steps, E = Events> {
    /// Control period (s).
    pub t_s: f64,
    /// Periods to run.
    pub periods: u32,
    /// The drive.
    pub drive: DriveSettings,
    /// Speed or position control; the reference is of that kind.
    pub mode: ControlMode,
    /// The start.
    pub start: Start,
    /// The plant in its initial state (the load's `t0` is set by `load`).
    pub plant: PlantParams,
    /// The inverter.
    pub inverter: InverterParams,
    /// Current channels a, b, c.
    pub current_sensors: [CurrentSensorParams; 3],
    /// The low-side shunts' ringing after their switch turns on (the
    /// board's T_noise + T_rise), applied to a sampled phase whose low side
    /// conducted for less than `settle` before the sample; `None`: clean
    /// readings.
    pub shunt_ringing: Option<EdgeRinging>,
    /// The bus channel.
    pub bus_sensor: BusSensorParams,
    /// The encoder.
    pub encoder: EncoderParams,
    /// How the drive samples the plant.
    pub sampling: Sampling,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Reference (rad/s or rad).
    pub reference: S,
    /// Load torque t0 (N·m).
    pub load: S,
    /// Plant changes, in time order.
    pub events: E,
}

/// Why a case cannot run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CaseError {
    /// The bytes are not a case (postcard).
    Decode,
    /// The case does not fit [`MAX_ENCODED`] bytes.
    Encode,
    /// A profile or the event list is longer than a fixed-capacity case
    /// holds.
    Capacity {
        /// `reference`, `load` or `events`.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The capacity.
        max: usize,
    },
    /// The plant rejected a parameter set (initial, from event `event`, or
    /// a load step).
    Plant {
        /// The index of the event in time order, `None` for the initial
        /// parameters or a load step.
        event: Option<usize>,
        /// The refused parameter.
        error: PlantParamError,
    },
    /// The drive's settings do not build.
    Drive(ParamError),
    /// The drive refused the start command.
    Start,
}

impl CaseError {
    pub(crate) fn plant(error: PlantParamError) -> Self {
        Self::Plant { event: None, error }
    }
}

impl core::fmt::Display for CaseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Decode => f.write_str("the bytes are not a case"),
            Self::Encode => write!(f, "the case does not fit {MAX_ENCODED} bytes"),
            Self::Capacity { what, len, max } => {
                write!(f, "{what}: {len} entries, this target holds at most {max}")
            }
            Self::Plant {
                event: Some(k),
                error,
            } => write!(f, "event {k}: {error}"),
            Self::Plant { event: None, error } => write!(f, "{error}"),
            Self::Drive(e) => write!(f, "{e}"),
            Self::Start => f.write_str("the drive refused the start command"),
        }
    }
}

impl<S: AsRef<[Step]>, E: AsRef<[Event]>> Case<S, E> {
    /// The case with fixed capacity (for the PIL image), or
    /// [`CaseError::Capacity`] naming the list that does not fit.
    pub fn to_fixed(&self) -> Result<Case, CaseError> {
        fn fixed<T: Copy, const N: usize>(
            what: &'static str,
            v: &[T],
        ) -> Result<heapless::Vec<T, N>, CaseError> {
            heapless::Vec::from_slice(v).map_err(|_| CaseError::Capacity {
                what,
                len: v.len(),
                max: N,
            })
        }
        Ok(Case {
            t_s: self.t_s,
            periods: self.periods,
            drive: self.drive,
            mode: self.mode,
            start: self.start,
            plant: self.plant,
            inverter: self.inverter,
            current_sensors: self.current_sensors,
            shunt_ringing: self.shunt_ringing,
            bus_sensor: self.bus_sensor,
            encoder: self.encoder,
            sampling: self.sampling,
            seed: self.seed,
            reference: fixed("reference", self.reference.as_ref())?,
            load: fixed("load", self.load.as_ref())?,
            events: fixed("events", self.events.as_ref())?,
        })
    }
}

impl Case {
    /// The case from postcard bytes.
    pub fn decode(bytes: &[u8]) -> Result<Self, CaseError> {
        postcard::from_bytes(bytes).map_err(|_| CaseError::Decode)
    }

    /// The case as postcard bytes in `buf`; the used part.
    pub fn encode<'a>(&self, buf: &'a mut [u8]) -> Result<&'a mut [u8], CaseError> {
        postcard::to_slice(self, buf).map_err(|_| CaseError::Encode)
    }
}

/// Looks up a piecewise-constant profile, moving forward only.
pub struct Cursor<'a> {
    steps: &'a [Step],
    at: usize,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `steps`.
    pub fn new(steps: &'a [Step]) -> Self {
        Self { steps, at: 0 }
    }

    /// The value at `t`: the first step's value before it, 0 for no steps.
    pub fn value(&mut self, t: f64) -> f64 {
        while self.at + 1 < self.steps.len() && self.steps[self.at + 1].at <= t + 1e-12 {
            self.at += 1;
        }
        self.steps.get(self.at).map_or(0.0, |s| s.value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_profile_holds_each_value_from_its_start() {
        let steps = [
            Step {
                at: 0.0,
                value: 0.0,
            },
            Step {
                at: 0.05,
                value: 100.0,
            },
            Step {
                at: 0.4,
                value: 50.0,
            },
        ];
        let mut c = Cursor::new(&steps);
        assert_eq!(c.value(0.0), 0.0);
        assert_eq!(c.value(0.049), 0.0);
        assert_eq!(c.value(0.05), 100.0);
        assert_eq!(c.value(0.3999), 100.0);
        assert_eq!(c.value(1.0), 50.0);
        let late = [Step {
            at: 0.1,
            value: 5.0,
        }];
        assert_eq!(
            Cursor::new(&late).value(0.0),
            5.0,
            "held before the first step"
        );
        assert_eq!(Cursor::new(&[]).value(1.0), 0.0);
    }
}
