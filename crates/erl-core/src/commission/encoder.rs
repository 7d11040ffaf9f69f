//! The encoder stage: the field turned slowly with the shaft free, the
//! encoder's counts compared with the field's angle.
//!
//! # Method
//! A current vector of the rated magnetizing current turns at ω_f (a tenth of
//! the rated frequency, reached by a ramp), held by a PI in its own frame.
//! The rotor follows it as an induction machine does, at ω_f/n_p less the
//! slip its friction needs. The ramp never leads the rotor by more than a
//! slip ω_sl = 1/(2τ_r) (the field's speed is at most n_p·|Ω̂| + ω_sl, Ω̂ from
//! the counts' magnitude): near the torque's peak at 1/τ_r, so that a rotor
//! of any inertia is pulled up to speed instead of falling behind a ramp it
//! cannot follow (beyond the peak its torque falls with the slip, and a
//! 1 MW rotor stalled at a slip of 70/τ_r). Once the count rate is steady,
//! the counts over whole field turns give
//!
//! counts per revolution ≈ Σcounts · 2π·n_p / Δθ_f,
//!
//! and their sign the direction against the phase sequence (a-b-c turning
//! positive, docs/design.md §3). The slip is not removed: with the shaft free
//! it is the friction's, a few 10⁻⁴ of ω_f, so the measurement checks the
//! configured counts (within [`COUNTS_TOLERANCE`]) rather than replacing them;
//! an index pulse would be needed for an exact count, and the boards' encoder
//! inputs have none wired.
//!
//! # The no-load flux
//! Over the same field turns the machine runs at no load (the slip is the
//! friction's) with the magnetizing current i_m held in the field's d axis:
//! its stator flux is ψ_s = L_s(ψ)·i_m and the q voltage the PI applies is
//! ω_f·ψ_s (the inverter's error lies along the current, in d, and R_s·i_q
//! averages to nothing). The mean of v_q/ω_f is one point of the magnetizing
//! curve measured where the drive will run, at the current of the rated
//! point, independent of the standstill curve's integrals
//! ([`EncoderResult::psi_s`]).

use super::{IdError, Reason, Stage};
use crate::error::{ParamError, positive};
use crate::math;
use crate::transforms::{Abc, AlphaBeta, Rotation, clarke, inverse_park, park};

/// The measured counts may differ from the configured ones by this fraction.
pub const COUNTS_TOLERANCE: f32 = 0.01;

/// Settings of the encoder stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderCheckSettings {
    /// Sample period (s).
    pub t_s: f32,
    /// The current vector's magnitude (A): the rated magnetizing current.
    pub i_m: f32,
    /// The field's final speed ω_f (rad/s, electrical).
    pub omega_f: f32,
    /// Pole pairs.
    pub n_p: u32,
    /// The encoder's configured counts per revolution.
    pub counts: u32,
    /// The PI's plant: transient inductance (H) and resistance (Ω).
    pub l_sigma: f32,
    /// Resistance of the current path (Ω).
    pub r: f32,
    /// Voltage limit (V).
    pub v_max: f32,
    /// Time limit of the whole stage (s).
    pub timeout: f32,
    /// The field's largest lead over the rotor while it speeds up (rad/s,
    /// electrical): 1/(2τ_r).
    pub slip: f32,
    /// The inverter's error per leg fed forward (V; 0 for none) and the
    /// current over which it builds up (A), as the drive's
    /// `InverterCompensation`: uncompensated, the dead time's error leaks
    /// into the q voltage the no-load flux is read from (1 % on a 2.3 kV
    /// stack with 3 µs of dead time).
    pub inverter_volts: f32,
    /// See `inverter_volts`.
    pub inverter_i0: f32,
}

/// Validated settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderCheckPlan {
    s: EncoderCheckSettings,
    kp: f32,
    ki_t_s: f32,
    ramp_steps: u32,
    window: u32,
    timeout_steps: u32,
    /// Periods of the speed estimate's window during the ramp.
    speed_window: u32,
    /// Periods without a count during the ramp before the stage stops.
    stall_steps: u32,
}

impl EncoderCheckSettings {
    /// Validates and derives the plan.
    pub fn try_build(&self) -> Result<EncoderCheckPlan, ParamError> {
        let t_s = positive("t_s", self.t_s)?;
        positive("i_m", self.i_m)?;
        positive("omega_f", self.omega_f)?;
        if self.n_p == 0 {
            return Err(ParamError::new("n_p", 0.0, "at least 1"));
        }
        if self.counts < 4 {
            return Err(ParamError::new("counts", self.counts as f32, "at least 4"));
        }
        let l = positive("l_sigma", self.l_sigma)?;
        let r = positive("r", self.r)?;
        positive("v_max", self.v_max)?;
        let timeout = positive("timeout", self.timeout)?;
        positive("slip", self.slip)?;
        if !(self.inverter_volts >= 0.0) {
            return Err(ParamError::new(
                "inverter_volts",
                self.inverter_volts,
                "at least 0",
            ));
        }
        if self.inverter_volts > 0.0 {
            positive("inverter_i0", self.inverter_i0)?;
        }
        let omega_c = math::min(1.0 / (10.0 * t_s), 2000.0);
        Ok(EncoderCheckPlan {
            s: *self,
            kp: omega_c * l,
            ki_t_s: omega_c * r * t_s,
            ramp_steps: (1.0 / t_s) as u32,
            window: (0.25 / t_s) as u32,
            timeout_steps: (timeout / t_s) as u32,
            speed_window: math::max(0.01 / t_s, 1.0) as u32,
            stall_steps: (2.0 / t_s) as u32,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// The field accelerates to ω_f.
    Ramp,
    /// Waiting for a steady count rate.
    Settle,
    /// Counting over whole field turns.
    Measure,
    /// The field decelerates, then the current goes to zero.
    Stop,
}

/// What the encoder stage found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderResult {
    /// +1 when the counts rise with the a-b-c sequence, −1 when they fall.
    pub direction: i8,
    /// The counts per revolution measured (slip not removed).
    pub counts_measured: f32,
    /// The configured counts, confirmed.
    pub counts: u32,
    /// Mechanical revolutions measured over.
    pub revolutions: f32,
    /// The no-load stator flux at the stage's current (Wb): the mean q
    /// voltage over the field's speed.
    pub psi_s: f32,
    /// The mean d current it was measured at (A).
    pub i_d: f32,
}

/// What one step asks of the inverter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EncoderOutput {
    /// Apply this voltage (V, αβ).
    Voltage(AlphaBeta),
    /// Finished.
    Done(EncoderResult),
}

/// The running encoder stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderCheck {
    p: EncoderCheckPlan,
    phase: Phase,
    steps: u32,
    total_steps: u32,
    omega: f32,
    theta: f32,
    /// The PI's integrators in the field frame (V).
    x: [f32; 2],
    win_counts: i64,
    win_n: u32,
    last_rate: Option<f64>,
    /// The field's speed limit from the rotor's (rad/s, electrical).
    follow: f32,
    /// Σv_q, Σi_d and their count over the measurement (the no-load flux).
    sum_vq: f64,
    sum_id: f64,
    sum_n: u32,
    /// Periods of the ramp since the last count.
    idle: u32,
    counts: i64,
    field_angle: f64,
    /// The counts and the field's angle at the measurement's half (an
    /// angle of zero: not reached yet).
    half: (i64, f64),
    result: Option<EncoderResult>,
}

impl EncoderCheck {
    /// The plan this run was built from.
    pub(crate) fn plan(&self) -> EncoderCheckPlan {
        self.p
    }

    /// The speed the field (and the current vector) turns at now (rad/s,
    /// electrical).
    pub(crate) fn field_speed(&self) -> f32 {
        self.omega
    }

    /// Starts with the field at rest on α.
    pub fn new(p: EncoderCheckPlan) -> Self {
        Self {
            p,
            phase: Phase::Ramp,
            steps: 0,
            total_steps: 0,
            omega: 0.0,
            theta: 0.0,
            x: [0.0; 2],
            win_counts: 0,
            win_n: 0,
            last_rate: None,
            follow: p.s.slip,
            idle: 0,
            sum_vq: 0.0,
            sum_id: 0.0,
            sum_n: 0,
            counts: 0,
            field_angle: 0.0,
            half: (0, 0.0),
            result: None,
        }
    }

    /// One period: the phase currents (A, offsets removed) and the encoder
    /// counts since the last step.
    pub fn step(&mut self, i_abc: [f32; 3], d_count: i32) -> Result<EncoderOutput, IdError> {
        let s = self.p.s;
        self.steps += 1;
        self.total_steps += 1;
        if self.total_steps > self.p.timeout_steps {
            return Err(IdError::new(
                Stage::Encoder,
                Reason::Timeout,
                self.total_steps as f32,
            ));
        }
        match self.phase {
            Phase::Ramp => {
                self.follow_rotor(d_count)?;
                let ramp = s.omega_f * math::min(self.steps as f32 / self.p.ramp_steps as f32, 1.0);
                self.omega = math::max(self.omega, math::min(ramp, self.follow));
                if self.omega >= s.omega_f {
                    self.omega = s.omega_f;
                    self.next(Phase::Settle);
                }
            }
            Phase::Settle => {
                self.win_counts += i64::from(d_count);
                self.win_n += 1;
                if self.win_n >= self.p.window {
                    let rate = self.win_counts as f64 / f64::from(self.win_n);
                    self.win_counts = 0;
                    self.win_n = 0;
                    let expected = f64::from(s.counts) * f64::from(s.omega_f) * f64::from(s.t_s)
                        / (core::f64::consts::TAU * f64::from(s.n_p));
                    if let Some(prev) = self.last_rate.replace(rate)
                        && (rate - prev).abs() <= 5e-4 * rate.abs().max(1e-2 * expected)
                    {
                        self.check_moving(rate, expected)?;
                        self.next(Phase::Measure);
                    }
                }
            }
            Phase::Measure => {
                self.counts += i64::from(d_count);
                self.field_angle += f64::from(self.omega) * f64::from(s.t_s);
                // Four field turns, at least one mechanical revolution.
                let turns = 4.0f64.max(f64::from(s.n_p));
                let full = turns * core::f64::consts::TAU;
                if self.half.1 == 0.0 && self.field_angle >= 0.5 * full {
                    self.half = (self.counts, self.field_angle);
                }
                if self.field_angle >= full {
                    let measured = self.counts as f64 * core::f64::consts::TAU * f64::from(s.n_p)
                        / self.field_angle;
                    // A heavy rotor on a slow field hunts about its speed,
                    // and two windows can agree at a swing's turning point:
                    // halves whose rates c₁/a₁ and c₂/a₂ disagree by more
                    // than a quarter of the tolerance measure the swing, not
                    // the encoder (a 922 kW rotor's read 2 % off). Measure
                    // again; the stage's limit bounds the repeats. (Cross
                    // products in f32: a few 10⁴ counts, 10⁻⁷ relative.)
                    let (c1, a1) = self.half;
                    let x = c1 as f32 * (self.field_angle - a1) as f32;
                    let y = (self.counts - c1) as f32 * a1 as f32;
                    let apart = math::abs(x - y);
                    let bound = 0.25 * COUNTS_TOLERANCE * math::max(math::abs(x), math::abs(y));
                    if a1 > 0.0 && !(apart <= bound) {
                        self.restart_measure();
                    } else {
                        self.result = Some(self.verdict(measured)?);
                        self.next(Phase::Stop);
                    }
                }
            }
            Phase::Stop => {
                let left = 1.0 - self.steps as f32 / self.p.ramp_steps as f32;
                self.omega = s.omega_f * math::max(left, 0.0);
                if left <= 0.0
                    && let Some(r) = self.result
                {
                    return Ok(EncoderOutput::Done(r));
                }
            }
        }
        self.theta = math::wrap_pi(self.theta + self.omega * s.t_s);
        Ok(EncoderOutput::Voltage(self.pi(i_abc)))
    }

    /// During the ramp: the rotor's speed from the counts' magnitude over
    /// a short window, and the field's limit a slip ahead of it; no count
    /// at all for two seconds stops the stage (a locked shaft or a cut
    /// encoder: the field at the slip turns any free rotor by many counts).
    fn follow_rotor(&mut self, d_count: i32) -> Result<(), IdError> {
        let s = self.p.s;
        self.win_counts += i64::from(d_count);
        self.win_n += 1;
        if d_count == 0 {
            self.idle += 1;
            if self.idle > self.p.stall_steps {
                return Err(IdError::new(Stage::Encoder, Reason::NoCounts, 0.0));
            }
        } else {
            self.idle = 0;
        }
        if self.win_n >= self.p.speed_window {
            let counts = self.win_counts.unsigned_abs() as f32;
            let omega_m =
                counts * core::f32::consts::TAU / (s.counts as f32 * self.win_n as f32 * s.t_s);
            self.follow = s.n_p as f32 * omega_m + s.slip;
            self.win_counts = 0;
            self.win_n = 0;
        }
        Ok(())
    }

    fn next(&mut self, phase: Phase) {
        self.phase = phase;
        self.steps = 0;
        self.win_counts = 0;
        self.win_n = 0;
    }

    /// The measurement from its start: the counts, the field's angle and
    /// the no-load flux's sums.
    fn restart_measure(&mut self) {
        self.counts = 0;
        self.field_angle = 0.0;
        self.half = (0, 0.0);
        self.sum_vq = 0.0;
        self.sum_id = 0.0;
        self.sum_n = 0;
    }

    /// The rotor turns, the right way, in the settle phase.
    fn check_moving(&self, rate: f64, expected: f64) -> Result<(), IdError> {
        if rate.abs() < 0.05 * expected {
            return Err(IdError::new(Stage::Encoder, Reason::NoCounts, rate as f32));
        }
        if rate < 0.0 {
            return Err(IdError::new(Stage::Encoder, Reason::Reversed, rate as f32));
        }
        Ok(())
    }

    fn verdict(&self, measured: f64) -> Result<EncoderResult, IdError> {
        let s = self.p.s;
        let c = f64::from(s.counts);
        if !((measured - c).abs() <= f64::from(COUNTS_TOLERANCE) * c) {
            return Err(IdError::new(
                Stage::Encoder,
                Reason::CountsMismatch,
                measured as f32,
            ));
        }
        let n = f64::from(self.sum_n.max(1));
        Ok(EncoderResult {
            direction: 1,
            counts_measured: measured as f32,
            counts: s.counts,
            revolutions: (self.counts as f64 / c) as f32,
            psi_s: (self.sum_vq / n / f64::from(s.omega_f)) as f32,
            i_d: (self.sum_id / n) as f32,
        })
    }

    /// The PI in the field's frame: d to the magnetizing current, q to zero.
    fn pi(&mut self, i_abc: [f32; 3]) -> AlphaBeta {
        let rot = Rotation::from_angle(self.theta);
        let i = park(clarke(Abc::from_array(i_abc)), rot);
        let ramp_down = self.phase == Phase::Stop && self.omega <= 0.0;
        let i_ref = if ramp_down { 0.0 } else { self.p.s.i_m };
        let e = [i_ref - i.d, -i.q];
        let mut v = [self.x[0] + self.p.kp * e[0], self.x[1] + self.p.kp * e[1]];
        let m = math::sqrt(v[0] * v[0] + v[1] * v[1]);
        let v_max = self.p.s.v_max;
        if m > v_max {
            v = [v[0] * v_max / m, v[1] * v_max / m];
        } else {
            self.x[0] += self.p.ki_t_s * e[0];
            self.x[1] += self.p.ki_t_s * e[1];
        }
        if self.phase == Phase::Measure {
            self.sum_vq += f64::from(v[1]);
            self.sum_id += f64::from(i.d);
            self.sum_n += 1;
        }
        // The voltage is applied 1.5 periods later: advance its angle.
        let ahead = rot.advanced(self.theta, 1.5 * self.omega * self.p.s.t_s);
        let mut out = inverse_park(crate::transforms::Dq::new(v[0], v[1]), ahead);
        let s = &self.p.s;
        if s.inverter_volts > 0.0 {
            let i_ref = inverse_park(crate::transforms::Dq::new(i_ref, 0.0), ahead);
            let e = crate::drive::inverter_error(s.inverter_volts, 1.0 / s.inverter_i0, i_ref);
            out.alpha += e.alpha;
            out.beta += e.beta;
        }
        out
    }
}
