//! The inverter models against each other, and the sensors' statistics.

use std::f64::consts::{PI, TAU};

use im_plant::Rng;
use im_plant::inverter::{InverterModel, InverterParams};
use im_plant::machine::MachineParams;
use im_plant::plant::{Mechanics, Plant, PlantParams};
use im_plant::sensors::{Adc, AdcCode, BusSensorParams, CurrentSensorParams, EncoderParams};

/// The fundamental (complex amplitude) at `f` Hz of `x` sampled every `dt`.
fn fundamental(x: &[f64], dt: f64, f: f64) -> (f64, f64) {
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let a = TAU * f * k as f64 * dt;
        re += v * a.cos();
        im -= v * a.sin();
    }
    let n = x.len() as f64;
    (2.0 * re / n, 2.0 * im / n)
}

/// Open-loop sinusoidal duties at 50 Hz on a motor held at 1450 rpm; returns
/// the phase-a current sampled at every carrier peak over the last 0.2 s.
fn run(params: InverterParams, m: f64) -> Vec<f64> {
    let plant_params = PlantParams {
        mechanics: Mechanics::FixedSpeed,
        ..PlantParams::PAPER
    };
    let mut plant = Plant::new(plant_params).unwrap();
    plant.set_speed(1450.0 / 60.0 * TAU).unwrap();
    let inv = params.try_build().unwrap();
    let t_s = 2e-4;
    let mut out = Vec::new();
    for k in 0..5000 {
        let th = TAU * 50.0 * k as f64 * t_s;
        let d = [0.0, 1.0, 2.0].map(|x: f64| 0.5 + 0.5 * m * (th - x * 2.0 * PI / 3.0).cos());
        if k >= 4000 {
            out.push(plant.phase_currents()[0]);
        }
        inv.run_period(&mut plant, Some(d), t_s);
    }
    out
}

#[test]
fn switching_and_averaged_models_agree_on_the_fundamental() {
    for (dead_time, v_device) in [(0.0, 0.0), (2e-6, 1.5)] {
        let make = |model| InverterParams {
            model,
            dead_time,
            v_device,
            h_max: 2e-4,
        };
        let a = run(make(InverterModel::Averaged), 0.8);
        let s = run(make(InverterModel::Switching), 0.8);
        let fa = fundamental(&a, 2e-4, 50.0);
        let fs = fundamental(&s, 2e-4, 50.0);
        let (ma, ms) = (fa.0.hypot(fa.1), fs.0.hypot(fs.1));
        let phase = (fa.1.atan2(fa.0) - fs.1.atan2(fs.0)).abs();
        eprintln!(
            "t_d {dead_time}: averaged {ma:.4} A, switching {ms:.4} A, phase diff {phase:.2e} rad"
        );
        assert!(((ma - ms) / ma).abs() < 0.005, "{ma} vs {ms}");
        assert!(phase < 0.005, "phase {phase}");
    }
}

#[test]
fn dead_time_reduces_the_fundamental_as_expected() {
    // With t_d the mean pole voltage loses sign(i)·t_d/T_s·u_dc: 2 µs at
    // 5 kHz is 1 % of the bus, so the fundamental current must fall.
    let ideal = run(InverterParams::IDEAL_SWITCHING, 0.8);
    let with_dt = run(
        InverterParams {
            dead_time: 4e-6,
            ..InverterParams::IDEAL_SWITCHING
        },
        0.8,
    );
    let f0 = fundamental(&ideal, 2e-4, 50.0);
    let f1 = fundamental(&with_dt, 2e-4, 50.0);
    assert!(f1.0.hypot(f1.1) < 0.99 * f0.0.hypot(f0.1));
}

#[test]
fn switching_model_reproduces_the_duty_volt_seconds() {
    // At standstill with no flux, one period's stator-flux change is the
    // applied volt-seconds minus R_s∫i dt; with duties (1, 0, 0) held for one
    // short period the α volt-seconds are (2/3)·u_dc·T_s·(d_a − d_b).
    let mut plant = Plant::new(PlantParams {
        mechanics: Mechanics::FixedSpeed,
        ..PlantParams::PAPER
    })
    .unwrap();
    let inv = InverterParams::IDEAL_SWITCHING.try_build().unwrap();
    let t_s = 2e-4;
    let d = [0.73, 0.21, 0.5];
    inv.run_period(&mut plant, Some(d), t_s);
    let psi = plant.fluxes().psi_s;
    let expect_alpha = 540.0 * t_s * (2.0 * d[0] - d[1] - d[2]) / 3.0;
    let expect_beta = 540.0 * t_s * (d[1] - d[2]) / 3f64.sqrt();
    // R_s ∫ i dt is tiny (the current reaches a few A): within 2 %.
    assert!(
        ((psi[0] - expect_alpha) / expect_alpha).abs() < 0.02,
        "{} vs {expect_alpha}",
        psi[0]
    );
    assert!(
        ((psi[1] - expect_beta) / expect_beta).abs() < 0.02,
        "{} vs {expect_beta}",
        psi[1]
    );
}

/// A pulse narrower than the dead time is swallowed: with the current
/// leaving the leg the pole stays low for the whole period, in both models
/// (a timer's dead-time generator never turns the delayed switch on).
#[test]
fn a_pulse_narrower_than_the_dead_time_is_swallowed() {
    for model in [InverterModel::Switching, InverterModel::Averaged] {
        let inv = InverterParams {
            model,
            dead_time: 1e-6,
            v_device: 0.0,
            h_max: 2e-4,
        }
        .try_build()
        .unwrap();
        let t_s = 2e-4;
        let mut plant = Plant::new(PlantParams {
            mechanics: Mechanics::FixedSpeed,
            ..PlantParams::PAPER
        })
        .unwrap();
        // A current out of leg a.
        for _ in 0..20 {
            inv.run_period(&mut plant, Some([0.6, 0.4, 0.4]), t_s);
        }
        assert!(
            plant.phase_currents()[0] > 0.5,
            "{:?}",
            plant.phase_currents()
        );
        let mut narrow = plant.clone();
        let mut low = plant.clone();
        // 0.4 µs high against 1 µs of dead time, and the leg held low.
        inv.run_period(&mut narrow, Some([0.002, 0.0, 0.0]), t_s);
        inv.run_period(&mut low, Some([0.0, 0.0, 0.0]), t_s);
        let (a, b) = (narrow.fluxes().psi_s, low.fluxes().psi_s);
        // Had the pole gone high for the rest of the period: about
        // (2/3)·540 V·100 µs = 36 mWb on α.
        let d = (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(d < 1e-6, "{model:?}: {d} Wb apart");
    }
}

#[test]
fn safe_state_opens_the_stator() {
    let mut plant = Plant::new(PlantParams::PAPER).unwrap();
    plant.set_fluxes(plant.machine().magnetized(0.99));
    let inv = InverterParams::IDEAL_SWITCHING.try_build().unwrap();
    inv.run_period(&mut plant, None, 2e-4);
    let i = plant.currents().i_s;
    assert!(i[0].abs() < 1e-12 && i[1].abs() < 1e-12);
    // The rotor flux then decays with T_r.
    for _ in 0..462 {
        inv.run_period(&mut plant, None, 2e-4);
    }
    let psi = plant.fluxes().psi_r;
    let mag = psi[0].hypot(psi[1]);
    let t = 463.0 * 2e-4;
    let expect = 0.99 * (-t / MachineParams::PAPER.t_r()).exp();
    assert!((mag - expect).abs() < 1e-6, "{mag} vs {expect}");
}

#[test]
fn current_sensor_quantizes_to_one_lsb() {
    let s = CurrentSensorParams::IDEAL_33A;
    s.validate().unwrap();
    let mut rng = Rng::new(1);
    let lsb = s.adc.volt_per_lsb() / s.gain;
    assert!((lsb - 3.3 / 4095.0 / 0.05).abs() < 1e-15, "{lsb}");
    for k in 0..=2000 {
        let i = -30.0 + 60.0 * k as f64 / 2000.0;
        let read = s.nominal_amps(s.sample(i, &mut rng));
        assert!((read - i).abs() <= 0.5 * lsb + 1e-12, "i {i} read {read}");
    }
    // Beyond the range the code saturates at the ends.
    assert_eq!(s.sample(100.0, &mut rng), AdcCode(4095));
    assert_eq!(s.sample(-100.0, &mut rng), AdcCode(0));
}

#[test]
fn current_sensor_noise_gain_and_offset_are_as_configured() {
    let s = CurrentSensorParams {
        gain_error: 0.02,
        offset: 0.01,
        noise_rms: 0.005,
        ..CurrentSensorParams::IDEAL_33A
    };
    let mut rng = Rng::new(42);
    let n = 200_000;
    let i = 4.0;
    let reads: Vec<f64> = (0..n)
        .map(|_| s.nominal_amps(s.sample(i, &mut rng)))
        .collect();
    let mean = reads.iter().sum::<f64>() / n as f64;
    let var = reads.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    // Expected mean: (1 + gain error)·i + offset/gain.
    let expect_mean = 1.02 * i + 0.01 / 0.05;
    // Expected std: the noise in amps, plus the quantization's LSB²/12.
    let lsb = s.adc.volt_per_lsb() / s.gain;
    let expect_std = ((0.005f64 / 0.05).powi(2) + lsb * lsb / 12.0).sqrt();
    eprintln!(
        "mean {mean:.5} vs {expect_mean:.5}, std {:.5} vs {expect_std:.5}",
        var.sqrt()
    );
    assert!((mean - expect_mean).abs() < 4.0 * expect_std / (n as f64).sqrt() + 1e-4);
    assert!((var.sqrt() / expect_std - 1.0).abs() < 0.02);
    // The same seed gives the same samples.
    let mut a = Rng::new(7);
    let mut b = Rng::new(7);
    for _ in 0..100 {
        assert_eq!(s.sample(1.0, &mut a), s.sample(1.0, &mut b));
    }
}

#[test]
fn gaussian_deviates_have_unit_variance() {
    let mut rng = Rng::new(3);
    let n = 400_000;
    let x: Vec<f64> = (0..n).map(|_| rng.gaussian()).collect();
    let mean = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    let kurt = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
    assert!(mean.abs() < 5.0 / (n as f64).sqrt());
    assert!((var - 1.0).abs() < 0.01);
    assert!((kurt - 3.0).abs() < 0.05, "kurtosis {kurt}");
}

#[test]
fn bus_sensor_reads_the_bus() {
    let s = BusSensorParams::IDEAL_1000V;
    s.validate().unwrap();
    let mut rng = Rng::new(0);
    let lsb = s.adc.volt_per_lsb() / s.ratio;
    for u in [0.0, 100.0, 540.0, 749.9] {
        let read = s.nominal_volts(s.sample(u, &mut rng));
        assert!((read - u).abs() <= 0.5 * lsb + 1e-9, "{u}: {read}");
    }
    assert_eq!(s.sample(2000.0, &mut rng), AdcCode(4095));
}

#[test]
fn encoder_counts_edges_and_index_pulses() {
    let e = EncoderParams::DEFAULT;
    e.validate().unwrap();
    assert_eq!(e.counts_per_rev(), 10_000);
    assert_eq!(e.count(0.0), 0);
    assert_eq!(e.count(TAU * 1.5), 15_000);
    assert_eq!(
        e.count(-TAU / 10_000.0 * 0.5),
        u32::MAX,
        "one count back wraps"
    );
    // Increments between two angles are exact counts of edges passed.
    let a = 123.456;
    let b = a + TAU / 10_000.0 * 37.2;
    assert_eq!(e.count(b).wrapping_sub(e.count(a)), 37);
    assert_eq!(e.index_pulses(TAU * 2.5), 2);
    assert_eq!(e.index_pulses(-0.1), -1);
    let x1 = EncoderParams {
        quadrature: false,
        ..EncoderParams::DEFAULT
    };
    assert_eq!(x1.counts_per_rev(), 2500);
    assert!(
        EncoderParams {
            lines: 0,
            ..EncoderParams::DEFAULT
        }
        .validate()
        .is_err()
    );
}

#[test]
fn adc_rounds_and_clamps() {
    let adc = Adc::STM32_12BIT;
    assert_eq!(adc.convert(-1.0), AdcCode(0));
    assert_eq!(adc.convert(f64::NAN), AdcCode(0));
    assert_eq!(adc.convert(3.3), AdcCode(4095));
    assert_eq!(adc.convert(1.65), AdcCode(2048));
}

#[test]
fn one_rk4_step_per_segment_is_accurate() {
    // The default switching model takes one RK4 step per constant-voltage
    // segment (h_max = T_s). Against 1 µs steps over 0.3 s of a DOL-like
    // V/f drive with a free shaft, the currents and speed differ by less
    // than 1e-6 of their scale.
    let run = |h_max: f64| {
        let mut plant = Plant::new(PlantParams::PAPER).unwrap();
        let inv = InverterParams {
            h_max,
            ..InverterParams::IDEAL_SWITCHING
        }
        .try_build()
        .unwrap();
        let t_s = 2e-4;
        let mut trace = Vec::new();
        for k in 0..1500 {
            let th = TAU * 30.0 * k as f64 * t_s;
            let d = [0.0, 1.0, 2.0].map(|x: f64| 0.5 + 0.4 * (th - x * 2.0 * PI / 3.0).cos());
            inv.run_period(&mut plant, Some(d), t_s);
            let i = plant.currents().i_s;
            trace.push([i[0], i[1], plant.speed()]);
        }
        trace
    };
    let coarse = run(2e-4);
    let fine = run(1e-6);
    let (mut e_i, mut e_w, mut i_scale, mut w_scale) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (c, f) in coarse.iter().zip(fine.iter()) {
        e_i = e_i.max((c[0] - f[0]).abs()).max((c[1] - f[1]).abs());
        e_w = e_w.max((c[2] - f[2]).abs());
        i_scale = i_scale.max(f[0].abs());
        w_scale = w_scale.max(f[2].abs());
    }
    eprintln!(
        "one step per segment: current error {e_i:.2e} A (scale {i_scale:.1}), speed error {e_w:.2e} rad/s (scale {w_scale:.1})"
    );
    assert!(e_i < 1e-6 * i_scale && e_w < 1e-6 * w_scale);
}
