//! The arithmetic of the reaching laws, the modulator and the flux model,
//! pinned to values computed independently of the code under test (closed
//! forms, the Gamma function, geometry of the hexagon). Each test names the
//! expression it holds; a changed operator or a dropped branch in those
//! expressions fails one of them.

use erl_core::irfoc::{FluxModelSettings, FluxState};
use erl_core::motor::MotorParams;
use erl_core::reaching::{
    MAX_P, ReachingLawSettings, Shape, Switching, erl_integral, reaching_time_erl,
};
use erl_core::svm::{SvmSettings, U_DC_MIN};
use erl_core::transforms::AlphaBeta;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

// ---------------------------------------------------------------- reaching

#[test]
fn the_built_law_reports_its_gain_form_and_switching() {
    let erl = ReachingLawSettings::erl(7.5, 0.2, 3.0, 2)
        .try_build()
        .unwrap();
    assert_eq!(erl.k(), 7.5);
    assert!(erl.is_exponential());
    assert!(!erl.is_saturated());
    assert_eq!(erl.erl_parameters(), Some((0.2, 3.0, 2)));

    let constant = ReachingLawSettings::constant_rate(4.0)
        .with_boundary_layer(0.5)
        .try_build()
        .unwrap();
    assert_eq!(constant.k(), 4.0);
    assert!(!constant.is_exponential());
    assert!(constant.is_saturated());
    assert_eq!(constant.erl_parameters(), None);
}

#[test]
fn the_exponent_range_is_one_to_max_p_inclusive() {
    let with_p = |p| ReachingLawSettings::erl(1.0, 0.5, 1.0, p).try_build();
    assert!(with_p(MAX_P).is_ok(), "p = MAX_P is allowed");
    assert_eq!(with_p(MAX_P + 1).unwrap_err().name(), "p");
    assert_eq!(with_p(0).unwrap_err().name(), "p");
}

#[test]
fn delta0_must_lie_strictly_inside_zero_one() {
    let with = |d| ReachingLawSettings::erl(1.0, d, 1.0, 2).try_build();
    assert_eq!(with(0.0).unwrap_err().name(), "delta0");
    assert_eq!(with(1.0).unwrap_err().name(), "delta0");
    assert!(with(1e-6).is_ok());
}

#[test]
fn the_erl_term_is_k_sw_over_n_with_n_from_12() {
    // N(S) = δ₀ + (1 − δ₀)·exp(−α|S|^p) (12); term = k·sign(S)/N(S) (11).
    for (p, s) in [(1u32, -0.7f32), (2, 0.4), (3, 1.1), (5, -0.9)] {
        let (k, d, a) = (3.0f32, 0.1f32, 2.0f32);
        let law = ReachingLawSettings::erl(k, d, a, p).try_build().unwrap();
        let n = d as f64 + (1.0 - d as f64) * (-(a as f64) * (s.abs() as f64).powi(p as i32)).exp();
        assert!(close(law.n(s) as f64, n, 2e-6), "N, p = {p}");
        let term = k as f64 * (s as f64).signum() / n;
        assert!(close(law.term(s) as f64, term, 2e-6), "term, p = {p}");
        assert_eq!(law.rate(s), -law.term(s));
    }
}

#[test]
fn the_boundary_layer_is_s_over_epsilon_inside_and_one_outside() {
    let law = ReachingLawSettings {
        k: 2.0,
        shape: Shape::ConstantRate,
        switching: Switching::Saturation { epsilon: 0.5 },
    }
    .try_build()
    .unwrap();
    assert_eq!(law.switch(0.25), 0.5);
    assert_eq!(law.switch(-0.1), -0.2);
    assert_eq!(law.switch(3.0), 1.0);
    assert_eq!(law.term(0.25), 1.0);
}

/// ∫₀^∞ exp(−α s^p) ds = Γ(1 + 1/p)·α^(−1/p).
fn integral_to_infinity(alpha: f64, p: u32) -> f64 {
    libm::tgamma(1.0 + 1.0 / p as f64) * alpha.powf(-1.0 / p as f64)
}

#[test]
fn the_integral_of_15_matches_the_gamma_function_beyond_its_cut_off() {
    // Far beyond the cut-off where exp(−α s^p) < e^−60, for small and large
    // α and for the quadrature exponents: the truncation point must scale
    // as (60/α)^(1/p).
    for (alpha, p) in [(0.05, 3u32), (0.05, 4), (3.0, 3), (40.0, 5), (0.002, 6)] {
        let x = 4.0 * (60.0f64 / alpha).powf(1.0 / p as f64);
        let got = erl_integral(x, alpha, p);
        let want = integral_to_infinity(alpha, p);
        assert!(close(got, want, 1e-9), "α {alpha}, p {p}: {got} vs {want}");
    }
}

#[test]
fn the_integral_of_15_is_cut_at_the_e_minus_60_point_for_any_far_limit() {
    // The quadrature runs over [0, min(x, (60/α)^(1/p))]: for an upper limit
    // ten thousand times beyond that point the result is still the integral
    // to infinity (without the cut, 256 panels over [0, x] would miss the
    // integrand's support).
    for (alpha, p) in [(3.0, 3u32), (0.002, 6), (0.05, 4)] {
        let x = 1e4 * (60.0f64 / alpha).powf(1.0 / p as f64);
        let got = erl_integral(x, alpha, p);
        let want = integral_to_infinity(alpha, p);
        assert!(close(got, want, 1e-9), "α {alpha}, p {p}: {got} vs {want}");
    }
}

#[test]
fn the_integral_of_15_is_the_closed_form_for_p_one_and_two() {
    // p = 1: (1 − e^(−αx))/α; p = 2: √π/(2√α)·erf(√α x). The closed forms
    // are used as written, not approximated.
    for (alpha, x) in [(3.0, 0.2), (0.05, 7.0), (12.0, 1.5)] {
        let p1 = -libm::expm1(-alpha * x) / alpha;
        assert_eq!(erl_integral(x, alpha, 1), p1);
        let ra = libm::sqrt(alpha);
        let p2 = 0.5 * libm::sqrt(core::f64::consts::PI) / ra * libm::erf(ra * x);
        assert_eq!(erl_integral(x, alpha, 2), p2);
    }
}

#[test]
fn the_erl_reaching_time_15_from_its_parts() {
    // t'_r = (δ₀|S₀| + (1 − δ₀)·I)/k with I in closed form for p = 2.
    let (s0, k, d, a) = (-2.0f64, 40.0, 0.05, 3.0);
    let i = 0.5 * (core::f64::consts::PI / a).sqrt() * libm::erf(a.sqrt() * 2.0);
    let want = (d * 2.0 + (1.0 - d) * i) / k;
    assert!(close(reaching_time_erl(s0, k, d, a, 2), want, 1e-14));
}

// --------------------------------------------------------------------- svm

#[test]
fn the_duty_window_bounds_are_strict_where_documented() {
    let with = |lo, hi| {
        SvmSettings {
            duty_min: lo,
            duty_max: hi,
        }
        .try_build()
    };
    assert_eq!(with(0.0, 0.5).unwrap_err().name(), "duty_max");
    assert!(with(0.0, 0.500_001).is_ok());
    assert!(with(0.0, 1.0).is_ok());
    assert_eq!(with(0.0, 1.000_001).unwrap_err().name(), "duty_max");
    assert_eq!(with(0.5, 1.0).unwrap_err().name(), "duty_min");
}

#[test]
fn no_bus_at_or_below_the_minimum_gives_centred_duties_and_no_voltage() {
    let svm = SvmSettings::default().try_build().unwrap();
    for u_dc in [U_DC_MIN, 0.0, -5.0] {
        let out = svm.modulate(AlphaBeta::new(10.0, 0.0), u_dc);
        assert_eq!(out.duties, [0.5; 3], "u_dc = {u_dc}");
        assert_eq!(out.v_realized, AlphaBeta::default());
        assert!(out.saturated);
    }
    // Just above it, a tiny reference inside the hexagon is realized.
    let u_dc = 2.0 * U_DC_MIN;
    let out = svm.modulate(AlphaBeta::new(1e-4, 0.0), u_dc);
    assert!(!out.saturated);
    assert_eq!(out.v_realized, AlphaBeta::new(1e-4, 0.0));
}

/// The hexagon's radius in the direction `angle` (rad) for a bus u_dc:
/// u_dc·(2/3)·cos(π/6)/cos(φ) with φ the angle from the nearest
/// inscribed-circle normal (the normals point at 30° + k·60°).
fn hexagon_radius(u_dc: f64, angle: f64) -> f64 {
    let sector = core::f64::consts::PI / 3.0;
    let phi = angle.rem_euclid(sector) - sector / 2.0;
    u_dc / 3f64.sqrt() / phi.cos()
}

#[test]
fn an_overmodulated_reference_is_scaled_to_the_hexagon_along_its_direction() {
    let svm = SvmSettings::default().try_build().unwrap();
    let u_dc = 540.0f32;
    for (alpha, beta) in [
        (1000.0f32, 0.0f32),
        (400.0, 300.0),
        (-250.0, 900.0),
        // Beyond 1e30 V the modulator works on the unit vector; at 3e38 the
        // phase voltages of the raw reference would overflow to infinity.
        (3.0e38, 1.0e38),
        (-2.0e38, 3.0e38),
        (1.0e31, -2.5e31),
    ] {
        let out = svm.modulate(AlphaBeta::new(alpha, beta), u_dc);
        assert!(out.saturated, "({alpha}, {beta})");
        let angle = (beta as f64).atan2(alpha as f64);
        let r = hexagon_radius(u_dc as f64, angle);
        let (ra, rb) = (out.v_realized.alpha as f64, out.v_realized.beta as f64);
        assert!(
            close(ra.hypot(rb), r, 1e-5),
            "({alpha}, {beta}): |v| = {} vs hexagon {r}",
            ra.hypot(rb)
        );
        let err = (rb.atan2(ra) - angle).abs();
        assert!(err < 1e-5, "({alpha}, {beta}): direction off by {err} rad");
        // On the hexagon one leg is at 0 and one at 1.
        let hi = out.duties.iter().cloned().fold(f32::MIN, f32::max);
        let lo = out.duties.iter().cloned().fold(f32::MAX, f32::min);
        assert!(
            (hi - 1.0).abs() < 1e-5 && lo.abs() < 1e-5,
            "{:?}",
            out.duties
        );
    }
}

#[test]
fn inside_the_hexagon_the_duties_are_the_min_max_centred_phase_voltages() {
    // d_x = 1/2 + (u_x − (max + min)/2)/u_dc, u_x from the inverse Clarke
    // transform of the reference.
    let svm = SvmSettings::default().try_build().unwrap();
    let (u_dc, va, vb) = (400.0f64, 120.0f64, -70.0f64);
    let out = svm.modulate(AlphaBeta::new(va as f32, vb as f32), u_dc as f32);
    assert!(!out.saturated);
    let s3 = 3f64.sqrt();
    let u = [va, -0.5 * va + 0.5 * s3 * vb, -0.5 * va - 0.5 * s3 * vb];
    let mid = 0.5
        * (u.iter().cloned().fold(f64::MIN, f64::max) + u.iter().cloned().fold(f64::MAX, f64::min));
    for (x, d) in u.iter().zip(out.duties) {
        let want = 0.5 + (x - mid) / u_dc;
        assert!((d as f64 - want).abs() < 1e-6, "{d} vs {want}");
    }
}

// -------------------------------------------------------------------- irfoc

#[test]
fn a_flux_state_carries_the_reciprocal_of_the_limited_flux() {
    let st = FluxState::with_flux(0.5, 0.05);
    assert_eq!(st.psi_rd, 0.5);
    assert_eq!(st.inv_psi, 2.0);
    // Below ψ_min the slip divides by ψ_min.
    assert_eq!(FluxState::with_flux(0.01, 0.05).inv_psi, 20.0);
}

#[test]
fn the_flux_model_reports_its_minimum_flux() {
    let m = MotorParams::PAPER.try_build().unwrap();
    let fm = FluxModelSettings {
        psi_min: 0.125,
        ..FluxModelSettings::default()
    }
    .try_build(&m, 2e-4)
    .unwrap();
    assert_eq!(fm.psi_min(), 0.125);
}
