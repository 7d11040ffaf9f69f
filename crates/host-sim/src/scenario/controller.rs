//! The `[controller]` tree. Where erl-core's own settings type says it, the
//! file is that type (`motor`, `limits`, `speed_pi`, `current_pi`,
//! `observer`, `flux`, `svm`, `load`), with erl-core's defaults. What stays
//! here is what erl-core's types cannot say in the file's form:
//! - `speed_law`/`current_law = "smc" | "pi"` with the PI settings in their
//!   own tables (erl-core holds the PI settings inside the law's enum);
//! - the flat reaching-law table (`law`, `k`, `delta0`, `alpha`, `p`,
//!   `switching`, `epsilon`), which keeps every field whichever law and
//!   switching it selects, so a file is valid or not as a whole and the
//!   comparison can switch a law without losing its other values;
//! - the flat `reference_derivative = { enabled, tau }`,
//!   `voltage_limit = { kind, fraction }`, `field_weakening = { kind,
//!   reserve, bandwidth, filter_tau, rate, i_sd_min }` and
//!   `rotor_adaptation = { kind, k_i, … }` forms of erl-core's enums. The
//!   rotor adaptation is the one default that is not the paper's: a file
//!   gets the shipped drive's MRAS unless it says `kind = "off"`.

use erl_core::current::CurrentSmcSettings;
use erl_core::drive::{CurrentDisturbance, SpeedLead};
use erl_core::irfoc::FluxModelSettings;
use erl_core::observer::ObserverSettings;
use erl_core::pi::{CurrentPiSettings, SpeedPiSettings};
use erl_core::position::PositionSmcSettings;
use erl_core::reaching::{ReachingLawSettings, Shape, Switching};
use erl_core::speed::{AntiWindup, SpeedSmcSettings};
use erl_core::svm::SvmSettings;
use erl_core::{CurrentLaw, DriveSettings, InverterCompensation, LoadCompensation, SpeedLaw};
use serde::Deserialize;

mod kinds;
pub use kinds::{
    FieldWeakeningKind, FieldWeakeningSection, ReferenceDerivativeSection, RotorAdaptationKind,
    RotorAdaptationSection, VoltageLimitKind, VoltageLimitSection,
};

/// `[controller]`: erl-core's `DriveSettings` in the file's form.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `file` (the gain tables below) or `designed` (erl-core's gain design
    /// from the motor, `[controller.design]` and the board).
    pub gains: super::designed::GainsKind,
    /// The design's nameplate and duty, for `gains = "designed"`.
    pub design: Option<super::designed::DesignSection>,
    /// `smc` or `pi`.
    pub speed_law: LawKind,
    /// `smc` or `pi`.
    pub current_law: LawKind,
    /// Outer loop every this many current steps.
    pub outer_decimation: u32,
    /// `none`, `observer` or `measured`.
    pub load: LoadCompensation,
    /// What the controller believes about the motor.
    pub motor: erl_core::motor::MotorParams,
    /// Speed SMC.
    pub speed: SpeedSection,
    /// Position SMC.
    pub position: PositionSection,
    /// Current SMCs in speed mode.
    pub current_speed: CurrentSection,
    /// Current SMCs in position mode.
    pub current_position: CurrentSection,
    /// Reference PI for the speed.
    pub speed_pi: SpeedPiSettings,
    /// Reference PIs for the currents.
    pub current_pi: CurrentPiSettings,
    /// di*/dt feed-forward.
    pub reference_derivative: ReferenceDerivativeSection,
    /// Mechanical observer.
    pub observer: ObserverSettings,
    /// Flux model.
    pub flux: FluxModelSettings,
    /// Modulator.
    pub svm: SvmSettings,
    /// Voltage limit before the modulator.
    pub voltage_limit: VoltageLimitSection,
    /// Online rotor-resistance adaptation.
    pub rotor_adaptation: RotorAdaptationSection,
    /// Encoder counts per revolution the controller assumes (refused in the
    /// ideal setting, which fixes it).
    pub encoder_counts_per_rev: Option<u32>,
    /// Fault thresholds.
    pub limits: erl_core::FaultLimits,
    /// Offset-calibration samples.
    pub calibration_samples: u32,
    /// End of magnetizing, fraction of ψ_r*.
    pub magnetized_fraction: f32,
    /// The magnetizing d-current's boost (× rated i_sd*); absent: none,
    /// or the designed one with `gains = "designed"`.
    pub magnetizing_boost: Option<f32>,
    /// The current references' largest rate (A/s); absent: none, or the
    /// designed one with `gains = "designed"`.
    pub current_slew: Option<f32>,
    /// The speed lead while limited, `"off"` or `"reversal"`; absent: off,
    /// or the designed one with `gains = "designed"`.
    pub speed_lead: Option<SpeedLead>,
    /// The inverter's error fed forward, `{ volts, i_0 }`; absent: off.
    pub inverter_compensation: Option<InverterCompensationSection>,
    /// Field weakening (on by default; no scenario needs the key).
    pub field_weakening: FieldWeakeningSection,
    /// The d-axis disturbance estimate, `{ time_constant }`; absent: off
    /// (the designed gains set it).
    pub current_disturbance: Option<CurrentDisturbanceSection>,
}

/// `[controller.current_disturbance]`: the d-axis disturbance estimate's
/// time constant (s).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentDisturbanceSection {
    /// Its low-pass time constant (s).
    pub time_constant: f32,
}

/// `[controller.inverter_compensation]`: the per-leg error (V) and its
/// transition width (A).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InverterCompensationSection {
    /// The voltage a leg loses at full current (V).
    pub volts: f32,
    /// The current over which the error builds up (A).
    pub i_0: f32,
}

/// The settings every default of the file comes from: the paper's.
const PAPER: DriveSettings = DriveSettings::paper(2e-4);

impl Default for ControllerSection {
    fn default() -> Self {
        let d = PAPER;
        Self {
            gains: super::designed::GainsKind::File,
            design: None,
            speed_law: LawKind::Smc,
            current_law: LawKind::Smc,
            outer_decimation: d.outer_decimation,
            load: d.load,
            motor: d.motor,
            speed: SpeedSection::from(d.speed),
            position: PositionSection::from(d.position),
            current_speed: CurrentSection::from(d.current_speed),
            current_position: CurrentSection::from(d.current_position),
            speed_pi: SpeedPiSettings::default(),
            current_pi: CurrentPiSettings::default(),
            reference_derivative: ReferenceDerivativeSection::default(),
            observer: d.observer,
            flux: d.flux,
            svm: d.svm,
            voltage_limit: VoltageLimitSection::default(),
            rotor_adaptation: RotorAdaptationSection::default(),
            encoder_counts_per_rev: None,
            limits: d.limits,
            calibration_samples: d.calibration_samples,
            magnetized_fraction: d.magnetized_fraction,
            magnetizing_boost: None,
            current_slew: None,
            speed_lead: None,
            inverter_compensation: None,
            field_weakening: FieldWeakeningSection::default(),
            current_disturbance: None,
        }
    }
}

impl ControllerSection {
    /// erl-core's settings at `t_s` (the sampling mode's part is set by
    /// [`closed_loop::board::Sampling::configure`]).
    pub fn settings(&self, t_s: f32) -> DriveSettings {
        let mut d = DriveSettings::paper(t_s);
        d.motor = self.motor;
        d.outer_decimation = self.outer_decimation;
        d.speed_law = match self.speed_law {
            LawKind::Smc => SpeedLaw::SlidingMode,
            LawKind::Pi => SpeedLaw::Pi(self.speed_pi),
        };
        d.current_law = match self.current_law {
            LawKind::Smc => CurrentLaw::SlidingMode,
            LawKind::Pi => CurrentLaw::Pi(self.current_pi),
        };
        d.speed = self.speed.settings();
        d.position = self.position.settings();
        d.current_speed = self.current_speed.settings();
        d.current_position = self.current_position.settings();
        d.reference_derivative = self.reference_derivative.settings();
        d.observer = self.observer;
        d.load = self.load;
        d.flux = self.flux;
        d.svm = self.svm;
        d.voltage_limit = self.voltage_limit.settings();
        d.rotor_adaptation = self.rotor_adaptation.settings();
        if let Some(cpr) = self.encoder_counts_per_rev {
            d.encoder_counts_per_rev = cpr;
        }
        d.limits = self.limits;
        d.calibration_samples = self.calibration_samples;
        d.magnetized_fraction = self.magnetized_fraction;
        if let Some(l) = self.speed_lead {
            d.speed_lead = l;
        }
        if let Some(b) = self.magnetizing_boost {
            d.magnetizing_boost = b;
        }
        if self.current_slew.is_some() {
            d.current_slew = self.current_slew;
        }
        d.inverter_compensation = match self.inverter_compensation {
            None => InverterCompensation::Off,
            Some(c) => InverterCompensation::PhaseError {
                volts: c.volts,
                i_0: c.i_0,
            },
        };
        d.field_weakening = self.field_weakening.settings();
        d.current_disturbance = match self.current_disturbance {
            None => CurrentDisturbance::Off,
            Some(c) => CurrentDisturbance::DAxis {
                time_constant: c.time_constant,
            },
        };
        d
    }

    /// Each reaching-law table with its key path.
    pub fn reaching_laws(&self) -> [(&'static str, &ReachingSection); 6] {
        [
            ("controller.speed.reaching", &self.speed.reaching),
            ("controller.position.reaching", &self.position.reaching),
            (
                "controller.current_speed.reaching_d",
                &self.current_speed.reaching_d,
            ),
            (
                "controller.current_speed.reaching_q",
                &self.current_speed.reaching_q,
            ),
            (
                "controller.current_position.reaching_d",
                &self.current_position.reaching_d,
            ),
            (
                "controller.current_position.reaching_q",
                &self.current_position.reaching_q,
            ),
        ]
    }
}

/// Controller kind.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum LawKind {
    /// Sliding mode.
    Smc,
    /// PI.
    Pi,
}

/// A reaching law in the file's flat form: every field is kept whichever
/// law and switching it selects.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReachingSection {
    /// `erl` (11)–(13) or `constant` (9).
    pub law: ReachingKind,
    /// Gain k.
    pub k: f32,
    /// δ₀ (ERL).
    #[serde(default = "default_delta0")]
    pub delta0: f32,
    /// α (ERL).
    #[serde(default = "default_alpha")]
    pub alpha: f32,
    /// p (ERL).
    #[serde(default = "default_p")]
    pub p: u32,
    /// `sign` or `sat` (36).
    #[serde(default = "default_switching")]
    pub switching: SwitchingKind,
    /// Boundary layer ε (with `sat`).
    #[serde(default = "default_epsilon")]
    pub epsilon: f32,
}

/// The paper's ERL shape (δ₀, α, p), from erl-core's paper speed law.
fn paper_shape() -> (f32, f32, u32) {
    match PAPER.speed.reaching.shape {
        Shape::Exponential { delta0, alpha, p } => (delta0, alpha, p),
        Shape::ConstantRate => (0.01, 3.0, 2),
    }
}
fn default_delta0() -> f32 {
    paper_shape().0
}
fn default_alpha() -> f32 {
    paper_shape().1
}
fn default_p() -> u32 {
    paper_shape().2
}
fn default_switching() -> SwitchingKind {
    SwitchingKind::Sign
}
/// ε when a file gives none (the paper uses sign switching and has none).
const DEFAULT_EPSILON: f32 = 1.0;
fn default_epsilon() -> f32 {
    DEFAULT_EPSILON
}

/// Reaching-law shape.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ReachingKind {
    /// Fallaha's ERL.
    Erl,
    /// Constant rate.
    Constant,
}

/// Switching function.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SwitchingKind {
    /// Signum.
    Sign,
    /// Boundary-layer saturation.
    Sat,
}

impl From<ReachingLawSettings> for ReachingSection {
    fn from(r: ReachingLawSettings) -> Self {
        let (d0, a0, p0) = paper_shape();
        let (law, delta0, alpha, p) = match r.shape {
            Shape::Exponential { delta0, alpha, p } => (ReachingKind::Erl, delta0, alpha, p),
            Shape::ConstantRate => (ReachingKind::Constant, d0, a0, p0),
        };
        let (switching, epsilon) = match r.switching {
            Switching::Sign => (SwitchingKind::Sign, DEFAULT_EPSILON),
            Switching::Saturation { epsilon } => (SwitchingKind::Sat, epsilon),
        };
        Self {
            law,
            k: r.k,
            delta0,
            alpha,
            p,
            switching,
            epsilon,
        }
    }
}

impl ReachingSection {
    /// The erl-core settings.
    pub fn settings(&self) -> ReachingLawSettings {
        ReachingLawSettings {
            k: self.k,
            shape: match self.law {
                ReachingKind::Erl => Shape::Exponential {
                    delta0: self.delta0,
                    alpha: self.alpha,
                    p: self.p,
                },
                ReachingKind::Constant => Shape::ConstantRate,
            },
            switching: match self.switching {
                SwitchingKind::Sign => Switching::Sign,
                SwitchingKind::Sat => Switching::Saturation {
                    epsilon: self.epsilon,
                },
            },
        }
    }

    /// Every field as an ERL with a boundary layer, to validate the fields
    /// this law does not use as well.
    pub fn every_field(&self) -> ReachingLawSettings {
        ReachingLawSettings {
            k: self.k,
            shape: Shape::Exponential {
                delta0: self.delta0,
                alpha: self.alpha,
                p: self.p,
            },
            switching: Switching::Saturation {
                epsilon: self.epsilon,
            },
        }
    }
}

/// `[controller.speed]`: erl-core's `SpeedSmcSettings` with a flat law.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpeedSection {
    /// k_Ω (1/s, < 0).
    pub k_omega: f32,
    /// |i_sq*| limit (A).
    pub i_sq_max: f32,
    /// Reaching law, gain β (rad/s²).
    pub reaching: ReachingSection,
    /// The integral while limited, `"hold"` or `"track"`; absent: hold, or
    /// the designed one (track) with `gains = "designed"`.
    pub anti_windup: Option<AntiWindup>,
}

impl Default for SpeedSection {
    fn default() -> Self {
        Self::from(PAPER.speed)
    }
}

impl From<SpeedSmcSettings> for SpeedSection {
    fn from(s: SpeedSmcSettings) -> Self {
        Self {
            k_omega: s.k_omega,
            i_sq_max: s.i_sq_max,
            reaching: s.reaching.into(),
            anti_windup: None,
        }
    }
}

impl SpeedSection {
    fn settings(&self) -> SpeedSmcSettings {
        SpeedSmcSettings {
            k_omega: self.k_omega,
            reaching: self.reaching.settings(),
            i_sq_max: self.i_sq_max,
            anti_windup: self.anti_windup.unwrap_or(PAPER.speed.anti_windup),
        }
    }
}

/// `[controller.position]`: erl-core's `PositionSmcSettings` with a flat law.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionSection {
    /// λ (1/s).
    pub lambda: f32,
    /// The braking branch's deceleration a_b (rad/s²); 0: the paper's
    /// linear surface.
    pub braking: f32,
    /// |i_sq*| limit (A).
    pub i_sq_max: f32,
    /// Reaching law, gain k_θ (A).
    pub reaching: ReachingSection,
}

impl Default for PositionSection {
    fn default() -> Self {
        Self::from(PAPER.position)
    }
}

impl From<PositionSmcSettings> for PositionSection {
    fn from(s: PositionSmcSettings) -> Self {
        Self {
            lambda: s.lambda,
            braking: s.braking,
            i_sq_max: s.i_sq_max,
            reaching: s.reaching.into(),
        }
    }
}

impl PositionSection {
    fn settings(&self) -> PositionSmcSettings {
        PositionSmcSettings {
            lambda: self.lambda,
            braking: self.braking,
            reaching: self.reaching.settings(),
            i_sq_max: self.i_sq_max,
        }
    }
}

/// `[controller.current_*]`: erl-core's `CurrentSmcSettings` with flat laws.
/// Both axes are required when the table is given (the speed and position
/// tables have different defaults).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentSection {
    /// d axis, gain k_id (V).
    pub reaching_d: ReachingSection,
    /// q axis, gain k_iq (V).
    pub reaching_q: ReachingSection,
}

impl From<CurrentSmcSettings> for CurrentSection {
    fn from(s: CurrentSmcSettings) -> Self {
        Self {
            reaching_d: s.reaching_d.into(),
            reaching_q: s.reaching_q.into(),
        }
    }
}

impl CurrentSection {
    fn settings(&self) -> CurrentSmcSettings {
        CurrentSmcSettings {
            reaching_d: self.reaching_d.settings(),
            reaching_q: self.reaching_q.settings(),
        }
    }
}
