//! Phase selection for three low-side shunts
//! (`CurrentSensing::Selected`): its setting's validation, and the drive
//! using the two readings of the widest low-side windows.

use erl_core::{
    Command, ControlMode, CurrentSensing, Drive, DriveSettings, FaultKind, Instant, Measurements,
    Mode, PwmCommand, ReconfigureError,
};

const T_S_NS: u64 = 200_000;

fn settings(min_window: f32) -> DriveSettings {
    let mut s = DriveSettings::digital(2e-4);
    s.sensing = CurrentSensing::Selected { min_window };
    s
}

fn at(k: u64, i_abc: [f32; 3]) -> Measurements {
    let now = Instant::from_nanos(k * T_S_NS);
    Measurements {
        now,
        i_abc: Some(i_abc),
        i_sampled_at: now,
        u_dc: Some(540.0),
        encoder_count: Some(0),
        ..Default::default()
    }
}

#[test]
fn min_window_is_validated_and_named() {
    for bad in [-0.01, 0.5, 0.75, f32::NAN, f32::INFINITY] {
        let e = settings(bad).try_build().unwrap_err();
        assert_eq!(e.path.to_string(), "sensing.min_window", "{bad}");
        assert!(e.value.to_bits() == bad.to_bits(), "{bad}: {e}");
        assert!(e.to_string().contains("[0, 0.5)"), "{e}");
    }
    for good in [0.0, 0.045, 0.05, 0.499] {
        assert!(settings(good).try_build().is_ok(), "{good}");
    }
    // The other sensing modes have nothing to validate.
    let mut s = settings(0.05);
    s.sensing = CurrentSensing::TwoPhase;
    assert!(s.try_build().is_ok());
}

#[test]
fn at_standstill_the_drive_reconstructs_the_largest_duty_and_still_checks_the_sum() {
    // Magnetized at standstill with the steady magnetizing current on α:
    // a carries +6.1875 A, b and c −3.09 A each.
    let steady = [6.1875, -3.09375, -3.09375];
    let mut d = Drive::new(settings(0.045).try_build().unwrap());
    d.step(&at(0, steady)).unwrap();
    d.start_magnetized(ControlMode::Speed).unwrap();
    for k in 1..20 {
        d.step(&at(k, steady)).unwrap();
    }
    assert_eq!(d.mode(), Mode::Speed);
    // The voltage is on α: phase a has the largest duty and is the one
    // reconstructed; every window is wide.
    let duties = d.telemetry().duties;
    assert!(duties[0] > duties[1] && duties[0] > duties[2], "{duties:?}");
    assert!(duties[0] < 0.9, "{duties:?}");
    // a's reading 1.5 A off is not used: a is −(b + c), exactly.
    let out = d.step(&at(20, [7.6875, -3.09375, -3.09375]));
    assert!(matches!(out, Ok(PwmCommand::On(_))), "{out:?}");
    assert_eq!(d.telemetry().i_abc, [6.1875, -3.09375, -3.09375]);
    // With all three windows valid the sum is still checked: 20 A off on
    // a trips it, as with three fixed shunts.
    let e = d.step(&at(21, [26.1875, -3.09375, -3.09375])).unwrap_err();
    assert_eq!(e.kind, FaultKind::CurrentSum);
    assert!((e.value - 20.0).abs() < 1e-4, "{e:?}");
    // A bad reading on a sampled phase is caught and named.
    let mut d = Drive::new(settings(0.045).try_build().unwrap());
    d.step(&at(0, steady)).unwrap();
    d.start_magnetized(ControlMode::Speed).unwrap();
    d.step(&at(1, steady)).unwrap();
    let e = d.step(&at(2, [6.1875, f32::NAN, -3.09375])).unwrap_err();
    assert_eq!(e.kind, FaultKind::CurrentNonFinite(erl_core::Phase::B));
}

#[test]
fn a_change_to_or_from_selected_is_refused_while_running() {
    let steady = [6.1875, -3.09375, -3.09375];
    let mut d = Drive::new(settings(0.045).try_build().unwrap());
    d.step(&at(0, steady)).unwrap();
    d.start_magnetized(ControlMode::Speed).unwrap();
    d.step(&at(1, steady)).unwrap();
    // Another window is a sensing change too.
    for other in [
        CurrentSensing::ThreePhase,
        CurrentSensing::Selected { min_window: 0.05 },
    ] {
        let mut s = *d.config().settings();
        s.sensing = other;
        assert_eq!(
            d.reconfigure(s.try_build().unwrap()),
            Err(ReconfigureError::Structural { field: "sensing" })
        );
    }
    // Stopped, it is accepted and the offsets are measured again.
    d.command(Command::Stop).unwrap();
    d.step(&at(2, [0.0; 3])).unwrap();
    let mut s = *d.config().settings();
    s.sensing = CurrentSensing::ThreePhase;
    assert_eq!(d.reconfigure(s.try_build().unwrap()), Ok(()));
    assert!(!d.offsets().1);
}
