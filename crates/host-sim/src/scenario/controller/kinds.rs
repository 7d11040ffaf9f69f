//! The flat file forms of erl-core's enum-shaped settings:
//! `reference_derivative`, `voltage_limit`, `field_weakening` and
//! `rotor_adaptation` (see the parent module).

use erl_core::adapt::{MrasSettings, RotorAdaptation};
use erl_core::weakening::FieldWeakeningSettings;
use erl_core::{ReferenceDerivative, VoltageLimit};
use serde::Deserialize;

use super::PAPER;

/// `[controller.reference_derivative]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceDerivativeSection {
    /// Feed di*/dt forward.
    pub enabled: bool,
    /// Its filter time constant (s).
    pub tau: f32,
}

impl Default for ReferenceDerivativeSection {
    fn default() -> Self {
        Self {
            enabled: !matches!(PAPER.reference_derivative, ReferenceDerivative::Off),
            tau: match PAPER.reference_derivative {
                ReferenceDerivative::Filtered { tau } => tau,
                ReferenceDerivative::Off => 1e-3,
            },
        }
    }
}

impl ReferenceDerivativeSection {
    pub(super) fn settings(&self) -> ReferenceDerivative {
        if self.enabled {
            ReferenceDerivative::Filtered { tau: self.tau }
        } else {
            ReferenceDerivative::Off
        }
    }
}

/// `[controller.voltage_limit]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoltageLimitSection {
    /// `d-priority` (a circle, d first) or `hexagon` (the modulator's
    /// angle-keeping limit only).
    pub kind: VoltageLimitKind,
    /// Circle radius as a fraction of V_dc/√3.
    pub fraction: f32,
}

/// Voltage limit.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum VoltageLimitKind {
    /// d-axis priority circle.
    DPriority,
    /// The hexagon only.
    Hexagon,
}

impl Default for VoltageLimitSection {
    fn default() -> Self {
        match PAPER.voltage_limit {
            VoltageLimit::DPriority { fraction } => Self {
                kind: VoltageLimitKind::DPriority,
                fraction,
            },
            VoltageLimit::Hexagon => Self {
                kind: VoltageLimitKind::Hexagon,
                fraction: 1.0,
            },
        }
    }
}

impl VoltageLimitSection {
    pub(super) fn settings(&self) -> VoltageLimit {
        match self.kind {
            VoltageLimitKind::DPriority => VoltageLimit::DPriority {
                fraction: self.fraction,
            },
            VoltageLimitKind::Hexagon => VoltageLimit::Hexagon,
        }
    }
}

/// `[controller.field_weakening]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldWeakeningSection {
    /// `voltage-feedback` or `off`.
    pub kind: FieldWeakeningKind,
    /// Fraction of the voltage limit's radius the voltage is kept at.
    pub reserve: f32,
    /// The integrator's crossover (rad/s).
    pub bandwidth: f32,
    /// The voltage filter's time constant (s).
    pub filter_tau: f32,
    /// Largest change of the integral (A/s).
    pub rate: f32,
    /// Lower bound of i_sd*, fraction of rated.
    pub i_sd_min: f32,
}

/// Field weakening.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum FieldWeakeningKind {
    /// Voltage feedback on the modulation reserve.
    VoltageFeedback,
    /// The flux reference stays at rated.
    Off,
}

impl Default for FieldWeakeningSection {
    fn default() -> Self {
        let (kind, fw) = match PAPER.field_weakening {
            FieldWeakeningSettings::Off => {
                (FieldWeakeningKind::Off, FieldWeakeningSettings::DEFAULT)
            }
            fw => (FieldWeakeningKind::VoltageFeedback, fw),
        };
        let FieldWeakeningSettings::VoltageFeedback {
            reserve,
            bandwidth,
            filter_tau,
            rate,
            i_sd_min,
        } = fw
        else {
            unreachable!("DEFAULT is the voltage feedback")
        };
        Self {
            kind,
            reserve,
            bandwidth,
            filter_tau,
            rate,
            i_sd_min,
        }
    }
}

/// `rotor_adaptation = { kind = "mras" | "off", k_i, k_p, tau, omega_s_min,
/// i_sq_min, omega_s_dot_max, settle, r_min, r_max, rate_max, filtered_gate }`: erl-core's
/// [`MrasSettings`] with the kind beside them (kept when off).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RotorAdaptationSection {
    /// `mras` (the default) or `off`.
    pub kind: RotorAdaptationKind,
    /// Integral gain (1/s).
    pub k_i: f32,
    /// Proportional gain.
    pub k_p: f32,
    /// Filter time constant (s).
    pub tau: f32,
    /// Smallest |ω_s| (rad/s, electrical).
    pub omega_s_min: f32,
    /// Smallest |i_sq| (A).
    pub i_sq_min: f32,
    /// Largest |dω_s/dt| (rad/s², electrical).
    pub omega_s_dot_max: f32,
    /// Hold time of the conditions (s).
    pub settle: f32,
    /// Lower bound, fraction of the nominal R_r.
    pub r_min: f32,
    /// Upper bound, fraction of the nominal R_r.
    pub r_max: f32,
    /// Largest rate, nominal R_r per second.
    pub rate_max: f32,
    /// The transient gate on the filtered lag.
    pub filtered_gate: bool,
}

/// Rotor adaptation.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum RotorAdaptationKind {
    /// The reactive-power MRAS.
    Mras,
    /// The nominal R_r.
    Off,
}

impl Default for RotorAdaptationSection {
    fn default() -> Self {
        let m = MrasSettings::DEFAULT;
        Self {
            kind: RotorAdaptationKind::Mras,
            k_i: m.k_i,
            k_p: m.k_p,
            tau: m.tau,
            omega_s_min: m.omega_s_min,
            i_sq_min: m.i_sq_min,
            omega_s_dot_max: m.omega_s_dot_max,
            settle: m.settle,
            r_min: m.r_min,
            r_max: m.r_max,
            rate_max: m.rate_max,
            filtered_gate: m.filtered_gate,
        }
    }
}

impl FieldWeakeningSection {
    pub(super) fn settings(&self) -> FieldWeakeningSettings {
        match self.kind {
            FieldWeakeningKind::Off => FieldWeakeningSettings::Off,
            FieldWeakeningKind::VoltageFeedback => FieldWeakeningSettings::VoltageFeedback {
                reserve: self.reserve,
                bandwidth: self.bandwidth,
                filter_tau: self.filter_tau,
                rate: self.rate,
                i_sd_min: self.i_sd_min,
            },
        }
    }
}

impl RotorAdaptationSection {
    pub(super) fn settings(&self) -> RotorAdaptation {
        match self.kind {
            RotorAdaptationKind::Mras => RotorAdaptation::Mras(MrasSettings {
                k_i: self.k_i,
                k_p: self.k_p,
                tau: self.tau,
                omega_s_min: self.omega_s_min,
                i_sq_min: self.i_sq_min,
                omega_s_dot_max: self.omega_s_dot_max,
                settle: self.settle,
                r_min: self.r_min,
                r_max: self.r_max,
                rate_max: self.rate_max,
                filtered_gate: self.filtered_gate,
            }),
            RotorAdaptationKind::Off => RotorAdaptation::Off,
        }
    }
}
