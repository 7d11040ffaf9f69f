//! What goes in and out of the drive: references, measurements, the PWM
//! command and the telemetry.

use crate::time::Instant;
use crate::transforms::Dq;

/// Speed reference with its derivative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedReference {
    /// Ω* (rad/s).
    pub omega: f32,
    /// dΩ*/dt (rad/s²); 0 for steps.
    pub omega_dot: f32,
}

/// Position reference with its derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionReference {
    /// θ* (rad).
    pub theta: f32,
    /// dθ*/dt (rad/s).
    pub theta_dot: f32,
    /// d²θ*/dt² (rad/s²).
    pub theta_ddot: f32,
}

/// One period's measurements, as the hardware delivers them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurements {
    /// When this step runs.
    pub now: Instant,
    /// Phase currents a, b, c (A), sensor offsets *not* removed; `None` if
    /// the conversion did not complete.
    pub i_abc: Option<[f32; 3]>,
    /// When the currents were sampled.
    pub i_sampled_at: Instant,
    /// DC-bus voltage (V).
    pub u_dc: Option<f32>,
    /// Encoder counter, free-running and wrapping.
    pub encoder_count: Option<u32>,
    /// Measured mechanical speed (rad/s), used with [`SpeedSource::Sensor`](super::SpeedSource::Sensor).
    pub speed: Option<f32>,
    /// Measured load torque (N·m), used with [`LoadCompensation::Measured`](super::LoadCompensation::Measured).
    pub load_torque: Option<f32>,
    /// Power-stage temperature (°C), if the board has a sensor.
    pub temperature: Option<f32>,
    /// The hardware overcurrent (break) input is active.
    pub hardware_fault: bool,
}

/// What the inverter must do for the next period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PwmCommand {
    /// All switches off (the safe state).
    Off,
    /// Switch with these upper-switch duties of legs a, b, c, in [0, 1].
    On([f32; 3]),
}

/// Everything the step computed, for telemetry and plots.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// Mode code ([`Mode::code`](super::Mode::code)).
    pub mode: u8,
    /// Phase currents with offsets removed (A).
    pub i_abc: [f32; 3],
    /// Stator current in the controller's frame (A).
    pub i_dq: Dq,
    /// Current references (A).
    pub i_dq_ref: Dq,
    /// Realized stator voltage in the controller's frame (V); while a
    /// standstill or encoder commissioning stage runs, the stationary
    /// frame's (d = α along phase a, q = β).
    pub u_dq: Dq,
    /// Voltage reference before the modulator's limit (V).
    pub u_dq_ref: Dq,
    /// The modulator limited the voltage.
    pub u_saturated: bool,
    /// DC-bus voltage (V).
    pub u_dc: f32,
    /// Duties a, b, c (0 when off).
    pub duties: [f32; 3],
    /// Estimated rotor flux ψ̂_rd (Wb).
    pub psi_rd_est: f32,
    /// Flux angle θ_s at the sample (rad).
    pub theta_s: f32,
    /// Frame speed ω_s (rad/s, electrical).
    pub omega_s: f32,
    /// Speed the controllers used (rad/s).
    pub omega: f32,
    /// Observer speed Ω̂ (rad/s).
    pub omega_est: f32,
    /// Observer load torque T̂_L (N·m).
    pub t_l_est: f32,
    /// Electromagnetic torque estimate K_t(ψ̂) i_sq (N·m).
    pub t_e_est: f32,
    /// Encoder position (rad, mechanical, unwrapped).
    pub theta: f32,
    /// Speed reference (rad/s).
    pub omega_ref: f32,
    /// Position reference (rad).
    pub theta_ref: f32,
    /// S_Ω (rad/s).
    pub s_speed: f32,
    /// S_θ (rad/s).
    pub s_position: f32,
    /// S_d, S_q (A).
    pub s_dq: Dq,
    /// Rotor-resistance estimate R̂_r (Ω): the nominal R_r when the
    /// adaptation is off.
    pub r_r_est: f32,
    /// The rotor-resistance adaptation's gate this period
    /// ([`MrasGate`](crate::adapt::MrasGate) as its code): 0 adapting, or
    /// why the estimate is frozen.
    pub r_r_gate: u8,
}
