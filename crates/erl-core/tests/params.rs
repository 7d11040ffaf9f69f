//! Every parameter is validated when settings are built, and the error names
//! it by its path.

use erl_core::drive::{ComputationDelay, CurrentDisturbance};
use erl_core::reaching::{ReachingLawSettings, Shape, Switching};
use erl_core::{DriveSettings, ReferenceDerivative};
use proptest::prelude::*;

/// A setter of one field of `DriveSettings` to a given value, and the path
/// the error must carry.
type Setter = fn(&mut DriveSettings, f32);

fn float_fields() -> Vec<(&'static str, Setter)> {
    vec![
        ("t_s", |s, v| s.t_s = v),
        ("motor.r_s", |s, v| s.motor.r_s = v),
        ("motor.r_r", |s, v| s.motor.r_r = v),
        ("motor.l_s", |s, v| s.motor.l_s = v),
        ("motor.l_r", |s, v| s.motor.l_r = v),
        ("motor.l_m", |s, v| s.motor.l_m = v),
        ("motor.j", |s, v| s.motor.j = v),
        ("motor.f_v", |s, v| s.motor.f_v = v),
        ("motor.psi_r_ref", |s, v| s.motor.psi_r_ref = v),
        ("speed.k_omega", |s, v| s.speed.k_omega = v),
        ("speed.i_sq_max", |s, v| s.speed.i_sq_max = v),
        ("speed.reaching.k", |s, v| s.speed.reaching.k = v),
        ("speed.reaching.delta0", |s, v| {
            s.speed.reaching.shape = Shape::Exponential {
                delta0: v,
                alpha: 3.0,
                p: 2,
            }
        }),
        ("speed.reaching.alpha", |s, v| {
            s.speed.reaching.shape = Shape::Exponential {
                delta0: 0.01,
                alpha: v,
                p: 2,
            }
        }),
        ("speed.reaching.epsilon", |s, v| {
            s.speed.reaching.switching = Switching::Saturation { epsilon: v }
        }),
        ("position.lambda", |s, v| s.position.lambda = v),
        ("position.braking", |s, v| s.position.braking = v),
        ("position.i_sq_max", |s, v| s.position.i_sq_max = v),
        ("position.reaching.k", |s, v| s.position.reaching.k = v),
        ("current_speed.reaching_d.k", |s, v| {
            s.current_speed.reaching_d.k = v
        }),
        ("current_speed.reaching_q.k", |s, v| {
            s.current_speed.reaching_q.k = v
        }),
        ("current_position.reaching_d.k", |s, v| {
            s.current_position.reaching_d.k = v
        }),
        ("current_position.reaching_q.epsilon", |s, v| {
            s.current_position.reaching_q.switching = Switching::Saturation { epsilon: v }
        }),
        ("reference_derivative.tau", |s, v| {
            s.reference_derivative = ReferenceDerivative::Filtered { tau: v }
        }),
        ("observer.bandwidth", |s, v| s.observer.bandwidth = v),
        ("flux.psi_min", |s, v| s.flux.psi_min = v),
        ("svm.duty_min", |s, v| s.svm.duty_min = v),
        ("svm.duty_max", |s, v| s.svm.duty_max = v),
        ("limits.i_phase_max", |s, v| s.limits.i_phase_max = v),
        ("limits.i_sense_full_scale", |s, v| {
            s.limits.i_sense_full_scale = v
        }),
        ("limits.i_sum_max", |s, v| s.limits.i_sum_max = v),
        ("limits.i_offset_max", |s, v| s.limits.i_offset_max = v),
        ("limits.u_dc_max", |s, v| s.limits.u_dc_max = v),
        ("limits.u_dc_min", |s, v| s.limits.u_dc_min = v),
        ("limits.omega_max", |s, v| s.limits.omega_max = v),
        ("limits.encoder_timeout", |s, v| {
            s.limits.encoder_timeout = v
        }),
        ("limits.sample_age_max", |s, v| s.limits.sample_age_max = v),
        ("limits.step_interval_max", |s, v| {
            s.limits.step_interval_max = v
        }),
        ("limits.temperature_max", |s, v| {
            s.limits.temperature_max = v
        }),
        ("limits.magnetizing_timeout", |s, v| {
            s.limits.magnetizing_timeout = v
        }),
        ("limits.phase_open_current", |s, v| {
            s.limits.phase_open_current = v
        }),
        ("magnetized_fraction", |s, v| s.magnetized_fraction = v),
        ("magnetizing_boost", |s, v| s.magnetizing_boost = v),
        ("current_slew", |s, v| s.current_slew = Some(v)),
        ("current_disturbance.time_constant", |s, v| {
            s.current_disturbance = CurrentDisturbance::DAxis { time_constant: v }
        }),
    ]
}

#[test]
fn paper_settings_build() {
    DriveSettings::paper(2e-4)
        .try_build()
        .expect("the defaults are valid");
}

#[test]
fn every_float_parameter_rejects_non_finite_values_by_name() {
    for (path, set) in float_fields() {
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut s = DriveSettings::paper(2e-4);
            set(&mut s, bad);
            let err = s.try_build().expect_err(path);
            assert_eq!(err.path.to_string(), path, "value {bad}");
            assert!(err.value.is_nan() || err.value == bad);
            // The message names the parameter and the requirement.
            let msg = err.to_string();
            assert!(msg.contains(path) && msg.contains("must be"), "{msg}");
        }
    }
}

#[test]
fn out_of_range_values_are_rejected_by_name() {
    let cases: Vec<(&str, Setter, f32)> = vec![
        ("t_s", |s, v| s.t_s = v, 0.0),
        ("t_s", |s, v| s.t_s = v, 1.0),
        ("motor.r_s", |s, v| s.motor.r_s = v, -1.0),
        ("motor.l_m", |s, v| s.motor.l_m = v, 0.5),
        ("motor.f_v", |s, v| s.motor.f_v = v, -0.001),
        ("speed.k_omega", |s, v| s.speed.k_omega = v, 5000.0),
        ("speed.reaching.k", |s, v| s.speed.reaching.k = v, 0.0),
        (
            "speed.reaching.delta0",
            |s, v| {
                s.speed.reaching.shape = Shape::Exponential {
                    delta0: v,
                    alpha: 3.0,
                    p: 2,
                }
            },
            1.0,
        ),
        (
            "speed.reaching.delta0",
            |s, v| {
                s.speed.reaching.shape = Shape::Exponential {
                    delta0: v,
                    alpha: 3.0,
                    p: 2,
                }
            },
            0.0,
        ),
        (
            "speed.reaching.alpha",
            |s, v| {
                s.speed.reaching.shape = Shape::Exponential {
                    delta0: 0.5,
                    alpha: v,
                    p: 2,
                }
            },
            -3.0,
        ),
        (
            "speed.reaching.epsilon",
            |s, v| s.speed.reaching.switching = Switching::Saturation { epsilon: v },
            0.0,
        ),
        ("position.lambda", |s, v| s.position.lambda = v, 0.0),
        ("position.braking", |s, v| s.position.braking = v, -1.0),
        ("observer.bandwidth", |s, v| s.observer.bandwidth = v, 1e5),
        ("svm.duty_max", |s, v| s.svm.duty_max = v, 1.5),
        ("limits.u_dc_min", |s, v| s.limits.u_dc_min = v, 800.0),
        (
            "limits.i_sense_full_scale",
            |s, v| s.limits.i_sense_full_scale = v,
            10.0,
        ),
        (
            "limits.step_interval_max",
            |s, v| s.limits.step_interval_max = v,
            1.0,
        ),
        ("magnetized_fraction", |s, v| s.magnetized_fraction = v, 1.0),
        ("magnetizing_boost", |s, v| s.magnetizing_boost = v, 0.9),
        ("magnetizing_boost", |s, v| s.magnetizing_boost = v, 4.5),
        ("current_slew", |s, v| s.current_slew = Some(v), 0.0),
        ("current_slew", |s, v| s.current_slew = Some(v), -1.0e6),
        (
            "current_disturbance.time_constant",
            |s, v| s.current_disturbance = CurrentDisturbance::DAxis { time_constant: v },
            3.0e-4,
        ),
        (
            "current_disturbance.time_constant",
            |s, v| {
                s.delay = ComputationDelay::None;
                s.current_disturbance = CurrentDisturbance::DAxis { time_constant: v }
            },
            5.0e-3,
        ),
    ];
    for (path, set, v) in cases {
        let mut s = DriveSettings::paper(2e-4);
        set(&mut s, v);
        let err = s.try_build().expect_err(path);
        assert_eq!(err.path.to_string(), path, "value {v}");
        assert_eq!(err.value, v);
    }
}

#[test]
fn integer_parameters_are_range_checked() {
    let mut s = DriveSettings::paper(2e-4);
    s.speed.reaching = ReachingLawSettings::erl(5.0, 0.01, 3.0, 0);
    assert_eq!(
        s.try_build().unwrap_err().path.to_string(),
        "speed.reaching.p"
    );
    s.speed.reaching = ReachingLawSettings::erl(5.0, 0.01, 3.0, 17);
    assert_eq!(
        s.try_build().unwrap_err().path.to_string(),
        "speed.reaching.p"
    );
    let mut s = DriveSettings::paper(2e-4);
    s.motor.n_p = 0;
    assert_eq!(s.try_build().unwrap_err().path.to_string(), "motor.n_p");
    let mut s = DriveSettings::paper(2e-4);
    s.outer_decimation = 0;
    assert_eq!(
        s.try_build().unwrap_err().path.to_string(),
        "outer_decimation"
    );
    let mut s = DriveSettings::paper(2e-4);
    s.calibration_samples = 0;
    assert_eq!(
        s.try_build().unwrap_err().path.to_string(),
        "calibration_samples"
    );
    let mut s = DriveSettings::paper(2e-4);
    s.encoder_counts_per_rev = 2;
    assert_eq!(
        s.try_build().unwrap_err().path.to_string(),
        "encoder_counts_per_rev"
    );
    // Too coarse: the jump guard (at least 2 counts) times n_p = 2 reaches a
    // whole revolution of 4 counts.
    let mut s = DriveSettings::paper(1e-3);
    s.encoder_counts_per_rev = 4;
    assert_eq!(
        s.try_build().unwrap_err().path.to_string(),
        "encoder_counts_per_rev"
    );
}

proptest! {
    /// Any single field set to an arbitrary value either builds, or fails
    /// naming exactly that field.
    #[test]
    fn a_bad_field_is_the_one_named(idx in 0usize..41, v in prop::num::f32::ANY) {
        let fields = float_fields();
        let (path, set) = fields[idx % fields.len()];
        let mut s = DriveSettings::paper(2e-4);
        set(&mut s, v);
        if let Err(err) = s.try_build() {
            // Cross-field checks may name the partner of the changed field.
            let partners: &[(&str, &str)] = &[
                ("limits.u_dc_max", "limits.u_dc_min"),
                ("limits.i_phase_max", "limits.i_sense_full_scale"),
                ("limits.i_phase_max", "limits.phase_open_current"),
                ("motor.l_s", "motor.l_m"),
                ("motor.l_r", "motor.l_m"),
                ("t_s", "observer.bandwidth"),
                ("t_s", "encoder_counts_per_rev"),
                ("limits.omega_max", "encoder_counts_per_rev"),
            ];
            let named = err.path.to_string();
            prop_assert!(
                named == path || partners.iter().any(|(a, b)| *a == path && *b == named),
                "changed {path} = {v}, error names {named}"
            );
        }
    }
}

#[test]
fn every_float_parameter_refuses_an_absurd_magnitude_by_name() {
    // ±1e30 is out of range for every parameter: at least one sign is
    // refused, and the error names the parameter (or its cross-field
    // partner). No parameter accepts both.
    let partners: &[(&str, &str)] = &[
        ("limits.u_dc_max", "limits.u_dc_min"),
        ("limits.i_phase_max", "limits.i_sense_full_scale"),
        ("limits.i_phase_max", "limits.phase_open_current"),
        ("limits.omega_max", "encoder_counts_per_rev"),
        ("motor.l_s", "motor.l_m"),
        ("motor.l_r", "motor.l_m"),
        ("t_s", "observer.bandwidth"),
        ("t_s", "encoder_counts_per_rev"),
    ];
    for (path, set) in float_fields() {
        let mut refused = 0;
        for v in [-1e30f32, 1e30] {
            let mut s = DriveSettings::paper(2e-4);
            set(&mut s, v);
            if let Err(err) = s.try_build() {
                refused += 1;
                let named = err.path.to_string();
                assert!(
                    named == path || partners.iter().any(|(a, b)| *a == path && *b == named),
                    "{path} = {v}: named {named}"
                );
            }
        }
        assert!(refused > 0, "{path} accepts both -1e30 and 1e30");
    }
}
