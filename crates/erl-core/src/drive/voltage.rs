//! The voltage limit and what the drive does about it: the limit itself
//! (stage 9: the d-priority circle, and while the field is weakened the
//! equivalent control kept ahead of it) and the torque-current bounds whose
//! voltage fits at the present flux.

use super::config::DriveConfig;
use super::protection::Sensed;
use super::state::DriveState;
use crate::math;
use crate::transforms::Dq;
use crate::weakening::VoltageBoundInput;

/// The voltage bounds on i_sq* (A) at this sample's flux estimate, bus
/// and speed, while the field is weakened (unbounded otherwise).
#[inline(always)]
pub(super) fn torque_bounds(
    cfg: &DriveConfig,
    st: &DriveState,
    s: &Sensed,
    omega: f32,
) -> (f32, f32) {
    // Below base speed (the feed-forward at rated) the bound lies beyond the
    // current limit: not computed.
    let Some(w) = cfg.weakening.as_ref().filter(|_| st.fw.weakened) else {
        return (f32::NEG_INFINITY, f32::INFINITY);
    };
    let (lo, hi) = w.i_sq_voltage_bounds(&VoltageBoundInput {
        v_max: w.v_max_per_u_dc() * s.u_dc,
        omega_s: st.flux.omega_s,
        omega_e: cfg.motor.n_p * omega,
        i_sd: st.fw.i_sd_ref,
        psi_rd: st.flux.psi_rd,
    });
    // Widened to hold zero: where no torque current of a sign fits, that
    // sign is cut to zero, never to the other sign.
    (math::min(lo, 0.0), math::max(hi, 0.0))
}

/// `i` (A) cut to the voltage `bounds` (from [`torque_bounds`], which
/// widen them to hold zero, so the cut moves towards zero only and never
/// beyond the current limit `i` already holds); `limited` set when they
/// cut. `demand` keeps `i` before the cut: the weakener's feed-forward aims
/// at the flux for the torque asked, not for the torque the lagging flux
/// leaves.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
pub(super) fn bound(i: &mut f32, limited: &mut bool, bounds: (f32, f32), demand: &mut f32) {
    *demand = *i;
    let b = math::min(math::max(*i, bounds.0), bounds.1);
    if b != *i {
        *i = b;
        *limited = true;
    }
}

/// The voltage limit while the field is weakened, ahead of the d-priority
/// circle (which then takes only rounding): `v` = `v_eq` + w limited to the
/// circle of radius `v_max` (V) keeping the equivalent control: v = v_eq +
/// λ·w with the largest λ ≤ 1 that fits, |v_eq + λw| = v_max. The
/// equivalent control is the voltage the machine needs for the reference's
/// trajectory; cutting the correction w instead leaves the steady state
/// balanced and each axis' correction of its own sign. The d-priority circle cut v_q first when a d switching term
/// swung out, so at the limit (the weakened field) the q current lost its
/// voltage, ran backwards and tripped. Where v_eq alone does not fit (the
/// flux too high for the speed), `v_eq` is returned for the d-priority
/// circle to limit. Returns the voltage and whether `v` lay beyond.
#[inline(always)]
pub(super) fn keep_equivalent(v: Dq, v_eq: Dq, v_max: f32) -> (Dq, bool) {
    let v_max2 = v_max * v_max;
    if v.d * v.d + v.q * v.q <= v_max2 {
        return (v, false);
    }
    let c = v_eq.d * v_eq.d + v_eq.q * v_eq.q - v_max2;
    if !(c < 0.0) {
        return (v_eq, true);
    }
    // |v_eq + λw|² = a·λ² + 2b·λ + c + v_max²; a > 0 since |v| > v_max > |v_eq|.
    let w = Dq::new(v.d - v_eq.d, v.q - v_eq.q);
    let a = w.d * w.d + w.q * w.q;
    let b = v_eq.d * w.d + v_eq.q * w.q;
    let lambda = (math::sqrt(b * b - a * c) - b) / a;
    (Dq::new(v_eq.d + lambda * w.d, v_eq.q + lambda * w.q), true)
}

/// Limits `v` to the circle of radius `v_max` (V) with d-axis priority: v_d
/// keeps up to the whole radius, v_q gets what is left. Returns the limited
/// voltage and whether it was limited. NaN passes through.
#[cfg_attr(not(feature = "size"), inline(always))]
#[cfg_attr(feature = "size", inline(never))]
pub(super) fn limit_d_priority(v: Dq, v_max: f32) -> (Dq, bool) {
    let v_max2 = v_max * v_max;
    if v.d * v.d + v.q * v.q <= v_max2 {
        return (v, false);
    }
    let d = math::clamp_sym(v.d, v_max);
    let q_max = math::sqrt(math::max(v_max2 - d * d, 0.0));
    (Dq::new(d, math::clamp_sym(v.q, q_max)), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-5 * b.abs().max(1.0)
    }

    #[test]
    fn the_limit_keeps_the_equivalent_control_and_cuts_the_correction() {
        // v_eq = (−100, 280) V inside a 311.77 V circle, a correction
        // w = (−200, 100) V: v = (−300, 380) V lies outside. The result is
        // on the circle and on the segment from v_eq to v (one λ for both
        // axes), so each axis keeps its correction's sign.
        let r = 540.0 / 3f32.sqrt();
        let (v_eq, v) = (Dq::new(-100.0, 280.0), Dq::new(-300.0, 380.0));
        let (out, lim) = keep_equivalent(v, v_eq, r);
        assert!(lim);
        assert!(close(out.d.hypot(out.q), r), "{out:?}");
        let lambda = (out.d - v_eq.d) / (v.d - v_eq.d);
        assert!(lambda > 0.0 && lambda < 1.0, "{lambda}");
        assert!(close((out.q - v_eq.q) / (v.q - v_eq.q), lambda));
        // The d-priority circle would have kept v_d = −300 V and left v_q
        // 141.4 V, half the 280 V the machine needs.
        let (dp, _) = limit_d_priority(v, r);
        assert!(dp.q < 0.55 * v_eq.q && out.q > v_eq.q, "{dp:?} {out:?}");
        // Inside, unchanged; v_eq itself outside: v_eq, for the d-priority
        // circle.
        assert_eq!(keep_equivalent(v_eq, v_eq, r), (v_eq, false));
        let big = Dq::new(100.0, 400.0);
        let (out, lim) = keep_equivalent(Dq::new(150.0, 420.0), big, r);
        assert!(lim);
        assert_eq!(out, big, "left to the d-priority circle");
    }

    #[test]
    fn the_torque_current_bound_is_cut_towards_zero_only() {
        let mut demand = 0.0;
        let (mut i, mut lim) = (50.0, false);
        bound(&mut i, &mut lim, (-80.0, 30.0), &mut demand);
        assert_eq!((i, lim, demand), (30.0, true, 50.0));
        // No torque current of its sign fits (bounds widened to hold zero,
        // as torque_bounds gives them): zero, never the other sign.
        let (mut i, mut lim) = (50.0, false);
        bound(&mut i, &mut lim, (-12.0, 0.0), &mut demand);
        assert_eq!((i, lim), (0.0, true));
        let (mut i, mut lim) = (-20.0, false);
        bound(&mut i, &mut lim, (-80.0, 30.0), &mut demand);
        assert_eq!((i, lim, demand), (-20.0, false, -20.0));
        let (mut i, mut lim) = (-90.0, false);
        bound(
            &mut i,
            &mut lim,
            (f32::NEG_INFINITY, f32::INFINITY),
            &mut demand,
        );
        assert_eq!((i, lim), (-90.0, false));
    }

    #[test]
    fn inside_the_circle_the_voltage_passes_unchanged() {
        let v = Dq::new(30.0, 40.0);
        assert_eq!(limit_d_priority(v, 50.0), (v, false), "on the circle");
        assert_eq!(limit_d_priority(v, 60.0), (v, false));
        let v = Dq::new(-300.0, 1.0);
        assert_eq!(limit_d_priority(v, 310.0), (v, false));
    }

    #[test]
    fn the_d_axis_keeps_its_voltage_and_q_gets_what_is_left() {
        // |v| = 500 V against a 311.77 V circle (540 V/√3): v_d = 100 V
        // stays, v_q = √(311.77² − 100²) = 295.30 V.
        let r = 540.0 / 3f32.sqrt();
        let (v, lim) = limit_d_priority(Dq::new(100.0, 489.9), r);
        assert!(lim);
        assert_eq!(v.d, 100.0);
        assert!(close(v.q, 295.2965), "{}", v.q);
        assert!(close(v.d.hypot(v.q), r));
        // The sign of v_q is kept.
        let (v, _) = limit_d_priority(Dq::new(-100.0, -489.9), r);
        assert_eq!(v.d, -100.0);
        assert!(close(v.q, -295.2965), "{}", v.q);
        // Inside the circle in q but not in total: q is cut to 240 V.
        let (v, lim) = limit_d_priority(Dq::new(180.0, 250.0), 300.0);
        assert!(lim);
        assert_eq!(v.d, 180.0);
        assert!(close(v.q, 240.0), "{}", v.q);
    }

    #[test]
    fn a_d_request_beyond_the_radius_takes_all_of_it() {
        let (v, lim) = limit_d_priority(Dq::new(400.0, 50.0), 300.0);
        assert!(lim);
        assert_eq!((v.d, v.q), (300.0, 0.0));
        let (v, _) = limit_d_priority(Dq::new(-400.0, -50.0), 300.0);
        assert_eq!(v.d, -300.0);
        assert!(v.q.abs() == 0.0);
    }

    #[test]
    fn nan_passes_through_the_limit() {
        let (v, _) = limit_d_priority(Dq::new(f32::NAN, 1.0), 300.0);
        assert!(v.d.is_nan());
    }
}
