//! Lyapunov properties of the four sliding surfaces.
//!
//! For random states, parameters and disturbances inside the design bound
//! (switching gain above the disturbance), the controller's own output,
//! applied to the continuous-time plant, makes V = S²/2 decrease:
//! S·dS/dt < 0. With sign switching this holds for every S ≠ 0; with the
//! boundary layer (36) it holds outside the layer, |S| > ε.
//!
//! Then the sampled law: S_{k+1} = S_k + h(−term(S_k) + d_k) with the
//! boundary layer stays bounded by |S_0|, enters the layer, and stays in it,
//! under the stated step-size conditions.

use erl_core::control::Controller;
use erl_core::current::{CurrentInput, CurrentSmcSettings};
use erl_core::motor::MotorParams;
use erl_core::position::{PositionInput, PositionSmcSettings};
use erl_core::reaching::{ReachingLaw, ReachingLawSettings, Shape, Switching};
use erl_core::speed::{AntiWindup, SpeedInput, SpeedSmcSettings, SpeedSmcState};
use erl_core::transforms::Dq;
use proptest::prelude::*;

/// A random reaching law: constant or ERL, sign or saturation.
fn law(k: std::ops::Range<f32>) -> impl Strategy<Value = ReachingLawSettings> {
    (
        k,
        prop::bool::ANY,
        0.001f32..0.99,
        0.01f32..20.0,
        1u32..=6,
        prop::option::of(0.01f32..5.0),
    )
        .prop_map(|(k, erl, delta0, alpha, p, eps)| ReachingLawSettings {
            k,
            shape: if erl {
                Shape::Exponential { delta0, alpha, p }
            } else {
                Shape::ConstantRate
            },
            switching: match eps {
                Some(epsilon) => Switching::Saturation { epsilon },
                None => Switching::Sign,
            },
        })
}

fn epsilon(l: &ReachingLawSettings) -> f32 {
    match l.switching {
        Switching::Sign => 0.0,
        Switching::Saturation { epsilon } => epsilon,
    }
}

/// Random motor parameters around the paper's (the controller's belief).
fn motor() -> impl Strategy<Value = MotorParams> {
    (0.5f32..2.0, 0.5f32..2.0, 0.5f32..2.0, 0.5f32..2.0).prop_map(|(r, l, j, f)| MotorParams {
        r_s: 1.84 * r,
        r_r: 1.84 * r,
        l_s: 0.17 * l,
        l_r: 0.17 * l,
        l_m: 0.16 * l,
        j: 0.0154 * j,
        f_v: 0.002 * f,
        ..MotorParams::PAPER
    })
}

/// True when the surface is far enough from zero for the property to apply.
fn outside_layer(s: f32, eps: f32) -> bool {
    s.abs() > eps.max(1e-3)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Speed surface (17): dS/dt = de/dt − (k_Ω − a)e with the plant
    /// dΩ/dt = −aΩ − f₁ + b·i_sq + d, |d| < β, i_sq = i_sq* (ideal current
    /// loop, limit not active).
    #[test]
    fn speed_surface_lyapunov_decreases(
        m in motor(),
        reaching in law(0.5f32..50.0),
        k_omega in -5000.0f32..-1.0,
        omega in -150.0f32..150.0,
        omega_ref in -150.0f32..150.0,
        omega_ref_dot in -1000.0f32..1000.0,
        z in -50.0f32..50.0,
        f1 in -1000.0f32..1000.0,
        rho in -0.95f32..0.95,
    ) {
        let mm = m.try_build().unwrap();
        let settings = SpeedSmcSettings { k_omega, reaching, i_sq_max: f32::MAX, anti_windup: AntiWindup::Hold };
        let c = settings.try_build(&mm, 1e-4).unwrap();
        let st = SpeedSmcState { z, ..Default::default() };
        let x = SpeedInput { omega, omega_ref, omega_ref_dot, f1, inv_psi: 1.0 / mm.params.psi_r_ref };
        let (i_sq, s) = c.law(&st, &x);
        // The surface is (17): S = e − ∫(k_Ω − a)e dτ.
        prop_assert!((s - ((omega - omega_ref) - z)).abs() <= 1e-4 * (1.0 + s.abs()));
        prop_assume!(outside_layer(s, epsilon(&reaching)));
        let d = rho as f64 * reaching.k as f64;
        let (a, b) = (mm.a as f64, mm.b as f64);
        let e = omega as f64 - omega_ref as f64;
        // The controller computes in f32: the reaching margin must be above
        // the rounding of the terms it cancels.
        let scale = (k_omega as f64 * e).abs() + f1.abs() as f64 + omega_ref_dot.abs() as f64 + (a * omega as f64).abs();
        prop_assume!((1.0 - rho.abs() as f64) * reaching.k as f64 > 1e-6 * scale);
        let omega_dot = -a * omega as f64 - f1 as f64 + b * i_sq as f64 + d;
        let s_dot = (omega_dot - omega_ref_dot as f64) - (k_omega as f64 - a) * e;
        prop_assert!((s as f64) * s_dot < 0.0, "S={s} dS/dt={s_dot}");
    }

    /// Position surface (38) with e_θ = θ − θ* (37), with and without the
    /// braking branch g(e) = sign(e)·√(2a_b(|e| − a_b/(2λ²))) beyond
    /// a_b/λ²: d²θ/dt² = −a dθ/dt + b i_sq − f₁ + d, |d| < b·k_θ.
    #[test]
    fn position_surface_lyapunov_decreases(
        m in motor(),
        reaching in law(0.5f32..50.0),
        lambda in 0.5f32..100.0,
        braking in prop_oneof![Just(0.0f32), 1.0f32..1e4],
        theta in -20.0f32..20.0,
        theta_ref in -20.0f32..20.0,
        omega in -150.0f32..150.0,
        theta_ref_dot in -150.0f32..150.0,
        theta_ref_ddot in -1000.0f32..1000.0,
        f1 in -1000.0f32..1000.0,
        rho in -0.95f32..0.95,
    ) {
        let mm = m.try_build().unwrap();
        let settings = PositionSmcSettings { lambda, braking, reaching, i_sq_max: f32::MAX };
        let c = settings.try_build(&mm).unwrap();
        let x = PositionInput { theta, omega, theta_ref, theta_ref_dot, theta_ref_ddot, f1, inv_psi: 1.0 / mm.params.psi_r_ref };
        let (i_sq, s) = c.law(&x);
        // The surface, from its definition in f64.
        let (l, ab) = (lambda as f64, braking as f64);
        let e = theta as f64 - theta_ref as f64;
        let e_dot = omega as f64 - theta_ref_dot as f64;
        let (g, slope) = if ab == 0.0 || e.abs() <= ab / (l * l) {
            (l * e, l)
        } else {
            let g = (2.0 * ab * (e.abs() - ab / (2.0 * l * l))).sqrt();
            (g.copysign(e), ab / g)
        };
        let s_def = g + e_dot;
        prop_assert!((s as f64 - s_def).abs() <= 1e-4 * (1.0 + s_def.abs()), "S={s} from its definition {s_def}");
        prop_assume!(outside_layer(s, epsilon(&reaching)));
        let (a, b) = (mm.a as f64, mm.b as f64);
        let d = rho as f64 * b * reaching.k as f64;
        let scale = f1.abs() as f64 + (slope * omega as f64).abs() + (slope * theta_ref_dot as f64).abs() + theta_ref_ddot.abs() as f64 + (a * omega as f64).abs();
        prop_assume!((1.0 - rho.abs() as f64) * b * reaching.k as f64 > 1e-5 * scale);
        let theta_ddot = -a * omega as f64 + b * i_sq as f64 - f1 as f64 + d;
        let s_dot = slope * e_dot + (theta_ddot - theta_ref_ddot as f64);
        prop_assert!((s as f64) * s_dot < 0.0, "S={s} dS/dt={s_dot}");
    }

    /// Current surfaces (26)–(27) under the stator equations of (1) with a
    /// voltage disturbance |d| < k on each axis, ψ_rq = 0.
    #[test]
    fn current_surfaces_lyapunov_decrease(
        m in motor(),
        reaching_d in law(5.0f32..300.0),
        reaching_q in law(5.0f32..300.0),
        i in (-15.0f32..15.0, -15.0f32..15.0),
        i_ref in (-15.0f32..15.0, -15.0f32..15.0),
        i_ref_dot in (-1e4f32..1e4, -1e4f32..1e4),
        omega_e in -300.0f32..300.0,
        omega_sl in -30.0f32..30.0,
        psi in 0.0f32..1.2,
        rho in (-0.95f32..0.95, -0.95f32..0.95),
    ) {
        let mm = m.try_build().unwrap();
        let c = CurrentSmcSettings { reaching_d, reaching_q }.try_build(&mm).unwrap();
        let x = CurrentInput {
            i: Dq::new(i.0, i.1),
            i_ref: Dq::new(i_ref.0, i_ref.1),
            i_ref_dot: Dq::new(i_ref_dot.0, i_ref_dot.1),
            omega_s: omega_e + omega_sl,
            omega_e,
            psi_rd: psi,
            rotor: None,
        };
        let out = c.output(&(), &x);
        let (s_d, s_q) = (out.s.d, out.s.q);
        let omega_s = x.omega_s as f64;
        let p = mm.params;
        let (r_eq, sls) = (mm.r_eq as f64, mm.sigma_l_s as f64);
        let (rr, lm, lr) = (p.r_r as f64, p.l_m as f64, p.l_r as f64);
        let (id, iq, psi, we) = (i.0 as f64, i.1 as f64, psi as f64, omega_e as f64);
        let d_d = rho.0 as f64 * reaching_d.k as f64;
        let d_q = rho.1 as f64 * reaching_q.k as f64;
        // The f32 controller must resolve its switching margin.
        let scale = sls * (i_ref_dot.0.abs() + i_ref_dot.1.abs()) as f64 + r_eq * 15.0 + sls * omega_s.abs() * 15.0 + lm / lr * 300.0 * 1.2;
        let di_d = (-r_eq * id + sls * omega_s * iq + rr * lm / (lr * lr) * psi + out.v_ref.d as f64 + d_d) / sls;
        let di_q = (-r_eq * iq - sls * omega_s * id - lm / lr * we * psi + out.v_ref.q as f64 + d_q) / sls;
        let sd_dot = i_ref_dot.0 as f64 - di_d;
        let sq_dot = i_ref_dot.1 as f64 - di_q;
        if outside_layer(s_d, epsilon(&reaching_d)) && (1.0 - rho.0.abs() as f64) * reaching_d.k as f64 > 1e-6 * scale {
            prop_assert!((s_d as f64) * sd_dot < 0.0, "S_d={s_d} dS_d/dt={sd_dot}");
        }
        if outside_layer(s_q, epsilon(&reaching_q)) && (1.0 - rho.1.abs() as f64) * reaching_q.k as f64 > 1e-6 * scale {
            prop_assert!((s_q as f64) * sq_dot < 0.0, "S_q={s_q} dS_q/dt={sq_dot}");
        }
    }
}

/// The smallest |S|·N(S) over |S| ∈ [ε, s_max], on a fine grid.
fn min_s_n(law: &ReachingLaw, eps: f32, s_max: f32) -> f32 {
    let n = 4000;
    (0..=n)
        .map(|i| eps + (s_max - eps) * i as f32 / n as f32)
        .map(|s| s * law.n(s))
        .fold(f32::MAX, f32::min)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// The sampled law with the boundary layer: for h·k/(ε·N(ε)) ≤ 1 and
    /// h·k(1 + ρ)/N(S) < 2|S| on |S| ≥ ε (the sampled ERL overshoots the
    /// surface where its rate k/N(S) is large and |S| is small), |S| never
    /// grows, enters the layer, stays in it, and settles in the band ρ·ε.
    #[test]
    fn sampled_boundary_layer_law_keeps_s_bounded(
        k in 0.1f32..100.0,
        erl in prop::bool::ANY,
        delta0 in 0.01f32..0.99,
        alpha in 0.01f32..10.0,
        p in 1u32..=4,
        epsilon in 0.01f32..5.0,
        gamma in 0.05f32..1.0,
        s0 in -100.0f32..100.0,
        rho in 0.0f32..0.9,
        seed in any::<u64>(),
    ) {
        let shape = if erl { Shape::Exponential { delta0, alpha, p } } else { Shape::ConstantRate };
        let law = ReachingLawSettings { k, shape, switching: Switching::Saturation { epsilon } }
            .try_build()
            .unwrap();
        let h = gamma * epsilon * law.n(epsilon) / k;
        let s_max = s0.abs().max(epsilon);
        prop_assume!(h * k * (1.0 + rho) < 2.0 * min_s_n(&law, epsilon, s_max) * 0.999);
        // A bounded disturbance |d| ≤ ρk, changing every step (xorshift).
        let mut state = seed | 1;
        let mut next_d = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
            (2.0 * u - 1.0) as f32 * rho * k
        };
        let mut s = s0;
        let mut entered = None;
        // Reaching the layer: |S| falls by at least h·k(1 − ρ) per step.
        let reach_steps = (s0.abs() / (h * k * (1.0 - rho))).ceil() as usize + 2;
        // Inside, |S| − ρε contracts by c ≤ 1 − h·k/ε = 1 − γN(ε) per step:
        // this many steps shrink the excess over the band a hundredfold.
        let settle_steps = (100f32.ln() / (gamma * law.n(epsilon))).ceil() as usize;
        prop_assume!(reach_steps + settle_steps < 3_000_000);
        for step in 0..reach_steps + settle_steps {
            let next = s + h * (-law.term(s) + next_d());
            prop_assert!(next.abs() <= s.abs().max(epsilon) * (1.0 + 1e-5) + 1e-6,
                "|S| grew outside the layer at step {step}: {s} -> {next}");
            if let Some(at) = entered {
                prop_assert!(next.abs() <= epsilon * (1.0 + 1e-5), "left the layer after entering at {at}: {next}");
            }
            s = next;
            if entered.is_none() && s.abs() <= epsilon {
                entered = Some(step);
            }
            if let Some(at) = entered
                && step >= at + settle_steps
            {
                break;
            }
        }
        let at = entered.unwrap_or(usize::MAX);
        prop_assert!(at <= reach_steps, "did not enter the layer within {reach_steps} steps: S = {s}");
        prop_assert!(s.abs() <= (rho + 0.01) * epsilon * (1.0 + 1e-4) + 1e-5,
            "settled at {s}, band {}", rho * epsilon);
    }
}
