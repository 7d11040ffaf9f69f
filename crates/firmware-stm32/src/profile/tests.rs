//! The profiles against their ratings, the motor check, the conversions.
use super::*;
use std::string::ToString;

#[test]
fn every_profile_builds_a_valid_drive() {
    for p in ALL {
        assert_eq!(p.check(), Ok(()), "{}", p.id);
        p.drive_settings()
            .try_build()
            .unwrap_or_else(|e| panic!("{}: {e:?}", p.id));
        assert!((p.t_s() - 2e-4).abs() < 1e-9);
    }
}

#[test]
fn a_bad_profile_names_its_field() {
    assert_eq!(STEVAL_IHM023V3.arr(), 17_000);
    type Spoil = fn(&mut BoardProfile);
    let cases: [(Spoil, &str); 13] = [
        (|p| p.pwm_hz = 1_299, "pwm_hz"),
        (|p| p.pwm_hz = 50_000, "pwm_hz"),
        (|p| p.dead_time_ns = 20_000, "dead_time_ns"),
        (|p| p.dead_time_ns = 600, "dead_time_ns"),
        (|p| p.shunt = -0.1, "shunt"),
        (|p| p.amp_gain = f32::NAN, "amp_gain"),
        (|p| p.amp_bias = 3.3, "amp_bias"),
        (|p| p.u_dc_min = 500.0, "u_dc_min"),
        (|p| p.u_dc_max = 410.0, "u_dc_max"),
        (|p| p.i_phase_max = 14.0, "i_phase_max"),
        (|p| p.i_phase_max = 6.3, "i_phase_max"),
        (|p| p.encoder_lines = 0, "encoder_lines"),
        (
            |p| {
                p.temperature_sensor = TemperatureSensor::Linear {
                    v0: 0.875,
                    t0: 25.0,
                    slope: -0.028,
                }
            },
            "temperature_sensor",
        ),
    ];
    for (spoil, field) in cases {
        let mut p = STEVAL_IHM023V3;
        spoil(&mut p);
        assert_eq!(p.check().map_err(|e| e.field), Err(field));
    }
    // 40 kHz: ARR 2125; the 5 µs window is 1/5 of the 25 µs period.
    let fast = BoardProfile {
        pwm_hz: 40_000,
        ..STEVAL_IHM023V3
    };
    assert_eq!(fast.check().map_err(|e| e.field), Err("t_noise_ns"));
    let fast = BoardProfile {
        pwm_hz: 40_000,
        t_noise_ns: 500,
        t_rise_ns: 500,
        ..STEVAL_IHM023V3
    };
    assert_eq!(fast.check(), Ok(()));
    assert_eq!(fast.arr(), 2_125);
    fast.drive_settings()
        .try_build()
        .expect("a 40 kHz drive builds");
}

#[test]
fn the_limits_sit_inside_the_ratings() {
    for p in ALL {
        assert!(p.i_phase_max < p.i_hw_trip, "{}", p.id);
        assert!(p.i_phase_max < p.current_full_scale(), "{}", p.id);
        assert!(p.u_dc_max <= p.u_dc_rated[1], "{}", p.id);
        assert!(p.temperature_max <= 70.0, "{}", p.id);
        assert!(p.dead_time_ns >= p.min_dead_time_ns, "{}", p.id);
    }
    // IHM023V3: 0.255 V/A around 1.705 V: −6.25 A … +6.69 A.
    let [lo, hi] = STEVAL_IHM023V3.current_range();
    assert!(
        (lo + 6.255).abs() < 0.01 && (hi - 6.686).abs() < 0.01,
        "{lo} {hi}"
    );
}

#[test]
fn the_sampling_window_selects_the_phases_and_leaves_the_duty_free() {
    // IHM023V3 at 5 kHz: 2·(1 + 2 + 2) µs / 200 µs = 5 %.
    let p = STEVAL_IHM023V3;
    assert!((p.min_low_side_window() - 0.05).abs() < 1e-6);
    // IPM15B: 2·(1 + 2 + 1.5)/200 = 4.5 %.
    let q = STEVAL_IPM15B;
    assert!((q.min_low_side_window() - 0.045).abs() < 1e-6);
    for (b, w) in [(p, 0.05), (STEVAL_IHM023V3_LV, 0.05), (q, 0.045)] {
        let s = b.drive_settings();
        assert_eq!(s.svm.duty_max, 1.0, "{}", b.id);
        match s.sensing {
            CurrentSensing::Selected { min_window } => {
                assert!((min_window - w).abs() < 1e-6, "{}: {min_window}", b.id)
            }
            other => panic!("{}: {other:?}", b.id),
        }
        assert!(s.try_build().is_ok(), "{}", b.id);
    }
}

#[test]
fn the_paper_motor_is_refused_on_the_ihm023v3_and_fits_the_ipm15b() {
    let s = DriveSettings::digital(2e-4);
    let need = MotorDemand::of(&s, 100.0);
    // ψ_r*/L_m = 0.99/0.16 = 6.19 A; with i_sq 7 A: 9.34 A peak.
    assert!((need.i_sd - 6.1875).abs() < 1e-3, "{need:?}");
    assert!((need.i_peak - 9.344).abs() < 1e-2, "{need:?}");
    for p in [STEVAL_IHM023V3, STEVAL_IHM023V3_LV] {
        let e = p.check_motor(&s, 100.0).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("6.19 A") && text.contains("5.60 A"), "{text}");
        assert!(p.derate(&s, 100.0).is_err());
    }
    STEVAL_IPM15B
        .check_motor(&s, 100.0)
        .expect("the IPM15B drives the paper's motor at 100 rad/s");
    // 100 rad/s needs about 375 V: inside the IPM15B's 400 V.
    assert!(need.u_dc > 330.0 && need.u_dc < 400.0, "{need:?}");
    // 150 rad/s would need more bus than 400 V.
    let e = STEVAL_IPM15B.check_motor(&s, 150.0).unwrap_err();
    assert!(matches!(e, BoardMismatch::Voltage { .. }), "{e}");
    assert!(e.to_string().contains("400 V"), "{e}");
}

#[test]
fn a_torque_current_that_does_not_fit_is_derated() {
    // A weaker-field motor (i_sd 3 A) with 7 A torque current on the
    // IHM023V3: derated to √((0.95·5.6)² − 3²) = 4.39 A.
    let mut s = DriveSettings::digital(2e-4);
    s.motor.psi_r_ref = 0.48;
    let e = STEVAL_IHM023V3.check_motor(&s, 10.0).unwrap_err();
    assert!(e.to_string().contains("derates to 4.39 A"), "{e}");
    let d = STEVAL_IHM023V3.derate(&s, 10.0).expect("derated");
    assert!(
        (d.speed.i_sq_max - 4.393).abs() < 0.01,
        "{}",
        d.speed.i_sq_max
    );
    assert_eq!(STEVAL_IHM023V3.check_motor(&d, 10.0), Ok(()));
}

#[test]
fn the_pin_map_is_one_routing() {
    let m = IHM09M1_ON_NUCLEO_G474RE;
    assert!(m.same(&m));
    let other = PinMap {
        pwm_low: ["PB13", "PB14", "PB15"],
        ..m
    };
    assert!(!m.same(&other));
    // No pin carries two signals.
    let s = m.signals();
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            assert_ne!(s[i].1, s[j].1, "{} and {}", s[i].0, s[j].0);
        }
    }
    for p in ALL {
        assert!(p.pins.same(&m));
    }
}

#[test]
fn every_gate_pin_rests_at_its_drivers_off_level() {
    use PinLevel::{High, Low};
    // The table per board: the IHM023V3's L6390 has active-high HIN and
    // active-low LIN; the IPM15B's SLLIMM is active high on both; both have
    // their own input pulls, so the held pins stay analog (undriven).
    let expect = [
        ("steval-ihm023v3", Low, High),
        ("steval-ihm023v3-lv", Low, High),
        ("steval-ipm15b", Low, Low),
        ("steval-ipm15b-lv", Low, Low),
    ];
    for (p, (id, high_off, low_off)) in ALL.iter().zip(expect) {
        assert_eq!(p.id, id);
        let g = p.gate_levels();
        assert_eq!((g.high_off, g.low_off), (high_off, low_off), "{id}");
        assert_eq!(g.held, HeldPin::Analog, "{id}");
    }
    // Drivers without pulls: the held pins pulled to the low-side off level
    // (pull-down for active-high inputs, where a pull-up is ON).
    for (base, level) in [(STEVAL_IPM15B, Low), (STEVAL_IHM023V3, High)] {
        let p = BoardProfile {
            gate_inputs_pulled_off: false,
            ..base
        };
        assert_eq!(p.gate_levels().held, HeldPin::Pulled(level), "{}", p.id);
    }
}

#[test]
fn the_encoder_filter_and_the_bootstrap_charge_fit_every_profile() {
    for p in ALL {
        // 2500 lines, 753 ns: a channel's pulse (2 counts) lasts 2 × 753 ns
        // at π/(2·2500·753 ns) = 834 rad/s.
        let lim = p.encoder_speed_limit();
        assert!((lim - 834.3).abs() < 0.5, "{}: {lim}", p.id);
        let omega_max = p.drive_settings().limits.omega_max;
        assert!(omega_max < lim, "{}: {omega_max} rad/s", p.id);
        // 10 ms at 5 kHz.
        assert_eq!(p.bootstrap_charge_periods(), 50, "{}", p.id);
    }
    let mut p = STEVAL_IPM15B;
    p.bootstrap_charge_ms = 0;
    assert_eq!(p.check().map_err(|e| e.field), Err("bootstrap_charge_ms"));
}

#[test]
fn the_ipm15b_bench_profile_runs_below_the_extra_low_voltage_limit() {
    let lv = STEVAL_IPM15B_LV;
    assert!(lv.u_dc_max < 60.0 && lv.u_dc_rated[1] <= 60.0);
    assert!(lv.u_dc_min < lv.u_dc_rated[0]);
    // Everything but the bus as the IPM15B's.
    let same = BoardProfile {
        name: STEVAL_IPM15B.name,
        id: STEVAL_IPM15B.id,
        u_dc_max: STEVAL_IPM15B.u_dc_max,
        u_dc_min: STEVAL_IPM15B.u_dc_min,
        u_dc_rated: STEVAL_IPM15B.u_dc_rated,
        ..lv
    };
    assert_eq!(same, STEVAL_IPM15B);
    // Each board feature names a profile.
    for (feature, id) in BOARD_FEATURES {
        assert!(ALL.iter().any(|p| p.id == id), "{feature}");
    }
    assert_eq!(BOARD_FEATURES.len(), ALL.len());
}

#[test]
fn the_no_board_build_error_and_the_features_list_every_board() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(dir.join("src/profile/mod.rs")).unwrap();
    let at = src
        .find("compile_error!(\n    \"no inverter board chosen")
        .unwrap();
    let message = &src[at..at + src[at..].find(");").unwrap()];
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    for (feature, id) in BOARD_FEATURES {
        assert!(message.contains(feature), "the build error lacks {feature}");
        assert!(
            manifest.contains(&std::format!("\n{feature} = []")),
            "Cargo.toml lacks the feature {feature}"
        );
        assert!(
            src.contains(&std::format!(
                "#[cfg(feature = \"{feature}\")]\npub const SELECTED"
            )),
            "{feature} selects no profile ({id})"
        );
    }
}
