//! A named inverter board in the simulation: the firmware's board profile
//! (`firmware_stm32::profile`) turned into the plant's sensor settings, the
//! drive's limits and the inverter's dead time, through the firmware's own
//! conversion code (every number here is read back from the profile's
//! conversion functions, not from its fields), and the `boards` listing.
//!
//! Hook for `--board <id>` (and a scenario key): look the profile up with
//! [`find`], check the scenario's drive against it with
//! [`SimulatedBoard::apply`] (which refuses a motor the board cannot drive,
//! with the message naming both currents), after the `--set` overrides.

use firmware_stm32::profile::{ALL, BoardMismatch, BoardProfile};
use im_plant::sensors::{Adc, BusSensorParams, CurrentSensorParams, EdgeRinging};
use serde_json::{Map, Value, json};

use closed_loop::case::Case;

#[cfg(test)]
use crate::scenario::Scenario;

/// The error (A) of a low-side shunt reading taken at the switching edge,
/// decaying to zero over the board's T_noise + T_rise. A modelling
/// assumption, not a vendor figure: ST's data give the times (the
/// workbench's "Tnoise" and "Trise"), not the ringing's amplitude.
pub const SHUNT_RINGING_A: f64 = 3.0;

/// The sensor-voltage points `boards` converts to °C (mV).
pub const TEMPERATURE_POINTS_MV: [u32; 4] = [500, 875, 1400, 2000];

/// A linear heatsink sensor as the plant would drive its ADC pin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TemperatureChannel {
    /// Volts at 0 °C.
    pub v_at_0c: f64,
    /// Volts per °C (> 0: rising).
    pub volts_per_c: f64,
    /// The converter.
    pub adc: Adc,
}

impl TemperatureChannel {
    /// The ADC code of the sensor at `t` °C.
    pub fn code(&self, t: f64) -> u16 {
        self.adc.convert(self.v_at_0c + self.volts_per_c * t).0
    }
}

/// What a board profile sets in a simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulatedBoard {
    /// The firmware's profile.
    pub profile: &'static BoardProfile,
    /// A phase-current channel (noise and errors zero; a scenario's own
    /// per-channel errors are kept by [`apply`](Self::apply)).
    pub current_sensor: CurrentSensorParams,
    /// The bus channel.
    pub bus_sensor: BusSensorParams,
    /// The heatsink sensor, if the board has one.
    pub temperature: Option<TemperatureChannel>,
    /// The inverter's dead time (s).
    pub dead_time: f64,
    /// The shunts' ringing after a low-side turn-on: [`SHUNT_RINGING_A`]
    /// over the profile's T_noise + T_rise.
    pub shunt_ringing: EdgeRinging,
}

/// The bits of an ADC whose largest code is `max`.
fn adc_bits(max: u16) -> u32 {
    (max as u32 + 1).trailing_zeros()
}

/// The simulated board for `p`.
pub fn simulated_board(p: &'static BoardProfile) -> SimulatedBoard {
    let adc = Adc {
        v_ref: p.v_ref as f64,
        bits: adc_bits(p.adc_max),
    };
    let lsb = adc.volt_per_lsb();
    // The firmware's conversion, read back: A per code (signed) and the
    // code it reads as zero current.
    let amps_per_code = p.amps_per_code() as f64;
    let zero_code = -(p.current(0) as f64) / amps_per_code;
    let current_sensor = CurrentSensorParams {
        gain: lsb / amps_per_code,
        gain_error: 0.0,
        bias: zero_code * lsb,
        offset: 0.0,
        noise_rms: 0.0,
        adc,
    };
    // Bus: volts per code from the firmware's conversion of one code.
    let bus_sensor = BusSensorParams {
        ratio: lsb / p.bus_voltage(1) as f64,
        noise_rms: 0.0,
        adc,
    };
    let temperature = match (p.temperature_volts(0.0), p.temperature_volts(1.0)) {
        (Some(v0), Some(v1)) => Some(TemperatureChannel {
            v_at_0c: v0 as f64,
            volts_per_c: (v1 - v0) as f64,
            adc,
        }),
        _ => None,
    };
    SimulatedBoard {
        profile: p,
        current_sensor,
        bus_sensor,
        temperature,
        dead_time: p.dead_time_ns as f64 * 1e-9,
        shunt_ringing: EdgeRinging {
            amplitude: SHUNT_RINGING_A,
            settle: (p.t_noise_ns + p.t_rise_ns) as f64 * 1e-9,
        },
    }
}

/// The profile named `id` (`steval-ihm023v3`, `steval-ihm023v3-lv`,
/// `steval-ipm15b`), or an error listing the known ones.
pub fn find(id: &str) -> Result<&'static BoardProfile, String> {
    ALL.iter().find(|p| p.id == id).ok_or_else(|| {
        let known: Vec<&str> = ALL.iter().map(|p| p.id).collect();
        format!("unknown board `{id}`: one of {}", known.join(", "))
    })
}

impl SimulatedBoard {
    /// Puts this board into `sc`: the sensors' nominal scaling (keeping the
    /// scenario's per-channel gain/offset errors and noise), the shunts'
    /// ringing after a switching edge, the dead time, and the board's
    /// limits, duty range and current sensing (the phase selection over the
    /// board's sampling window) in the drive. Refused (the
    /// scenario unchanged) if the scenario's motor and drive do not fit the
    /// board at the scenario's top speed `omega_m` (rad/s).
    pub fn apply<S, E>(&self, case: &mut Case<S, E>, omega_m: f32) -> Result<(), BoardMismatch> {
        self.profile.check_motor(&case.drive, omega_m)?;
        for s in &mut case.current_sensors {
            *s = CurrentSensorParams {
                gain_error: s.gain_error,
                offset: s.offset,
                noise_rms: s.noise_rms,
                ..self.current_sensor
            };
        }
        case.bus_sensor = BusSensorParams {
            noise_rms: case.bus_sensor.noise_rms,
            ..self.bus_sensor
        };
        case.inverter.dead_time = self.dead_time;
        case.shunt_ringing = Some(self.shunt_ringing);
        let b = self.profile.drive_settings();
        case.drive.limits = b.limits;
        case.drive.svm = b.svm;
        case.drive.sensing = b.sensing;
        case.drive.encoder_counts_per_rev = b.encoder_counts_per_rev;
        case.drive.rotor_adaptation = self
            .profile
            .rotor_adaptation(&case.drive.motor, case.drive.rotor_adaptation);
        Ok(())
    }
}

/// An `f32` as the shortest decimal that reads back to it (not its f64
/// widening: 25.0_f32 prints as 25, not 25.000001907…).
fn num(x: f32) -> Value {
    x.to_string()
        .parse::<f64>()
        .map_or(Value::Null, |v| json!(v))
}

/// One `boards` line for `p`.
pub fn board_json(p: &'static BoardProfile) -> Value {
    let [lo, hi] = p.current_range();
    let mut temps = Map::new();
    for mv in TEMPERATURE_POINTS_MV {
        let t = p.temperature_at_volts(mv as f32 * 1e-3);
        temps.insert(mv.to_string(), t.map_or(Value::Null, num));
    }
    let mut pins = Map::new();
    for (signal, pin) in p.pins.signals() {
        pins.insert(signal.to_string(), json!(pin));
    }
    json!({
        "name": p.id,
        "amps_per_code": num(p.amps_per_code()),
        "current_range_a": [num(lo), num(hi)],
        "hw_overcurrent_a": num(p.i_hw_trip),
        "i_phase_max_a": num(p.i_phase_max),
        "u_dc_trip_v": num(p.u_dc_max),
        "u_dc_rated_max_v": num(p.u_dc_rated[1]),
        "temperature_c_at_mv": temps,
        "dead_time_ns": p.dead_time_ns,
        "pins": pins,
    })
}

/// `host-sim boards`: one JSON object per line per profile.
pub fn boards_lines() -> Vec<String> {
    ALL.iter().map(|p| board_json(p).to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_stm32::profile::{STEVAL_IHM023V3, STEVAL_IPM15B};

    #[test]
    fn the_plant_reads_what_the_firmware_converts() {
        for p in ALL.iter() {
            let b = simulated_board(p);
            // Every code: the plant's nominal reading is the firmware's.
            for code in (0..=p.adc_max).step_by(7) {
                let plant = b
                    .current_sensor
                    .nominal_amps(im_plant::sensors::AdcCode(code));
                let fw = p.current(code) as f64;
                assert!((plant - fw).abs() < 1e-4, "{} {code}: {plant} {fw}", p.id);
                let bus = b.bus_sensor.nominal_volts(im_plant::sensors::AdcCode(code));
                assert!((bus - p.bus_voltage(code) as f64).abs() < 1e-2);
            }
            b.current_sensor.validate().expect("valid sensor");
            b.bus_sensor.validate().expect("valid bus sensor");
        }
        // The sign: a positive current lowers the code (ST: Ia = offset − code).
        let b = simulated_board(&STEVAL_IHM023V3);
        assert!(
            (b.current_sensor.gain + 0.255).abs() < 1e-4,
            "{}",
            b.current_sensor.gain
        );
        assert!((b.current_sensor.bias - 1.705).abs() < 1e-4);
        let mut rng = im_plant::rng::Rng::new(1);
        let c0 = b.current_sensor.sample(0.0, &mut rng).0;
        let c1 = b.current_sensor.sample(1.0, &mut rng).0;
        assert!(c1 < c0, "{c1} {c0}");
        // Temperature: ST's 875 mV at 25 °C, the firmware reads 25 °C back.
        let t = b.temperature.unwrap();
        let code = t.code(25.0);
        assert!((STEVAL_IHM023V3.temperature(code).unwrap() - 25.0).abs() < 0.1);
        assert!((b.dead_time - 1e-6).abs() < 1e-12);
    }

    #[test]
    fn boards_lists_every_profile_with_its_facts() {
        let lines = boards_lines();
        assert_eq!(lines.len(), ALL.len());
        let v: Value = serde_json::from_str(&lines[0]).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        let mut want = vec![
            "name",
            "amps_per_code",
            "current_range_a",
            "hw_overcurrent_a",
            "i_phase_max_a",
            "u_dc_trip_v",
            "u_dc_rated_max_v",
            "temperature_c_at_mv",
            "dead_time_ns",
            "pins",
        ];
        want.sort();
        let mut keys = keys;
        keys.sort();
        assert_eq!(keys, want);
        assert_eq!(v["name"], "steval-ihm023v3");
        // 3.3/4095 V per code over −0.255 V/A.
        let apc = v["amps_per_code"].as_f64().unwrap();
        assert!((apc + 3.3 / 4095.0 / 0.255).abs() < 1e-6, "{apc}");
        let t = v["temperature_c_at_mv"]["875"].as_f64().unwrap();
        assert!((t - 25.0).abs() < 1e-4, "{t}");
        assert_eq!(v["pins"]["pwm_u_low"], "PA7");
        let ipm: Value = serde_json::from_str(&lines[2]).unwrap();
        assert_eq!(ipm["hw_overcurrent_a"].as_f64().unwrap(), 13.0);
        let t = ipm["temperature_c_at_mv"]["1400"].as_f64().unwrap();
        assert!((t - 25.0).abs() < 1e-4, "{t}");
        assert!(find("steval-ipm15b").is_ok());
        assert!(find("nope").unwrap_err().contains("steval-ipm15b"));
    }

    #[test]
    fn applying_a_board_to_speed_steps() {
        let mut sc = Scenario::load("speed-steps", &[]).unwrap();
        let before = sc.case.current_sensors;
        // The IHM023V3 refuses the paper's motor and leaves the scenario.
        let e = simulated_board(&STEVAL_IHM023V3)
            .apply(&mut sc.case, 100.0)
            .unwrap_err();
        assert!(e.to_string().contains("6.19 A"), "{e}");
        assert_eq!(sc.case.current_sensors, before);
        simulated_board(&STEVAL_IPM15B)
            .apply(&mut sc.case, 100.0)
            .expect("the IPM15B drives it");
        assert!(sc.case.current_sensors[0].gain < 0.0);
        assert_eq!(sc.case.drive.limits.i_phase_max, 12.0);
        assert_eq!(sc.case.drive.limits.u_dc_max, 400.0);
        // The phase selection over the 4.5 % window, the full duty range,
        // and the ringing over Tnoise + Trise = 3.5 µs.
        assert_eq!(
            sc.case.drive.sensing,
            erl_core::CurrentSensing::Selected {
                min_window: STEVAL_IPM15B.min_low_side_window()
            }
        );
        assert_eq!(sc.case.drive.svm.duty_max, 1.0);
        let r = sc.case.shunt_ringing.expect("ringing on");
        assert!((r.settle - 3.5e-6).abs() < 1e-15, "{r:?}");
        assert_eq!(r.amplitude, SHUNT_RINGING_A);
    }
}
