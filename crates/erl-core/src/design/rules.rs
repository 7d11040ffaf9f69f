//! The design rules, one function each, in SI units (docs/gain-design.md
//! gives the reasoning of every rule; its section numbers are cited here).
//!
//! Each function is pure and cheap; none is called from the control step.

use crate::math;
use crate::motor::MotorModel;
use crate::observer::{ObserverSettings, ObserverState};

/// Largest rated slip a nameplate may show (1 − n_p·n/(60 f)).
pub const SLIP_MAX: f32 = 0.15;

/// Relative uncertainty of the back-EMF, coupling and resistive voltages that
/// the current loops' switching gain must cover (k ≥ |d|, §3).
pub const VOLTAGE_UNCERTAINTY: f32 = 0.5;

/// Inside-the-layer gain of the d-axis loop in speed mode, as a fraction of
/// the deadbeat gain σL_s/T_s, when nothing asks for more (§4).
pub const RHO_D: f32 = 1.0;
/// The largest ρ the dead-time rule may raise a loop to: a margin of 4/3 to
/// the sampled loop's stability limit ρ = 2 (§4).
pub const RHO_MAX: f32 = 1.5;
/// The largest ρ of a q-axis loop: the torque current closes the speed or
/// position loop, and the closed current loop's gain at the Nyquist
/// frequency, ρ/(2 − ρ), must not exceed 1 there (§4).
pub const RHO_Q_MAX: f32 = 1.0;
/// The steady current offset the dead time's voltage error may leave inside
/// a layer, as a fraction of i_sd* (§4).
pub const FLUX_OFFSET: f32 = 0.01;
/// The same for the q-axis loop in speed mode (§4).
pub const RHO_Q: f32 = 0.65;
/// The same for both loops in position mode (§4).
pub const RHO_POSITION: f32 = 0.5;

/// The ERL's far-field fraction δ₀ of every loop (the paper's 0.01).
pub const DELTA0: f32 = 0.01;
/// The outer loops' ERL α (1/(rad/s)²) and p: the paper's 3 and 2 (§6).
pub const OUTER_ALPHA: f32 = 3.0;
/// The ERL exponent p of every loop (the paper's 2).
pub const P: u32 = 2;

/// Observer bandwidth times the sample period (§5).
pub const OBSERVER_BANDWIDTH_T_S: f32 = 0.08;
/// The slowest observer the design uses when the speed noise limits k_Ω
/// (rad/s): five times [`K_OMEGA_MIN`], so that the estimate stays well
/// ahead of the speed loop (§5).
pub const OBSERVER_BANDWIDTH_MIN: f32 = 5.0 * K_OMEGA_MIN;
/// The smallest |k_Ω| (1/s) the design accepts when even the slowest
/// observer's noise keeps it below [`K_OMEGA_MIN`]: a load dip then
/// recovers in about 3/|k_Ω| instead of 100 ms (§6).
pub const K_OMEGA_FLOOR: f32 = 5.0;

/// RMS torque noise the speed feedback may produce from the speed-estimate
/// noise, as a fraction of rated torque (§6).
pub const TORQUE_NOISE_FRACTION: f32 = 0.025;
/// Largest |k_Ω|·T_outer: the surface's pole stays at a fifth of the outer
/// loop's rate (§6).
pub const K_OMEGA_T_S_MAX: f32 = 0.2;
/// Smallest |k_Ω| (1/s) that recovers a load dip within 100 ms (three time
/// constants).
pub const K_OMEGA_MIN: f32 = 30.0;
/// β/δ₀ as a fraction of the acceleration the torque limit gives (§6).
pub const BETA_FRACTION: f32 = 0.4;
/// The switching term's gain inside the speed layer, β/ε_Ω, as a fraction
/// of |k_Ω| (§6).
pub const BETA_LAYER_FRACTION: f32 = 0.005;
/// Every layer holds at least this many RMS noises of its measurement: the
/// speed estimate's (§6), the current sensor's (§4).
pub const EPSILON_NOISE_RATIO: f32 = 10.0;
/// λ as a fraction of the largest λ whose braking cannot overshoot on the
/// linear surface alone (§7).
pub const LAMBDA_MARGIN: f32 = 0.9;
/// λ as a fraction of the position layer's rate b·k_θ/ε_θ, at which S_θ
/// decays inside its layer: the error's decay on the surface stays twenty
/// times slower than the surface's own, so the two do not add up to an
/// overshoot, and the held position's torque ripple stays near the linear
/// surface's (0.1 and 0.2 raised a 62 kW rotor's from 26 to 37 and 43 N·m
/// RMS; 0.05 gives 33, §7).
pub const LAMBDA_LAYER_FRACTION: f32 = 0.05;
/// The braking branch's deceleration as a fraction of a_dec = (T_max −
/// T_L)/J: the fifth left over is the switching term's room to correct a
/// torque lower than the model's (§7).
pub const BRAKING_MARGIN: f32 = 0.8;

/// Pole pairs and rated slip from the supply frequency `f` (Hz) and the rated
/// speed `rpm`: n_p = ⌊60 f / n⌋, the largest whose synchronous speed
/// 60 f / n_p is not below the rated speed; `None` when the slip is not in
/// (0, [`SLIP_MAX`]] (a speed at or above a synchronous speed, or too far
/// below it), §1.
pub fn pole_pairs(f: f32, rpm: f32) -> Option<(u32, f32)> {
    let ratio = 60.0 * f / rpm;
    if !(1.0..=64.0).contains(&ratio) {
        return None;
    }
    let n_p = ratio as u32;
    let slip = 1.0 - n_p as f32 * rpm / (60.0 * f);
    (slip > 1e-4 && slip <= SLIP_MAX).then_some((n_p, slip))
}

/// Rated magnetizing current (A, peak): the no-load stator current of the
/// T-equivalent circuit at the rated phase voltage `v_phase` (V, peak) and
/// supply frequency `omega_e` (rad/s): |V|/|R_s + jω_e L_s| (§2).
pub fn magnetizing_current(m: &MotorModel, v_phase: f32, omega_e: f32) -> f32 {
    let r = m.params.r_s;
    let x = omega_e * m.params.l_s;
    v_phase / math::sqrt(r * r + x * x)
}

/// The d-current reference (A): the magnetizing current, limited so that at
/// least as much current is left for the torque, i_sd ≤ i_max/√2 (§2).
pub fn i_sd_reference(i_m: f32, i_max: f32) -> f32 {
    math::min(i_m, i_max * core::f32::consts::FRAC_1_SQRT_2)
}

/// The torque-current limit (A) that keeps |i_s| ≤ `i_max` with `i_sd` (§2).
pub fn i_sq_limit(i_max: f32, i_sd: f32) -> f32 {
    math::sqrt(i_max * i_max - i_sd * i_sd)
}

/// The bound |d| (V) of what the equivalent control (32)–(33) gets wrong at
/// rated speed: [`VOLTAGE_UNCERTAINTY`] of the back-EMF `e_rated`, the
/// coupling σL_s·ω_s·i_max and the resistive drop R_eq·i_max, plus the dead
/// time's mean voltage error (4/π)·u_dc·t_d/T_s, which no model term
/// carries (§3).
pub fn current_disturbance(
    m: &MotorModel,
    e_rated: f32,
    omega_s: f32,
    i_max: f32,
    u_dc: f32,
    dead_time: f32,
    t_s: f32,
) -> f32 {
    let model = e_rated + m.sigma_l_s * omega_s * i_max + m.r_eq * i_max;
    VOLTAGE_UNCERTAINTY * model + dead_time_voltage(u_dc, dead_time, t_s)
}

/// The current one period at the full voltage `v_max` (V) moves (A):
/// v_max·T_s/σL_s (§4).
pub fn current_per_period(m: &MotorModel, v_max: f32, t_s: f32) -> f32 {
    v_max * t_s / m.sigma_l_s
}

/// The current loops' ERL α (1/A²): N(S) leaves 1 by more than 1 − e^(−1/2)
/// only beyond the current one full-voltage period moves, α = 1/(2ΔI²) (§4).
pub fn current_alpha(delta_i: f32) -> f32 {
    0.5 / (delta_i * delta_i)
}

/// The dead time's mean voltage error (V, phase peak): (4/π)·u_dc·t_d/T_s,
/// the fundamental of a phase voltage that loses u_dc·t_d/T_s against the
/// sign of its current (§3).
pub fn dead_time_voltage(u_dc: f32, dead_time: f32, t_s: f32) -> f32 {
    4.0 / core::f32::consts::PI * u_dc * dead_time / t_s
}

/// ρ of a current loop whose base value is `base`: inside the layer the
/// loop is proportional, so a voltage error `v_dead` the model does not
/// carry leaves an offset v_dead/(ρ·σL_s/T_s) in the current (in i_sd the
/// flux's, in i_sq the torque's, which the position loop has no integral to
/// remove); ρ is raised from `base` until that offset is
/// [`FLUX_OFFSET`]·i_sd*, at most to `cap` (§4).
pub fn rho(base: f32, cap: f32, m: &MotorModel, v_dead: f32, i_sd: f32, t_s: f32) -> f32 {
    let deadbeat = m.sigma_l_s / t_s;
    let need = v_dead / (FLUX_OFFSET * i_sd * deadbeat);
    math::max(base, math::min(need, cap))
}

/// Boundary-layer width ε (A) that gives the inside-the-layer gain
/// k/ε = ρ·σL_s/T_s (§4).
pub fn current_epsilon(m: &MotorModel, k: f32, rho: f32, t_s: f32) -> f32 {
    k * t_s / (rho * m.sigma_l_s)
}

/// The observer bandwidth ω_o (rad/s) at the period `t_s` (§5).
pub fn observer_bandwidth(t_s: f32) -> f32 {
    OBSERVER_BANDWIDTH_T_S / t_s
}

/// RMS speed-estimate noise (rad/s) of the observer `obs` from the encoder's
/// quantization: white position noise of variance q²/12, q = 2π/counts,
/// through the observer's discrete impulse response from position to Ω̂,
/// summed over ~40 time constants (§5). `None` if the observer settings are
/// refused.
pub fn speed_noise(m: &MotorModel, obs: &ObserverSettings, t_s: f32, counts: u32) -> Option<f32> {
    let o = obs.try_build(m, t_s).ok()?;
    let steps = (40.0 / (obs.bandwidth * t_s)) as u32 + 2;
    let mut st = ObserverState::default();
    let mut sum = 0.0f32;
    for k in 0..steps {
        // A unit position impulse at sample 0: increments +1, then −1.
        let d = match k {
            0 => 1.0,
            1 => -1.0,
            _ => 0.0,
        };
        // The shaft stands still (T_e = 0): what moves Ω̂ is the noise only.
        o.step(&mut st, d, 0.0);
        sum += st.omega_now * st.omega_now;
    }
    let q = core::f32::consts::TAU / counts as f32;
    Some(q * math::sqrt(sum / 12.0))
}

/// The largest jump (rad/s) one encoder count gives the observer's speed
/// estimate: q = 2π/counts times the peak of its discrete impulse response
/// from position to Ω̂ (§5). Near standstill the counts are not white
/// noise but single events, and each moves Ω̂ by this much.
pub fn count_step(m: &MotorModel, obs: &ObserverSettings, t_s: f32, counts: u32) -> Option<f32> {
    count_response(m, obs, t_s, counts).map(|r| r.0)
}

/// The largest jump (N·m) one encoder count gives the observer's load
/// estimate T̂_L, which the speed and position laws feed forward as f₁:
/// the observer's gains scale with J, so on a large inertia a single count
/// moves T̂_L by a large torque (§5).
pub fn load_count_step(
    m: &MotorModel,
    obs: &ObserverSettings,
    t_s: f32,
    counts: u32,
) -> Option<f32> {
    count_response(m, obs, t_s, counts).map(|r| r.1)
}

/// The peaks of |Ω̂| (rad/s) and |T̂_L| (N·m) after one count.
fn count_response(
    m: &MotorModel,
    obs: &ObserverSettings,
    t_s: f32,
    counts: u32,
) -> Option<(f32, f32)> {
    let o = obs.try_build(m, t_s).ok()?;
    let steps = (40.0 / (obs.bandwidth * t_s)) as u32 + 2;
    let mut st = ObserverState::default();
    let (mut w, mut t) = (0.0f32, 0.0f32);
    for k in 0..steps {
        // One count: a position step, an increment at sample 0 only.
        o.step(&mut st, if k == 0 { 1.0 } else { 0.0 }, 0.0);
        w = math::max(w, math::abs(st.omega));
        t = math::max(t, math::abs(st.t_l));
    }
    let q = core::f32::consts::TAU / counts as f32;
    Some((q * w, q * t))
}

/// The largest jump of the load estimate one count may give, as a
/// fraction of rated torque (§5): the observer is slowed until it holds.
pub const LOAD_COUNT_FRACTION: f32 = 0.05;

/// k_Ω (1/s, negative): the largest |k_Ω| whose RMS torque noise
/// J·|k_Ω|·σ_Ω stays at [`TORQUE_NOISE_FRACTION`] of rated torque, capped at
/// [`K_OMEGA_T_S_MAX`]/T_outer (§6).
pub fn k_omega(j: f32, sigma_omega: f32, t_rated: f32, t_outer: f32) -> f32 {
    let noise = TORQUE_NOISE_FRACTION * t_rated / (j * sigma_omega);
    -math::min(noise, K_OMEGA_T_S_MAX / t_outer)
}

/// β (rad/s²): the ERL's far-field rate β/δ₀ is [`BETA_FRACTION`] of the
/// acceleration `a_max` = T_max/J (§6).
pub fn beta(a_max: f32) -> f32 {
    BETA_FRACTION * DELTA0 * a_max
}

/// ε_Ω (rad/s): β/ε_Ω = [`BETA_LAYER_FRACTION`]·|k_Ω|, at least
/// [`EPSILON_NOISE_RATIO`]·σ_Ω (§6).
pub fn speed_epsilon(beta: f32, k_omega: f32, sigma_omega: f32) -> f32 {
    math::max(
        beta / (BETA_LAYER_FRACTION * math::abs(k_omega)),
        EPSILON_NOISE_RATIO * sigma_omega,
    )
}

/// The largest λ (1/s) of the surface (38) whose move of `travel` rad cannot
/// overshoot: accelerating at `a_acc` from rest, the state reaches
/// S_θ = 0 at e_h with speed λ·e_h; braking at `a_dec` from there stops
/// within e_h when λ²·e_h ≤ 2·a_dec, which with
/// (λe_h)² = 2·a_acc·(travel − e_h) gives
/// λ² ≤ 2·a_dec·(a_dec + a_acc)/(a_acc·travel) (§7).
pub fn lambda_max(a_acc: f32, a_dec: f32, travel: f32) -> f32 {
    math::sqrt(2.0 * a_dec * (a_dec + a_acc) / (a_acc * travel))
}

/// k_θ (A): b·k_θ > |d| for a disturbance up to the load `t_load` plus the
/// full torque `t_max` of a wrong equivalent control, (T_max + T_L)/K_t (§7).
pub fn k_theta(t_max: f32, t_load: f32, k_t: f32) -> f32 {
    (t_max + t_load) / k_t
}

/// ε_θ (rad/s): the position loop's inside-the-layer gain b·k_θ/ε_θ equals
/// the speed loop's |k_Ω|, the same noise limit on the same speed estimate
/// (§7).
pub fn position_epsilon(b: f32, k_theta: f32, k_omega: f32) -> f32 {
    b * k_theta / math::abs(k_omega)
}

/// The position layer's width in counts' jumps: ε_θ ≥ this times
/// [`count_step`], so that the switching term answers one count with at
/// most k_θ/10 (§7). Without it a rotor whose inertia slows the loop to a
/// λ of 1–2 1/s held a load through a 48 Hz limit cycle: each count's jump
/// of Ω̂ swung i_sq* from the limit to zero, and the clipped half-cycles
/// left a steady error of 0.6–1° under load.
pub const EPSILON_COUNT_RATIO: f32 = 10.0;

/// Periods of the d-axis disturbance estimate's time constant (§11).
pub const D_DISTURBANCE_PERIODS: f32 = 25.0;

/// τ (s) of the d-axis disturbance estimate: [`D_DISTURBANCE_PERIODS`]·T_s.
/// Slow against the current loop (one or two periods: the estimate must not
/// take the residual of a step the SMC is still making), fast against what
/// moves the unmodelled d-voltage — the frame error follows the flux
/// (τ_r ≥ 50 ms on induction motors of this range) and the load (the speed
/// loop recovers a load step in ≈ 15 ms) — and it averages the residual's
/// noise over 25 samples: σ(ΔV̂) = (σL_s/T_s)·√2·σ_i·√(1/(2·25)) = 0.2·σ_i·σL_s/T_s,
/// a fifth of one sample's noise voltage (§11).
pub fn d_disturbance_time_constant(t_s: f32) -> f32 {
    D_DISTURBANCE_PERIODS * t_s
}

/// The magnetizing timeout (s) for the rotor time constant `tau_r` (s) and
/// the magnetized fraction `f`: twice the τ_r·ln(1/(1 − f)) the flux model
/// takes to reach f·ψ_r* at the rated d-current (3.9·τ_r at f = 0.98),
/// so a motor with a long rotor time constant (τ_r ≈ 0.5 s at 37 kW) is not
/// refused for a healthy start, and a broken phase or a lost current still
/// trips within a few rotor time constants (§2).
pub fn magnetizing_timeout(tau_r: f32, f: f32) -> f32 {
    2.0 * tau_r * libm::logf(1.0 / (1.0 - f))
}

/// Periods over which the d-current reference may cover the current limit
/// (`DriveSettings::current_slew`, §12).
pub const SLEW_PERIODS: f32 = 4.0;

/// The d-current reference's slew (A/s): the current limit `i_max` (A) in
/// [`SLEW_PERIODS`] periods of `t_s` (s). The magnetizing start's step of
/// i_sd* to the limit then reaches the loop as a four-period ramp, which the
/// equivalent control's di*/dt term carries, instead of a step that the
/// sampled loop overshoots by about 7 % (§12).
pub fn current_slew(i_max: f32, t_s: f32) -> f32 {
    i_max / (SLEW_PERIODS * t_s)
}

/// The largest magnetizing boost (× rated i_sd*).
pub const MAGNETIZING_BOOST_MAX: f32 = 2.5;

/// The magnetizing boost: [`MAGNETIZING_BOOST_MAX`] within the current
/// limit `i_max` (A) over the rated d-current `i_sd` (A), at least 1. At
/// 2.5 the flux model reaches 0.98·ψ_r* in about 0.5·τ_r instead of
/// 3.9·τ_r: a 37 kW motor (τ_r ≈ 0.5 s) is ready a quarter of a second
/// after the offsets, so a load already on the shaft is held sooner (§2).
pub fn magnetizing_boost(i_max: f32, i_sd: f32) -> f32 {
    math::max(1.0, math::min(MAGNETIZING_BOOST_MAX, i_max / i_sd))
}

/// The MRAS's proportional gain k_p (dimensionless): the shipped tuning's
/// (k_i = 40 1/s on the paper's T_r = 92 ms).
pub const MRAS_K_P: f32 = 3.7;

/// The field weakener's crossover times the rotor time constant. The
/// voltage answers a change of i_sd* through the rotor flux, a lag τ_r
/// (all but the leakage share σ of it): crossing over at g ≫ 1/τ_r puts
/// nearly 90° of that lag on the integrator's 90°. At the shipped
/// 20 rad/s a 0.31 s rotor's weakened i_sd* swung between 0.3 and 0.8 of
/// rated once a second and the q current was lost at 1.4 × rated speed
/// (docs/field-weakening.md). At g = 1/τ_r the margin is about 60°.
pub const WEAKENING_BANDWIDTH_TAU_R: f32 = 1.0;

/// The weakener's crossover (rad/s) for the rotor time constant `tau_r`
/// (s): [`WEAKENING_BANDWIDTH_TAU_R`]/τ_r, at most the shipped 20 rad/s.
pub fn weakening_bandwidth(tau_r: f32) -> f32 {
    math::min(WEAKENING_BANDWIDTH_TAU_R / tau_r, 20.0)
}

/// The weakener's reserve m (the share of the voltage circle the weakened
/// voltage is kept at) for the current loops' d-axis switching gain `k_d`
/// (V) on the circle `v_max` (V), a rule made for a d-priority circle
/// (conservative under the limit that keeps the equivalent control, which
/// scales a d excursion together with v_q's): that circle gave v_d first,
/// so a d-current error beyond the boundary layer, which puts up to ±k_d
/// on v_d, must still leave v_q the weakened voltage:
/// m = √(1 − (k_d/v_max)²), at most the shipped 0.92 and at least 0.5. The
/// designed k_d is 0.53–0.65 of v_max on the generated motors (m = 0.76–0.85);
/// at 0.92 an 850 W motor's q current was lost in one period at 1.3 × rated
/// speed and the phase current reached the trip, at 0.85 it peaks at
/// 1.09 × the continuous limit (docs/field-weakening.md).
pub fn weakening_reserve(k_d: f32, v_max: f32) -> f32 {
    let x = k_d / v_max;
    math::max(
        0.5,
        math::min(0.92, math::sqrt(math::max(1.0 - x * x, 0.0))),
    )
}

/// The weakener's integral rate (A/s) for the rated d-current `i_sd` (A):
/// the shipped 200 A/s on the paper's 6.2 A, 32 × i_sd per second, so a
/// motor's field moves at the same pace whatever its current.
pub fn weakening_rate(i_sd: f32) -> f32 {
    32.0 * i_sd
}

/// The MRAS's smallest |i_sq| over the rated d-current, ρ_min: at
/// ρ = i_sq/i_sd = 0.24 the reactive-power error's sensitivity to the
/// rotor resistance, 2ρ²/(1 + ρ²) of its magnetizing share, is 0.11;
/// below it the error is the current loops' noise (docs/adaptation.md). The
/// shipped 1.5 A is this on the paper's motor (i_sd = 6.2 A); as a fixed
/// current it froze the estimate for good on motors whose rated current is
/// below it, and let a 1 MW machine adapt at 0.3 % of its rated torque.
pub const MRAS_RHO_MIN: f32 = 0.24;

/// The share of the dead time's voltage error `v_dead` that the MRAS's
/// frequency floor counts. The designed drive feeds the dead time forward
/// (commissioning replaces it by the measured error): what the reference
/// model still sees is the compensation's residual, its shape near the
/// current's zero crossings and the devices' drops, not the whole error.
/// With the whole error counted, a 3 µs medium-voltage stack put the floor
/// above the frame speed at a third of rated speed (2.3–4.2 kV, 34 of 200
/// generated motors frozen for the whole of a warming run).
pub const MRAS_RESIDUAL_SHARE: f32 = 0.25;

/// The MRAS's frequency floor is at least this many rated slip frequencies:
/// a position held under load turns the frame at the slip alone (up to
/// 1.5 rated slips on a hot rotor at rated torque), where the voltage is
/// the residual's own size and the estimate would follow it.
pub const MRAS_SLIP_GUARD: f32 = 2.0;

/// The MRAS's frequency floor (rad/s, electrical): the frame speed at which
/// the back-EMF (L_m/L_r)·ω_s·ψ_r* is ten times the compensated residual
/// [`MRAS_RESIDUAL_SHARE`]·`v_dead` (V), and at least
/// [`MRAS_SLIP_GUARD`] rated slip frequencies `omega_slip` (rad/s).
pub fn mras_frequency_floor(v_dead: f32, l_r_over_l_m: f32, psi_r: f32, omega_slip: f32) -> f32 {
    math::max(
        10.0 * MRAS_RESIDUAL_SHARE * v_dead * l_r_over_l_m / psi_r,
        MRAS_SLIP_GUARD * omega_slip,
    )
}

/// The MRAS's transient gate passes a torque-limited ramp up to this
/// multiple of its frame acceleration.
pub const MRAS_RAMP_MARGIN: f32 = 1.5;

/// The MRAS's transient gate (rad/s², electrical): [`MRAS_RAMP_MARGIN`]
/// times the frame's acceleration `n_p`·`a_ramp` in a ramp at the torque
/// limit (`a_ramp` (rad/s², mechanical): the limit's torque with the
/// design's load against the inertia), and at least `floor` (rad/s²).
/// The gate is there for current steps, whose slip step moves the
/// filtered frame speed's lag by ρ/T_r within a few periods; a ramp at
/// constant current changes neither the models' currents nor their
/// difference, and the first full-current acceleration is where an
/// identified R_r a few per cent off moves the flux most (i_sq/i_sd ≈ 5:
/// R_r 3 % low gave a 1.34 MW machine's flux +3.1 % with the gate at
/// 300 rad/s², which its 540 rad/s² ramp closed; +1.9 % with it open).
pub fn mras_transient_gate(n_p: f32, a_ramp: f32, floor: f32) -> f32 {
    math::max(floor, MRAS_RAMP_MARGIN * n_p * a_ramp)
}

/// The MRAS's integral gain (1/s) for the rotor time constant `tau_r` (s):
/// k_p/τ_r, so the PI's zero sits on the rotor's lag and the adaptation's
/// loop crosses over at its sensitivity times k_p/τ_r, a fixed fraction of
/// the rotor's own rate (§11). A fixed 40 1/s made an 807 kW machine's
/// estimate (τ_r = 0.4 s) oscillate under load with the flux 23 % low; at
/// k_p/τ_r = 9 1/s the flux stays within 1.5 % and the estimate ends the
/// loaded segment within 0.5 %. At most 0.05/T_s (the relative
/// update's step, `MrasSettings::try_build`).
pub fn mras_k_i(tau_r: f32, t_s: f32) -> f32 {
    math::min(MRAS_K_P / tau_r, 0.05 / t_s)
}
