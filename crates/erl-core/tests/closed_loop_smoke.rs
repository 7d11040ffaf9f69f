//! Closed-loop smoke tests of the whole `Drive` against the small motor model
//! in `common`: the paper's speed steps and position square wave, and a real
//! start-up (calibration, magnetizing, speed). These catch sign, frame and
//! timing errors in the cascade; the scenario tests with the full plant live
//! in the workspace's `tests/`.

mod common;

use common::{Bench, PAPER};
use erl_core::hal::control_period;
use erl_core::{
    Command, ComputationDelay, ControlMode, Drive, DriveSettings, Mode, PositionReference,
    SpeedReference,
};

struct Run {
    t: Vec<f64>,
    omega: Vec<f64>,
    theta: Vec<f64>,
    flux: Vec<f64>,
    i_sq_ref: Vec<f32>,
}

fn speed_ref(t: f64) -> f32 {
    if t < 0.05 {
        0.0
    } else if t < 0.4 {
        100.0
    } else if t < 0.9 {
        50.0
    } else {
        -100.0
    }
}

fn run_speed_steps(settings: DriveSettings, delay: bool) -> Run {
    let cfg = settings.try_build().unwrap();
    let t_s = cfg.t_s() as f64;
    let mut drive = Drive::new(cfg);
    let mut bench = Bench::new(PAPER, delay);
    bench.counts_per_rev = settings.encoder_counts_per_rev as f64;
    bench.magnetize(0.99);
    drive.start_magnetized(ControlMode::Speed).unwrap();
    let n = (1.3 / t_s).round() as usize;
    let mut r = Run {
        t: vec![],
        omega: vec![],
        theta: vec![],
        flux: vec![],
        i_sq_ref: vec![],
    };
    for _ in 0..n {
        let t = bench.t;
        bench.t_l = if t >= 0.65 { 10.0 } else { 0.0 };
        drive
            .set_speed_reference(SpeedReference {
                omega: speed_ref(t),
                omega_dot: 0.0,
            })
            .unwrap();
        let now = bench.now();
        control_period(&mut drive, &mut bench, now).expect("no fault");
        r.t.push(t);
        r.omega.push(bench.x.0[4]);
        r.theta.push(bench.x.0[5]);
        r.flux.push(bench.flux_magnitude());
        r.i_sq_ref.push(drive.telemetry().i_dq_ref.q);
        bench.advance(t_s);
    }
    r
}

fn max_abs_err(r: &Run, from: f64, to: f64, reference: f64) -> f64 {
    r.t.iter()
        .zip(r.omega.iter())
        .filter(|(t, _)| **t >= from && **t < to)
        .map(|(_, w)| (w - reference).abs())
        .fold(0.0, f64::max)
}

fn flux_band(r: &Run, from: f64) -> (f64, f64) {
    r.t.iter()
        .zip(r.flux.iter())
        .filter(|(t, _)| **t >= from)
        .fold((f64::MAX, f64::MIN), |(lo, hi), (_, f)| {
            (lo.min(*f), hi.max(*f))
        })
}

#[test]
fn speed_steps_track_in_the_digital_drive() {
    // The drive that ships: the paper's k_Ω = −5000 1/s is far beyond what a
    // 5 kHz loop behind a 400 rad/s observer can carry.
    let r = run_speed_steps(DriveSettings::digital(2e-4), true);
    let e1 = max_abs_err(&r, 0.3, 0.4, 100.0);
    let e2 = max_abs_err(&r, 0.6, 0.65, 50.0);
    let e3 = max_abs_err(&r, 0.85, 0.9, 50.0);
    let e4 = max_abs_err(&r, 1.2, 1.3, -100.0);
    let (lo, hi) = flux_band(&r, 0.0);
    eprintln!("digital: errors {e1:.3} {e2:.3} {e3:.3} {e4:.3} rad/s, flux [{lo:.4}, {hi:.4}] Wb");
    assert!(
        e1 < 1.0 && e2 < 1.0 && e3 < 1.5 && e4 < 1.5,
        "{e1} {e2} {e3} {e4}"
    );
    assert!(lo > 0.9702 && hi < 1.0098, "flux [{lo}, {hi}]");
}

#[test]
fn speed_steps_track_in_the_ideal_setting_with_paper_gains() {
    // The paper's gains, controller at 20 µs with no delay and exact speed.
    let mut s = DriveSettings::paper(2e-5);
    s.delay = ComputationDelay::None;
    s.speed_source = erl_core::SpeedSource::Sensor;
    s.load = erl_core::LoadCompensation::Measured;
    s.observer.bandwidth = 2000.0;
    s.encoder_counts_per_rev = 1 << 24;
    let r = run_speed_steps(s, false);
    let e1 = max_abs_err(&r, 0.3, 0.4, 100.0);
    let e2 = max_abs_err(&r, 0.6, 0.65, 50.0);
    let e3 = max_abs_err(&r, 0.8, 0.9, 50.0);
    let e4 = max_abs_err(&r, 1.2, 1.3, -100.0);
    let (lo, hi) = flux_band(&r, 0.0);
    eprintln!("ideal: errors {e1:.3} {e2:.3} {e3:.3} {e4:.3} rad/s, flux [{lo:.4}, {hi:.4}] Wb");
    assert!(
        e1 < 0.5 && e2 < 0.5 && e3 < 0.5 && e4 < 0.5,
        "{e1} {e2} {e3} {e4}"
    );
    assert!(lo > 0.9702 && hi < 1.0098, "flux [{lo}, {hi}]");
}

#[test]
fn position_square_wave_settles_without_overshoot() {
    // The drive that ships. Its boundary layer ε = 5 rad/s on S_θ keeps the
    // encoder's speed noise (≈0.05 rad/s through 10 A per rad/s of S_θ) out
    // of i_sq*; with ε = 2 the q current loop saturates the hexagon at
    // standstill and the flux sags by 6 %.
    let cfg = DriveSettings::digital(2e-4).try_build().unwrap();
    let t_s = cfg.t_s() as f64;
    let mut drive = Drive::new(cfg);
    let mut bench = Bench::new(PAPER, true);
    bench.magnetize(0.99);
    drive.start_magnetized(ControlMode::Position).unwrap();
    let amp = 240f64.to_radians();
    let target = |t: f64| {
        if t < 0.5 {
            0.0
        } else if !(1.0..1.5).contains(&t) {
            amp
        } else {
            -amp
        }
    };
    let n = (2.0 / t_s).round() as usize;
    let mut worst_overshoot = 0.0f64;
    let mut settle_err = Vec::new();
    let (mut flux_lo, mut flux_hi) = (f64::MAX, f64::MIN);
    for _ in 0..n {
        let t = bench.t;
        bench.t_l = if t >= 0.6 { 10.0 } else { 0.0 };
        drive
            .set_position_reference(PositionReference {
                theta: target(t) as f32,
                ..Default::default()
            })
            .unwrap();
        let now = bench.now();
        control_period(&mut drive, &mut bench, now).expect("no fault");
        let th = bench.x.0[5];
        let r = target(t);
        if t > 0.5 {
            let over = if r > 0.0 { th - r } else { r - th };
            worst_overshoot = worst_overshoot.max(over);
        }
        // On S_θ = 0 the error decays as e^(−λt) (72 ms): at the end of each
        // half-period, 0.5 s after a step of up to 8.4 rad, it is below 0.03 rad.
        if (t > 0.99 && t < 1.0) || (t > 1.49 && t < 1.5) || t > 1.99 {
            settle_err.push((th - r).abs());
        }
        flux_lo = flux_lo.min(bench.flux_magnitude());
        flux_hi = flux_hi.max(bench.flux_magnitude());
        bench.advance(t_s);
    }
    let settle = settle_err.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "position: overshoot {worst_overshoot:.4} rad, settled error {settle:.4} rad, flux [{flux_lo:.4}, {flux_hi:.4}] Wb"
    );
    assert!(worst_overshoot < 0.005, "overshoot {worst_overshoot}");
    assert!(settle < 0.03, "settled error {settle}");
    // Rotor flux within ±2 % of 0.99 Wb.
    assert!(
        flux_lo > 0.9702 && flux_hi < 1.0098,
        "flux [{flux_lo}, {flux_hi}]"
    );
}

#[test]
fn start_up_calibrates_magnetizes_and_runs() {
    let cfg = DriveSettings::digital(2e-4).try_build().unwrap();
    let t_s = cfg.t_s() as f64;
    let mut drive = Drive::new(cfg);
    let mut bench = Bench::new(PAPER, true);
    drive.command(Command::Run(ControlMode::Speed)).unwrap();
    drive
        .set_speed_reference(SpeedReference {
            omega: 100.0,
            omega_dot: 0.0,
        })
        .unwrap();
    let mut modes = Vec::new();
    for _ in 0..(1.5 / t_s) as usize {
        let now = bench.now();
        control_period(&mut drive, &mut bench, now).expect("no fault");
        if modes.last() != Some(&drive.mode()) {
            modes.push(drive.mode());
        }
        bench.advance(t_s);
    }
    assert_eq!(modes, [Mode::Calibrating, Mode::Magnetizing, Mode::Speed]);
    assert!((bench.x.0[4] - 100.0).abs() < 1.0, "speed {}", bench.x.0[4]);
    assert!((bench.flux_magnitude() - 0.99).abs() < 0.02);
}

#[test]
fn the_reference_pi_cascade_tracks_speed_steps() {
    let mut s = DriveSettings::paper(2e-4);
    s.speed_law = erl_core::SpeedLaw::Pi(Default::default());
    s.current_law = erl_core::CurrentLaw::Pi(Default::default());
    let r = run_speed_steps(s, true);
    let e1 = max_abs_err(&r, 0.3, 0.4, 100.0);
    let e3 = max_abs_err(&r, 0.85, 0.9, 50.0);
    let e4 = max_abs_err(&r, 1.2, 1.3, -100.0);
    let (lo, hi) = flux_band(&r, 0.0);
    eprintln!("pi: errors {e1:.3} {e3:.3} {e4:.3} rad/s, flux [{lo:.4}, {hi:.4}] Wb");
    assert!(e1 < 0.5 && e3 < 0.5 && e4 < 0.5, "{e1} {e3} {e4}");
    assert!(lo > 0.9702 && hi < 1.0098, "flux [{lo}, {hi}]");
}

/// The mean d-current error i_sd* − i_sd (A) and the plant's rotor-flux
/// magnitude (Wb) over the last 0.2 s of 100 rad/s under 10 N·m, with the
/// controller's R_r 40 % high and its adaptation off: a frame error whose
/// back-EMF lands on the d-axis.
fn detuned_d_current(disturbance: erl_core::drive::CurrentDisturbance) -> (f64, f64) {
    let mut s = DriveSettings::digital(2e-4);
    s.motor.r_r *= 1.4;
    s.rotor_adaptation = erl_core::adapt::RotorAdaptation::Off;
    s.current_disturbance = disturbance;
    let cfg = s.try_build().unwrap();
    let t_s = cfg.t_s() as f64;
    let mut drive = Drive::new(cfg);
    let mut bench = Bench::new(PAPER, true);
    bench.magnetize(0.99);
    drive.start_magnetized(ControlMode::Speed).unwrap();
    let (mut e_sum, mut psi_sum, mut n) = (0.0, 0.0, 0);
    for _ in 0..(1.2 / t_s).round() as usize {
        let t = bench.t;
        bench.t_l = if t >= 0.3 { 10.0 } else { 0.0 };
        drive
            .set_speed_reference(SpeedReference {
                omega: 100.0,
                omega_dot: 0.0,
            })
            .unwrap();
        let now = bench.now();
        control_period(&mut drive, &mut bench, now).expect("no fault");
        if t >= 1.0 {
            let tel = drive.telemetry();
            e_sum += (tel.i_dq_ref.d - tel.i_dq.d) as f64;
            psi_sum += bench.flux_magnitude();
            n += 1;
        }
        bench.advance(t_s);
    }
    (e_sum / n as f64, psi_sum / n as f64)
}

#[test]
fn the_d_axis_disturbance_estimate_holds_the_d_current_under_a_frame_error() {
    use erl_core::drive::CurrentDisturbance;
    let (e_off, psi_off) = detuned_d_current(CurrentDisturbance::Off);
    let (e_on, psi_on) = detuned_d_current(CurrentDisturbance::DAxis {
        time_constant: 5e-3,
    });
    eprintln!(
        "i_sd* - i_sd: off {e_off:.4} A, on {e_on:.4} A; flux off {psi_off:.4}, on {psi_on:.4} Wb"
    );
    // Without it the SMC, proportional inside its layer, leaves the
    // frame error's d-voltage as a d-current offset; with it the mean
    // offset is gone (the ADC-free bench: only the step's ripple is left).
    assert!(e_off.abs() > 0.1, "{e_off}");
    assert!(
        e_on.abs() < 0.2 * e_off.abs() && e_on.abs() < 0.03,
        "{e_on} vs {e_off}"
    );
}
