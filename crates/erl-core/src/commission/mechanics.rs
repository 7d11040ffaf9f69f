//! The mechanical stage: inertia J and friction from speed-controlled runs
//! with the gains designed from the electrical parameters.
//!
//! # Method
//! The drive runs in speed mode; this stage only sets the references and
//! reads the speed and the torque estimate T̂_e = (3/2)·n_p·(L_m/L_r)·ψ̂_rd·i_sq.
//! 1. Two steady speeds Ω₁ < Ω₂: the mean torque at each is the friction
//!    there, T_f(Ω) = T_c + f_v·Ω: their difference gives f_v, the rest T_c.
//! 2. Ramps between Ω₁ and Ω₂, up at +a and down at −a over the same speed
//!    band: J·(dΩ/dt) = T_e − T_f(Ω), and with the friction the same on both
//!    ramps, J = (T̄_up − T̄_down)/(ā_up − ā_down), the accelerations ā
//!    fitted to the speed itself (not taken from the reference), the torques
//!    averaged over the middle of each ramp. Repeated pairs give the
//!    repeatability. If the acceleration torque is too small against the
//!    friction to measure (under a tenth of the torque limit), the ramps
//!    become steeper and the pair is repeated.

use super::fit::LineFit;
use super::{IdError, Reason, Stage};
use crate::drive::SpeedReference;
use crate::error::{ParamError, positive, require};
use crate::math;

/// Settings of the mechanical stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicsSettings {
    /// Sample period (s).
    pub t_s: f32,
    /// The lower and upper steady speed (rad/s, mechanical).
    pub omega: [f32; 2],
    /// The drive's torque limit (N·m).
    pub t_max: f32,
    /// The first ramps' acceleration (rad/s²).
    pub accel: f32,
    /// Ramp pairs to average.
    pub pairs: u32,
    /// Time limit of the whole stage (s).
    pub timeout: f32,
}

/// Validated settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicsPlan {
    s: MechanicsSettings,
    hold_steps: u32,
    timeout_steps: u32,
}

impl MechanicsSettings {
    /// Validates and derives the plan.
    pub fn try_build(&self) -> Result<MechanicsPlan, ParamError> {
        let t_s = positive("t_s", self.t_s)?;
        let lo = positive("omega", self.omega[0])?;
        require(
            "omega",
            self.omega[1],
            self.omega[1] > 1.5 * lo,
            "the upper speed above 1.5 × the lower",
        )?;
        positive("t_max", self.t_max)?;
        positive("accel", self.accel)?;
        if self.pairs == 0 || self.pairs > 16 {
            return Err(ParamError::new(
                "pairs",
                self.pairs as f32,
                "an integer in 1..=16",
            ));
        }
        let timeout = positive("timeout", self.timeout)?;
        Ok(MechanicsPlan {
            s: *self,
            hold_steps: (1.0 / t_s) as u32,
            timeout_steps: (timeout / t_s) as u32,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Going to or holding speed k: settle, then measure.
    Hold { k: usize, measuring: bool },
    /// A ramp, up or down.
    Ramp { up: bool },
    /// Back to standstill.
    Stop,
}

/// What the mechanical stage found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicsResult {
    /// Inertia J (kg·m²).
    pub j: f32,
    /// Viscous friction f_v (N·m·s/rad).
    pub f_v: f32,
    /// Constant friction T_c (N·m).
    pub t_c: f32,
    /// Largest relative deviation of one pair's J from the mean.
    pub j_spread: f32,
    /// The acceleration used (rad/s²).
    pub accel: f32,
}

/// What one step asks of the drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MechanicsOutput {
    /// The speed reference for this period.
    Reference(SpeedReference),
    /// Finished, back at standstill.
    Done(MechanicsResult),
}

/// The sums of one ramp's middle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct RampSums {
    speed: LineFit,
    torque: f64,
    n: f64,
}

/// The running mechanical stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mechanics {
    p: MechanicsPlan,
    phase: Phase,
    steps: u32,
    total: u32,
    reference: f32,
    accel: f32,
    hold_torque: [f64; 2],
    hold_n: f64,
    ramp: RampSums,
    /// The last down ramp's acceleration and mean torque.
    down: Option<(f64, f64)>,
    j: [f32; 16],
    pairs: usize,
    result: Option<MechanicsResult>,
}

impl Mechanics {
    /// Starts at standstill.
    pub fn new(p: MechanicsPlan) -> Self {
        Self {
            p,
            phase: Phase::Hold {
                k: 0,
                measuring: false,
            },
            steps: 0,
            total: 0,
            reference: 0.0,
            accel: p.s.accel,
            hold_torque: [0.0; 2],
            hold_n: 0.0,
            ramp: RampSums::default(),
            down: None,
            j: [0.0; 16],
            pairs: 0,
            result: None,
        }
    }

    /// One period with the drive's speed Ω (rad/s) and torque estimate T̂_e
    /// (N·m) of this step.
    pub fn step(&mut self, omega: f32, t_e: f32) -> Result<MechanicsOutput, IdError> {
        let s = self.p.s;
        self.steps += 1;
        self.total += 1;
        if self.total > self.p.timeout_steps {
            return Err(IdError::new(
                Stage::Mechanics,
                Reason::Timeout,
                self.total as f32,
            ));
        }
        let mut omega_dot = 0.0;
        match self.phase {
            Phase::Hold { k, measuring } => {
                // Approach at the ramp's acceleration, settle one second,
                // measure one second.
                let target = s.omega[k];
                let d = target - self.reference;
                let step = self.accel * s.t_s;
                if math::abs(d) > step {
                    self.reference += math::copysign(step, d);
                    omega_dot = math::copysign(self.accel, d);
                    self.steps = 0;
                } else {
                    self.reference = target;
                    if measuring {
                        self.hold_torque[k] += f64::from(t_e);
                        self.hold_n += 1.0;
                    }
                    if self.steps >= self.p.hold_steps {
                        self.steps = 0;
                        if !measuring {
                            self.phase = Phase::Hold { k, measuring: true };
                            self.hold_n = 0.0;
                        } else {
                            self.hold_torque[k] /= self.hold_n;
                            self.phase = if k == 0 {
                                Phase::Hold {
                                    k: 1,
                                    measuring: false,
                                }
                            } else {
                                Phase::Ramp { up: false }
                            };
                        }
                    }
                }
            }
            Phase::Ramp { up } => {
                let (from, to) = if up {
                    (s.omega[0], s.omega[1])
                } else {
                    (s.omega[1], s.omega[0])
                };
                let sign = if up { 1.0 } else { -1.0 };
                if (sign * (self.reference - to)) < 0.0 {
                    self.reference += sign * self.accel * s.t_s;
                    omega_dot = sign * self.accel;
                }
                // The middle 60 % of the band, by the measured speed.
                let x = (omega - from) / (to - from);
                if (0.2..=0.8).contains(&x) {
                    let r = &mut self.ramp;
                    r.speed
                        .add(f64::from(self.total) * f64::from(s.t_s), f64::from(omega));
                    r.torque += f64::from(t_e);
                    r.n += 1.0;
                }
                // The ramp ends when the speed, not only the reference, is
                // through the band: a ramp steeper than the torque limit
                // allows leaves the speed behind its reference, and is
                // measured where the speed really is.
                if (sign * (self.reference - to)) >= 0.0 {
                    self.reference = to;
                    omega_dot = 0.0;
                    if x > 0.8 {
                        self.end_of_ramp(up)?;
                    }
                }
            }
            Phase::Stop => {
                let step = self.accel * s.t_s;
                if self.reference > step {
                    self.reference -= step;
                    omega_dot = -self.accel;
                } else {
                    self.reference = 0.0;
                    if self.steps > self.p.hold_steps
                        && let Some(r) = self.result
                    {
                        return Ok(MechanicsOutput::Done(r));
                    }
                }
            }
        }
        Ok(MechanicsOutput::Reference(SpeedReference {
            omega: self.reference,
            omega_dot,
        }))
    }

    fn end_of_ramp(&mut self, up: bool) -> Result<(), IdError> {
        let r = self.ramp;
        self.ramp = RampSums::default();
        let a = r
            .speed
            .line()
            .ok_or(IdError::new(Stage::Mechanics, Reason::Implausible, 0.0))?
            .b;
        let t = r.torque / r.n.max(1.0);
        if up {
            let (a_down, t_down) = self.down.take().unwrap_or((0.0, 0.0));
            let dt = t - t_down;
            if !(a > 0.0 && a_down < 0.0) {
                return Err(IdError::new(
                    Stage::Mechanics,
                    Reason::Implausible,
                    a as f32,
                ));
            }
            // The acceleration torque against the limit: steeper ramps
            // when it is too small to measure.
            let s = self.p.s;
            if dt.abs() < 0.2 * f64::from(s.t_max) && self.accel < 1e4 {
                self.accel *= 2.0;
            } else {
                // `pairs` stays below the array's length (the stage ends
                // at `s.pairs`, validated at most that): `get_mut`, so the
                // image keeps no bounds check.
                if let Some(slot) = self.j.get_mut(self.pairs) {
                    *slot = (dt / (a - a_down)) as f32;
                }
                self.pairs += 1;
            }
            if self.pairs >= s.pairs as usize {
                self.finish()?;
                self.phase = Phase::Stop;
                self.steps = 0;
                return Ok(());
            }
            self.phase = Phase::Ramp { up: false };
        } else {
            self.down = Some((a, t));
            self.phase = Phase::Ramp { up: true };
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), IdError> {
        let s = self.p.s;
        let js = self.j.get(..self.pairs).unwrap_or(&self.j);
        let j = js.iter().sum::<f32>() / js.len() as f32;
        if !(j > 0.0) {
            return Err(IdError::new(Stage::Mechanics, Reason::Implausible, j));
        }
        let spread = js.iter().map(|x| math::abs(x - j) / j).fold(0.0, math::max);
        let f_v = ((self.hold_torque[1] - self.hold_torque[0]) / f64::from(s.omega[1] - s.omega[0]))
            as f32;
        let t_c = self.hold_torque[0] as f32 - f_v * s.omega[0];
        self.result = Some(MechanicsResult {
            j,
            f_v,
            t_c,
            j_spread: spread,
            accel: self.accel,
        });
        Ok(())
    }
}

/// The electromagnetic torque (N·m) from the air-gap power: the realized
/// voltage `u` (V) and current `i` (A) in the frame turning at `omega_s`
/// (rad/s, electrical), T_e = (3/2)·n_p·(u·i − R_s·|i|²)/ω_s. It needs only
/// R_s, not the flux model: a flux estimate x % off scales K_t·i_sq and the
/// inertia with it, while this estimate's errors (the voltage's delay in
/// the turning frame, the inverter's residual error) are the same on the
/// ramp up and the ramp down at the same speed and cancel in
/// J = ΔT/Δa. `None` below 1 rad/s of frame speed.
pub fn airgap_torque(
    u: crate::transforms::Dq,
    i: crate::transforms::Dq,
    omega_s: f32,
    r_s: f32,
    n_p: u32,
) -> Option<f32> {
    if !(math::abs(omega_s) >= 1.0) {
        return None;
    }
    let p = u.d * i.d + u.q * i.q - r_s * (i.d * i.d + i.q * i.q);
    Some(1.5 * n_p as f32 * p / omega_s)
}
