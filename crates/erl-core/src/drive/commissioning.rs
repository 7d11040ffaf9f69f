//! The commissioning stages that drive the inverter themselves (the
//! standstill identification and the encoder check) inside the step: the
//! protection, the sensing and the modulator are the drive's own; the stage
//! replaces the control cascade.

use super::config::DriveConfig;
use super::encoder::Shaft;
use super::io::PwmCommand;
use super::protection::Sensed;
use super::settings::ComputationDelay;
use super::state::{DriveState, Mode};
use crate::commission::IdError;
use crate::commission::encoder::{EncoderCheck, EncoderCheckPlan, EncoderOutput, EncoderResult};
use crate::commission::standstill::{Output, Standstill, StandstillPlan};
use crate::fault::{FaultKind, Trip};
use crate::transforms::AlphaBeta;

/// A stage for [`Drive::commission`](super::Drive::commission).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommissionStage {
    /// At standstill: R_s, the inverter's error, the magnetizing curve, R_R,
    /// L_σ.
    Standstill(StandstillPlan),
    /// Shaft free: the encoder's direction and counts.
    Encoder(EncoderCheckPlan),
}

/// What a finished stage found. (No allocator: by value.)
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum CommissionDone {
    /// The standstill stages' measurement: [`Standstill::result`] evaluates
    /// it (outside the interrupt).
    Standstill(Standstill),
    /// The encoder stage's result.
    Encoder(EncoderResult),
}

/// A stage running in the step. (No allocator: the state is static, and
/// the larger stage sets its size boxed or not.)
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub(super) enum CommissionRun {
    Standstill(Standstill),
    Encoder(EncoderCheck),
}

impl CommissionRun {
    pub(super) fn new(stage: CommissionStage) -> Self {
        match stage {
            CommissionStage::Standstill(p) => Self::Standstill(Standstill::new(p)),
            CommissionStage::Encoder(p) => Self::Encoder(EncoderCheck::new(p)),
        }
    }

    /// The speed the stage turns the current vector at (rad/s, electrical),
    /// for the open-phase detector: the encoder stage's field; zero at
    /// standstill, whose current lies along α (an open phase b or c shows
    /// there in the levels' balance, `commission::standstill`).
    #[inline(always)]
    pub(super) fn field_speed(&self) -> f32 {
        match self {
            Self::Standstill(_) => 0.0,
            Self::Encoder(r) => r.field_speed(),
        }
    }

    /// The same stage from its first period.
    pub(super) fn restarted(&self) -> Self {
        match self {
            Self::Standstill(r) => Self::Standstill(Standstill::new(r.plan())),
            Self::Encoder(r) => Self::Encoder(EncoderCheck::new(r.plan())),
        }
    }
}

/// The stage's period: its voltage through the modulator, or its end (the
/// inverter off, the drive idle, the outcome kept).
#[inline(never)]
pub(super) fn step(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    sh: &Shaft,
) -> Result<PwmCommand, Trip> {
    // The voltage applied over the period that ends at this sample: with
    // one period of delay, the one realized two steps ago.
    let applied = match cfg.settings.delay {
        ComputationDelay::OnePeriod => st.commission_v[1],
        ComputationDelay::None => st.commission_v[0],
    };
    let out: Result<Option<AlphaBeta>, IdError> = match &mut st.commission {
        Some(CommissionRun::Standstill(run)) => match run.step(s.i_abc, applied) {
            Ok(Output::Voltage(v)) => Ok(Some(v)),
            Ok(Output::Done(r)) => {
                st.commission_outcome = Some(Ok(CommissionDone::Standstill(r)));
                Ok(None)
            }
            Err(e) => Err(e),
        },
        Some(CommissionRun::Encoder(run)) => match run.step(s.i_abc, sh.d_count) {
            Ok(EncoderOutput::Voltage(v)) => Ok(Some(v)),
            Ok(EncoderOutput::Done(r)) => {
                st.commission_outcome = Some(Ok(CommissionDone::Encoder(r)));
                Ok(None)
            }
            Err(e) => Err(e),
        },
        None => return Err(Trip::new(FaultKind::NonFiniteOutput, f32::NAN, 0.0)),
    };
    match out {
        Ok(Some(v)) => {
            let svm = cfg.svm.modulate(v, s.u_dc);
            let d = svm.duties;
            if !(d[0].is_finite() && d[1].is_finite() && d[2].is_finite()) {
                return Err(Trip::new(FaultKind::NonFiniteOutput, f32::NAN, 0.0));
            }
            st.commission_v = [svm.v_realized, st.commission_v[0]];
            st.rec.duties = d;
            Ok(PwmCommand::On(d))
        }
        Ok(None) => {
            end(st);
            Ok(PwmCommand::Off)
        }
        Err(e) => {
            st.commission_outcome = Some(Err(e));
            end(st);
            Ok(PwmCommand::Off)
        }
    }
}

fn end(st: &mut DriveState) {
    st.commission = None;
    st.commission_v = [AlphaBeta::default(); 2];
    st.mode = Mode::Idle;
    st.reset_for_inverter_off();
}
