//! The drive's settings in physical units, their validation, and the build
//! into a [`DriveConfig`].

use super::config::{CurrentCtl, DriveConfig, LeadConfig, SpeedCtl};
use crate::adapt::{MrasSettings, RotorAdaptation};
use crate::current::{CurrentPredictor, CurrentSmcSettings};
use crate::error::{ParamError, Within, positive, require};
use crate::fault::FaultLimits;
use crate::irfoc::FluxModelSettings;
use crate::math;
use crate::motor::MotorParams;
use crate::observer::ObserverSettings;
use crate::pi::{CurrentPiSettings, SpeedPiSettings};
use crate::position::PositionSmcSettings;
use crate::reaching::ReachingLawSettings;
use crate::speed::SpeedSmcSettings;
use crate::svm::SvmSettings;
use crate::weakening::FieldWeakeningSettings;

/// The computation delay between a sample and the voltage it produces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ComputationDelay {
    /// The voltage is applied from the sample instant (ideal, continuous-like).
    None,
    /// The voltage is applied one period later (a real digital drive); the
    /// current is predicted over the delay and the angle advanced by 1.5 T_s.
    OnePeriod,
}

impl ComputationDelay {
    /// Whole periods between the sample and the voltage it produces.
    pub const fn periods(self) -> u8 {
        match self {
            Self::None => 0,
            Self::OnePeriod => 1,
        }
    }
}

/// Where f₁ = T_L/J in (25) and (41) comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum LoadCompensation {
    /// f₁ = 0: the load is left to the switching and feedback terms.
    None,
    /// f₁ = T̂_L/J from the mechanical observer (the default).
    Observer,
    /// f₁ = T_L/J from a measured load torque (the paper's known-load setting).
    Measured,
}

/// Where the speed used by the controllers comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpeedSource {
    /// The mechanical observer on the encoder position (the default).
    Observer,
    /// A speed measurement in [`Measurements::speed`](super::Measurements::speed) (a tachometer, or the
    /// exact speed in the paper's ideal setting).
    Sensor,
}

/// How many phase currents are measured, and which are used.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CurrentSensing {
    /// Three shunts: the sum check is active.
    ThreePhase,
    /// Phases a and b; c is −a − b and its reading is ignored.
    TwoPhase,
    /// Three low-side shunts, of which each period uses the two whose
    /// low-side switches conducted longest around the sample
    /// ([`crate::sensing::select_phases`]); the third phase is −(sum of the
    /// two), its reading ignored. This keeps valid samples at full duty,
    /// where the narrowest window is shorter than the board's dead time +
    /// ringing + amplifier settling. Saturation and finiteness are checked
    /// on the two readings used; when the third window is valid too (low
    /// and medium modulation), on the third reading as well, with the
    /// phase-sum check. At high modulation the sum is not checked (a stuck
    /// or offset sensor is caught only where all three windows are valid).
    ///
    /// The window of a phase is taken from the duties applied around the
    /// sample: with [`ComputationDelay::OnePeriod`] the larger of the last
    /// two steps' outputs (the period ending at the sample, whose low-side
    /// turn-on precedes it, and the one starting there); without delay the
    /// last step's. Where even the second-widest window is below
    /// `min_window` (within a few per cent of a hexagon vertex, reachable
    /// only with [`VoltageLimit::Hexagon`] or a circle above the linear
    /// limit), that phase holds its previous value for the period.
    Selected {
        /// The shortest low-side conduction, as a fraction of the period,
        /// centred on the sample, that gives a valid reading: 2·(t_dead +
        /// T_noise + T_rise)/T_s. In [0, 0.5).
        min_window: f32,
    },
}

/// The feed-forward of the reference derivatives di*/dt in (32)–(33).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ReferenceDerivative {
    /// di*/dt = 0 in the equivalent control.
    Off,
    /// The finite difference of the references, low-pass filtered with the
    /// time constant `tau` (s, 0 for none).
    Filtered {
        /// Filter time constant (s).
        tau: f32,
    },
}

/// The speed controller.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SpeedLaw {
    /// The sliding-mode controller (17)–(25).
    SlidingMode,
    /// The reference PI.
    Pi(SpeedPiSettings),
}

/// The current controllers.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CurrentLaw {
    /// The sliding-mode controllers (26)–(35).
    SlidingMode,
    /// The reference PIs with decoupling.
    Pi(CurrentPiSettings),
}

/// How the current controllers' voltage reference is limited before the
/// modulator.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum VoltageLimit {
    /// Only the modulator's angle-keeping overmodulation: d and q shrink
    /// together when the reference leaves the hexagon.
    Hexagon,
    /// First a circle of `fraction` × the linear limit V_dc/√3 with d-axis
    /// priority: v_d keeps up to the whole radius, v_q gets what is left. The
    /// flux-producing current stays controlled when the q axis asks too
    /// much (a detuned, over-excited machine at speed, a switching term
    /// at k/δ₀).
    DPriority {
        /// Radius as a fraction of the linear limit, in (0, 1.155].
        fraction: f32,
    },
}

/// The inverter's voltage error (dead time, device drops) fed forward.
///
/// Each leg loses `volts` against the sign of its current: the dead time's
/// t_d/T_s·u_dc and the conducting device's drop. The drive adds, per phase,
/// volts·sat(i*/i_0) to the voltage it modulates, with i* the phase's
/// *reference* current at the angle the voltage will be applied at (smooth and
/// noise-free, so the correction does not chatter around zero crossings), and
/// sat the unit ramp: linear within ±i_0, where the PWM ripple crosses zero
/// and the error fades, and ±1 beyond. The controllers see the voltage that
/// reaches the motor, without the correction. Commissioning measures
/// `volts` at its bus ([`crate::commission`]; the dead time's part scales
/// with u_dc, the drops do not: it holds for the bus it was measured on).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum InverterCompensation {
    /// No correction.
    Off,
    /// The per-phase error and its transition width.
    PhaseError {
        /// The voltage a leg loses at full current (V).
        volts: f32,
        /// The current over which the error builds up (A).
        i_0: f32,
    },
}

/// An estimate of the voltage the d-axis current model misses, from the
/// delay predictor's one-period residual (a disturbance observer on the
/// flux-producing axis; docs/gain-design.md, section 11).
///
/// The current SMC's equivalent control (32) and the predictor share one
/// model; a voltage it lacks — the back-EMF −(L_m/L_r)·ω·ψ_rq of a frame
/// error, an inverter error the feed-forward leaves — moves i_sd by h·ΔV
/// each period (h = T_s/σL_s), and the SMC, proportional inside its layer at
/// about 1/h, settles with i_sd short of i_sd* by 2·h·ΔV: the flux, which no
/// outer loop watches, follows it down. The estimate ΔV̂_d is the residual
/// i_sd,k − i_sd,pred(k) over h, low-passed with `time_constant`; the
/// predictor adds it to the realized voltage and the controller subtracts it
/// from its reference, so i_sd = i_sd* in steady state whatever the
/// unmodelled d-voltage. The q axis has the speed loop's integral surface
/// (17) and is left alone.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CurrentDisturbance {
    /// No estimate: the paper's law.
    Off,
    /// The d-axis estimate; needs `delay = OnePeriod` (the predictor).
    DAxis {
        /// Its low-pass time constant (s), at least 2·T_s.
        time_constant: f32,
    },
}

/// The speed the speed SMC acts on while its output is limited.
///
/// (25) assumes the q-current follows i_sq* within the delay. Braking at
/// the torque limit, the reversal of i_sq from −i_sq,max to the load's
/// current is voltage-limited when the back-EMF takes most of the voltage:
/// σL_s·di_sq/dt ≈ U_max − E, so it lasts t_rev ≈ 2σL_s·i_sq,max/(U_max − E)
/// (1.7 ms on a 3 kW motor at 5 kHz with 2,200 rad/s² braking), while the
/// speed keeps falling; the SMC, which leaves its limit only at S_Ω = 0,
/// then overshoots by about Ω̇·(t_rev/2 + the computation delay).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum SpeedLead {
    /// The measured speed: the paper's law.
    Off,
    /// While the outer output is limited or the voltage saturated, the
    /// speed t_lead ahead at the estimated acceleration Ω̇ = T̂_e/J − f₁ −
    /// aΩ̂: Ω̂ + t_lead·Ω̇, t_lead = t/2 + the computation delay, with t the
    /// voltage-limited move of i_sq to the current of zero acceleration,
    /// t = σL_s·|Ω̇|/(b·(U_dc/√3 − |ω_s|·L_s·i_sd*)) (ω_s the frame speed),
    /// at most 2 ms in all: the speed at which the reversal, begun now,
    /// would end. Elsewhere Ω̂: in the linear region it would be a
    /// derivative gain on the current ripple.
    Reversal,
}

/// The closed-loop mode the drive runs once magnetized.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ControlMode {
    /// Speed control (section 3.2).
    Speed,
    /// Position control (section 3.4).
    Position,
}

/// All settings of the drive, in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DriveSettings {
    /// What the controller believes about the motor.
    pub motor: MotorParams,
    /// Current-loop (PWM) period T_s (s).
    pub t_s: f32,
    /// The speed or position loop runs every this many current steps (≥ 1).
    pub outer_decimation: u32,
    /// Computation delay model.
    pub delay: ComputationDelay,
    /// Which speed controller runs (the SMC, or the reference PI).
    pub speed_law: SpeedLaw,
    /// Which current controllers run.
    pub current_law: CurrentLaw,
    /// Speed controller.
    pub speed: SpeedSmcSettings,
    /// Position controller.
    pub position: PositionSmcSettings,
    /// Current controllers in speed mode and while magnetizing.
    pub current_speed: CurrentSmcSettings,
    /// Current controllers in position mode.
    pub current_position: CurrentSmcSettings,
    /// di*/dt feed-forward in the equivalent control.
    pub reference_derivative: ReferenceDerivative,
    /// Mechanical observer.
    pub observer: ObserverSettings,
    /// Source of f₁.
    pub load: LoadCompensation,
    /// Source of the speed.
    pub speed_source: SpeedSource,
    /// Rotor-flux model.
    pub flux: FluxModelSettings,
    /// Online rotor-resistance adaptation of the slip (7) and the flux
    /// model (5).
    pub rotor_adaptation: RotorAdaptation,
    /// Modulator.
    pub svm: SvmSettings,
    /// Voltage limit before the modulator.
    pub voltage_limit: VoltageLimit,
    /// Encoder counts per mechanical revolution (lines × 4 for quadrature).
    pub encoder_counts_per_rev: u32,
    /// Current sensing.
    pub sensing: CurrentSensing,
    /// Fault thresholds.
    pub limits: FaultLimits,
    /// Samples averaged for the current offsets (PWM off).
    pub calibration_samples: u32,
    /// Magnetizing ends when ψ̂_rd reaches this fraction of ψ_r* (0, 1).
    pub magnetized_fraction: f32,
    /// The largest d-current while magnetizing, as a multiple of the rated
    /// i_sd* (1: none, the paper's start). Above 1 the drive magnetizes
    /// with i_sd* = min(boost·i_sd,rated, i_sd,rated·(1 + 2(boost − 1)·
    /// (ψ_r* − ψ̂_rd)/ψ_r*)): the flux model's time constant shortened
    /// by 1 + 2(boost − 1) near the end, the current back at rated without
    /// a step when the flux is reached (docs/gain-design.md, section 11).
    pub magnetizing_boost: f32,
    /// The largest rate of the d-current reference the loop follows (A/s),
    /// or `None` for none (the paper's). The d reference moves towards
    /// i_sd* by at most this times T_s per period: the boosted magnetizing
    /// start's step to the current limit reaches the loop as a ramp of a
    /// few periods, which it follows without the 7 % overshoot of a step
    /// (docs/gain-design.md, section 12). The q reference is not slewed:
    /// the speed loop's braking reversal, voltage-limited already, would
    /// overshoot the speed by the delay.
    pub current_slew: Option<f32>,
    /// The inverter's voltage error fed forward.
    pub inverter_compensation: InverterCompensation,
    /// Field weakening above base speed and on a low bus.
    pub field_weakening: FieldWeakeningSettings,
    /// The d-axis disturbance estimate of the current loop.
    pub current_disturbance: CurrentDisturbance,
    /// The speed the speed SMC acts on while limited.
    pub speed_lead: SpeedLead,
}

impl DriveSettings {
    /// The paper's controllers (section 4) as a digital drive at `t_s`
    /// (5 kHz: 200 µs) with one-period delay, the load observer, a 10 000-count
    /// encoder and three shunts.
    pub const fn paper(t_s: f32) -> Self {
        Self {
            motor: MotorParams::PAPER,
            t_s,
            outer_decimation: 1,
            delay: ComputationDelay::OnePeriod,
            speed_law: SpeedLaw::SlidingMode,
            current_law: CurrentLaw::SlidingMode,
            speed: SpeedSmcSettings::PAPER,
            position: PositionSmcSettings::PAPER,
            current_speed: CurrentSmcSettings::PAPER_SPEED,
            current_position: CurrentSmcSettings::PAPER_POSITION,
            reference_derivative: ReferenceDerivative::Off,
            observer: ObserverSettings { bandwidth: 400.0 },
            load: LoadCompensation::Observer,
            speed_source: SpeedSource::Observer,
            flux: FluxModelSettings::DEFAULT,
            // The paper's drive keeps the nominal R_r: its Fig. 5 and 6 are
            // the detuned drive (docs/adaptation.md).
            rotor_adaptation: RotorAdaptation::Off,
            svm: SvmSettings {
                duty_min: 0.0,
                duty_max: 1.0,
            },
            voltage_limit: VoltageLimit::DPriority { fraction: 1.0 },
            encoder_counts_per_rev: 10_000,
            sensing: CurrentSensing::ThreePhase,
            limits: FaultLimits::PAPER,
            calibration_samples: 1024,
            magnetized_fraction: 0.98,
            magnetizing_boost: 1.0,
            current_slew: None,
            inverter_compensation: InverterCompensation::Off,
            // Exactly inactive below base speed with voltage reserve (every
            // result of the paper is there), so it is on here too.
            field_weakening: FieldWeakeningSettings::DEFAULT,
            current_disturbance: CurrentDisturbance::Off,
            speed_lead: SpeedLead::Off,
        }
    }

    /// The drive that ships: the paper's motor and controllers retuned for a
    /// sampled current loop at `t_s` with one period of computation delay
    /// (the firmware's default, host-sim's `speed-steps`, the benches).
    ///
    /// Against [`DriveSettings::paper`]: k_Ω = −1000 1/s (−5000 doubles the
    /// torque ripple at 5 kHz); boundary layers (36) ε = 1 rad/s (speed),
    /// 5 rad/s (position), 1.5/4 A (d/q in speed mode) and 3/3 A (position
    /// mode); the current loops' α = 0.05 1/A², which moves the ERL's
    /// transition from k/δ₀ to k to |S| = 2–6 A, beyond the 3.2 A that one
    /// full-voltage period moves the current; k_id = 150 V (the paper's
    /// 30 V is below the d-axis disturbance of a detuned flux); the rotor
    /// resistance adapted online ([`MrasSettings::DEFAULT`]).
    pub const fn digital(t_s: f32) -> Self {
        const fn current(k: f32, epsilon: f32) -> ReachingLawSettings {
            ReachingLawSettings::erl(k, 0.01, 0.05, 2).with_boundary_layer(epsilon)
        }
        let paper = Self::paper(t_s);
        Self {
            speed: SpeedSmcSettings {
                k_omega: -1000.0,
                reaching: paper.speed.reaching.with_boundary_layer(1.0),
                ..paper.speed
            },
            position: PositionSmcSettings {
                reaching: paper.position.reaching.with_boundary_layer(5.0),
                ..paper.position
            },
            current_speed: CurrentSmcSettings {
                reaching_d: current(150.0, 1.5),
                reaching_q: current(250.0, 4.0),
            },
            current_position: CurrentSmcSettings {
                reaching_d: current(150.0, 3.0),
                reaching_q: current(150.0, 3.0),
            },
            rotor_adaptation: RotorAdaptation::Mras(MrasSettings::DEFAULT),
            ..paper
        }
    }

    /// Validates everything and builds the runtime configuration. The error
    /// names the parameter by its path, e.g. `speed.reaching.delta0`.
    pub fn try_build(&self) -> Result<DriveConfig, ParamError> {
        let t_s = require(
            "t_s",
            self.t_s,
            self.t_s >= 1.0e-6 && self.t_s <= 0.01,
            "in [1e-6, 0.01] s",
        )?;
        if self.outer_decimation == 0 || self.outer_decimation > 1000 {
            return Err(ParamError::new(
                "outer_decimation",
                self.outer_decimation as f32,
                "an integer in 1..=1000",
            ));
        }
        let motor = self.motor.try_build().within("motor")?;
        let t_outer = t_s * self.outer_decimation as f32;
        // Every section is validated, also those of the law not chosen, so a
        // bad value is named whichever law runs.
        let speed_smc = self.speed.try_build(&motor, t_outer).within("speed")?;
        let position = self.position.try_build(&motor).within("position")?;
        let speed = match self.speed_law {
            SpeedLaw::SlidingMode => SpeedCtl::Smc(speed_smc),
            SpeedLaw::Pi(p) => SpeedCtl::Pi(p.try_build(&motor, t_outer).within("speed_pi")?),
        };
        let current_pi = match self.current_law {
            CurrentLaw::SlidingMode => None,
            CurrentLaw::Pi(p) => Some(p.try_build(&motor, t_s).within("current_pi")?),
        };
        let current_speed = self
            .current_speed
            .try_build(&motor)
            .within("current_speed")?;
        let current_position = self
            .current_position
            .try_build(&motor)
            .within("current_position")?;
        let current = match current_pi {
            None => CurrentCtl::Smc {
                speed: current_speed,
                position: current_position,
            },
            Some(pi) => CurrentCtl::Pi(pi),
        };
        let ref_dot = match self.reference_derivative {
            ReferenceDerivative::Off => None,
            ReferenceDerivative::Filtered { tau } => {
                let tau = require("tau", tau, tau >= 0.0, "finite and >= 0 s")
                    .within("reference_derivative")?;
                Some(t_s / (tau + t_s))
            }
        };
        if let CurrentSensing::Selected { min_window } = self.sensing {
            // 0.5 is the window of every leg at zero voltage (min–max SVM).
            require(
                "min_window",
                min_window,
                (0.0..0.5).contains(&min_window),
                "in [0, 0.5) of the period",
            )
            .within("sensing")?;
        }
        let observer = self.observer.try_build(&motor, t_s).within("observer")?;
        let flux = self.flux.try_build(&motor, t_s).within("flux")?;
        let svm = self.svm.try_build().within("svm")?;
        let v_limit_per_u_dc = match self.voltage_limit {
            VoltageLimit::Hexagon => None,
            VoltageLimit::DPriority { fraction } => {
                let f = require(
                    "fraction",
                    fraction,
                    fraction > 0.0 && fraction <= 1.155,
                    "in (0, 1.155]",
                )
                .within("voltage_limit")?;
                Some(f * svm.linear_limit(1.0))
            }
        };
        let inverter_comp = match self.inverter_compensation {
            InverterCompensation::Off => None,
            InverterCompensation::PhaseError { volts, i_0 } => {
                // A leg's error is the dead time's share of the bus plus the
                // device drop: a tenth of the overvoltage threshold covers a
                // 5 % dead time (3 µs at 5 kHz on a 4.16 kV stack) with room.
                let volts = require(
                    "volts",
                    volts,
                    volts >= 0.0 && volts <= 0.1 * self.limits.u_dc_max,
                    "in [0, 0.1 · limits.u_dc_max] V",
                )
                .within("inverter_compensation")?;
                let i_0 = positive("i_0", i_0).within("inverter_compensation")?;
                Some((volts, 1.0 / i_0))
            }
        };
        let d_disturbance = match self.current_disturbance {
            CurrentDisturbance::Off => None,
            CurrentDisturbance::DAxis { time_constant } => {
                let tau = require(
                    "time_constant",
                    time_constant,
                    time_constant >= 2.0 * t_s && time_constant <= 1.0,
                    "in [2·t_s, 1] s",
                )
                .within("current_disturbance")?;
                if self.delay != ComputationDelay::OnePeriod {
                    return Err(ParamError::new(
                        "time_constant",
                        tau,
                        "only with delay = OnePeriod (the predictor's residual)",
                    ))
                    .within("current_disturbance");
                }
                // ΔV̂ += (T_s/τ)·(residual/h) = (σL_s/τ)·residual.
                Some(motor.sigma_l_s / tau)
            }
        };
        let speed_i_sq_max = match self.speed_law {
            SpeedLaw::SlidingMode => self.speed.i_sq_max,
            SpeedLaw::Pi(p) => p.i_sq_max,
        };
        let weakening = self
            .field_weakening
            .try_build(
                &motor,
                t_s,
                [speed_i_sq_max, self.position.i_sq_max],
                v_limit_per_u_dc.unwrap_or(svm.linear_limit(1.0)),
            )
            .within("field_weakening")?;
        let cpr = self.encoder_counts_per_rev;
        if !(4..=(1 << 30)).contains(&cpr) {
            return Err(ParamError::new(
                "encoder_counts_per_rev",
                cpr as f32,
                "an integer in 4..=2^30",
            ));
        }
        let limits = validate_limits(&self.limits).within("limits")?;
        if self.calibration_samples == 0 || self.calibration_samples > 1 << 20 {
            return Err(ParamError::new(
                "calibration_samples",
                self.calibration_samples as f32,
                "an integer in 1..=2^20",
            ));
        }
        let boost = require(
            "magnetizing_boost",
            self.magnetizing_boost,
            (1.0..=4.0).contains(&self.magnetizing_boost),
            "in [1, 4]",
        )?;
        let current_slew_step = match self.current_slew {
            None => None,
            Some(r) => Some(positive("current_slew", r)? * t_s),
        };
        let magnetized_fraction = require(
            "magnetized_fraction",
            self.magnetized_fraction,
            self.magnetized_fraction > 0.0 && self.magnetized_fraction < 1.0,
            "in (0, 1)",
        )?;
        let rad_per_count = math::TAU / cpr as f32;
        // An increment beyond twice the overspeed limit in one period is
        // physically impossible; at least 2 counts for coarse encoders.
        let jump = 2.0 * limits.omega_max * t_s / rad_per_count;
        let max_counts_per_step = if jump < 2.0 { 2 } else { jump as i32 };
        // The electrical counter advances by n_p·Δ per step and is wrapped
        // once: that needs n_p·Δ_max < counts per revolution.
        if (self.motor.n_p as i64) * (max_counts_per_step as i64) >= cpr as i64 {
            return Err(ParamError::new(
                "encoder_counts_per_rev",
                cpr as f32,
                "above n_p * 2 * omega_max * t_s / (2 pi / counts): too coarse for the speed limit",
            ));
        }
        // Last, after every check of the motor. The adaptation's series for
        // the flux model needs T_r ≥ 50 T_s at the nominal R_r (and r_max
        // times that within its bound): a motor beyond it is the motor's
        // error.
        let adapt = match self.rotor_adaptation {
            RotorAdaptation::Off => None,
            RotorAdaptation::Mras(m) => Some({
                let p = &motor.params;
                require(
                    "r_r",
                    p.r_r,
                    t_s * p.r_r / p.l_r <= 0.02,
                    "such that t_s * r_r / l_r <= 0.02 with the rotor adaptation (T_r >= 50 t_s)",
                )
                .within("motor")?;
                m.try_build(&motor, t_s, self.delay.periods())
                    .within("mras")
                    .within("rotor_adaptation")?
            }),
        };
        Ok(DriveConfig {
            settings: *self,
            motor,
            t_s,
            t_s_ns: (t_s as f64 * 1e9 + 0.5) as u64,
            outer_decimation: self.outer_decimation,
            speed,
            position,
            current,
            ref_dot_alpha: ref_dot,
            current_slew_step,
            inv_t_s: 1.0 / t_s,
            observer,
            flux,
            adapt,
            svm,
            v_limit_per_u_dc,
            inverter_comp,
            weakening,
            d_disturbance,
            speed_lead: match (self.speed_lead, self.speed_law) {
                (SpeedLead::Reversal, SpeedLaw::SlidingMode) => Some(LeadConfig {
                    k: 0.5 * motor.sigma_l_s / motor.b,
                    delay: f32::from(self.delay.periods()) * t_s,
                    // 2 ms (the longest lead) in outer periods, rounded up.
                    hold: (2.0e-3 / (t_s * self.outer_decimation as f32)) as u32 + 1,
                }),
                _ => None,
            },
            predictor: match self.delay {
                ComputationDelay::None => None,
                ComputationDelay::OnePeriod => Some(CurrentPredictor::new(&motor, t_s)),
            },
            advance: match self.delay {
                ComputationDelay::None => 0.5 * t_s,
                ComputationDelay::OnePeriod => 1.5 * t_s,
            },
            load: self.load,
            speed_source: self.speed_source,
            rad_per_count,
            max_counts_per_step,
            cpr: cpr as i32,
            n_p: self.motor.n_p as i32,
            sensing: self.sensing,
            limits,
            sample_age_max_ns: (limits.sample_age_max as f64 * t_s as f64 * 1e9 + 0.5) as u64,
            step_interval_max_ns: (limits.step_interval_max as f64 * t_s as f64 * 1e9 + 0.5) as u64,
            phase_open_periods_max: (0.25 / t_s) as u32,
            calibration_samples: self.calibration_samples,
            inv_calibration_samples: 1.0 / self.calibration_samples as f32,
            psi_ready: magnetized_fraction * motor.params.psi_r_ref,
            magnetizing_cap: boost * motor.i_sd_ref,
            magnetizing_gain: 2.0 * (boost - 1.0) * motor.i_sd_ref * (1.0 / motor.params.psi_r_ref),
        })
    }
}

fn validate_limits(l: &FaultLimits) -> Result<FaultLimits, ParamError> {
    positive("i_phase_max", l.i_phase_max)?;
    require(
        "i_sense_full_scale",
        l.i_sense_full_scale,
        l.i_sense_full_scale > l.i_phase_max,
        "above i_phase_max",
    )?;
    positive("i_sum_max", l.i_sum_max)?;
    positive("i_offset_max", l.i_offset_max)?;
    positive("u_dc_max", l.u_dc_max)?;
    require(
        "u_dc_min",
        l.u_dc_min,
        l.u_dc_min > 0.0 && l.u_dc_min < l.u_dc_max,
        "in (0, u_dc_max)",
    )?;
    positive("omega_max", l.omega_max)?;
    positive("encoder_timeout", l.encoder_timeout)?;
    require(
        "sample_age_max",
        l.sample_age_max,
        l.sample_age_max > 0.0 && l.sample_age_max < 1.0,
        "in (0, 1) sample periods",
    )?;
    require(
        "step_interval_max",
        l.step_interval_max,
        l.step_interval_max > 1.0 && l.step_interval_max <= 10.0,
        "in (1, 10] sample periods",
    )?;
    positive("temperature_max", l.temperature_max)?;
    positive("magnetizing_timeout", l.magnetizing_timeout)?;
    require(
        "phase_open_current",
        l.phase_open_current,
        l.phase_open_current > 0.0 && l.phase_open_current < l.i_phase_max,
        "in (0, i_phase_max)",
    )?;
    Ok(*l)
}
