//! The rotor-resistance MRAS's tests.

use super::*;

/// Running in speed control at the rated flux of the paper's motor (i_sd
/// = 6.19 A), every permission given.
fn running(i_sq: f32, v_new: Dq, omega_s: f32) -> MrasInput {
    MrasInput {
        i: Dq::new(6.19, i_sq),
        v_new,
        omega_s,
        psi_rd: 0.99,
        psi_linear: 0.99,
        enabled: true,
        v_saturated: false,
        outer_limited: false,
        position: false,
        braking: false,
    }
}

fn mras() -> (Mras, MotorModel) {
    let m = MotorParams::PAPER.try_build().unwrap();
    (MrasSettings::DEFAULT.try_build(&m, 2e-4, 1).unwrap(), m)
}

#[test]
fn the_series_decay_matches_the_exponential() {
    for x in [1e-4f32, 2.2e-3, 5.4e-3, 0.02, 0.05] {
        let exact = -libm::expm1(-(x as f64));
        let rel = ((decay_series(x) as f64 - exact) / exact).abs();
        assert!(rel < 2e-6 + (x as f64).powi(3) / 24.0, "{x}: {rel}");
    }
}

/// The steady state of a plant whose R_r is `k` times the estimate, at
/// frame speed `omega_s` with i_sd = i_sd* and i_sq: (Q, Q̂) from the
/// formulas of the module's documentation, fed through the step.
fn steady_error(k: f32, omega_s: f32, i_sq: f32) -> f32 {
    let (c, m) = mras();
    let p = m.params;
    let i_sd = m.i_sd_ref;
    let rho = i_sq / i_sd;
    let i2 = i_sd * i_sd + i_sq * i_sq;
    let lm2_lr = p.l_m * p.l_m / p.l_r;
    let id_real2 = i2 / (1.0 + rho * rho / (k * k));
    let q_plant = omega_s * (m.sigma_l_s * i2 + lm2_lr * id_real2);
    // Q is the cross product v × i: any voltage with that cross product
    // against i = (i_sd, i_sq) is the plant's.
    let i = Dq::new(i_sd, i_sq);
    let v = Dq::new(-q_plant * i_sq / i2, q_plant * i_sd / i2);
    let mut st = c.initial();
    st.i_prev = i;
    let x = MrasInput {
        i,
        v_new: v,
        omega_s,
        psi_rd: p.l_m * i_sd,
        psi_linear: p.l_m * i_sd,
        enabled: false,
        v_saturated: false,
        outer_limited: false,
        position: false,
        braking: false,
    };
    for _ in 0..400 {
        c.step(&mut st, &x);
    }
    (st.q - st.q_hat) / st.q_hat
}

#[test]
fn the_error_has_the_sign_of_the_resistance_error_in_all_quadrants() {
    for omega_s in [212.0f32, -212.0, 60.0, -60.0] {
        for i_sq in [3.6f32, -3.6, 7.0, -7.0] {
            let hot = steady_error(1.3, omega_s, i_sq);
            let cold = steady_error(0.7, omega_s, i_sq);
            let same = steady_error(1.0, omega_s, i_sq);
            assert!(hot > 0.02, "ω_s {omega_s} i_sq {i_sq}: {hot}");
            assert!(cold < -0.02, "ω_s {omega_s} i_sq {i_sq}: {cold}");
            assert!(same.abs() < 1e-4, "ω_s {omega_s} i_sq {i_sq}: {same}");
        }
    }
    // The sensitivity at 10 N·m (i_sq = 3.6 A) is 0.43 per unit of ln k.
    let e = steady_error(1.01, 212.0, 3.6);
    let s = e / libm::logf(1.01);
    assert!((s - 0.43).abs() < 0.03, "{s}");
}

#[test]
fn it_is_frozen_without_load_speed_or_permission_and_says_why() {
    let (c, _) = mras();
    let mut st = c.initial();
    let r0 = st.r_r;
    // The voltage far from the model.
    let run = |omega_s, i_sq| running(i_sq, Dq::new(-100.0, 300.0), omega_s);
    let cases = [
        // ρ = 31/6.19 = 5: in position control the floor is 5·5/2 =
        // 12.5 rad/s.
        (
            MrasInput {
                position: true,
                ..run(12.0, 31.0)
            },
            MrasGate::LowFrequency,
        ),
        (run(212.0, 0.5), MrasGate::LowCurrent), // no load
        (run(2.0, 7.0), MrasGate::LowFrequency), // near ω_s = 0
        (
            MrasInput {
                enabled: false,
                ..run(212.0, 7.0)
            },
            MrasGate::Off, // magnetizing
        ),
        (
            MrasInput {
                v_saturated: true,
                ..run(212.0, 7.0)
            },
            MrasGate::VoltageLimit,
        ),
        (
            MrasInput {
                outer_limited: true,
                ..run(212.0, 7.0)
            },
            MrasGate::CurrentLimit,
        ),
    ];
    for (x, why) in cases {
        // A jump of the frame speed reads as a transient until the
        // filter has followed it.
        for _ in 0..5000 {
            assert!(!c.step(&mut st, &x));
            assert!(matches!(st.gate, MrasGate::Transient) || st.gate == why);
        }
        assert_eq!(st.gate, why);
        assert_eq!(st.r_r, r0);
    }
    // Every condition held: settling for `settle`, then adapting.
    let x = run(212.0, 7.0);
    assert!(!c.step(&mut st, &x));
    assert_eq!(st.gate, MrasGate::Settling);
    let mut moved_after = None;
    for k in 1..10_000 {
        if c.step(&mut st, &x) {
            moved_after = Some(k);
            break;
        }
        assert_eq!(st.gate, MrasGate::Settling);
    }
    assert_eq!(st.gate, MrasGate::Adapting);
    assert_eq!(moved_after, Some(c.settle_steps as usize));
    // A frame-speed jump is a transient, and the settling starts over.
    let jump = run(400.0, 7.0);
    c.step(&mut st, &jump);
    assert_eq!(st.gate, MrasGate::Transient);
    assert_eq!(st.valid_steps, 0);
    // In speed control the same point is above the floor of 5 rad/s.
    let mut sp = c.initial();
    for _ in 0..5000 {
        c.step(&mut sp, &run(12.0, 31.0));
    }
    assert_ne!(sp.gate, MrasGate::LowFrequency);
    for code in 0..=8 {
        let g = MrasGate::from_code(code).unwrap();
        assert_eq!(g as u8, code, "{}", g.name());
    }
    assert_eq!(MrasGate::from_code(9), None);
}

#[test]
fn it_is_bounded_and_rate_limited() {
    let (c, m) = mras();
    let mut st = c.initial();
    // Q far above Q̂: "hotter".
    let x = running(5.0, Dq::new(-300.0, 600.0), 212.0);
    let mut last = st.r_r;
    for _ in 0..50_000 {
        c.step(&mut st, &x);
        assert!((st.r_r - last).abs() <= 5.0 * m.params.r_r * 2e-4 * 1.0001);
        last = st.r_r;
    }
    assert!((st.r_r - 2.5 * m.params.r_r).abs() < 1e-4, "{}", st.r_r);
}

#[test]
fn a_braking_ramp_is_a_transient_where_a_driving_one_is_not() {
    let m = MotorParams::PAPER.try_build().unwrap();
    let c = MrasSettings {
        omega_s_dot_max: 2000.0,
        ..MrasSettings::DEFAULT
    }
    .try_build(&m, 2e-4, 1)
    .unwrap();
    // A ramp of 1,000 rad/s², between the braking gate and the
    // widened one, under load at ρ ≈ 1.
    let ramp = |braking: bool| {
        let mut st = c.initial();
        let mut omega_s = 100.0f32;
        for _ in 0..2000 {
            omega_s += 1000.0 * 2e-4;
            let x = MrasInput {
                braking,
                ..running(7.0, Dq::new(-50.0, 300.0), omega_s)
            };
            c.step(&mut st, &x);
        }
        st.gate
    };
    assert_eq!(ramp(true), MrasGate::Transient);
    assert_eq!(ramp(false), MrasGate::Adapting);
}

#[test]
fn a_voltage_error_raises_the_frequency_threshold() {
    let p = MotorParams::PAPER;
    let m = MrasSettings::DEFAULT.with_voltage_error(&p, 1e-6 / 2e-4 * 400.0);
    assert!((m.omega_s_min - 21.46).abs() < 0.01, "{}", m.omega_s_min);
    let m = MrasSettings::DEFAULT.with_voltage_error(&p, 0.0);
    assert_eq!(m.omega_s_min, MrasSettings::DEFAULT.omega_s_min);
}

#[test]
fn settings_are_validated_by_name() {
    let m = MotorParams::PAPER.try_build().unwrap();
    type Breaker = fn(&mut MrasSettings);
    let cases: [(&str, Breaker); 10] = [
        ("k_i", |s| s.k_i = 0.0),
        ("k_p", |s| s.k_p = -1.0),
        ("tau", |s| s.tau = 1e-5),
        ("omega_s_min", |s| s.omega_s_min = f32::NAN),
        ("i_sq_min", |s| s.i_sq_min = 0.0),
        ("settle", |s| s.settle = -1.0),
        ("omega_s_dot_max", |s| s.omega_s_dot_max = 0.0),
        ("r_min", |s| s.r_min = 1.5),
        ("r_max", |s| s.r_max = 0.9),
        ("rate_max", |s| s.rate_max = 0.0),
    ];
    for (name, f) in cases {
        let mut s = MrasSettings::DEFAULT;
        f(&mut s);
        assert_eq!(s.try_build(&m, 2e-4, 1).unwrap_err().name(), name);
    }
    let mut s = MrasSettings::DEFAULT;
    s.k_i = 1000.0;
    assert_eq!(s.try_build(&m, 2e-4, 1).unwrap_err().name(), "k_i");
}
