//! Gain design: every gain of [`DriveSettings`] from the motor's parameters,
//! its nameplate and the board (docs/gain-design.md).
//!
//! [`design`] takes what a user knows — the motor's equivalent circuit and
//! inertia (identified or from a data sheet), the nameplate, and the board's
//! bus, current limit, period, encoder and sensor noise — and returns
//! settings that [`DriveSettings::try_build`] accepts. Every rule is a
//! function of [`rules`], with its reasoning in docs/gain-design.md; the
//! numbers the rules produce, and the intermediate quantities (σ_Ω, ΔI, |d|,
//! λ_max), are in [`Design`].

pub mod rules;
#[cfg(test)]
mod tests;

use core::fmt;

use crate::current::CurrentSmcSettings;
use crate::drive::{ComputationDelay, DriveSettings, VoltageLimit};
use crate::error::{ParamError, Within, non_negative, positive, require};
use crate::fault::FaultLimits;
use crate::math;
use crate::motor::MotorParams;
use crate::observer::ObserverSettings;
use crate::position::PositionSmcSettings;
use crate::reaching::ReachingLawSettings;
use crate::speed::{AntiWindup, SpeedSmcSettings};
use crate::weakening::FieldWeakeningSettings;

/// A motor's rating plate.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Nameplate {
    /// Rated mechanical output power (W).
    pub power: f32,
    /// Rated line-to-line voltage (V RMS) of the connection used.
    pub voltage: f32,
    /// Rated line current (A RMS) at that voltage.
    pub current: f32,
    /// Rated supply frequency (Hz).
    pub frequency: f32,
    /// Rated speed (rpm).
    pub speed: f32,
}

/// What the nameplate gives, derived and checked by [`Nameplate::try_build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rated {
    /// Pole pairs ⌊60 f/n⌋.
    pub n_p: u32,
    /// Rated slip.
    pub slip: f32,
    /// Rated speed (rad/s, mechanical).
    pub omega: f32,
    /// Supply angular frequency 2πf (rad/s, electrical).
    pub omega_e: f32,
    /// Rated torque P/Ω (N·m).
    pub torque: f32,
    /// Rated phase voltage (V, peak): √2·V/√3.
    pub v_phase: f32,
    /// Rated current (A, peak): √2·I.
    pub i_peak: f32,
}

impl Nameplate {
    /// The paper's motor (docs/design.md §2): 3 kW, 380 V, 6.9 A, 50 Hz,
    /// 1415 rpm.
    pub const PAPER: Self = Self {
        power: 3000.0,
        voltage: 380.0,
        current: 6.9,
        frequency: 50.0,
        speed: 1415.0,
    };

    /// Validates the plate and derives the rated point. The pole pairs come
    /// from the frequency and the speed; a speed that is not 0–15 % below a
    /// synchronous speed is refused as `speed`, a current that a motor of
    /// this power and voltage cannot draw (η·cos φ = P/(√3·V·I) outside
    /// [0.3, 1)) as `current`.
    pub fn try_build(&self) -> Result<Rated, ParamError> {
        let power = positive("power", self.power)?;
        let voltage = positive("voltage", self.voltage)?;
        let current = positive("current", self.current)?;
        let f = require(
            "frequency",
            self.frequency,
            self.frequency >= 1.0 && self.frequency <= 1000.0,
            "in [1, 1000] Hz",
        )?;
        let rpm = positive("speed", self.speed)?;
        let (n_p, slip) = rules::pole_pairs(f, rpm).ok_or(ParamError::new(
            "speed",
            rpm,
            "0-15 % below a synchronous speed 60 f / n_p (n_p = 1..=64)",
        ))?;
        let eta_pf = power / (SQRT_3 * voltage * current);
        require(
            "current",
            current,
            (0.3..1.0).contains(&eta_pf),
            "such that power / (sqrt(3) voltage current) is in [0.3, 1)",
        )?;
        let omega = rpm * core::f32::consts::PI / 30.0;
        Ok(Rated {
            n_p,
            slip,
            omega,
            omega_e: core::f32::consts::TAU * f,
            torque: power / omega,
            v_phase: core::f32::consts::SQRT_2 * voltage / SQRT_3,
            i_peak: core::f32::consts::SQRT_2 * current,
        })
    }
}

const SQRT_3: f32 = 1.732_050_8;

/// The board and the loop: what the design needs besides the motor.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Board {
    /// DC-bus voltage (V) the drive runs at.
    pub u_dc: f32,
    /// Largest phase current (A, peak) the inverter may carry continuously;
    /// the design uses the smaller of this and the motor's rated peak.
    pub i_max: f32,
    /// PWM and current-loop period T_s (s).
    pub t_s: f32,
    /// Computation delay.
    pub delay: ComputationDelay,
    /// Encoder counts per mechanical revolution.
    pub encoder_counts_per_rev: u32,
    /// Current-sensor noise (A RMS per phase).
    pub current_noise_rms: f32,
    /// Radius of the d-priority voltage circle, fraction of V_dc/√3.
    pub voltage_fraction: f32,
    /// Inverter dead time (s).
    pub dead_time: f32,
    /// The fault thresholds.
    pub limits: FaultLimits,
}

impl Board {
    /// The paper's setting as `speed-steps` runs it: 540 V, 15 A (the
    /// motor's rated current is the smaller limit), 5 kHz with one period of delay, 10 000 counts, 20 mA
    /// of sensor noise, no dead time, the paper's fault limits.
    pub const PAPER: Self = Self {
        u_dc: 540.0,
        i_max: 15.0,
        t_s: 2e-4,
        delay: ComputationDelay::OnePeriod,
        encoder_counts_per_rev: 10_000,
        current_noise_rms: 0.02,
        voltage_fraction: 1.0,
        dead_time: 0.0,
        limits: FaultLimits::PAPER,
    };

    fn validate(&self) -> Result<(), ParamError> {
        let l = &self.limits;
        require(
            "u_dc",
            self.u_dc,
            self.u_dc > l.u_dc_min && self.u_dc < l.u_dc_max,
            "between limits.u_dc_min and limits.u_dc_max",
        )?;
        require(
            "i_max",
            self.i_max,
            self.i_max > 0.0 && self.i_max < l.i_phase_max,
            "in (0, limits.i_phase_max)",
        )?;
        require(
            "t_s",
            self.t_s,
            self.t_s >= 1e-6 && self.t_s <= 0.01,
            "in [1e-6, 0.01] s",
        )?;
        if self.encoder_counts_per_rev < 4 {
            return Err(ParamError::new(
                "encoder_counts_per_rev",
                self.encoder_counts_per_rev as f32,
                "at least 4",
            ));
        }
        non_negative("current_noise_rms", self.current_noise_rms)?;
        require(
            "voltage_fraction",
            self.voltage_fraction,
            self.voltage_fraction > 0.0 && self.voltage_fraction <= 1.155,
            "in (0, 1.155]",
        )?;
        require(
            "dead_time",
            self.dead_time,
            self.dead_time >= 0.0 && self.dead_time < 0.1 * self.t_s,
            "in [0, 0.1 t_s)",
        )?;
        Ok(())
    }
}

/// What the drive is designed to do: the load it must hold and the largest
/// position move it must make without overshoot.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Duty {
    /// Largest load torque, as a fraction of rated torque, in [0, 1).
    pub load: f32,
    /// Largest position step (rad, mechanical).
    pub travel: f32,
}

impl Duty {
    /// Two thirds of rated torque; a 480° move (a ±240° square wave).
    pub const DEFAULT: Self = Self {
        load: 2.0 / 3.0,
        travel: 480.0 * core::f32::consts::PI / 180.0,
    };
}

impl Default for Duty {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Why no settings could be designed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DesignError {
    /// An input was refused; the path names it (`nameplate.speed`,
    /// `board.i_max`, `motor.l_m`, `duty.load`, …).
    Input(ParamError),
    /// The inputs are valid, but a rule has no solution; the path names the
    /// input that would have to change.
    Infeasible(ParamError),
    /// The designed settings were refused by [`DriveSettings::try_build`]
    /// (a rule produced a value outside what the drive accepts).
    Settings(ParamError),
}

impl DesignError {
    /// The error inside, whatever its kind.
    pub fn param(&self) -> &ParamError {
        match self {
            Self::Input(e) | Self::Infeasible(e) | Self::Settings(e) => e,
        }
    }
}

impl fmt::Display for DesignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(e) => write!(f, "design input refused: {e}"),
            Self::Infeasible(e) => write!(f, "no design: {e}"),
            Self::Settings(e) => write!(f, "designed settings refused: {e}"),
        }
    }
}

impl core::error::Error for DesignError {}

/// The designed settings and the quantities the rules went through.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Design {
    /// The settings.
    pub settings: DriveSettings,
    /// The rated point from the nameplate.
    pub rated: Rated,
    /// The current limit used, min(board, rated) (A, peak).
    pub i_max: f32,
    /// Rated magnetizing current from the equivalent circuit (A, peak).
    pub i_magnetizing: f32,
    /// The linear voltage limit fraction·V_dc/√3 (V, phase peak).
    pub v_max: f32,
    /// Back-EMF (L_m/L_r)·n_p·Ω_n·ψ_r* at rated speed (V).
    pub e_rated: f32,
    /// The current loops' disturbance bound |d| (V).
    pub d_current: f32,
    /// The current one full-voltage period moves (A).
    pub delta_i: f32,
    /// RMS speed-estimate noise (rad/s).
    pub sigma_omega: f32,
    /// Torque limit K_t·i_sq_max (N·m).
    pub t_max: f32,
    /// The design load torque (N·m).
    pub t_load: f32,
    /// The largest overshoot-free λ before the margin (1/s).
    pub lambda_max: f32,
}

/// Designs the drive for `motor` (its ψ_r* is replaced by the designed one)
/// with the default [`Duty`].
pub fn design(
    motor: &MotorParams,
    nameplate: &Nameplate,
    board: &Board,
) -> Result<DriveSettings, DesignError> {
    design_with(motor, nameplate, board, &Duty::DEFAULT).map(|d| d.settings)
}

fn input<T>(r: Result<T, ParamError>, outer: &'static str) -> Result<T, DesignError> {
    r.within(outer).map_err(DesignError::Input)
}

fn infeasible(
    name: &'static str,
    value: f32,
    why: &'static str,
    outer: &'static str,
) -> DesignError {
    DesignError::Infeasible(ParamError::new(name, value, why).within(outer))
}

/// Designs the drive for `motor` and `duty`, and returns the settings with
/// the quantities the rules used.
pub fn design_with(
    motor: &MotorParams,
    nameplate: &Nameplate,
    board: &Board,
    duty: &Duty,
) -> Result<Design, DesignError> {
    let rated = input(nameplate.try_build(), "nameplate")?;
    input(board.validate(), "board")?;
    input(
        require(
            "load",
            duty.load,
            (0.0..1.0).contains(&duty.load),
            "in [0, 1)",
        ),
        "duty",
    )?;
    input(positive("travel", duty.travel), "duty")?;
    let m0 = input(motor.try_build(), "motor")?;
    if motor.n_p != rated.n_p {
        return Err(infeasible(
            "speed",
            nameplate.speed,
            "consistent with motor.n_p: 60 f / speed gives another pole-pair count",
            "nameplate",
        ));
    }
    let t_s = board.t_s;

    // §2: current limit, flux reference, torque-current limit.
    let i_max = math::min(board.i_max, rated.i_peak);
    let i_magnetizing = rules::magnetizing_current(&m0, rated.v_phase, rated.omega_e);
    let i_sd = rules::i_sd_reference(i_magnetizing, i_max);
    let mut params = *motor;
    params.psi_r_ref = motor.l_m * i_sd;
    let m = input(params.try_build(), "motor")?;
    let i_sq_max = rules::i_sq_limit(i_max, i_sd);

    // §3–§4: current loops.
    let v_max = board.voltage_fraction * board.u_dc / SQRT_3;
    let e_rated = m.lm_over_lr * m.n_p * rated.omega * params.psi_r_ref;
    let omega_s = m.n_p * rated.omega + m.slip(i_sq_max, params.psi_r_ref);
    let d_current = rules::current_disturbance(
        &m,
        e_rated,
        omega_s,
        i_max,
        board.u_dc,
        board.dead_time,
        t_s,
    );
    let k_i = math::min(d_current, v_max);
    let delta_i = rules::current_per_period(&m, v_max, t_s);
    let alpha_i = rules::current_alpha(delta_i);
    let current = |rho: f32| {
        ReachingLawSettings::erl(k_i, rules::DELTA0, alpha_i, rules::P).with_boundary_layer(
            math::max(
                rules::current_epsilon(&m, k_i, rho, t_s),
                rules::EPSILON_NOISE_RATIO * board.current_noise_rms,
            ),
        )
    };

    // §5: observer and the speed-estimate noise; §6: the speed loop's
    // k_Ω from that noise. A large inertia over its torque asks for a small
    // speed noise: the observer is slowed (to no less than
    // rules::OBSERVER_BANDWIDTH_MIN) until k_Ω reaches K_OMEGA_MIN, and
    // below that the loop keeps the slower k_Ω down to K_OMEGA_FLOOR.
    let mut observer = ObserverSettings {
        bandwidth: rules::observer_bandwidth(t_s),
    };
    let noise = |o: &ObserverSettings| {
        rules::speed_noise(&m, o, t_s, board.encoder_counts_per_rev).ok_or(infeasible(
            "t_s",
            t_s,
            "a period the observer accepts",
            "board",
        ))
    };
    let mut sigma_omega = noise(&observer)?;
    let mut k_omega = rules::k_omega(params.j, sigma_omega, rated.torque, t_s);
    let load_jump = |o: &ObserverSettings| {
        rules::load_count_step(&m, o, t_s, board.encoder_counts_per_rev).unwrap_or(0.0)
    };
    while (-k_omega < rules::K_OMEGA_MIN
        || load_jump(&observer) > rules::LOAD_COUNT_FRACTION * rated.torque)
        && observer.bandwidth * 0.8 >= rules::OBSERVER_BANDWIDTH_MIN
    {
        observer.bandwidth *= 0.8;
        sigma_omega = noise(&observer)?;
        k_omega = rules::k_omega(params.j, sigma_omega, rated.torque, t_s);
    }
    if -k_omega < rules::K_OMEGA_FLOOR {
        return Err(infeasible(
            "encoder_counts_per_rev",
            board.encoder_counts_per_rev as f32,
            "fine enough that the speed-noise rule leaves |k_omega| >= 5 1/s",
            "board",
        ));
    }

    // §6: speed loop.
    let t_max = m.k_t * i_sq_max;
    let t_load = duty.load * rated.torque;
    let a_max = t_max / params.j;
    let beta = rules::beta(a_max);
    let eps_omega = rules::speed_epsilon(beta, k_omega, sigma_omega);
    let outer_erl = |k: f32, eps: f32| {
        ReachingLawSettings::erl(k, rules::DELTA0, rules::OUTER_ALPHA, rules::P)
            .with_boundary_layer(eps)
    };

    // §7: position loop.
    if !(t_max > t_load) {
        return Err(infeasible(
            "load",
            duty.load,
            "below the torque limit K_t i_sq_max / rated torque",
            "duty",
        ));
    }
    let a_acc = (t_max + t_load) / params.j;
    let a_dec = (t_max - t_load) / params.j;
    let lambda_max = rules::lambda_max(a_acc, a_dec, duty.travel);
    let k_theta = rules::k_theta(t_max, t_load, m.k_t);
    let count_step = rules::count_step(&m, &observer, t_s, board.encoder_counts_per_rev).ok_or(
        infeasible("t_s", t_s, "a period the observer accepts", "board"),
    )?;
    let eps_theta = math::max(
        rules::position_epsilon(m.b, k_theta, k_omega),
        rules::EPSILON_COUNT_RATIO * count_step,
    );

    let mut s = DriveSettings::digital(t_s);
    s.motor = params;
    s.delay = board.delay;
    s.speed = SpeedSmcSettings {
        k_omega,
        reaching: outer_erl(beta, eps_omega),
        i_sq_max,
        anti_windup: AntiWindup::Track,
    };
    let layer_rate = m.b * k_theta / eps_theta;
    s.position = PositionSmcSettings {
        lambda: math::max(
            rules::LAMBDA_MARGIN * lambda_max,
            rules::LAMBDA_LAYER_FRACTION * layer_rate,
        ),
        braking: rules::BRAKING_MARGIN * a_dec,
        reaching: outer_erl(k_theta, eps_theta),
        i_sq_max,
    };
    let v_dead = rules::dead_time_voltage(board.u_dc, board.dead_time, t_s);
    let rho = |base: f32, cap: f32| rules::rho(base, cap, &m, v_dead, i_sd, t_s);
    s.current_speed = CurrentSmcSettings {
        reaching_d: current(rho(rules::RHO_D, rules::RHO_MAX)),
        reaching_q: current(rho(rules::RHO_Q, rules::RHO_Q_MAX)),
    };
    s.current_position = CurrentSmcSettings {
        reaching_d: current(rho(rules::RHO_POSITION, rules::RHO_MAX)),
        reaching_q: current(rho(rules::RHO_POSITION, rules::RHO_Q_MAX)),
    };
    s.observer = observer;
    s.voltage_limit = VoltageLimit::DPriority {
        fraction: board.voltage_fraction,
    };
    s.encoder_counts_per_rev = board.encoder_counts_per_rev;
    s.limits = board.limits;
    s.magnetizing_boost = rules::magnetizing_boost(i_max, i_sd);
    s.current_slew = Some(rules::current_slew(i_max, board.t_s));
    s.limits.magnetizing_timeout = math::max(
        board.limits.magnetizing_timeout,
        rules::magnetizing_timeout(params.l_r / params.r_r, s.magnetized_fraction),
    );
    // The board's dead time fed forward (a board fact: the PWM timer's
    // dead-time setting), t_d/T_s·u_dc a leg, building up over 2 % of the
    // current limit; the devices' drops are not known before commissioning
    // measures the whole error.
    if board.dead_time > 0.0 {
        s.inverter_compensation = crate::drive::InverterCompensation::PhaseError {
            volts: board.dead_time / t_s * board.u_dc,
            i_0: 0.02 * i_max,
        };
    }
    s.speed_lead = crate::drive::SpeedLead::Reversal;
    // The MRAS's reference model reads the commanded voltage: frozen where
    // the compensated dead time's residual is not small against the
    // back-EMF, and at a held position (rules::mras_frequency_floor),
    // docs/adaptation.md. Its gains follow the rotor's time constant
    // (rules::mras_k_i), its current floor the rated d-current.
    if let crate::adapt::RotorAdaptation::Mras(mras) = s.rotor_adaptation {
        s.rotor_adaptation = crate::adapt::RotorAdaptation::Mras(crate::adapt::MrasSettings {
            filtered_gate: true,
            k_p: rules::MRAS_K_P,
            k_i: rules::mras_k_i(params.l_r / params.r_r, t_s),
            omega_s_dot_max: rules::mras_transient_gate(m.n_p, a_acc, mras.omega_s_dot_max),
            i_sq_min: rules::MRAS_RHO_MIN * i_sd,
            omega_s_min: math::max(
                mras.omega_s_min,
                rules::mras_frequency_floor(
                    v_dead,
                    params.l_r / params.l_m,
                    params.psi_r_ref,
                    rated.slip * rated.omega_e,
                ),
            ),
            ..mras
        });
    }
    // The weakener's loop closes through the rotor flux: its crossover
    // follows the rotor (rules::weakening_bandwidth).
    // Its reserve leaves the d loop's switching term room on the circle
    // (rules::weakening_reserve).
    if let FieldWeakeningSettings::VoltageFeedback {
        filter_tau,
        i_sd_min,
        ..
    } = s.field_weakening
    {
        let k_d = math::max(
            s.current_speed.reaching_d.k,
            s.current_position.reaching_d.k,
        );
        s.field_weakening = FieldWeakeningSettings::VoltageFeedback {
            reserve: rules::weakening_reserve(k_d, v_max),
            bandwidth: rules::weakening_bandwidth(params.l_r / params.r_r),
            filter_tau,
            rate: rules::weakening_rate(i_sd),
            i_sd_min,
        };
    }
    s.current_disturbance = crate::drive::CurrentDisturbance::DAxis {
        time_constant: rules::d_disturbance_time_constant(t_s),
    };
    s.try_build().map_err(DesignError::Settings)?;
    Ok(Design {
        settings: s,
        rated,
        i_max,
        i_magnetizing,
        v_max,
        e_rated,
        d_current,
        delta_i,
        sigma_omega,
        t_max,
        t_load,
        lambda_max,
    })
}
