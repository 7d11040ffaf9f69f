//! One test per rule on known numbers, the paper's shipped gains against
//! the designed ones, and the property that designs build for 0.5–50 kW.

use super::*;
use std::vec::Vec;

fn close(x: f32, y: f32, rel: f32) -> bool {
    ((x - y) / y).abs() <= rel
}

fn paper() -> Design {
    design_with(
        &MotorParams::PAPER,
        &Nameplate::PAPER,
        &Board::PAPER,
        &Duty::DEFAULT,
    )
    .unwrap()
}

#[test]
fn pole_pairs_come_from_the_rated_speed() {
    let (n_p, slip) = rules::pole_pairs(50.0, 1415.0).unwrap();
    assert_eq!(n_p, 2);
    assert!(close(slip, 0.056_667, 1e-4), "{slip}");
    assert_eq!(rules::pole_pairs(60.0, 1710.0).unwrap().0, 2);
    assert_eq!(rules::pole_pairs(50.0, 2880.0).unwrap().0, 1);
    assert_eq!(rules::pole_pairs(60.0, 1170.0).unwrap().0, 3);
    // At a synchronous speed, above one, or more than 15 % below it.
    assert!(rules::pole_pairs(60.0, 1800.0).is_none());
    assert!(rules::pole_pairs(50.0, 3100.0).is_none());
    assert!(rules::pole_pairs(50.0, 2400.0).is_none());
}

#[test]
fn nameplate_errors_name_the_field() {
    type Breaker = fn(&mut Nameplate);
    let cases: [(&str, Breaker); 6] = [
        ("power", |n| n.power = 0.0),
        ("voltage", |n| n.voltage = f32::NAN),
        ("frequency", |n| n.frequency = 0.5),
        ("speed", |n| n.speed = 1500.0),
        ("current", |n| n.current = 2.0),
        ("current", |n| n.current = 40.0),
    ];
    for (name, f) in cases {
        let mut n = Nameplate::PAPER;
        f(&mut n);
        let e = design(&MotorParams::PAPER, &n, &Board::PAPER).unwrap_err();
        assert!(matches!(e, DesignError::Input(_)), "{e}");
        assert_eq!(
            std::format!("{}", e.param().path),
            std::format!("nameplate.{name}")
        );
    }
}

#[test]
fn pole_pairs_that_contradict_the_motor_are_refused() {
    let mut n = Nameplate::PAPER;
    n.speed = 960.0; // 50 Hz: three pole pairs, the motor has two
    let e = design(&MotorParams::PAPER, &n, &Board::PAPER).unwrap_err();
    assert!(matches!(e, DesignError::Infeasible(_)));
    assert_eq!(std::format!("{}", e.param().path), "nameplate.speed");
}

#[test]
fn board_and_duty_errors_name_the_field() {
    let mut b = Board::PAPER;
    b.i_max = 25.0; // above the 20 A trip
    let e = design(&MotorParams::PAPER, &Nameplate::PAPER, &b).unwrap_err();
    assert_eq!(std::format!("{}", e.param().path), "board.i_max");
    let mut b = Board::PAPER;
    // σ_Ω far too large for any |k_Ω| ≥ 5, even with the slowest observer.
    b.encoder_counts_per_rev = 4;
    let e = design(&MotorParams::PAPER, &Nameplate::PAPER, &b).unwrap_err();
    assert!(matches!(e, DesignError::Infeasible(_)), "{e}");
    assert_eq!(
        std::format!("{}", e.param().path),
        "board.encoder_counts_per_rev"
    );
    let duty = Duty {
        load: 0.99,
        ..Duty::DEFAULT
    };
    let mut b = Board::PAPER;
    b.i_max = 8.0; // torque limit below 0.99 rated
    let e = design_with(&MotorParams::PAPER, &Nameplate::PAPER, &b, &duty).unwrap_err();
    assert_eq!(std::format!("{}", e.param().path), "duty.load");
}

#[test]
fn magnetizing_current_is_the_no_load_circuit() {
    // 380 V, 50 Hz: 310.3 V peak over |1.84 + j·314.16·0.17| = 53.44 Ω.
    let m = MotorParams::PAPER.try_build().unwrap();
    let v = core::f32::consts::SQRT_2 * 380.0 / SQRT_3;
    let i = rules::magnetizing_current(&m, v, 314.159_27);
    assert!(close(i, 5.806, 1e-3), "{i}");
    // The limit leaves at least as much for the torque.
    assert_eq!(rules::i_sd_reference(5.8, 20.0), 5.8);
    assert!(close(rules::i_sd_reference(8.0, 10.0), 7.0711, 1e-4));
    assert!(close(rules::i_sq_limit(10.0, 6.0), 8.0, 1e-6));
}

#[test]
fn current_rules_on_known_numbers() {
    let m = MotorParams::PAPER.try_build().unwrap();
    // ΔI = 311.77 V · 200 µs / 19.412 mH = 3.212 A; α = 1/(2ΔI²) = 0.0485.
    let di = rules::current_per_period(&m, 311.77, 2e-4);
    assert!(close(di, 3.212, 1e-3), "{di}");
    assert!(close(rules::current_alpha(di), 0.048_46, 1e-3));
    // k/ε = ρσL_s/T_s: 97.06 V/A at ρ = 1.
    let eps = rules::current_epsilon(&m, 150.0, 1.0, 2e-4);
    assert!(close(150.0 / eps, 97.06, 1e-3), "{eps}");
    // |d| = 0.5·(200 + 0.019412·300·10 + 3.4699·10) + (4/π)·540·1e-6/2e-4.
    let d = rules::current_disturbance(&m, 200.0, 300.0, 10.0, 540.0, 1e-6, 2e-4);
    let expect = 0.5 * (200.0 + 58.236 + 34.699) + 3.4377;
    assert!(close(d, expect, 1e-4), "{d} vs {expect}");
}

#[test]
fn speed_noise_is_the_quantization_through_the_observer() {
    let m = MotorParams::PAPER.try_build().unwrap();
    let obs = ObserverSettings { bandwidth: 400.0 };
    let s = rules::speed_noise(&m, &obs, 2e-4, 10_000).unwrap();
    // An independent f64 evaluation of the same impulse response: 0.02963.
    assert!(close(s, 0.029_63, 2e-3), "{s}");
    // Linear in the count size, independent of J.
    let s4 = rules::speed_noise(&m, &obs, 2e-4, 2_500).unwrap();
    assert!(close(s4, 4.0 * s, 1e-4));
    let mut heavy = MotorParams::PAPER;
    heavy.j *= 10.0;
    let sh = rules::speed_noise(&heavy.try_build().unwrap(), &obs, 2e-4, 10_000).unwrap();
    assert!(close(sh, s, 1e-3), "{sh} vs {s}");
    // And it is what a quantized encoder actually gives: an observer fed the
    // counts of a shaft at constant speed.
    let o = obs.try_build(&m, 2e-4).unwrap();
    let mut st = crate::observer::ObserverState::default();
    let q = core::f64::consts::TAU / 10_000.0;
    let (omega, mut last, mut sum, mut n) = (37.3f64, 0i64, 0.0f64, 0u32);
    let t_e = 0.002 * omega;
    for k in 1..=60_000 {
        let c = ((omega * k as f64 * 2e-4 + 0.3 * q) / q).floor() as i64;
        o.step(&mut st, ((c - last) as f64 * q) as f32, t_e as f32);
        last = c;
        if k > 20_000 {
            let e = st.omega_now as f64 - omega;
            sum += e * e;
            n += 1;
        }
    }
    let measured = (sum / n as f64).sqrt() as f32;
    assert!(
        measured > 0.5 * s && measured < 2.0 * s,
        "{measured} vs {s}"
    );
}

#[test]
fn speed_rules_on_known_numbers() {
    // 2.5 % of 20 N·m over 0.0154 kg·m² · 0.03 rad/s = 1082 1/s, capped at
    // 0.2/200 µs = 1000.
    assert!(close(
        rules::k_omega(0.0154, 0.03, 20.0, 2e-4),
        -1000.0,
        1e-6
    ));
    assert!(close(
        rules::k_omega(0.089, 0.03, 12.0, 2e-4),
        -112.36,
        1e-4
    ));
    assert!(close(rules::beta(1300.0), 5.2, 1e-6));
    assert!(close(rules::speed_epsilon(5.0, -1000.0, 0.03), 1.0, 1e-6));
    assert!(close(rules::speed_epsilon(0.1, -1000.0, 0.03), 0.3, 1e-6));
}

#[test]
fn position_rule_reproduces_the_papers_lambda() {
    // The paper's torque limit 7 A · 2.7953 N·m/A against its 10 N·m load on
    // a 480° move: λ_max = 14.0 1/s, the paper's λ = 13.85 just below it.
    let (t_max, t_l, j) = (7.0 * 2.7953f32, 10.0f32, 0.0154f32);
    let l = rules::lambda_max((t_max + t_l) / j, (t_max - t_l) / j, 480f32.to_radians());
    assert!(close(l, 14.0, 0.01), "{l}");
    // At twice the inertia the paper's λ can no longer brake in time.
    let l2 = rules::lambda_max(
        (t_max + t_l) / (2.0 * j),
        (t_max - t_l) / (2.0 * j),
        480f32.to_radians(),
    );
    assert!(l2 < 13.85 * 0.75, "{l2}");
    assert!(close(rules::k_theta(20.0, 10.0, 2.5), 12.0, 1e-6));
    assert!(close(
        rules::position_epsilon(170.0, 12.0, -1000.0),
        2.04,
        1e-5
    ));
}

/// The braking argument of `lambda_max`, checked by integrating the
/// kinematics: full acceleration until S_θ = λe + ė = 0, then full braking.
#[test]
fn lambda_max_is_the_overshoot_boundary() {
    let (a_acc, a_dec, travel) = (2000.0f64, 600.0f64, 8.0f64);
    let l = rules::lambda_max(a_acc as f32, a_dec as f32, travel as f32) as f64;
    let overshoot = |lambda: f64| {
        let (mut e, mut v, dt) = (-travel, 0.0f64, 1e-6);
        while lambda * e + v < 0.0 {
            v += a_acc * dt;
            e += v * dt;
        }
        while v > 0.0 {
            v -= a_dec * dt;
            e += v * dt;
        }
        e
    };
    assert!(overshoot(0.97 * l) < 0.0, "{}", overshoot(0.97 * l));
    assert!(overshoot(1.03 * l) > 0.0, "{}", overshoot(1.03 * l));
}

#[test]
fn a_noisy_current_sensor_widens_the_current_layers() {
    let mut b = Board::PAPER;
    b.current_noise_rms = 0.5; // 10σ = 5 A, above the 1.8–3.6 A the gain rule gives
    let s = design(&MotorParams::PAPER, &Nameplate::PAPER, &b).unwrap();
    for r in [s.current_speed.reaching_d, s.current_position.reaching_q] {
        assert_eq!(
            r.switching,
            crate::reaching::Switching::Saturation { epsilon: 5.0 }
        );
    }
}

#[test]
fn observer_bandwidth_is_a_fixed_fraction_of_the_rate() {
    assert!(close(rules::observer_bandwidth(2e-4), 400.0, 1e-6));
}

#[test]
fn the_papers_motor_gives_the_shipped_digital_gains() {
    let d = paper();
    let s = d.settings;
    let shipped = DriveSettings::digital(2e-4);
    // Equal: k_Ω (at its sampled-data cap) and the observer bandwidth.
    assert!(close(s.speed.k_omega, shipped.speed.k_omega, 1e-6));
    assert!(close(
        s.observer.bandwidth,
        shipped.observer.bandwidth,
        1e-6
    ));
    // Within a few per cent: β, ε_Ω, α of the current loops, the d-axis
    // inside-the-layer gain, λ (all explained in docs/gain-design.md).
    let k = |r: ReachingLawSettings| r.k;
    let eps = |r: ReachingLawSettings| match r.switching {
        crate::reaching::Switching::Saturation { epsilon } => epsilon,
        crate::reaching::Switching::Sign => f32::NAN,
    };
    let alpha = |r: ReachingLawSettings| match r.shape {
        crate::reaching::Shape::Exponential { alpha, .. } => alpha,
        crate::reaching::Shape::ConstantRate => f32::NAN,
    };
    assert!(
        close(k(s.speed.reaching), 5.0, 0.1),
        "beta {}",
        k(s.speed.reaching)
    );
    assert!(
        close(eps(s.speed.reaching), 1.0, 0.1),
        "eps {}",
        eps(s.speed.reaching)
    );
    let (d_s, d_h) = (s.current_speed.reaching_d, shipped.current_speed.reaching_d);
    assert!(close(alpha(d_s), alpha(d_h), 0.05), "alpha {}", alpha(d_s));
    assert!(close(k(d_s) / eps(d_s), k(d_h) / eps(d_h), 0.05));
    let (q_s, q_h) = (s.current_speed.reaching_q, shipped.current_speed.reaching_q);
    assert!(close(k(q_s) / eps(q_s), k(q_h) / eps(q_h), 0.05));
    let (p_s, p_h) = (
        s.current_position.reaching_q,
        shipped.current_position.reaching_q,
    );
    assert!(close(k(p_s) / eps(p_s), k(p_h) / eps(p_h), 0.05));
    // Different, by rule: the flux (no-load circuit: 0.929 vs 0.99 Wb), the
    // current limit (the rated 6.9 A: 7.84 vs 7 A), the current gains k
    // (one bound |d| for both axes), λ (the design load is 2/3 rated, not
    // the paper's 10 N·m).
    assert!(
        close(s.motor.psi_r_ref, 0.929, 0.005),
        "psi {}",
        s.motor.psi_r_ref
    );
    assert!(
        close(s.speed.i_sq_max, 7.84, 0.01),
        "isq {}",
        s.speed.i_sq_max
    );
    assert!(k(d_s) > 150.0 && k(d_s) < 250.0, "k {}", k(d_s));
    // The braking branch takes four fifths of the deceleration left under
    // the design load; λ is a twentieth of the position layer's rate (§7).
    let a_dec = (d.t_max - d.t_load) / MotorParams::PAPER.j;
    assert!(
        close(s.position.braking, 0.8 * a_dec, 1e-4),
        "braking {} of a_dec {a_dec}",
        s.position.braking
    );
    let eps = match s.position.reaching.switching {
        crate::reaching::Switching::Saturation { epsilon } => epsilon,
        crate::reaching::Switching::Sign => panic!("the design gives a layer"),
    };
    let m = s.motor.try_build().unwrap();
    let rate = m.b * s.position.reaching.k / eps;
    assert!(
        close(s.position.lambda, rules::LAMBDA_LAYER_FRACTION * rate, 1e-4)
            && s.position.lambda > d.lambda_max,
        "lambda {} of the layer rate {rate}",
        s.position.lambda
    );
}

/// A motor of rated power `p` (W) from textbook scaling: what a range test
/// needs is variety in every parameter, not any one catalogue.
fn scaled_motor(p: f32, n_p: u32, volts: f32) -> (MotorParams, Nameplate) {
    let f = 50.0;
    let slip = 0.06 * (750.0 / p).powf(0.15);
    let rpm = 60.0 * f / n_p as f32 * (1.0 - slip);
    let eta_pf = 0.62 + 0.08 * (p / 750.0).ln() / (50_000.0f32 / 750.0).ln() * 3.0;
    let i = p / (SQRT_3 * volts * eta_pf.min(0.88));
    let v_ph = volts / SQRT_3;
    let z_base = v_ph / i;
    let x_m = 2.2 * z_base * (p / 750.0).powf(0.05);
    let x_l = 0.08 * z_base;
    let r = 0.05 * z_base * (750.0 / p).powf(0.25);
    let w = core::f32::consts::TAU * f;
    let l_m = x_m / w;
    let l_l = x_l / w;
    let motor = MotorParams {
        r_s: r,
        r_r: 0.9 * r,
        l_s: l_m + l_l,
        l_r: l_m + l_l,
        l_m,
        n_p,
        j: 0.004 * (p / 750.0).powf(1.3) * n_p as f32,
        f_v: 0.001 * p / 750.0,
        psi_r_ref: 1.0,
    };
    let plate = Nameplate {
        power: p,
        voltage: volts,
        current: i,
        frequency: f,
        speed: rpm,
    };
    (motor, plate)
}

#[test]
fn designs_build_for_motors_from_half_a_kilowatt_to_fifty() {
    let mut powers = Vec::new();
    let mut p = 500.0f32;
    while p <= 50_000.0 {
        powers.push(p);
        p *= 1.25;
    }
    for &p in &powers {
        for n_p in [1, 2, 3] {
            for volts in [230.0, 400.0] {
                let (motor, plate) = scaled_motor(p, n_p, volts);
                let u_dc = volts * 1.414 * 1.05;
                let i_max = 1.5 * plate.current * 1.414;
                let board = Board {
                    u_dc,
                    i_max,
                    t_s: 1e-4,
                    delay: ComputationDelay::OnePeriod,
                    encoder_counts_per_rev: 10_000,
                    current_noise_rms: 0.01 * plate.current,
                    voltage_fraction: 1.0,
                    dead_time: 1e-6,
                    limits: FaultLimits {
                        i_phase_max: 2.0 * i_max,
                        i_sense_full_scale: 3.0 * i_max,
                        u_dc_max: 1.3 * u_dc,
                        u_dc_min: 0.6 * u_dc,
                        omega_max: 1.5 * 2.0 * core::f32::consts::PI * 50.0 / n_p as f32,
                        phase_open_current: 0.1 * i_max,
                        ..FaultLimits::PAPER
                    },
                };
                let d = design_with(&motor, &plate, &board, &Duty::DEFAULT)
                    .unwrap_or_else(|e| panic!("{p} W, n_p {n_p}, {volts} V: {e}"));
                let s = d.settings;
                // What every design must satisfy, whatever the motor.
                let m = s.motor.try_build().unwrap();
                let g = |r: ReachingLawSettings| match r.switching {
                    crate::reaching::Switching::Saturation { epsilon } => r.k / epsilon,
                    crate::reaching::Switching::Sign => f32::INFINITY,
                };
                let deadbeat = m.sigma_l_s / board.t_s;
                // The torque current's loop at most deadbeat (its Nyquist
                // gain ρ/(2 − ρ) ≤ 1 inside the speed and position loops).
                for (r, rho_max) in [
                    (s.current_speed.reaching_d, rules::RHO_MAX),
                    (s.current_speed.reaching_q, rules::RHO_Q_MAX),
                    (s.current_position.reaching_d, rules::RHO_MAX),
                    (s.current_position.reaching_q, rules::RHO_Q_MAX),
                ] {
                    assert!(
                        g(r) <= rho_max * 1.0001 * deadbeat,
                        "{p} W: k/eps {} > {rho_max} × {deadbeat}",
                        g(r)
                    );
                    assert!(r.k <= d.v_max * 1.0001);
                }
                assert!(s.speed.i_sq_max > 0.0 && m.i_sd_ref < d.i_max);
                assert_eq!(s.speed.anti_windup, crate::speed::AntiWindup::Track);
                assert!(s.speed.k_omega * board.t_s >= -0.2001);
                assert!(s.position.lambda >= rules::LAMBDA_MARGIN * d.lambda_max * 0.9999);
                let a_dec = (d.t_max - d.t_load) / m.params.j;
                assert!(s.position.braking > 0.0 && s.position.braking < a_dec);
                assert!(d.t_max > d.t_load);
            }
        }
    }
    assert!(powers.len() >= 20);
}

#[test]
fn the_designed_drive_s_additions_on_known_numbers() {
    // 25 periods at 5 kHz.
    assert!(close(rules::d_disturbance_time_constant(2e-4), 5e-3, 1e-6));
    // 2·τ_r·ln 50 = 3.912 s for τ_r = 0.5 s at f = 0.98.
    assert!(close(
        rules::magnetizing_timeout(0.5, 0.98),
        3.912_023,
        1e-5
    ));
    // The cap, the current limit, and never below rated.
    assert_eq!(rules::magnetizing_boost(40.0, 10.0), 2.5);
    assert!(close(rules::magnetizing_boost(15.0, 10.0), 1.5, 1e-6));
    assert_eq!(rules::magnetizing_boost(8.0, 10.0), 1.0);
    // The paper's motor on its board with a 1 µs dead time: τ_r = L_r/R_r
    // = 0.092 s gives 0.72 s, under the board's 1.5 s, which stays; the
    // boost is the current limit's (1.68, under the cap).
    let mut board = Board::PAPER;
    board.dead_time = 1e-6;
    let d = design_with(
        &MotorParams::PAPER,
        &Nameplate::PAPER,
        &board,
        &Duty::DEFAULT,
    )
    .unwrap();
    let s = &d.settings;
    assert_eq!(
        s.limits.magnetizing_timeout,
        Board::PAPER.limits.magnetizing_timeout
    );
    let i_sd = s.motor.psi_r_ref / s.motor.l_m;
    assert!(close(s.magnetizing_boost, d.i_max / i_sd, 1e-5));
    assert!(s.magnetizing_boost > 1.5 && s.magnetizing_boost < 2.5);
    assert_eq!(s.speed_lead, crate::drive::SpeedLead::Reversal);
    assert_eq!(
        s.current_disturbance,
        crate::drive::CurrentDisturbance::DAxis {
            time_constant: 5e-3
        }
    );
    // The MRAS floor: ten times the compensated dead time's residual in
    // back-EMF, at least two rated slips; its current floor 0.24·i_sd.
    let crate::adapt::RotorAdaptation::Mras(m) = s.rotor_adaptation else {
        panic!("the design keeps the adaptation on")
    };
    assert!(close(m.i_sq_min, rules::MRAS_RHO_MIN * i_sd, 1e-6));
    let v_dead = rules::dead_time_voltage(board.u_dc, board.dead_time, board.t_s);
    let p = &s.motor;
    let residual = 10.0 * rules::MRAS_RESIDUAL_SHARE * v_dead * p.l_r / (p.l_m * p.psi_r_ref);
    let slip = rules::MRAS_SLIP_GUARD * d.rated.slip * d.rated.omega_e;
    assert!(m.filtered_gate);
    // The transient gate passes a ramp at the torque limit under the
    // design's load, with its margin (at least the default's).
    let ramp = p.n_p as f32 * (d.t_max + d.t_load) / p.j;
    assert!(
        close(
            m.omega_s_dot_max,
            (rules::MRAS_RAMP_MARGIN * ramp).max(300.0),
            1e-5
        ),
        "{} {ramp}",
        m.omega_s_dot_max
    );
    assert!(residual > 1.0 && slip > 1.0, "{residual} {slip}");
    assert!(
        close(m.omega_s_min, residual.max(slip).max(5.0), 1e-5),
        "{}",
        m.omega_s_min
    );
    // The weakener: crossover 1/τ_r (at most 20 rad/s), 32·i_sd per second,
    // and a reserve that leaves the d loop's switching gain room on the
    // d-priority circle.
    let crate::weakening::FieldWeakeningSettings::VoltageFeedback {
        reserve,
        bandwidth,
        rate,
        ..
    } = s.field_weakening
    else {
        panic!("the design keeps the weakener on")
    };
    let tau_r = p.l_r / p.r_r;
    assert!(
        close(bandwidth, (1.0 / tau_r).min(20.0), 1e-5),
        "{bandwidth}"
    );
    assert!(close(rate, 32.0 * i_sd, 1e-5), "{rate}");
    let k_d = s
        .current_speed
        .reaching_d
        .k
        .max(s.current_position.reaching_d.k);
    let x = k_d / d.v_max;
    assert!(x > 0.0 && x < 1.0, "{x}");
    let expect = (1.0 - x * x).sqrt().clamp(0.5, 0.92);
    assert!(close(reserve, expect, 1e-5), "{reserve} against {expect}");
    // The d switching at its full gain still leaves v_q the weakened voltage.
    assert!((reserve * d.v_max).powi(2) + k_d * k_d <= d.v_max.powi(2) * (1.0 + 1e-5));
}
