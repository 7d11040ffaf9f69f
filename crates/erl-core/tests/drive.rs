//! The `Drive` as a state machine: modes, commands, fault checks, latching
//! and clearing, and robustness to arbitrary measurements.

use erl_core::{
    CLEAR_QUIET_PERIODS, Channel, Command, CommandError, ControlMode, CurrentSensing, Drive,
    DriveSettings, FaultKind, Instant, Measurements, Mode, Phase, PwmCommand, ReconfigureError,
    SpeedReference,
};
use proptest::prelude::*;

const T_S_NS: u64 = 200_000;

fn drive() -> Drive {
    Drive::new(DriveSettings::paper(2e-4).try_build().unwrap())
}

/// Healthy measurements at step `k`: zero currents, 540 V, encoder still.
fn healthy(k: u64) -> Measurements {
    let now = Instant::from_nanos(k * T_S_NS);
    Measurements {
        now,
        i_abc: Some([0.0; 3]),
        i_sampled_at: now,
        u_dc: Some(540.0),
        encoder_count: Some(0),
        ..Default::default()
    }
}

/// Steps `n` times from step `k0` with measurements from `f`, returning the
/// last outcome.
fn run(
    d: &mut Drive,
    k0: u64,
    n: u64,
    f: impl Fn(u64) -> Measurements,
) -> Result<PwmCommand, erl_core::Fault> {
    let mut out = Ok(PwmCommand::Off);
    for k in k0..k0 + n {
        out = d.step(&f(k));
    }
    out
}

#[test]
fn idle_keeps_the_inverter_off() {
    let mut d = drive();
    assert_eq!(run(&mut d, 0, 10, healthy), Ok(PwmCommand::Off));
    assert_eq!(d.mode(), Mode::Idle);
}

#[test]
fn run_calibrates_then_magnetizes() {
    let mut d = drive();
    d.command(Command::Run(ControlMode::Speed)).unwrap();
    assert_eq!(d.mode(), Mode::Calibrating);
    // Offsets of +0.2, −0.1, 0.05 A on a motor at rest.
    let offs = |k| Measurements {
        i_abc: Some([0.2, -0.1, 0.05]),
        ..healthy(k)
    };
    assert_eq!(run(&mut d, 0, 1023, offs), Ok(PwmCommand::Off));
    assert_eq!(d.mode(), Mode::Calibrating);
    let out = d.step(&offs(1023));
    assert_eq!(d.mode(), Mode::Magnetizing);
    assert_eq!(out, Ok(PwmCommand::Off));
    let (o, cal) = d.offsets();
    assert!(cal);
    // f32 accumulation of 1024 samples: a few 1e-6 A of rounding.
    assert!(
        (o[0] - 0.2).abs() < 2e-5 && (o[1] + 0.1).abs() < 2e-5 && (o[2] - 0.05).abs() < 2e-5,
        "{o:?}"
    );
    // Magnetizing switches.
    match d.step(&offs(1024)) {
        Ok(PwmCommand::On(duties)) => assert!(duties.iter().all(|x| (0.0..=1.0).contains(x))),
        other => panic!("{other:?}"),
    }
    // The offsets are removed from the measured currents.
    let t = d.telemetry();
    assert!(t.i_abc.iter().all(|x| x.abs() < 1e-5), "{:?}", t.i_abc);
}

#[test]
fn calibration_rejects_a_large_offset() {
    let mut d = drive();
    d.command(Command::Calibrate).unwrap();
    let bad = |k| Measurements {
        i_abc: Some([0.0, 1.5, -0.2]),
        ..healthy(k)
    };
    let out = run(&mut d, 0, 1024, bad);
    let f = out.unwrap_err();
    assert_eq!(f.kind, FaultKind::CurrentOffset(Phase::B));
    assert!((f.value - 1.5).abs() < 1e-6 && f.limit == 1.0);
    assert_eq!(d.mode(), Mode::Fault);
}

#[test]
fn magnetizing_times_out_when_no_current_flows() {
    // A phase open: the flux never builds.
    let mut d = drive();
    d.command(Command::Run(ControlMode::Speed)).unwrap();
    let out = run(&mut d, 0, 1024 + 7600, healthy);
    assert_eq!(out.unwrap_err().kind, FaultKind::MagnetizingTimeout);
}

/// A board that held its outputs for a bootstrap charge over the first
/// periods of magnetizing: with `restart_start` after each held step the
/// start afterwards is the fresh start's, period for period, and its
/// timeout comes as many periods later.
#[test]
fn a_restarted_start_is_a_fresh_start() {
    const HELD: u64 = 50;
    let mut fresh = drive();
    let mut held = drive();
    for d in [&mut fresh, &mut held] {
        d.command(Command::Run(ControlMode::Speed)).unwrap();
        run(d, 0, 1024, healthy).unwrap();
        assert_eq!(d.mode(), Mode::Magnetizing);
    }
    for k in 1024..1024 + HELD {
        assert!(matches!(held.step(&healthy(k)), Ok(PwmCommand::On(_))));
        held.restart_start();
    }
    for k in 1024..1024 + 300 {
        let a = fresh.step(&healthy(k));
        let b = held.step(&healthy(k + HELD));
        match (a, b) {
            (Ok(PwmCommand::On(x)), Ok(PwmCommand::On(y))) => {
                for (p, q) in x.iter().zip(y.iter()) {
                    assert!((p - q).abs() < 1e-6, "period {k}: {x:?} against {y:?}");
                }
            }
            other => panic!("period {k}: {other:?}"),
        }
    }
    // No current ever flows: both time out, the held one HELD periods later.
    let timeout = |d: &mut Drive, k0: u64| {
        (k0..k0 + 10_000)
            .find(|&k| d.step(&healthy(k)).is_err())
            .expect("magnetizing times out")
    };
    let kf = timeout(&mut fresh, 1324);
    let kh = timeout(&mut held, 1324 + HELD);
    assert_eq!(kh, kf + HELD);
    // Outside a start it changes nothing.
    let mut idle = drive();
    idle.restart_start();
    assert_eq!(idle.mode(), Mode::Idle);
}

/// The same for a commissioning stage: the standstill stage re-created from
/// its plan after the held periods runs as a fresh one.
#[test]
fn a_restarted_commissioning_stage_is_a_fresh_stage() {
    use erl_core::commission::standstill::StandstillSettings;
    const HELD: u64 = 50;
    let plan = StandstillSettings {
        t_s: 2e-4,
        i_max: 9.8,
        z_base: 220.0 / 6.9,
        omega_rated: 314.16,
        levels: 6,
        level_timeout: 10.0,
        v_max: 300.0,
    }
    .try_build()
    .unwrap();
    let mut fresh = drive();
    let mut held = drive();
    for d in [&mut fresh, &mut held] {
        d.commission(erl_core::CommissionStage::Standstill(plan))
            .unwrap();
        run(d, 0, 1024, healthy).unwrap();
        assert_eq!(d.mode(), Mode::Commissioning);
    }
    for k in 1024..1024 + HELD {
        assert!(matches!(held.step(&healthy(k)), Ok(PwmCommand::On(_))));
        held.restart_start();
    }
    // A current that follows the voltage a little, so that the stage's
    // regulator moves: the same function of the stage's own period count.
    let meas = |j: u64, k: u64| Measurements {
        i_abc: Some([
            0.01 * j.min(200) as f32,
            -0.005 * j.min(200) as f32,
            -0.005 * j.min(200) as f32,
        ]),
        ..healthy(k)
    };
    let mut moved = false;
    for j in 0..300 {
        let a = fresh.step(&meas(j, 1024 + j));
        let b = held.step(&meas(j, 1024 + HELD + j));
        match (a, b) {
            (Ok(PwmCommand::On(x)), Ok(PwmCommand::On(y))) => {
                moved |= x.iter().any(|v| (v - 0.5).abs() > 1e-3);
                for (p, q) in x.iter().zip(y.iter()) {
                    assert!((p - q).abs() < 1e-6, "period {j}: {x:?} against {y:?}");
                }
            }
            (a, b) => assert_eq!(a, b, "period {j}"),
        }
    }
    assert!(moved, "the stage applied a voltage");
}

#[test]
fn undervoltage_blocks_the_start_but_not_idle() {
    let mut d = drive();
    let low = |k| Measurements {
        u_dc: Some(100.0),
        ..healthy(k)
    };
    assert_eq!(run(&mut d, 0, 5, low), Ok(PwmCommand::Off));
    d.command(Command::Run(ControlMode::Speed)).unwrap();
    let out = run(&mut d, 5, 1100, low);
    let f = out.unwrap_err();
    assert_eq!(f.kind, FaultKind::DcUndervoltage);
    assert_eq!(f.value, 100.0);
}

/// A running drive (magnetized warm start) and the next step index.
fn running() -> (Drive, u64) {
    let mut d = drive();
    d.step(&healthy(0)).unwrap();
    d.start_magnetized(ControlMode::Speed).unwrap();
    let steady = |k| Measurements {
        i_abc: Some([6.1875, -3.09375, -3.09375]),
        ..healthy(k)
    };
    run(&mut d, 1, 5, steady).unwrap();
    assert_eq!(d.mode(), Mode::Speed);
    (d, 6)
}

#[test]
fn each_fault_is_detected_on_the_step_it_appears() {
    type Inject = fn(&mut Measurements);
    let cases: [(Inject, FaultKind); 14] = [
        (
            |m| m.i_abc = Some([25.0, -12.5, -12.5]),
            FaultKind::Overcurrent(Phase::A),
        ),
        (
            |m| m.i_abc = Some([1.0, 35.0, -36.0]),
            FaultKind::CurrentSaturation(Phase::B),
        ),
        (
            |m| m.i_abc = Some([1.0, 1.0, f32::NAN]),
            FaultKind::CurrentNonFinite(Phase::C),
        ),
        (|m| m.i_abc = Some([5.0, 0.0, 0.0]), FaultKind::CurrentSum),
        (
            |m| m.i_abc = None,
            FaultKind::MeasurementMissing(Channel::Currents),
        ),
        (
            |m| m.i_sampled_at = Instant::from_nanos(m.now.nanos() - 150_000),
            FaultKind::MeasurementStale(Channel::Currents),
        ),
        (|m| m.u_dc = Some(800.0), FaultKind::DcOvervoltage),
        (|m| m.u_dc = Some(300.0), FaultKind::DcUndervoltage),
        (
            |m| m.u_dc = Some(f32::INFINITY),
            FaultKind::MeasurementNonFinite(Channel::DcBus),
        ),
        (
            |m| m.u_dc = None,
            FaultKind::MeasurementMissing(Channel::DcBus),
        ),
        (
            |m| m.encoder_count = None,
            FaultKind::MeasurementMissing(Channel::Encoder),
        ),
        (|m| m.encoder_count = Some(5000), FaultKind::EncoderJump),
        (|m| m.hardware_fault = true, FaultKind::HardwareOvercurrent),
        (|m| m.temperature = Some(120.0), FaultKind::OverTemperature),
    ];
    for (inject, kind) in cases {
        let (mut d, k) = running();
        let mut m = Measurements {
            i_abc: Some([6.1875, -3.09375, -3.09375]),
            ..healthy(k)
        };
        inject(&mut m);
        let f = d.step(&m).unwrap_err();
        assert_eq!(f.kind, kind);
        assert_eq!(f.t, m.now);
        assert_eq!(d.mode(), Mode::Fault);
        let latched = d.fault().unwrap();
        assert_eq!((latched.kind, latched.t), (f.kind, f.t));
    }
}

#[test]
fn a_missed_period_is_a_deadline_fault() {
    let (mut d, k) = running();
    let late = Measurements {
        i_abc: Some([6.1875, -3.09375, -3.09375]),
        ..healthy(k + 1) // one period skipped
    };
    let f = d.step(&late).unwrap_err();
    assert_eq!(f.kind, FaultKind::DeadlineMissed);
    assert!(
        (f.value - 4e-4).abs() < 1e-9 && (f.limit - 3e-4).abs() < 1e-9,
        "{f:?}"
    );
}

#[test]
fn a_fault_latches_until_cleared_and_its_cause_is_gone() {
    let (mut d, k) = running();
    let hot = |k| Measurements {
        u_dc: Some(800.0),
        ..healthy(k)
    };
    let f = d.step(&hot(k)).unwrap_err();
    assert_eq!(f.kind, FaultKind::DcOvervoltage);
    // While the bus stays high: still faulted, clear refused, run refused.
    assert!(d.step(&hot(k + 1)).is_err());
    assert_eq!(
        d.command(Command::ClearFault),
        Err(CommandError::CauseActive)
    );
    assert_eq!(
        d.command(Command::Run(ControlMode::Speed)),
        Err(CommandError::Faulted)
    );
    assert_eq!(d.mode(), Mode::Fault);
    // The bus recovers: the step still reports the latched fault, and the
    // cause counts as gone only after CLEAR_QUIET_PERIODS quiet steps (one
    // hot step in between starts the count again).
    let n = k + 2;
    for j in 0..CLEAR_QUIET_PERIODS as u64 - 1 {
        let again = d.step(&healthy(n + j)).unwrap_err();
        assert_eq!(again, f, "the first cause and its values are kept");
        assert!(d.fault_cause_active(), "quiet for {} steps only", j + 1);
    }
    assert!(d.step(&hot(n + 9)).is_err());
    let n = n + 10;
    for j in 0..CLEAR_QUIET_PERIODS as u64 {
        assert_eq!(d.step(&healthy(n + j)).unwrap_err(), f);
    }
    assert!(!d.fault_cause_active());
    // Now it can be cleared, and the drive is idle with the inverter off.
    d.command(Command::ClearFault).unwrap();
    assert_eq!(d.mode(), Mode::Idle);
    assert_eq!(d.fault(), None);
    assert_eq!(
        d.step(&healthy(n + CLEAR_QUIET_PERIODS as u64)),
        Ok(PwmCommand::Off)
    );
}

#[test]
fn external_faults_latch() {
    let (mut d, k) = running();
    d.trip(FaultKind::WatchdogReset, Instant::from_nanos(5), 0.0, 0.0);
    let f = d.step(&healthy(k)).unwrap_err();
    assert_eq!(f.kind, FaultKind::WatchdogReset);
    for j in 1..CLEAR_QUIET_PERIODS as u64 {
        d.step(&healthy(k + j)).unwrap_err();
    }
    d.command(Command::ClearFault).unwrap();
    assert_eq!(d.mode(), Mode::Idle);
}

#[test]
fn references_are_validated() {
    let mut d = drive();
    let bad = SpeedReference {
        omega: f32::NAN,
        omega_dot: 0.0,
    };
    assert_eq!(d.set_speed_reference(bad), Err(CommandError::NonFinite));
    let fast = SpeedReference {
        omega: 500.0,
        omega_dot: 0.0,
    };
    assert_eq!(d.set_speed_reference(fast), Err(CommandError::OutOfRange));
    assert_eq!(
        d.speed_reference(),
        SpeedReference::default(),
        "nothing changed"
    );
}

#[test]
fn switching_to_position_holds_the_present_position() {
    let (mut d, k) = running();
    // Move the encoder a little, then switch.
    let moved = |k| Measurements {
        i_abc: Some([6.1875, -3.09375, -3.09375]),
        encoder_count: Some(3),
        ..healthy(k)
    };
    d.step(&moved(k)).unwrap();
    d.command(Command::Run(ControlMode::Position)).unwrap();
    assert_eq!(d.mode(), Mode::Position);
    let hold = d.position_reference().theta;
    assert!((hold - 3.0 * std::f32::consts::TAU / 10_000.0).abs() < 1e-7);
}

#[test]
fn reconfigure_refuses_structural_changes_while_running() {
    let (mut d, k) = running();
    let base = *d.config().settings();
    type Change = fn(&mut DriveSettings);
    let changes: [(&str, Change); 4] = [
        ("t_s", |s| s.t_s = 1e-4),
        ("encoder_counts_per_rev", |s| {
            s.encoder_counts_per_rev = 4096
        }),
        ("motor.n_p", |s| s.motor.n_p = 3),
        ("sensing", |s| s.sensing = CurrentSensing::TwoPhase),
    ];
    for (field, change) in changes {
        let mut s = base;
        change(&mut s);
        let before = *d.state();
        assert_eq!(
            d.reconfigure(s.try_build().unwrap()),
            Err(ReconfigureError::Structural { field }),
            "{field}"
        );
        assert_eq!(*d.state(), before, "{field}: nothing changes");
        assert_eq!(
            *d.config().settings(),
            base,
            "{field}: the old config stays"
        );
    }
    // Calibrating and magnetizing run the sensors and the inverter too.
    let mut c = drive();
    c.command(Command::Run(ControlMode::Speed)).unwrap();
    assert_eq!(c.mode(), Mode::Calibrating);
    let mut s = base;
    s.t_s = 1e-4;
    assert_eq!(
        c.reconfigure(s.try_build().unwrap()),
        Err(ReconfigureError::Structural { field: "t_s" })
    );
    // A tuning change is accepted while running.
    let mut s = base;
    s.speed.k_omega = -100.0;
    assert_eq!(d.reconfigure(s.try_build().unwrap()), Ok(()));
    assert!(d.step(&healthy(k)).is_ok());
}

#[test]
fn a_structural_change_when_stopped_restarts_the_encoder_and_the_estimators() {
    let (mut d, k) = running();
    // Move the shaft, then stop.
    let moved = |k| Measurements {
        encoder_count: Some(40),
        ..healthy(k)
    };
    d.step(&moved(k)).unwrap();
    d.command(Command::Stop).unwrap();
    d.step(&moved(k + 1)).unwrap();
    assert!(d.position() > 0.0);
    assert!(d.offsets().1);
    let mut s = *d.config().settings();
    s.encoder_counts_per_rev = 4096;
    s.sensing = CurrentSensing::TwoPhase;
    assert_eq!(d.reconfigure(s.try_build().unwrap()), Ok(()));
    assert_eq!(d.config().settings().encoder_counts_per_rev, 4096);
    assert_eq!(d.position(), 0.0, "the position restarts");
    assert!(!d.offsets().1, "other sensing: calibrate again");
    // The next count is the new reference: no jump although it is far
    // from the last one.
    let far = |k| Measurements {
        encoder_count: Some(3000),
        ..healthy(k)
    };
    assert_eq!(d.step(&far(k + 2)), Ok(PwmCommand::Off));
    assert_eq!(d.position(), 0.0);
    assert_eq!(d.telemetry().omega_est, 0.0);
}

#[test]
fn reconfigure_keeps_the_state() {
    let (mut d, k) = running();
    let before = *d.state();
    let mut s = *d.config().settings();
    s.speed.k_omega = -100.0;
    d.reconfigure(s.try_build().unwrap()).unwrap();
    assert_eq!(*d.state(), before);
    assert_eq!(d.config().speed_smc().unwrap().k_omega(), -100.0);
    let m = Measurements {
        i_abc: Some([6.1875, -3.09375, -3.09375]),
        ..healthy(k)
    };
    assert!(d.step(&m).is_ok());
}

#[test]
fn two_phase_sensing_ignores_phase_c() {
    let mut s = DriveSettings::paper(2e-4);
    s.sensing = erl_core::CurrentSensing::TwoPhase;
    let mut d = Drive::new(s.try_build().unwrap());
    let m = Measurements {
        i_abc: Some([1.0, -0.5, f32::NAN]),
        ..healthy(0)
    };
    assert_eq!(d.step(&m), Ok(PwmCommand::Off));
    assert!((d.telemetry().i_abc[2] + 0.5).abs() < 1e-6);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// Whatever the hardware delivers, the step never panics, and when it
    /// switches, the duties are finite and in [0, 1].
    #[test]
    fn any_measurement_gives_valid_duties_or_a_fault(
        start in 0u8..4,
        steps in prop::collection::vec(
            (
                prop::option::of(prop::array::uniform3(prop::num::f32::ANY)),
                prop::option::of(prop::num::f32::ANY),
                prop::option::of(any::<u32>()),
                0u64..400_000,
                any::<bool>(),
            ),
            1..40,
        ),
    ) {
        let mut d = drive();
        match start {
            0 => {}
            1 => d.command(Command::Run(ControlMode::Speed)).unwrap(),
            2 => d.start_magnetized(ControlMode::Speed).unwrap(),
            _ => d.start_magnetized(ControlMode::Position).unwrap(),
        }
        let mut now = 0u64;
        for (i_abc, u_dc, count, dt, hw) in steps {
            now += dt;
            let m = Measurements {
                now: Instant::from_nanos(now),
                i_abc,
                i_sampled_at: Instant::from_nanos(now),
                u_dc,
                encoder_count: count,
                hardware_fault: hw,
                ..Default::default()
            };
            match d.step(&m) {
                Ok(PwmCommand::On(duties)) => {
                    for x in duties {
                        prop_assert!(x.is_finite() && (0.0..=1.0).contains(&x), "duty {x}");
                    }
                    prop_assert!(d.mode().is_powered());
                }
                Ok(PwmCommand::Off) => prop_assert!(!d.mode().is_powered()),
                Err(_) => prop_assert_eq!(d.mode(), Mode::Fault),
            }
        }
    }

    /// Plausible running measurements (currents within limits, a healthy bus,
    /// small encoder motion) in speed mode with any reference never produce a
    /// fault of the controller's own making.
    #[test]
    fn plausible_running_inputs_never_give_non_finite_output(
        steps in prop::collection::vec(
            (prop::array::uniform2(-9.0f32..9.0), 400.0f32..700.0, -5i32..=5),
            1..60,
        ),
        omega_ref in -190.0f32..190.0,
    ) {
        let mut d = drive();
        d.step(&healthy(0)).unwrap();
        d.start_magnetized(ControlMode::Speed).unwrap();
        d.set_speed_reference(SpeedReference { omega: omega_ref, omega_dot: 0.0 }).unwrap();
        let mut count = 0u32;
        for (k, (ab, u_dc, dc)) in steps.into_iter().enumerate() {
            count = count.wrapping_add(dc as u32);
            let m = Measurements {
                i_abc: Some([ab[0], ab[1], -ab[0] - ab[1]]),
                u_dc: Some(u_dc),
                encoder_count: Some(count),
                ..healthy(k as u64 + 1)
            };
            match d.step(&m) {
                Ok(PwmCommand::On(_)) => {}
                other => prop_assert!(false, "{other:?}"),
            }
        }
    }
}

#[test]
fn the_rotor_estimate_starts_nominal_and_follows_the_nominal_rotor() {
    use erl_core::adapt::{MrasSettings, RotorAdaptation};
    let s = DriveSettings::digital(2e-4);
    assert!(matches!(s.rotor_adaptation, RotorAdaptation::Mras(_)));
    assert_eq!(
        DriveSettings::paper(2e-4).rotor_adaptation,
        RotorAdaptation::Off
    );
    let mut d = Drive::new(s.try_build().unwrap());
    assert_eq!(d.telemetry().r_r_est, 1.84);
    // Calibrating and magnetizing (no current flows here): frozen.
    d.command(Command::Run(ControlMode::Speed)).unwrap();
    let _ = run(&mut d, 0, 2000, healthy);
    assert_eq!(d.telemetry().r_r_est, 1.84);
    // A gain change keeps the estimate; a new nominal R_r resets it.
    let mut t = s;
    t.speed.k_omega = -900.0;
    d.reconfigure(t.try_build().unwrap()).unwrap();
    assert_eq!(d.telemetry().r_r_est, 1.84);
    t.motor.r_r = 2.0;
    d.reconfigure(t.try_build().unwrap()).unwrap();
    assert_eq!(d.telemetry().r_r_est, 2.0);
    // A bad setting is named by its path.
    t.rotor_adaptation = RotorAdaptation::Mras(MrasSettings {
        k_i: f32::NAN,
        ..MrasSettings::DEFAULT
    });
    let e = t.try_build().unwrap_err();
    assert_eq!(e.path.to_string(), "rotor_adaptation.mras.k_i");
}
