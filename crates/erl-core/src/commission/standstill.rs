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
//! The level currents I_k = k·I_max/n all have one sign, so the inverter's
//! error (dead time, device drops) is one constant c in α. In the steady
//! state of a level the stator voltage is v̄_k = R_s·Ī_k + c: the slope of the
//! line through the levels is R_s, the intercept is c, and the offset cancels.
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
//! At the level nearest half the test current a sinusoidal voltage of
//! frequency f_h = f_s/20 rides on the PI's output. With the voltage V_k held
//! over [t_k, t_{k+1}] and the currents sampled at the period boundaries, an
//! R–L branch obeys V_k = R·(i_k + i_{k+1})/2 + L·(i_{k+1} − i_k)/T_s, whose
//! phasors give Z = V/I = e^{jωT/2}·[R·cos(ωT/2) + j(2L/T)·sin(ωT/2)]:
//! L = Im(Z·e^{−jωT/2})·T/(2 sin(ωT/2)). At f_h the rotor branch is nearly
//! its resistance R_R; the small reactive part it adds, L_M·R_R²/(R_R² +
//! ω²L_M²), is removed once R_R and L_M are known. The current never changes
//! sign, so the inverter's error stays constant and has no component at f_h.

use super::curve::Curve;
use super::fit::{LineFit, LockIn, divide};
use super::levels::{FinalMean, Level, LevelSums, Windows, settle_tolerance};
use super::{IdError, Reason, Stage};
use crate::error::{ParamError, positive, require};
use crate::math;
use crate::transforms::{Abc, AlphaBeta, clarke};

/// The most DC levels a run can hold.
pub const LEVELS_MAX: usize = 10;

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
    /// The longest a level may take to settle (s).
    pub level_timeout: f32,
    /// The voltage the PI may use (V, αβ magnitude).
    pub v_max: f32,
}

/// Validated settings, with the derived constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandstillPlan {
    s: StandstillSettings,
    /// The guessed leakage inductance (H) the PI is tuned for.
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
    pub fn level_current(&self, k: usize) -> f32 {
        let n = self.s.levels as usize;
        if k >= n {
            -self.s.i_max
        } else {
            self.s.i_max * (k + 1) as f32 / n as f32
        }
    }

    /// The settings.
    pub fn settings(&self) -> &StandstillSettings {
        &self.s
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// Driving level `k` (0-based) to its target.
    Level(usize),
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
    /// Steps in the present phase.
    steps: u32,
    target: f32,
    /// The PI's integrators (V).
    x: AlphaBeta,
    /// The last sample's α current (A).
    i_last: f32,
    sums: LevelSums,
    win: Windows,
    /// The steady level's final mean, while it is taken.
    fin: Option<FinalMean>,
    levels: [Level; LEVELS_MAX],
    hf_v: f32,
    hf_bias: f32,
    /// The PI's integral gain per step (V/A): the plan's guess, then from
    /// the resistance the first level shows.
    ki_t_s: f32,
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
    /// Starts at zero current, zero flux.
    pub fn new(p: StandstillPlan) -> Self {
        Self {
            p,
            phase: Phase::Level(0),
            steps: 0,
            target: p.level_current(0),
            x: AlphaBeta::default(),
            i_last: 0.0,
            sums: LevelSums::default(),
            win: Windows::default(),
            fin: None,
            levels: [Level::default(); LEVELS_MAX],
            hf_v: 0.0,
            hf_bias: 0.0,
            ki_t_s: p.ki_t_s,
            hf_i: LockIn::default(),
            hf_u: LockIn::default(),
            hf_k: 0,
            hf_first: None,
        }
    }

    /// The stage running now.
    pub fn stage(&self) -> Stage {
        match self.phase {
            Phase::Level(_) => Stage::DcLevels,
            _ => Stage::Inductance,
        }
    }

    /// The α current the PI holds now (A).
    pub fn target(&self) -> f32 {
        self.target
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
        if self.steps > self.p.timeout_steps {
            return Err(IdError::new(
                self.stage(),
                Reason::Timeout,
                self.steps as f32,
            ));
        }
        match self.phase {
            Phase::Level(k) => {
                self.sums.add(v, i_mid);
                if let Some((prev, mv, mi)) = self.win.add(v, i_mid, self.p.window) {
                    self.end_of_window(k, prev, mv, mi, i_abc)?;
                }
                self.pi(i)
            }
            Phase::HfBias => {
                if let Some((Some(prev), mv, _)) = self.win.add(v, i_mid, self.p.window)
                    && self.win.count >= 2
                    && (mv - prev).abs() < settle_tolerance(mv)
                {
                    self.phase = Phase::Hf { rescaled: false };
                    self.steps = 0;
                    self.hf_k = 0;
                    // A first amplitude from the guessed inductance, for a
                    // ripple of a quarter of the bias (a tenth at −I_max).
                    let omega_h = self.p.hf_omega_t / self.p.s.t_s;
                    self.hf_v = self.ripple() * math::abs(self.hf_bias) * omega_h * self.p.l_guess;
                }
                self.pi(i)
            }
            Phase::Hf { rescaled } => self.hf(rescaled, i, v_applied),
            Phase::Ramp => {
                self.target = 0.0;
                if self.steps > self.p.window {
                    return Ok(Output::Done(*self));
                }
                self.pi(i)
            }
        }
    }

    /// A level's window ended: is the level steady (the window mean moved
    /// less than the tolerance, and the level has lasted eight of its own
    /// time constants)? Then it is kept and the next begins.
    fn end_of_window(
        &mut self,
        k: usize,
        prev: Option<f64>,
        mv: f64,
        mi: f64,
        i_abc: [f32; 3],
    ) -> Result<(), IdError> {
        // Phases b and c share the return current: an open or unbalanced
        // phase shows as soon as phase a carries half its target.
        let gap = math::abs(i_abc[1] - i_abc[2]);
        let ia = math::abs(i_abc[0]);
        if ia >= 0.5 * math::abs(self.target) && !(gap <= 0.15 * ia) {
            return Err(IdError::new(Stage::DcLevels, Reason::PhaseUnbalanced, gap));
        }
        let Some(prev) = prev else { return Ok(()) };
        let (mv, mi) = match &mut self.fin {
            Some(f) => match f.add(mv, mi) {
                Some(m) => m,
                None => return Ok(()),
            },
            None => {
                let tau = self.sums.voltage_moment(mv).unwrap_or(0.0).max(0.0);
                let steady = self.win.count >= 4
                    && (mv - prev).abs() < settle_tolerance(mv)
                    && self.sums.n >= 8.0 * tau;
                if steady {
                    // Steady: the level's values are the mean of the
                    // windows that follow (levels::FinalMean).
                    self.fin = Some(FinalMean {
                        len: (self.win.count / 4).max(2),
                        ..FinalMean::default()
                    });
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
        if k == 0 && mi > 0.0 && mv > 0.0 {
            // The PI's zero on the circuit's own R/L: the first level's
            // v/i (R_s with the inverter's error, an over-estimate that
            // only speeds the integral) replaces the guess, so that the
            // current reaches each level without a slow integral tail,
            // against which the chords' lags are measured.
            let omega_c = self.p.kp / self.p.l_guess;
            self.ki_t_s = omega_c * (mv / mi) as f32 * self.p.s.t_s;
        }
        let n = self.p.s.levels as usize;
        if k < n {
            self.phase = Phase::Level(k + 1);
            self.target = self.p.level_current(k + 1);
        } else {
            // After the reversal: the injection at −I_max/2.
            self.phase = Phase::HfBias;
            self.hf_bias = -self.p.level_current(n / 2 - 1);
            self.target = self.hf_bias;
        }
        self.steps = 0;
        self.sums = LevelSums::default();
        self.win = Windows::default();
        Ok(())
    }

    /// The injection's ripple as a fraction of its bias.
    fn ripple(&self) -> f32 {
        if self.hf_first.is_none() { 0.25 } else { 0.1 }
    }

    fn hf(&mut self, rescaled: bool, i: AlphaBeta, v: AlphaBeta) -> Result<Output, IdError> {
        // The sample i_k and the voltage of interval k − 1 (which ended at
        // it) carry the phases of k and k − 1.
        let k = self.hf_k;
        if k >= 1 {
            let (s, c) = self.hf_phase(k);
            self.hf_i.add(f64::from(i.alpha), c, s);
            let (s, c) = self.hf_phase(k - 1);
            self.hf_u.add(f64::from(v.alpha), c, s);
        }
        self.hf_k += 1;
        if !rescaled && self.hf_k == 101 {
            // After five periods: the amplitude for a ripple of a quarter of
            // the bias, and the sums start again.
            let (re, im) = self.hf_i.phasor();
            let amp = libm::sqrt(re * re + im * im) as f32;
            let bias = math::abs(self.hf_bias);
            if !(amp > 1e-3 * bias) {
                return Err(IdError::new(Stage::Inductance, Reason::NoCurrent, amp));
            }
            self.hf_v = math::min(self.hf_v * self.ripple() * bias / amp, 0.5 * self.p.s.v_max);
            self.hf_i = LockIn::default();
            self.hf_u = LockIn::default();
            self.hf_k = 0;
            self.phase = Phase::Hf { rescaled: true };
        } else if rescaled && self.hf_k > self.p.hf_steps {
            self.steps = 0;
            self.hf_v = 0.0;
            if self.hf_first.is_none() {
                // The second injection, at −I_max: where the incremental
                // inductance is smallest, L_σ shows the leakage split.
                self.hf_first = Some((self.hf_i, self.hf_u, self.hf_bias));
                self.hf_i = LockIn::default();
                self.hf_u = LockIn::default();
                self.hf_bias = self.p.level_current(self.p.s.levels as usize);
                self.target = self.hf_bias;
                self.win = Windows::default();
                self.phase = Phase::HfBias;
            } else {
                self.phase = Phase::Ramp;
            }
        }
        let out = self.pi(i)?;
        let Output::Voltage(mut v_out) = out else {
            return Ok(out);
        };
        let (_, c) = self.hf_phase(self.hf_k);
        v_out.alpha += self.hf_v * c as f32;
        Ok(Output::Voltage(v_out))
    }

    /// e^(jω_h·k·T_s) as (sin, cos), periodic over the 20 samples of a
    /// period.
    fn hf_phase(&self, k: u32) -> (f64, f64) {
        let (s, c) = self
            .p
            .hf_table
            .get((k % 20) as usize)
            .copied()
            .unwrap_or((0.0, 1.0));
        (f64::from(s), f64::from(c))
    }

    /// The PI in the stationary frame: α to the target, β to zero, limited
    /// to the voltage circle (the integrators hold at the limit).
    fn pi(&mut self, i: AlphaBeta) -> Result<Output, IdError> {
        let e = AlphaBeta::new(self.target - i.alpha, -i.beta);
        let v_max = self.p.s.v_max;
        let v = AlphaBeta::new(
            self.x.alpha + self.p.kp * e.alpha,
            self.x.beta + self.p.kp * e.beta,
        );
        let m = math::sqrt(v.norm_sq());
        if m > v_max {
            // At the limit with almost no current: nothing is connected.
            if math::abs(i.alpha) < 0.1 * math::abs(self.target) {
                return Err(IdError::new(self.stage(), Reason::NoCurrent, i.alpha));
            }
            return Ok(Output::Voltage(AlphaBeta::new(
                v.alpha * v_max / m,
                v.beta * v_max / m,
            )));
        }
        self.x.alpha += self.ki_t_s * e.alpha;
        self.x.beta += self.ki_t_s * e.beta;
        Ok(Output::Voltage(v))
    }

    /// The results from the levels and the injection of a finished run
    /// (outside the interrupt: see [`Output::Done`]).
    pub fn result(&self) -> Result<StandstillResult, IdError> {
        let n = self.p.s.levels as usize;
        let t = f64::from(self.p.s.t_s);
        // R_s and the inverter's error: the line through the levels above
        // the first (whose current may sit in the inverter's transition).
        let mut line = LineFit::default();
        for l in &self.levels[1..n] {
            line.add(l.i, l.v);
        }
        let fit = line
            .line()
            .ok_or(IdError::new(Stage::DcLevels, Reason::Implausible, 0.0))?;
        let r_s = fit.b;
        // The injections' impedances: L_σ at −I_max/2 and at −I_max.
        let (first_i, first_u, first_bias) =
            self.hf_first
                .ok_or(IdError::new(Stage::Inductance, Reason::NoCurrent, 0.0))?;
        let (r_hf, l_raw) = self.injection(first_u, first_i)?;
        let (_, l_raw_top) = self.injection(self.hf_u, self.hf_i)?;
        let omega_h = f64::from(self.p.hf_omega_t) / t;
        // Each injection's L_σ with the rotor branch removed, the rotor
        // branch being jωL_inc ‖ R_R of the curve at its bias.
        let branch = |c: &Curve, bias: f32| {
            let l_inc = c.l_inc_at(f64::from(math::abs(bias)));
            let rr = c.r_r;
            (
                l_inc,
                l_inc * rr * rr / (rr * rr + omega_h * omega_h * l_inc * l_inc),
            )
        };
        // The curve depends on L_σ and the leakages, and their correction
        // on the curve: three passes settle all to far below the
        // measurement's accuracy.
        let mut l_sigma = l_raw;
        let mut leak = (0.5 * l_raw, 0.5 * l_raw);
        let mut curve = Curve::default();
        for _ in 0..3 {
            curve = self.curve(r_s, l_sigma, leak, t)?;
            let (l_inc, corr) = branch(&curve, first_bias);
            let (l_inc_top, corr_top) = branch(&curve, self.hf_bias);
            l_sigma = l_raw - corr;
            leak = super::curve::leakages(l_sigma, l_inc, l_raw_top - corr_top, l_inc_top);
        }
        let mut out = StandstillResult {
            r_s: r_s as f32,
            inverter_error: fit.a as f32,
            r_s_residual: fit.residual as f32,
            l_sigma: l_sigma as f32,
            r_hf: r_hf as f32,
            r_r: curve.r_r as f32,
            r_rotor: curve.r_rotor as f32,
            l_ls: leak.0 as f32,
            l_lr: leak.1 as f32,
            r_r_spread: curve.spread as f32,
            curve_i: [0.0; LEVELS_MAX],
            curve_psi: [0.0; LEVELS_MAX],
            chord_r_r: [0.0; LEVELS_MAX],
            points: n,
        };
        for k in 0..n {
            out.curve_i[k] = curve.i[k] as f32;
            out.curve_psi[k] = curve.psi[k] as f32;
            out.chord_r_r[k] = curve.chord_r_r[k] as f32;
        }
        Ok(out)
    }

    /// An injection's (R, L) from its voltage and current sums:
    /// Z·e^(−jωT/2) = R·cos(ωT/2) + j(2L/T)·sin(ωT/2).
    fn injection(&self, u: LockIn, i: LockIn) -> Result<(f64, f64), IdError> {
        let z = divide(u.phasor(), i.phasor()).ok_or(IdError::new(
            Stage::Inductance,
            Reason::NoCurrent,
            0.0,
        ))?;
        let t = f64::from(self.p.s.t_s);
        let half = 0.5 * f64::from(self.p.hf_omega_t);
        let (sh, ch) = math::sin_cos(half as f32);
        let (sh, ch) = (f64::from(sh), f64::from(ch));
        let zr = (z.0 * ch + z.1 * sh, z.1 * ch - z.0 * sh);
        Ok((zr.0 / ch, zr.1 * t / (2.0 * sh)))
    }

    /// The magnetizing curve and the chords' R_R for given R_s and L_σ.
    fn curve(&self, r_s: f64, l_sigma: f64, leak: (f64, f64), t: f64) -> Result<Curve, IdError> {
        let n = self.p.s.levels as usize;
        let bad = |v: f64| IdError::new(Stage::DcLevels, Reason::Implausible, v as f32);
        let mut c = Curve::default();
        // The inverter's error depends on the current (the dead time's share
        // falls where the ripple crosses zero): between two levels it is
        // taken linear in the current, from the last level's steady residual
        // to this level's. From zero current that is not known (the error
        // rises steeply near zero, where the first level's current settles),
        // so the curve is not summed from zero: its anchor is the reversal
        // from +I_max to −I_max, whose flux change is −2·ψ_s(I_max) (the curve
        // is odd), and whose current crosses the transition in a fraction of
        // a millisecond.
        let mut d_psi = [0.0f64; LEVELS_MAX];
        let (mut i_prev, mut g_prev) = (0.0, 0.0);
        for (k, l) in self.levels[..=n].iter().enumerate() {
            let s = &l.sums;
            let g = l.v - r_s * l.i;
            let d_i = l.i - i_prev;
            if !(d_i.abs() > 0.0) {
                return Err(bad(d_i));
            }
            let slope = (g - g_prev) / d_i;
            let half_n2 = 0.5 * s.n * s.n;
            // ∫(v − R_s·i − g(i)) dt and ∫t·(…) dt over the level.
            let mut d_psi_s =
                t * ((s.sv - r_s * s.si) - s.n * g_prev - slope * (s.si - s.n * i_prev));
            if k == n {
                // The reversal: the error takes its new sign's value as the
                // current crosses zero (not linear across ±I_max).
                let p = s.n_pos;
                d_psi_s = t * ((s.sv - r_s * s.si) - p * g_prev - (s.n - p) * g);
            }
            let a_psi = t
                * t
                * ((s.skv - r_s * s.ski) - g_prev * half_n2 - slope * (s.ski - i_prev * half_n2));
            let a_i = t * (s.n * l.i - s.si);
            d_psi[k] = d_psi_s;
            if k < n {
                let d_psi_m = d_psi_s - l_sigma * d_i;
                if !(d_psi_m > 0.0) {
                    return Err(bad(d_psi_m));
                }
                c.tau[k] = (a_psi - l_sigma * a_i) / d_psi_m - a_i / d_i;
                c.i[k] = l.i;
            }
            i_prev = l.i;
            g_prev = g;
        }
        // The anchor: ψ_s at the top level from the reversal, the magnitude
        // of the reversed level moved onto the top level's current along the
        // top chord.
        let (top, rev) = (&self.levels[n - 1], &self.levels[n]);
        let l_top = (d_psi[n - 1] / (top.i - self.levels[n - 2].i)).max(0.0);
        let psi_top = -0.5 * (d_psi[n] + l_top * (-rev.i - top.i));
        if !(psi_top > 0.0) {
            return Err(bad(psi_top));
        }
        // Back down the levels.
        let mut psi_s = psi_top;
        for k in (0..n).rev() {
            c.psi[k] = psi_s - l_sigma * c.i[k];
            psi_s -= d_psi[k];
        }
        c.n = n;
        // R_R from the chords above the first, each against the T model's
        // lag on the curve (commission::curve).
        c.rotor_resistance(l_sigma - leak.0, leak.1)
            .ok_or(bad(0.0))?;
        Ok(c)
    }
}
