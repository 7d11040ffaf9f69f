//! What the sequence reports: its progress, its error, its result.

use core::fmt;

use super::super::encoder::EncoderResult;
use super::super::mechanics::MechanicsResult;
use super::super::standstill::StandstillResult;
use super::super::{IdError, RatedFlux, Stage};
use crate::design::{Design, DesignError, Rated};
use crate::drive::CommandError;
use crate::fault::Fault;
use crate::motor::MotorParams;

/// Why the sequence stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SequenceError {
    /// A stage refused its measurement or did not finish.
    Stage(IdError),
    /// The drive's protection tripped during `stage`: the inverter is off
    /// and the fault latched.
    Fault {
        /// The stage that was running.
        stage: Stage,
        /// The latched fault.
        fault: Fault,
    },
    /// The drive refused to start `stage` (a fault latched before it, or
    /// the drive not idle).
    Refused {
        /// The stage.
        stage: Stage,
        /// Why.
        error: CommandError,
    },
    /// The settings of `stage` or the design were refused: the identified
    /// parameters do not make a drive.
    Design {
        /// The stage whose result fed the refused design or settings.
        stage: Stage,
        /// The design's error.
        error: DesignError,
    },
}

impl SequenceError {
    /// The stage that stopped.
    pub fn stage(&self) -> Stage {
        match self {
            Self::Stage(e) => e.stage,
            Self::Fault { stage, .. }
            | Self::Refused { stage, .. }
            | Self::Design { stage, .. } => *stage,
        }
    }
}

impl fmt::Display for SequenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Stage(e) => write!(f, "{e}"),
            Self::Fault { stage, fault } => {
                write!(f, "{}: protection tripped: {:?}", stage.name(), fault.kind)
            }
            Self::Refused { stage, error } => {
                write!(
                    f,
                    "{}: the drive refused the stage: {error:?}",
                    stage.name()
                )
            }
            Self::Design { stage, error } => write!(f, "{}: {error}", stage.name()),
        }
    }
}

impl core::error::Error for SequenceError {}

/// Everything identified, and the drive designed from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Commissioned {
    /// The rated point from the nameplate.
    pub rated: Rated,
    /// The standstill stages' results.
    pub standstill: StandstillResult,
    /// The rated-flux point on the identified curve.
    pub rated_flux: RatedFlux,
    /// The encoder check.
    pub encoder: EncoderResult,
    /// The mechanical stage (the last pass).
    pub mechanics: MechanicsResult,
    /// The identified motor in the inverse-Γ form the controller uses:
    /// L_m = L_r = L_M, L_s = L_σ + L_M, R_r = R_R; ψ_r* the designed one.
    pub motor: MotorParams,
    /// The inverter's identified voltage error per phase (V), fed forward
    /// by [`InverterCompensation::PhaseError`](crate::drive::InverterCompensation::PhaseError).
    pub phase_error: f32,
    /// The design (its settings are the drive's new settings).
    pub design: Design,
    /// Passes of the mechanical stage (2 when J was far from the guess).
    pub mechanics_passes: u32,
}

/// What [`Sequence::poll`] reports.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Progress {
    /// `stage` is running.
    Running(Stage),
    /// Finished: the drive is idle with the designed settings.
    Done(Commissioned),
    /// Stopped: the inverter is off.
    Failed(SequenceError),
}
