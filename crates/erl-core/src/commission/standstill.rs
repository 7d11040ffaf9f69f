//! The standstill stages: the stator resistance and the inverter's voltage
//! error from DC levels, the magnetizing curve and the rotor resistance from
//! the transients between the levels, and the transient inductance from a
//! high-frequency injection.
//!
//! # The injection
//! All current is driven along the α axis (phase a against b and c): the field
//! pulsates and a rotor at rest feels no net torque. A PI in the stationary
//! frame holds i_α at the level and i_β at zero; its gains come from the
//! nameplate's impedance base until the inductance is known (a loop at
//! ω_c ≤ 2π·50 rad/s tolerates a factor of three in either guess).
//!
//! # What the levels give (the inverse-Γ model, R_s, L_σ, L_M(ψ), R_R)
//! The level currents I_k run geometrically from I_max/[`LEVEL_SPAN`] to
//! I_max and all have one sign, so the inverter's error (dead time, device
//! drops) is one smooth function of the current in α. In the steady state of
//! a level the stator voltage is v̄_k = R_s·Ī_k + c: the slope of the line
//! through the levels above the first is R_s, the intercept is c, and the
//! offset cancels.
//!
//! # The sequence of a run
//! A probe injection at the first level measures the leakage (within 30× of
//! the nameplate's guess, or the run stops as implausible) and retunes the
//! regulator for it (`commission::regulator`); each later level is reached
//! by a feed-forward ramp of a few periods, and the reversal from +I_max to
//! −I_max runs down a ramp, crosses the band of the first level's current
//! fast, and ramps out (`levels::ReversalSums`), so that the current never
//! overshoots the trip on a machine of high current per volt. A level is
//! settled when its window means stop moving: the last two quarters of its
//! history (`levels::History`) agree, and it has lasted eight of its own
//! time constants. The first level's limit comes from the nameplate
//! (`sequence`'s `OMEGA_TAU_R_MAX`), the later ones from the first's time
//! constant ([`LEVEL_TIMEOUT_TIME_CONSTANTS`]).
//!
//! Between two levels the stator flux moves by
//!
//! Δψ_s = ∫(v − R_s·i − g_k) dt,   g_k = v̄_k − R_s·Ī_k (the level's own c),
//!
//! of which L_σ·ΔI is leakage and the rest the main flux, Δψ_M: summed from
//! zero current they give the magnetizing curve ψ_M(I) point by point, with
//! saturation. The main flux follows dψ_M/dt = R_R·(i_s − i_M(ψ_M)); on the
//! chord between two points of the curve this is a first-order lag of time
//! constant τ = L_inc/R_R, L_inc = Δψ_M/ΔI. The lag is measured without a
//! curve fit, by first moments: for a step-like x from x₀ to x₁,
//! M(x) = ∫(x₁ − x) dt/(x₁ − x₀) is its mean rise time, M(ψ_M) = M(i) + τ,
//! and M(ψ_s)·Δψ_s = L_σ·ΔI·M(i) + Δψ_M·M(ψ_M). So R_R = L_inc/τ on every
//! chord of a linear machine; where it saturates `commission::curve` reads
//! each chord's lag against the saturated T model instead.
//!
//! # The transient inductance
//! On a bias of −I_max/2, and again on −I_max, a sinusoidal voltage of
//! frequency f_h = f_s/20 rides on the PI's output. With the voltage V_k held
//! over [t_k, t_{k+1}] and the currents sampled at the period boundaries, an
//! R–L branch obeys V_k = R·(i_k + i_{k+1})/2 + L·(i_{k+1} − i_k)/T_s, whose
//! phasors give Z = V/I = e^{jωT/2}·[R·cos(ωT/2) + j(2L/T)·sin(ωT/2)]:
//! L = Im(Z·e^{−jωT/2})·T/(2 sin(ωT/2)). At f_h the rotor branch is nearly
//! its resistance R_R; the small reactive part it adds, L_M·R_R²/(R_R² +
//! ω²L_M²), is removed once R_R and L_M are known. The current never changes
//! sign, so the inverter's error stays constant and has no component at f_h.

use super::fit::LockIn;
use super::levels::{
    Balance, FinalMean, History, Level, LevelSums, ReversalSums, Windows, settle_tolerance,
};
use super::regulator::{Drive, Regulator};

mod evaluate;
mod injection;
use super::{IdError, Reason, Stage};
use crate::error::{ParamError, positive, require};
use crate::math;
use crate::transforms::{Abc, AlphaBeta, clarke};

/// The test current over the first level's: the levels are spaced
/// geometrically over this span ([`StandstillPlan::level_current`]).
pub const LEVEL_SPAN: f32 = 8.0;

/// The most DC levels a run can hold.
pub const LEVELS_MAX: usize = 10;

/// A level (after the first) may last this many of the first level's
/// voltage time constants, plus its trajectory, before it times out.
pub const LEVEL_TIMEOUT_TIME_CONSTANTS: f32 = 40.0;

/// A level after the first lasts at least this many of the first level's
/// voltage time constants (its own, by the first moment, reads short when
/// the step's fast transient carries most of the area).
pub const LATER_LEVEL_TIME_CONSTANTS: f64 = 1.0;

/// The shortest limit of a level after the first (s).
pub const LEVEL_TIMEOUT_MIN: f32 = 2.0;

/// The ramps of the reversal and of the bias moves away from zero last
/// this many of the first level's voltage time constants per span of the
/// test current (regulator, "Trajectories").
pub const RAMP_TIME_CONSTANTS: f32 = 1.0;

/// The injections' ripple as a fraction of their bias: at −I_max/2, and at
/// −I_max (where the current's peak must stay within 1.1·I_max).
pub const RIPPLE: [f32; 2] = [0.25, 0.05];

/// The probe's injection at the first level: periods of f_s/20 before the
/// amplitude is set, and periods measured.
const PROBE_PERIODS: (u32, u32) = (5, 20);

/// Settings of the standstill stages, from the nameplate and the board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandstillSettings {
    /// Sample period T_s (s).
    pub t_s: f32,
    /// The largest test current (A, peak on phase a): √2 × the rated RMS
    /// current, or the board's continuous limit if lower.
    pub i_max: f32,
    /// Impedance base (Ω): rated phase voltage over rated current.
    pub z_base: f32,
    /// Rated electrical angular frequency (rad/s).
    pub omega_rated: f32,
    /// Number of DC levels n, 4..[`LEVELS_MAX`] (a reversal to −I_max
    /// follows them).
    pub levels: u32,
    /// The longest the first level may take to settle (s); the later
    /// levels' limits follow from its time constant
    /// ([`LEVEL_TIMEOUT_TIME_CONSTANTS`]).
    pub level_timeout: f32,
    /// The voltage the PI may use (V, αβ magnitude).
    pub v_max: f32,
}

/// Validated settings, with the derived constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandstillPlan {
    s: StandstillSettings,
    /// The guessed leakage inductance (H) the first level's PI is tuned for.
    l_guess: f32,
    kp: f32,
    ki_t_s: f32,
    window: u32,
    timeout_steps: u32,
    hf_omega_t: f32,
    /// e^(jω_h·k·T_s) over the 20 samples of a period, as (sin, cos).
    hf_table: [(f32, f32); 20],
    hf_steps: u32,
}

impl StandstillSettings {
    /// Validates the settings and derives the plan.
    pub fn try_build(&self) -> Result<StandstillPlan, ParamError> {
        let t_s = positive("t_s", self.t_s)?;
        positive("i_max", self.i_max)?;
        let z_base = positive("z_base", self.z_base)?;
        let omega_rated = positive("omega_rated", self.omega_rated)?;
        let levels = self.levels;
        if !(4..LEVELS_MAX as u32).contains(&levels) {
            return Err(ParamError::new(
                "levels",
                levels as f32,
                "an integer in 4..=9",
            ));
        }
        let level_timeout = positive("level_timeout", self.level_timeout)?;
        positive("v_max", self.v_max)?;
        require(
            "t_s",
            t_s,
            t_s <= 1e-3,
            "at most 1 ms (the injection runs at f_s/20)",
        )?;
        // The guesses: leakage 0.1 pu, resistance 0.03 pu.
        let l_guess = 0.1 * z_base / omega_rated;
        let r_guess = 0.03 * z_base;
        let omega_c = math::min(core::f32::consts::TAU * 50.0, 1.0 / (20.0 * t_s));
        let window = math::max(0.05 / t_s, 10.0) as u32;
        Ok(StandstillPlan {
            s: *self,
            l_guess,
            kp: omega_c * l_guess,
            ki_t_s: omega_c * r_guess * t_s,
            window,
            timeout_steps: (level_timeout / t_s) as u32,
            hf_omega_t: core::f32::consts::TAU / 20.0,
            hf_table: core::array::from_fn(|k| {
                math::sin_cos(core::f32::consts::TAU * k as f32 / 20.0)
            }),
            // 100 periods of the injection.
            hf_steps: 2000,
        })
    }
}

impl StandstillPlan {
    /// The target current of level `k` (0-based, A).
    /// Level n (after the last) is the reversal to −I_max.
    ///
    /// The levels are spaced geometrically from I_max/[`LEVEL_SPAN`] to I_max: the
    /// chords whose lags give R_R are read best below the knee, where the
    /// leakage split matters least (`commission::curve`), and a large
    /// machine's magnetizing current is a fifth of its rated current or
    /// less, under the second of n evenly spaced levels (R_R 8 % off on a
    /// 1.3 MW machine with six even levels, 2 % with six geometric ones).
    pub fn level_current(&self, k: usize) -> f32 {
        let n = self.s.levels as usize;
        if k >= n {
            -self.s.i_max
        } else {
            // ratio = LEVEL_SPAN^(1/(n − 1)) by Newton's method on
            // r^(n−1) = LEVEL_SPAN from above (convex: it decreases to the
            // root), with no general power function in the image.
            let m = (n - 1) as u32;
            let mut r = LEVEL_SPAN;
            for _ in 0..40 {
                let p = math::powi(r, m - 1);
                r -= (p * r - LEVEL_SPAN) / (m as f32 * p);
            }
            self.s.i_max / math::powi(r, (n - 1 - k) as u32)
        }
    }

    /// The settings.
    pub fn settings(&self) -> &StandstillSettings {
        &self.s
    }
}

/// The legs of the reversal (level n).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Leg {
    /// Ramping from +I_max down to +I₁.
    Down,
    /// Crossing to −I₁ within a few periods.
    Cross,
    /// Ramping from −I₁ to −I_max.
    Out,
    /// Held at −I_max until steady.
    Hold,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Driving level `k` (0-based) to its target; level n is the reversal.
    Level(usize),
    /// The first small measurement at the first level: an injection whose
    /// impedance gives the leakage the regulator is tuned for.
    Probe { rescaled: bool },
    /// Settling at the injection's bias.
    HfBias,
    /// Injecting; `rescaled` once the amplitude was set from a first look.
    Hf { rescaled: bool },
    /// Back to zero current, then done.
    Ramp,
}

/// The running standstill identification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Standstill {
    p: StandstillPlan,
    phase: Phase,
    leg: Leg,
    /// Steps in the present phase, and the phase's limit.
    steps: u32,
    limit: u32,
    reg: Regulator,
    /// The last sample's α current (A).
    i_last: f32,
    /// The level's sums from the moment its target was set, and from the
    /// moment its trajectory ended (the settling test's).
    sums: LevelSums,
    settle: LevelSums,
    rev: ReversalSums,
    win: Windows,
    history: History,
    balance: Balance,
    /// The steady level's final mean, while it is taken.
    fin: Option<FinalMean>,
    levels: [Level; LEVELS_MAX],
    /// The first level's voltage time constant (periods), once known.
    tau_1: f32,
    /// How long the first level took (periods).
    level_0_steps: u32,
    /// The leakage the probe measured (H), once known.
    l_probe: f32,
    hf_v: f32,
    hf_bias: f32,
    hf_i: LockIn,
    hf_u: LockIn,
    hf_k: u32,
    /// The first injection's sums and bias, kept while the second (at
    /// −I_max, deep in saturation) runs; `None` during the first.
    hf_first: Option<(LockIn, LockIn, f32)>,
}

/// What the standstill stages measured, before the rated-flux point is
/// taken from the curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandstillResult {
    /// Stator resistance R_s (Ω).
    pub r_s: f32,
    /// The inverter's voltage error along α at the test currents (V): what
    /// the command adds to R_s·i.
    pub inverter_error: f32,
    /// RMS residual of the levels about their line (V): the R_s fit's quality.
    pub r_s_residual: f32,
    /// Transient inductance L_σ = σL_s (H) at the injection's bias (the
    /// small-signal value there), the rotor branch removed.
    pub l_sigma: f32,
    /// Resistance of the injection branch at f_h, R_s + R_R (Ω).
    pub r_hf: f32,
    /// Rotor resistance R_R of the inverse-Γ model (Ω): the mean over the
    /// chords of the curve above the first.
    pub r_r: f32,
    /// The T model's R_r (Ω), each chord's lag read against the saturated
    /// T model with the identified leakages (`commission::curve`):
    /// [`super::rated_flux`] refers it to the rated flux.
    pub r_rotor: f32,
    /// The T model's stator and rotor leakages (H): from L_σ at the two
    /// injections' biases, where the curve's incremental inductances
    /// differ (`commission::curve::leakages`).
    pub l_ls: f32,
    /// See `l_ls`.
    pub l_lr: f32,
    /// Largest relative deviation of a chord's R_R from the mean.
    pub r_r_spread: f32,
    /// The magnetizing curve: level currents (A).
    pub curve_i: [f32; LEVELS_MAX],
    /// The main flux ψ_M at each level (Wb).
    pub curve_psi: [f32; LEVELS_MAX],
    /// R_R on each chord of the curve (Ω).
    pub chord_r_r: [f32; LEVELS_MAX],
    /// Number of points of the curve.
    pub points: usize,
    /// The first level's voltage time constant (s): the main flux's lag
    /// below the knee, the time scale the stages' limits follow.
    pub tau_1: f32,
}

/// What one step asks of the inverter. (No allocator: the measurement
/// travels by value.)
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Output {
    /// Apply this voltage (V, αβ).
    Voltage(AlphaBeta),
    /// Finished: the inverter may stop. The measurement is evaluated with
    /// [`Standstill::result`] outside the interrupt (some 10⁴ cycles of
    /// double-precision arithmetic on the Cortex-M4F).
    Done(Standstill),
}

impl Standstill {
    /// The plan this run was built from.
    pub(crate) fn plan(&self) -> StandstillPlan {
        self.p
    }

    /// Starts at zero current, zero flux.
    pub fn new(p: StandstillPlan) -> Self {
        let mut reg = Regulator::new(p.kp, p.ki_t_s, 0.0);
        reg.step_to(p.level_current(0));
        Self {
            p,
            phase: Phase::Level(0),
            leg: Leg::Down,
            steps: 0,
            limit: p.timeout_steps,
            reg,
            i_last: 0.0,
            sums: LevelSums::default(),
            settle: LevelSums::default(),
            rev: ReversalSums::default(),
            win: Windows::default(),
            history: History::default(),
            balance: Balance::default(),
            fin: None,
            levels: [Level::default(); LEVELS_MAX],
            tau_1: 0.0,
            level_0_steps: 0,
            l_probe: 0.0,
            hf_v: 0.0,
            hf_bias: 0.0,
            hf_i: LockIn::default(),
            hf_u: LockIn::default(),
            hf_k: 0,
            hf_first: None,
        }
    }

    /// The stage running now.
    pub fn stage(&self) -> Stage {
        match self.phase {
            Phase::Level(_) | Phase::Probe { .. } => Stage::DcLevels,
            _ => Stage::Inductance,
        }
    }

    /// The α current the PI holds now (A).
    pub fn target(&self) -> f32 {
        self.reg.target
    }

    /// The leakage the regulator is tuned for (H), once the probe has
    /// measured it (0 before).
    pub fn probe_leakage(&self) -> f32 {
        self.l_probe
    }

    /// The limit of a phase after the first level (periods): its ramps'
    /// length plus [`LEVEL_TIMEOUT_TIME_CONSTANTS`] of the first level's
    /// time constant or six times the first level's duration, whichever is
    /// longer (a level above the knee settles faster than the first), at
    /// least [`LEVEL_TIMEOUT_MIN`].
    fn later_limit(&self) -> u32 {
        let t = self.p.s.t_s;
        let ramps = 2.0 * RAMP_TIME_CONSTANTS * self.tau_1;
        let own = math::max(
            LEVEL_TIMEOUT_TIME_CONSTANTS * self.tau_1,
            6.0 * self.level_0_steps as f32,
        );
        math::max(ramps + own, LEVEL_TIMEOUT_MIN / t) as u32
    }

    /// The rate of a ramp over the whole test current (A per period).
    fn ramp_rate(&self) -> f32 {
        let periods = math::max(RAMP_TIME_CONSTANTS * self.tau_1, 50.0);
        self.p.s.i_max / periods
    }

    fn next_phase(&mut self, phase: Phase) {
        self.phase = phase;
        self.steps = 0;
        self.limit = if self.tau_1 > 0.0 {
            self.later_limit()
        } else {
            self.p.timeout_steps
        };
        self.sums = LevelSums::default();
        self.settle = LevelSums::default();
        self.win = Windows::default();
        self.history = History::default();
        self.balance = Balance::default();
    }

    /// One period: the phase currents `i_abc` sampled now (A, offsets
    /// removed) and the voltage `v_applied` (V, αβ) that was applied over the
    /// period ending at this sample.
    pub fn step(&mut self, i_abc: [f32; 3], v_applied: AlphaBeta) -> Result<Output, IdError> {
        let i = clarke(Abc::from_array(i_abc));
        let i_mid = 0.5 * (f64::from(self.i_last) + f64::from(i.alpha));
        self.i_last = i.alpha;
        self.steps += 1;
        let v = f64::from(v_applied.alpha);
        if self.steps > self.limit {
            return Err(IdError::new(
                self.stage(),
                Reason::Timeout,
                self.steps as f32 * self.p.s.t_s,
            ));
        }
        match self.phase {
            Phase::Level(k) => {
                self.sums.add(v, i_mid);
                if k == self.p.s.levels as usize {
                    // n < LEVELS_MAX by construction; `get` keeps the step
                    // free of a panic path.
                    let n = self.p.s.levels as usize;
                    self.rev.add(self.levels.get(..n).unwrap_or(&[]), v, i_mid);
                    self.reversal_leg();
                    if self.leg == Leg::Cross {
                        self.cross_feed_forward();
                    }
                }
                if !self.reg.ramping() {
                    self.settle.add(v, i_mid);
                    self.balance.add(i_abc);
                    if let Some((prev, mv, mi)) = self.win.add(v, i_mid, self.p.window) {
                        self.end_of_window(k, prev, mv, mi)?;
                    }
                }
                self.pi(i)
            }
            Phase::Probe { rescaled } => self.probe(rescaled, i, v_applied),
            Phase::HfBias => {
                if !self.reg.ramping()
                    && let Some((Some(prev), mv, _)) = self.win.add(v, i_mid, self.p.window)
                    && self.win.count >= 2
                    && (mv - prev).abs() < settle_tolerance(mv)
                {
                    self.phase = Phase::Hf { rescaled: false };
                    self.steps = 0;
                    self.hf_k = 0;
                    // A first amplitude from the probe's inductance.
                    let omega_h = self.p.hf_omega_t / self.p.s.t_s;
                    self.hf_v = self.ripple() * math::abs(self.hf_bias) * omega_h * self.l_probe;
                }
                self.pi(i)
            }
            Phase::Hf { rescaled } => self.hf(rescaled, i, v_applied),
            Phase::Ramp => {
                if self.steps > self.p.window {
                    return Ok(Output::Done(*self));
                }
                self.pi(i)
            }
        }
    }

    /// The reversal's legs: down to +I₁ along a ramp, across the band to
    /// −I₁ within a few periods (the feed-forward carries it), out to
    /// −I_max along a ramp, then held.
    fn reversal_leg(&mut self) {
        if self.reg.ramping() {
            return;
        }
        let i1 = self.p.level_current(0);
        let rate = self.ramp_rate();
        self.leg = match self.leg {
            Leg::Down => {
                // Crossing 2·I₁ with 0.6 of the voltage the stage may use,
                // the rest left for the inverter's error and the PI.
                let cross = self.fast_rate(2.0 * i1);
                self.reg.ramp_to(-i1, cross);
                Leg::Cross
            }
            Leg::Cross => {
                self.reg.ramp_to(-self.p.s.i_max, rate);
                Leg::Out
            }
            Leg::Out | Leg::Hold => Leg::Hold,
        };
    }

    /// The rate (A per period) of a fast move over `span` (A): 0.6 of the
    /// voltage the stage may use across the measured leakage, over at least
    /// two periods.
    fn fast_rate(&self, span: f32) -> f32 {
        let t = self.p.s.t_s;
        let periods = math::abs(span) * self.l_probe / (0.6 * self.p.s.v_max * t);
        // Whole periods, at least two (periods ≥ 0: the cast truncates).
        let whole = periods as u32 as f32;
        let whole = if whole < periods { whole + 1.0 } else { whole };
        math::abs(span) / math::max(whole, 2.0)
    }

    /// A level's step: the current moved within a few periods along a ramp
    /// whose voltage is fed forward (a step through the PI alone takes 35–48
    /// periods, and the chords' lags are read against a step).
    fn fast_to(&mut self, goal: f32) {
        let rate = self.fast_rate(goal - self.reg.target);
        self.reg.ramp_to(goal, rate);
    }

    /// While the target crosses the band: the steady voltage the next
    /// sample's target needs, V(i*) = v̄₁·i*/I₁ inside the band (the first
    /// level's steady voltage, odd), fed into the integrator period by
    /// period. The inverter's error reverses with the current, and without
    /// it the integrator takes hundreds of periods to swing by twice the
    /// error (99 V on a 4.16 kV stack with 3 µs of dead time), holding the
    /// current in the band, where its error is not known (a flux anchor
    /// 2 % off, and L_M 9 %).
    fn cross_feed_forward(&mut self) {
        let (i1, v1) = (self.levels[0].i as f32, self.levels[0].v as f32);
        if !(i1 > 0.0) {
            return;
        }
        let Some(r) = self.reg.ramp else { return };
        let t1 = r.next(self.reg.target);
        let t2 = r.next(t1);
        self.reg.shift(v1 * (t2 - t1) / i1);
    }

    /// A level's window ended: are b and c balanced, and is the level
    /// steady (the window mean moved less than the tolerance, and the
    /// level has lasted eight of its own time constants)? Then it is kept
    /// and the next begins.
    fn end_of_window(
        &mut self,
        k: usize,
        prev: Option<f64>,
        mv: f64,
        mi: f64,
    ) -> Result<(), IdError> {
        // Phases b and c share the return current: an open or unbalanced
        // phase shows as soon as phase a carries half its target, judged on
        // the window's means over a held target, two windows in a row.
        let (gap, ia) = self.balance.take();
        if ia >= 0.5 * f64::from(math::abs(self.reg.target)) && !(gap <= 0.15 * ia) {
            self.balance.strikes += 1;
            if self.balance.strikes >= 2 {
                return Err(IdError::new(
                    Stage::DcLevels,
                    Reason::PhaseUnbalanced,
                    gap as f32,
                ));
            }
        } else {
            self.balance.strikes = 0;
        }
        let Some(prev) = prev else { return Ok(()) };
        let (mv, mi) = match &mut self.fin {
            Some(f) => match f.add(mv, mi) {
                Some(m) => m,
                None => return Ok(()),
            },
            None => {
                // Steady: the last two windows agree, the level has lasted
                // eight of its voltage's time constants (the first moment,
                // which reads short while the voltage still creeps: the
                // moment is taken about the latest mean), and its last
                // quarter's mean is within the tolerance of the third's (a
                // long, small tail, such as a 2 MW rotor's 2 s flux lag
                // under a few volts of back-EMF, shows there).
                self.history.push(mv);
                let tol = settle_tolerance(mv);
                let tau = self.settle.voltage_moment(mv).unwrap_or(0.0).max(0.0);
                let quiet = self
                    .history
                    .quarters()
                    .is_some_and(|(q3, q4)| (q4 - q3).abs() < tol);
                let steady = self.win.count >= 4
                    && (mv - prev).abs() < tol
                    && quiet
                    && self.settle.n >= 8.0 * tau
                    && self.settle.n >= LATER_LEVEL_TIME_CONSTANTS * f64::from(self.tau_1);
                if steady {
                    // Steady: the level's values are the mean of the
                    // windows that follow (levels::FinalMean).
                    self.fin = Some(FinalMean {
                        len: (self.win.count / 4).max(2),
                        ..FinalMean::default()
                    });
                    if k == 0 {
                        self.tau_1 = math::max(tau as f32, 1.0);
                        self.level_0_steps = self.steps;
                    }
                }
                return Ok(());
            }
        };
        self.fin = None;
        // k ≤ levels < LEVELS_MAX by construction; `get_mut` keeps the step
        // free of a panic path.
        if let Some(slot) = self.levels.get_mut(k) {
            *slot = Level {
                sums: self.sums,
                v: mv,
                i: mi,
            };
        }
        let n = self.p.s.levels as usize;
        if k == 0 {
            // The first small measurement: the leakage, before the
            // current goes any higher.
            self.start_probe();
        } else if k + 1 < n {
            self.next_phase(Phase::Level(k + 1));
            self.fast_to(self.p.level_current(k + 1));
        } else if k + 1 == n {
            // The reversal: down the first ramp.
            self.next_phase(Phase::Level(n));
            self.rev = ReversalSums::default();
            self.leg = Leg::Down;
            let rate = self.ramp_rate();
            self.reg.ramp_to(self.p.level_current(0), rate);
        } else {
            // After the reversal: the injection at −I_max/2 (towards zero:
            // a step).
            self.next_phase(Phase::HfBias);
            self.hf_bias = -0.5 * self.p.s.i_max;
            self.reg.step_to(self.hf_bias);
        }
        Ok(())
    }

    /// The regulator (`commission::regulator`): α to the target, β to zero,
    /// limited to the voltage circle.
    fn pi(&mut self, i: AlphaBeta) -> Result<Output, IdError> {
        match self.reg.output(i, self.p.s.v_max, self.p.s.t_s) {
            Drive::Voltage(v) => Ok(Output::Voltage(v)),
            Drive::NoCurrent(x) => Err(IdError::new(self.stage(), Reason::NoCurrent, x)),
        }
    }
}
