//! Every constructor of the plant refuses a non-finite or out-of-range
//! parameter, naming it: the machine, the shaft, the load, the DC
//! link, the inverter and the three sensors.

use im_plant::InverterParams;
use im_plant::plant::{DcLink, LoadTorque, Mechanics, MechanicsParams, Plant, PlantParams};
use im_plant::sensors::{BusSensorParams, CurrentSensorParams, EncoderParams};

type Check = fn(f64) -> Result<(), im_plant::PlantParamError>;

fn plant_with(f: impl Fn(&mut PlantParams)) -> Result<(), im_plant::PlantParamError> {
    let mut p = PlantParams::PAPER;
    f(&mut p);
    Plant::new(p).map(|_| ())
}

/// (name the error must carry, a constructor with the parameter set to v,
/// an out-of-range value).
fn fields() -> Vec<(&'static str, Check, f64)> {
    vec![
        ("machine.r_s", |v| plant_with(|p| p.machine.r_s = v), -1.0),
        ("machine.r_r", |v| plant_with(|p| p.machine.r_r = v), 0.0),
        ("machine.l_s", |v| plant_with(|p| p.machine.l_s = v), -0.17),
        ("machine.l_r", |v| plant_with(|p| p.machine.l_r = v), -0.17),
        ("machine.l_m", |v| plant_with(|p| p.machine.l_m = v), 0.5),
        (
            "mechanics.j",
            |v| plant_with(|p| p.mechanics = Mechanics::Free(MechanicsParams { j: v, f_v: 0.0 })),
            0.0,
        ),
        (
            "mechanics.f_v",
            |v| plant_with(|p| p.mechanics = Mechanics::Free(MechanicsParams { j: 0.01, f_v: v })),
            -1.0,
        ),
        (
            "load.t0",
            |v| plant_with(|p| p.load = LoadTorque::constant(v)),
            f64::NAN,
        ),
        (
            "load.k1",
            |v| {
                plant_with(|p| {
                    p.load = LoadTorque {
                        t0: 0.0,
                        k1: v,
                        k2: 0.0,
                    }
                })
            },
            f64::NAN,
        ),
        (
            "load.k2",
            |v| {
                plant_with(|p| {
                    p.load = LoadTorque {
                        t0: 0.0,
                        k1: 0.0,
                        k2: v,
                    }
                })
            },
            f64::NAN,
        ),
        (
            "dc_link.u_dc",
            |v| plant_with(|p| p.dc_link = DcLink::Stiff(v)),
            -540.0,
        ),
        (
            "dc_link.c",
            |v| {
                plant_with(|p| {
                    p.dc_link = DcLink::Capacitor {
                        c: v,
                        u_source: 540.0,
                        r_source: 0.1,
                    }
                })
            },
            0.0,
        ),
        (
            "dc_link.r_source",
            |v| {
                plant_with(|p| {
                    p.dc_link = DcLink::Capacitor {
                        c: 1e-3,
                        u_source: 540.0,
                        r_source: v,
                    }
                })
            },
            0.0,
        ),
        (
            "inverter.dead_time",
            |v| {
                InverterParams {
                    dead_time: v,
                    ..InverterParams::IDEAL_SWITCHING
                }
                .try_build()
                .map(|_| ())
            },
            -1e-6,
        ),
        (
            "inverter.v_device",
            |v| {
                InverterParams {
                    v_device: v,
                    ..InverterParams::IDEAL_SWITCHING
                }
                .try_build()
                .map(|_| ())
            },
            -1.0,
        ),
        (
            "inverter.h_max",
            |v| {
                InverterParams {
                    h_max: v,
                    ..InverterParams::IDEAL_SWITCHING
                }
                .try_build()
                .map(|_| ())
            },
            0.0,
        ),
        (
            "current_sensor.gain",
            |v| {
                CurrentSensorParams {
                    gain: v,
                    ..CurrentSensorParams::IDEAL_33A
                }
                .validate()
            },
            0.0,
        ),
        (
            "current_sensor.gain_error",
            |v| {
                CurrentSensorParams {
                    gain_error: v,
                    ..CurrentSensorParams::IDEAL_33A
                }
                .validate()
            },
            0.7,
        ),
        (
            "current_sensor.bias",
            |v| {
                CurrentSensorParams {
                    bias: v,
                    ..CurrentSensorParams::IDEAL_33A
                }
                .validate()
            },
            5.0,
        ),
        (
            "current_sensor.offset",
            |v| {
                CurrentSensorParams {
                    offset: v,
                    ..CurrentSensorParams::IDEAL_33A
                }
                .validate()
            },
            f64::NAN,
        ),
        (
            "current_sensor.noise_rms",
            |v| {
                CurrentSensorParams {
                    noise_rms: v,
                    ..CurrentSensorParams::IDEAL_33A
                }
                .validate()
            },
            -0.1,
        ),
        (
            "current_sensor.adc.v_ref",
            |v| {
                let mut s = CurrentSensorParams::IDEAL_33A;
                s.adc.v_ref = v;
                s.validate()
            },
            0.0,
        ),
        (
            "bus_sensor.ratio",
            |v| {
                BusSensorParams {
                    ratio: v,
                    ..BusSensorParams::IDEAL_1000V
                }
                .validate()
            },
            -0.01,
        ),
        (
            "bus_sensor.noise_rms",
            |v| {
                BusSensorParams {
                    noise_rms: v,
                    ..BusSensorParams::IDEAL_1000V
                }
                .validate()
            },
            -0.1,
        ),
        (
            "encoder.index_angle",
            |v| {
                EncoderParams {
                    index_angle: v,
                    ..EncoderParams::DEFAULT
                }
                .validate()
            },
            f64::NAN,
        ),
    ]
}

#[test]
fn every_parameter_refuses_non_finite_values_by_name() {
    for (name, check, _) in fields() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = check(bad).expect_err(name);
            assert_eq!(e.path, name, "{name} = {bad}: {e}");
            assert!(e.value.is_nan() || e.value == bad);
            assert!(!e.requirement.is_empty());
        }
    }
}

#[test]
fn every_parameter_refuses_an_out_of_range_value_by_name() {
    for (name, check, bad) in fields() {
        let e = check(bad).expect_err(name);
        assert_eq!(e.path, name, "{name} = {bad}: {e}");
    }
    // The integers.
    let n_p = plant_with(|p| p.machine.n_p = 0).unwrap_err();
    assert_eq!(n_p.path, "machine.n_p");
    let bits = {
        let mut s = CurrentSensorParams::IDEAL_33A;
        s.adc.bits = 17;
        s.validate().unwrap_err()
    };
    assert_eq!(bits.path, "current_sensor.adc.bits");
    let lines = EncoderParams {
        lines: 0,
        ..EncoderParams::DEFAULT
    }
    .validate()
    .unwrap_err();
    assert_eq!(lines.path, "encoder.lines");
}

#[test]
fn the_defaults_are_valid() {
    for (name, check, _) in fields() {
        // Each constructor accepts its default (here: the paper's value or
        // a neutral one).
        let ok = match name {
            "machine.r_s" => 1.84,
            "machine.r_r" => 1.84,
            "machine.l_s" | "machine.l_r" => 0.17,
            "machine.l_m" => 0.16,
            "mechanics.j" => 0.0154,
            "dc_link.u_dc" => 540.0,
            "dc_link.c" => 1e-3,
            "dc_link.r_source" => 0.1,
            "inverter.h_max" => 2e-4,
            "current_sensor.gain" => 0.05,
            "current_sensor.bias" => 1.65,
            "current_sensor.adc.v_ref" => 3.3,
            "bus_sensor.ratio" => 0.0033,
            _ => 0.0,
        };
        check(ok).unwrap_or_else(|e| panic!("{name} = {ok}: {e}"));
    }
}
