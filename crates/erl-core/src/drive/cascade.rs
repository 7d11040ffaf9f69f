//! Stages 4 to 10: the outer loop, the transforms and the observer, the
//! modes without switching, the current loop, the voltage limit and the
//! modulator, and the flux model's advance.

use super::config::{CurrentCtl, DriveConfig, LeadConfig, SpeedCtl};
use super::encoder::Shaft;
use super::io::PwmCommand;
use super::protection::Sensed;
use super::settings::{CurrentSensing, LoadCompensation};
use super::state::{DriveState, Mode};
use super::voltage;
use crate::adapt::{Mras, MrasInput};
use crate::control::Controller;
use crate::current::{CurrentInput, CurrentOutput, CurrentRealized};
use crate::fault::{FaultKind, Phase, Trip};
use crate::math;
use crate::position::{PositionInput, PositionOutput};
use crate::speed::{SpeedInput, SpeedOutput, SpeedRealized};
use crate::transforms::{
    Abc, AlphaBeta, Dq, Rotation, clarke, clarke_two_phase, inverse_clarke, inverse_park, park,
};
use crate::weakening::{WeakeningInput, WeakeningState};

/// The feedback of this sample in the controller's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Feedback {
    /// The speed the controllers use (rad/s, mechanical).
    pub(super) omega: f32,
    /// The stator current at the flux angle of the sample (A).
    pub(super) i_dq: Dq,
    /// The rotation of the sample's flux angle.
    pub(super) rot: Rotation,
}

/// Stage 4: speed and load from the state (the observer's prediction for
/// this sample), overspeed, then the outer loop in the modes that run it.
/// Both need only the state and the encoder, so they come before the current
/// path: on an out-of-order host core the long ERL chain of the outer loop
/// then overlaps the sensor and transform work. Returns the speed.
#[inline(always)]
pub(super) fn outer_loop(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    sh: &Shaft,
) -> Result<f32, Trip> {
    let lim = &cfg.limits;
    let omega = s.speed.unwrap_or(st.obs.omega);
    if !(math::abs(omega) <= lim.omega_max) {
        // Keep the estimate tracking the shaft (without torque: the inverter
        // is off, or about to be), or it would stay above the limit and the
        // fault could never clear.
        cfg.observer.step(&mut st.obs, sh.d_theta, 0.0);
        return Err(Trip::new(FaultKind::Overspeed, omega, lim.omega_max));
    }
    let f1 = match cfg.load {
        LoadCompensation::None => 0.0,
        LoadCompensation::Observer => cfg.observer.f1(&st.obs),
        LoadCompensation::Measured => s.t_l * cfg.motor.inv_j,
    };
    match st.mode {
        Mode::Magnetizing => {
            // settings::DriveSettings::magnetizing_boost (exactly the rated
            // i_sd* without a boost).
            let i_sd = math::min(
                cfg.magnetizing_cap,
                cfg.motor.i_sd_ref
                    + cfg.magnetizing_gain * (cfg.motor.params.psi_r_ref - st.flux.psi_rd),
            );
            st.i_ref = Dq::new(i_sd, 0.0);
            st.fw = WeakeningState::rated(cfg.motor.i_sd_ref);
            st.magnetizing_time += cfg.t_s;
            if st.magnetizing_time > lim.magnetizing_timeout {
                return Err(Trip::new(
                    FaultKind::MagnetizingTimeout,
                    st.flux.psi_rd,
                    cfg.psi_ready,
                ));
            }
        }
        Mode::Speed | Mode::Position => {
            // i_sd* from the field weakener every sample (rated when it is
            // off or has reserve) plus what the torque current's
            // cross-saturation takes from the present flux estimate
            // (χ(ψ̂)·i_sq*², crate::magnetizing), i_sq* every outer period.
            st.i_ref.d = st.fw.i_sd_ref + st.flux.chi * st.i_ref.q * st.i_ref.q;
            if st.outer_tick == 0 {
                let (i_sq_ref, limited) = torque_current(cfg, st, s, omega, sh.theta, f1);
                st.i_ref.q = i_sq_ref;
                st.outer_limited = limited;
            }
            st.outer_tick += 1;
            if st.outer_tick >= cfg.outer_decimation {
                st.outer_tick = 0;
            }
            check_encoder_moves(cfg, st, sh)?;
        }
        _ => {}
    }
    Ok(omega)
}

/// The speed or position controller's period: the limited i_sq* (A) and
/// whether it was limited. The SMCs' reference (25) or (41) is limited to
/// their i_sq_max, or, while the field is weakened, to the weakener's limit
/// (the current circle and maximum torque per volt, crate::weakening), and
/// then, towards zero, to the torque currents whose voltage fits at the
/// present flux (FieldWeakener::i_sq_voltage_bounds, computed while the
/// field is weakened); the speed SMC's integral holds whenever a limit acts.
#[inline(always)]
fn torque_current(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    omega: f32,
    theta: f32,
    f1: f32,
) -> (f32, bool) {
    let bounds = voltage::torque_bounds(cfg, st, s, omega);
    // b of (25) and (41): below base speed on the flux reference
    // ψ_r* = L_m·i_sd*, the paper's constant, so the estimate's transients
    // (magnetizing, the MRAS moving the flux model) do not enter the torque
    // constant; weakened, on the flux estimate ψ̂_rd, because the flux lags
    // its falling target and runs on the curve's unsaturated part, where
    // L_m·i_sd* understated it and the speed loop's gain rose with the
    // ratio.
    let inv_psi = if st.fw.i_sd_target < cfg.motor.i_sd_ref {
        st.flux.inv_psi
    } else {
        1.0 / (cfg.motor.params.l_m * st.fw.i_sd_target)
    };
    if st.mode == Mode::Speed {
        let x = SpeedInput {
            omega: match cfg.speed_lead {
                Some(lead) if lead_active(st, &lead) => {
                    let accel = st.rec.t_e_est * cfg.motor.inv_j - f1 - cfg.motor.a * omega;
                    omega + reversal_lead(cfg, st, lead.k * math::abs(accel), lead.delay) * accel
                }
                _ => omega,
            },
            omega_ref: st.speed_ref.omega,
            omega_ref_dot: st.speed_ref.omega_dot,
            f1,
            inv_psi,
        };
        let out: SpeedOutput = match &cfg.speed {
            SpeedCtl::Smc(c) => {
                let mut out = match i_sq_limit(cfg, st, false) {
                    None => c.output(&st.speed_smc, &x),
                    Some(l) => {
                        let (raw, s) = c.law(&st.speed_smc, &x);
                        limited(raw, s, l)
                    }
                };
                voltage::bound(
                    &mut out.i_sq_ref,
                    &mut out.limited,
                    bounds,
                    &mut st.i_sq_demand,
                );
                // The integral holds on the saturation of the last period's
                // voltage: this period's is not known before the current loop.
                let realized = SpeedRealized {
                    out,
                    voltage_saturated: st.v_saturated,
                };
                c.update(&mut st.speed_smc, &x, &realized);
                out
            }
            SpeedCtl::Pi(c) => {
                let mut out = c.output(&st.speed_pi, &x);
                if let Some(l) = i_sq_limit(cfg, st, false) {
                    let i = math::clamp_sym(out.i_sq_ref, l);
                    out.limited |= i != out.i_sq_ref;
                    out.i_sq_ref = i;
                }
                voltage::bound(
                    &mut out.i_sq_ref,
                    &mut out.limited,
                    bounds,
                    &mut st.i_sq_demand,
                );
                c.update(&mut st.speed_pi, &x, &out);
                out
            }
        };
        (out.i_sq_ref, out.limited)
    } else {
        let x = PositionInput {
            theta,
            omega,
            theta_ref: st.pos_ref.theta,
            theta_ref_dot: st.pos_ref.theta_dot,
            theta_ref_ddot: st.pos_ref.theta_ddot,
            f1,
            inv_psi,
        };
        let c = &cfg.position;
        let mut out = match i_sq_limit(cfg, st, true) {
            None => c.output(&(), &x),
            Some(l) => {
                let (raw, s) = c.law(&x);
                let o = limited(raw, s, l);
                PositionOutput {
                    i_sq_ref: o.i_sq_ref,
                    s: o.s,
                    limited: o.limited,
                }
            }
        };
        voltage::bound(
            &mut out.i_sq_ref,
            &mut out.limited,
            bounds,
            &mut st.i_sq_demand,
        );
        c.update(&mut (), &x, &out);
        st.rec.s_position = out.s;
        (out.i_sq_ref, out.limited)
    }
}

/// The weakener's torque-current limit (A) at this sample's i_sd*, if the
/// field is weakened.
#[inline(always)]
fn i_sq_limit(cfg: &DriveConfig, st: &DriveState, position: bool) -> Option<f32> {
    match &cfg.weakening {
        Some(w) => w.i_sq_limit(&st.fw, position),
        None => None,
    }
}

/// The reference `raw` (A) with the sliding variable `s` limited to ±`l`.
#[inline(always)]
fn limited(raw: f32, s: f32, l: f32) -> SpeedOutput {
    let i_sq_ref = math::clamp_sym(raw, l);
    SpeedOutput {
        i_sq_ref,
        s,
        limited: i_sq_ref != raw,
    }
}

/// Encoder plausibility: the torque at its limit and no counts for longer
/// than the timeout.
#[inline(always)]
fn check_encoder_moves(cfg: &DriveConfig, st: &mut DriveState, sh: &Shaft) -> Result<(), Trip> {
    if st.outer_limited && sh.d_count == 0 {
        st.encoder_still_time += cfg.t_s;
        if st.encoder_still_time > cfg.limits.encoder_timeout {
            return Err(Trip::new(
                FaultKind::EncoderNoCounts,
                st.encoder_still_time,
                cfg.limits.encoder_timeout,
            ));
        }
    } else {
        st.encoder_still_time = 0.0;
    }
    Ok(())
}

/// Stages 5 and 6: Clarke, Park at the flux angle of the sample instant,
/// then the observer advances with this sample's torque.
#[inline(always)]
pub(super) fn feedback(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    sh: &Shaft,
    omega: f32,
) -> Feedback {
    let i_ab = match cfg.sensing {
        CurrentSensing::ThreePhase | CurrentSensing::Selected { .. } => {
            clarke(Abc::from_array(s.i_abc))
        }
        CurrentSensing::TwoPhase => clarke_two_phase(s.i_abc[0], s.i_abc[1]),
    };
    let rot = Rotation::from_angle(st.flux.theta_s);
    let i_dq = park(i_ab, rot);
    let t_e = cfg.motor.torque_factor * st.flux.psi_rd * i_dq.q;
    cfg.observer.step(&mut st.obs, sh.d_theta, t_e);
    let rec = &mut st.rec;
    rec.i_abc = s.i_abc;
    rec.i_dq = i_dq;
    rec.u_dc = s.u_dc;
    rec.omega = omega;
    rec.t_e_est = t_e;
    rec.theta = sh.theta;
    Feedback { omega, i_dq, rot }
}

/// Stage 7, the modes without switching (idle, calibrating, fault): the
/// calibration averages the offsets; the flux model runs on.
#[inline(always)]
pub(super) fn inverter_off(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    f: &Feedback,
) -> Result<PwmCommand, Trip> {
    if st.mode == Mode::Calibrating {
        calibrate(cfg, st, &s.raw)?;
    }
    cfg.flux.update_speed(&mut st.flux, f.i_dq.q, f.omega);
    cfg.flux.advance(&mut st.flux, f.i_dq.d, f.i_dq.q, true);
    st.reset_for_inverter_off();
    st.fw = WeakeningState::rated(cfg.motor.i_sd_ref);
    Ok(PwmCommand::Off)
}

/// Sums one raw sample; after the last one, checks and keeps the offsets
/// and goes on to magnetizing (or back to idle).
#[inline(always)]
fn calibrate(cfg: &DriveConfig, st: &mut DriveState, raw: &[f32; 3]) -> Result<(), Trip> {
    for (s, r) in st.cal_sum.iter_mut().zip(raw.iter()) {
        *s += r;
    }
    st.cal_n += 1;
    if st.cal_n >= cfg.calibration_samples {
        let lim = &cfg.limits;
        let mut offsets = [0.0f32; 3];
        for (k, (o, s)) in offsets.iter_mut().zip(st.cal_sum.iter()).enumerate() {
            *o = s * cfg.inv_calibration_samples;
            // Every channel that may be read is checked.
            let checked = k < 2 || cfg.sensing != CurrentSensing::TwoPhase;
            if checked && !(math::abs(*o) <= lim.i_offset_max) {
                return Err(Trip::new(
                    FaultKind::CurrentOffset(Phase::from_index(k)),
                    *o,
                    lim.i_offset_max,
                ));
            }
        }
        st.offsets = offsets;
        st.calibrated = true;
        if st.target.is_some() {
            st.enter_magnetizing();
        } else if st.commission.is_some() {
            st.mode = Mode::Commissioning;
        } else {
            st.mode = Mode::Idle;
        }
    }
    Ok(())
}

/// Stages 8 and 9 with the current controllers of the configuration: the
/// SMCs of the mode, or the PIs with their state. Returns the controllers'
/// output and the duties.
#[inline(always)]
pub(super) fn current_loop(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    f: &Feedback,
) -> (CurrentOutput, [f32; 3]) {
    // One match, and each arm its own copy of the path: the PIs' input is
    // kept for their update only where there is one.
    match &cfg.current {
        CurrentCtl::Smc { speed, position } => {
            let c = if st.mode == Mode::Position {
                position
            } else {
                speed
            };
            current_path(cfg, st, s, f, c, &mut ())
        }
        CurrentCtl::Pi(c) => {
            let mut pi = st.current_pi;
            let r = current_path(cfg, st, s, f, c, &mut pi);
            st.current_pi = pi;
            r
        }
    }
}

/// Stage 8, the controllers' output, then stage 9, and the controllers'
/// update with the voltage realized.
#[inline(always)]
fn current_path<C>(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    f: &Feedback,
    ctl: &C,
    ctl_st: &mut C::State,
) -> (CurrentOutput, [f32; 3])
where
    C: Controller<Input = CurrentInput, Output = CurrentOutput, Realized = CurrentRealized>,
{
    let x = current_input(cfg, st, f);
    let mut out = ctl.output(ctl_st, &x);
    if cfg.d_disturbance.is_some() {
        out.v_ref.d -= st.v_d_dist;
        out.v_eq.d -= st.v_d_dist;
    }
    let (v_realized, duties) = limit_and_modulate(cfg, st, s, f, out.v_ref, out.v_eq);
    weaken(cfg, st, s, v_realized);
    let realized = CurrentRealized {
        v_ref: out.v_ref,
        v_realized,
    };
    ctl.update(ctl_st, &x, &realized);
    (out, duties)
}

/// Whether the speed lead acts this outer period: while the output is
/// limited or the voltage saturated, and for `lead.hold` periods after.
#[inline(always)]
fn lead_active(st: &mut DriveState, lead: &LeadConfig) -> bool {
    if st.outer_limited || st.v_saturated {
        st.lead_hold = lead.hold;
        true
    } else if st.lead_hold > 0 {
        st.lead_hold -= 1;
        true
    } else {
        false
    }
}

/// The lead (s) of settings::SpeedLead: half the voltage-limited q-current
/// move that brings the acceleration to zero, t/2 = σL_s·|i_sq − i_eq|/
/// (2·(U_dc/√3 − |ω_s|·L_s·i_sd*)), plus the computation delay `delay` (s),
/// at most 2 ms; `num` = σL_s·|i_sq − i_eq|/2 = σL_s·|Ω̇|/(2b) (V·s). The
/// back-EMF is the q-voltage's steady part at the frame speed ω_s,
/// (σL_s + L_m²/L_r)·i_sd*. As the current arrives the lead vanishes with
/// the acceleration, so the speed the SMC sees does not jump back when the
/// reversal is under way.
#[inline(always)]
fn reversal_lead(cfg: &DriveConfig, st: &DriveState, num: f32, delay: f32) -> f32 {
    const LEAD_MAX: f32 = 2.0e-3;
    let emf = math::abs(st.flux.omega_s)
        * (cfg.motor.sigma_l_s + cfg.motor.lm_over_lr * cfg.motor.params.l_m)
        * st.fw.i_sd_ref;
    let head = 0.577_350_26 * st.rec.u_dc - emf;
    if head * (LEAD_MAX - delay) > num {
        num / head + delay
    } else {
        LEAD_MAX
    }
}

/// The d-axis disturbance estimate (settings::CurrentDisturbance): the
/// measured d-current against the one the predictor gave for this sample,
/// ΔV̂_d += (σL_s/τ)·(i_sd − i_sd,pred), bounded by a quarter of the bus
/// (a sensor fault must not run it away; the protection trips first).
#[inline(always)]
fn estimate_d_disturbance(st: &mut DriveState, gain: f32, i_d: f32) {
    if st.i_d_pred_valid {
        let v = st.v_d_dist + gain * (i_d - st.i_d_pred);
        let lim = 0.25 * st.rec.u_dc;
        st.v_d_dist = if v > lim {
            lim
        } else if v < -lim {
            -lim
        } else {
            v
        };
    }
}

/// Stage 8: the frame speed, the current predicted over the computation
/// delay and the filtered reference derivative: the current controllers'
/// input.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
fn current_input(cfg: &DriveConfig, st: &mut DriveState, f: &Feedback) -> CurrentInput {
    cfg.flux.update_speed(&mut st.flux, f.i_dq.q, f.omega);
    let omega_s = st.flux.omega_s;
    let omega_e = cfg.motor.n_p * f.omega;
    let psi_rd = st.flux.psi_rd;
    let i = match &cfg.predictor {
        Some(p) => {
            let mut v = st.v_applied;
            if let Some(g) = cfg.d_disturbance {
                estimate_d_disturbance(st, g, f.i_dq.d);
                v.d += st.v_d_dist;
            }
            p.predict_with(f.i_dq, v, omega_s, omega_e, psi_rd, st.rotor_terms)
        }
        None => f.i_dq,
    };
    if cfg.d_disturbance.is_some() {
        st.i_d_pred = i.d;
        st.i_d_pred_valid = true;
    }
    // The command the loops follow: the references, or with a slew limit
    // the last d command moved towards i_sd* by at most the step
    // (DriveSettings::current_slew).
    let cmd = match cfg.current_slew_step {
        None => st.i_ref,
        Some(d) => Dq::new(
            st.i_ref_prev.d + math::clamp_sym(st.i_ref.d - st.i_ref_prev.d, d),
            st.i_ref.q,
        ),
    };
    if let Some(alpha) = cfg.ref_dot_alpha {
        let raw = Dq::new(
            (cmd.d - st.i_ref_prev.d) * cfg.inv_t_s,
            (cmd.q - st.i_ref_prev.q) * cfg.inv_t_s,
        );
        st.i_ref_dot.d += alpha * (raw.d - st.i_ref_dot.d);
        st.i_ref_dot.q += alpha * (raw.q - st.i_ref_dot.q);
    }
    st.i_ref_prev = cmd;
    CurrentInput {
        i,
        i_ref: cmd,
        i_ref_dot: st.i_ref_dot,
        omega_s,
        omega_e,
        psi_rd,
        rotor: st.rotor_terms,
    }
}

/// After stage 9: the field weakener on this sample's realized voltage
/// and bus sets i_sd* for the next sample. The realized voltage, not the
/// reference: a switching term's excursions beyond the circle are cut, so
/// the reference's average overstates what the machine needs. While
/// magnetizing the weakener's state is reset at every sample (stage 4).
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
fn weaken(cfg: &DriveConfig, st: &mut DriveState, s: &Sensed, v: Dq) {
    if let Some(w) = &cfg.weakening {
        let x = WeakeningInput {
            v,
            v_max: w.v_max_per_u_dc() * s.u_dc,
            omega_s: st.flux.omega_s,
            i_sq_ref: st.i_sq_demand,
            psi_linear: st.flux.psi_linear,
        };
        w.step(&mut st.fw, &x, cfg.flux.curve());
    }
}

/// Stage 9: the voltage limit (keeping the equivalent control while
/// weakened, voltage::keep_equivalent, then the d-priority circle), inverse
/// Park at the angle the voltage will be applied at, SVM → duties and the
/// realized voltage (V, in the frame), which the state keeps.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
fn limit_and_modulate(
    cfg: &DriveConfig,
    st: &mut DriveState,
    s: &Sensed,
    f: &Feedback,
    v_ref: Dq,
    v_eq: Dq,
) -> (Dq, [f32; 3]) {
    let (v_lim, limited) = match cfg.v_limit_per_u_dc {
        // Weakened, the limit keeps the equivalent control
        // (voltage::keep_equivalent); otherwise v_d keeps priority
        // (the flux stays controlled when the bus cannot carry the speed).
        Some(k) => {
            let r = k * s.u_dc;
            let (v, beyond) = if st.fw.weakened {
                voltage::keep_equivalent(v_ref, v_eq, r)
            } else {
                (v_ref, false)
            };
            let (v, cut) = voltage::limit_d_priority(v, r);
            (v, beyond || cut)
        }
        None => (v_ref, false),
    };
    let rot_out = f
        .rot
        .advanced(st.flux.theta_s, cfg.advance * st.flux.omega_s);
    let v_ab = inverse_park(v_lim, rot_out);
    let (svm, v_realized) = match cfg.inverter_comp {
        None => {
            let svm = cfg.svm.modulate(v_ab, s.u_dc);
            (svm, park(svm.v_realized, rot_out))
        }
        Some((volts, inv_i0)) => {
            let e = inverter_error(volts, inv_i0, inverse_park(st.i_ref_prev, rot_out));
            let svm = cfg.svm.modulate(
                AlphaBeta::new(v_ab.alpha + e.alpha, v_ab.beta + e.beta),
                s.u_dc,
            );
            let v = svm.v_realized;
            // What reaches the motor: the modulated voltage less the error.
            let v_motor = AlphaBeta::new(v.alpha - e.alpha, v.beta - e.beta);
            (svm, park(v_motor, rot_out))
        }
    };
    st.v_applied = v_realized;
    st.v_saturated = svm.saturated || limited;
    (v_realized, svm.duties)
}

/// Stage 10: the flux model (5) and slip angle (7)–(8) advance, the end of
/// magnetizing, and the output check.
#[inline(always)]
pub(super) fn advance(
    cfg: &DriveConfig,
    st: &mut DriveState,
    f: &Feedback,
    out: &CurrentOutput,
    duties: [f32; 3],
) -> Result<PwmCommand, Trip> {
    if let Some(m) = &cfg.adapt {
        adapt_rotor(cfg, m, st, f);
    }
    cfg.flux.advance(
        &mut st.flux,
        f.i_dq.d,
        f.i_dq.q,
        st.mode != Mode::Magnetizing,
    );
    if st.mode == Mode::Magnetizing
        && st.flux.psi_rd >= cfg.psi_ready
        && let Some(target) = st.target
    {
        st.enter_control(target, cfg.rad_per_count);
    }
    let d = duties;
    if !(d[0].is_finite() && d[1].is_finite() && d[2].is_finite() && st.flux.psi_rd.is_finite()) {
        return Err(Trip::new(FaultKind::NonFiniteOutput, f32::NAN, 0.0));
    }
    let rec = &mut st.rec;
    rec.i_dq_ref = st.i_ref_prev;
    rec.u_dq_ref = out.v_ref;
    rec.duties = d;
    rec.s_dq = out.s;
    Ok(PwmCommand::On(d))
}

/// The inverter's error (V, αβ) for the reference current `i_ref` (A, αβ):
/// per leg volts·sat(i/i_0) against the current's sign, in αβ
/// ([`InverterCompensation`](super::InverterCompensation)).
#[inline(always)]
pub(crate) fn inverter_error(volts: f32, inv_i0: f32, i_ref: AlphaBeta) -> AlphaBeta {
    let i = inverse_clarke(i_ref);
    let leg = |x: f32| volts * math::clamp_sym(x * inv_i0, 1.0);
    clarke(Abc::from_array([leg(i.a), leg(i.b), leg(i.c)]))
}

/// The rotor-resistance adaptation's period (crate::adapt): the MRAS on
/// this sample's current and the realized voltages, and, when the estimate
/// moved, the flux model's coefficients for the next steps.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
fn adapt_rotor(cfg: &DriveConfig, m: &Mras, st: &mut DriveState, f: &Feedback) {
    let x = MrasInput {
        i: f.i_dq,
        v_new: st.v_applied,
        omega_s: st.flux.omega_s,
        psi_rd: st.flux.psi_rd,
        psi_linear: st.flux.psi_linear,
        // Frozen also while the position loop is at its current limit: a
        // torque-limited move sweeps the frame speed through zero under
        // full current, where the reactive power says little. A
        // torque-limited speed ramp is left to the transient and
        // frequency gates (a large machine's slow acceleration is where a
        // cold rotor's flux runs off).
        enabled: matches!(st.mode, Mode::Speed | Mode::Position),
        v_saturated: st.v_saturated || st.fw.weakened,
        outer_limited: st.outer_limited && st.mode == Mode::Position,
        position: st.mode == Mode::Position,
        // Torque against the speed: a braking ramp is gated as a transient
        // at the shipped rate (adapt::BRAKING_OMEGA_S_DOT_MAX).
        braking: f.omega * f.i_dq.q < 0.0,
    };
    if m.step(&mut st.adapt, &x) {
        cfg.flux
            .set_rotor_resistance(&mut st.flux, m.flux_coefficients(st.adapt.r_r));
        st.rotor_terms = Some(m.rotor_terms(st.adapt.r_r));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-5 * b.abs().max(1.0)
    }

    #[test]
    fn the_inverter_error_is_four_thirds_of_a_leg_on_phase_a() {
        // i_a = I, i_b = i_c = −I/2, all beyond i_0: (2/3)(E + E/2 + E/2).
        let e = inverter_error(3.0, 1.0 / 0.5, AlphaBeta::new(10.0, 0.0));
        assert!(close(e.alpha, 4.0), "{e:?}");
        assert!(e.beta.abs() < 1e-5, "{e:?}");
        // Within the ramp it is linear in the current.
        let e = inverter_error(3.0, 1.0 / 10.0, AlphaBeta::new(2.0, 0.0));
        assert!(close(e.alpha, 0.6), "{e:?}");
        // Along b − c (β): the legs b and c carry ∓√3/2·I, a none.
        let e = inverter_error(3.0, 1.0 / 0.5, AlphaBeta::new(0.0, 10.0));
        assert!(
            e.alpha.abs() < 1e-5 && close(e.beta, 2.0 * 3.0 / 3f32.sqrt()),
            "{e:?}"
        );
    }
}
