//! The control step, linked so that any reachable panic fails the link.
//!
//! The technique of the `panic-never` crate, written out: the panic handler
//! calls a function that is declared but defined nowhere. After whole-program
//! optimization the handler is linked only if some panic (an index out of
//! bounds, an `unwrap` on `None`, an integer overflow check, a slice range,
//! a division by zero) can still be reached; then the link fails with an
//! undefined `the_control_step_can_panic`. So a successful link proves that
//! `control_period` (the firmware's whole current-loop interrupt body) and
//! the drive's commands and setters cannot panic, for any input.
//!
//! Every input comes through `core::hint::black_box`, so the optimizer
//! cannot assume its value: measurements, commands, references, even the
//! period of the settings.
//!
//! To find a panic that breaks this build, build the same file without LTO
//! (`lto = false` in `crates/pil-image/.cargo/config.toml`) and look for the
//! callers of `core::panicking` in `llvm-objdump -d`.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(not(target_os = "none"))]
fn main() {}

#[cfg(target_os = "none")]
mod image {
    use core::hint::black_box;

    use cortex_m_rt::entry;
    use erl_core::hal::{
        CurrentSample, DcBusSensor, FaultInput, InverterBoard, PhaseCurrentSensor, PositionEncoder,
        ThreePhasePwm, control_period,
    };
    use erl_core::{
        Command, ControlMode, Drive, DriveSettings, Instant, PositionReference, SpeedReference,
    };

    /// A board whose every reading is opaque to the optimizer.
    struct Opaque;

    impl PhaseCurrentSensor for Opaque {
        fn sample_currents(&mut self) -> Option<CurrentSample> {
            black_box(Some(CurrentSample {
                i_abc: [0.0; 3],
                t: Instant::ZERO,
            }))
        }
    }

    impl DcBusSensor for Opaque {
        fn u_dc(&mut self) -> Option<f32> {
            black_box(Some(0.0))
        }
    }

    impl PositionEncoder for Opaque {
        fn count(&mut self) -> Option<u32> {
            black_box(Some(0))
        }

        fn speed(&mut self) -> Option<f32> {
            black_box(None)
        }
    }

    impl ThreePhasePwm for Opaque {
        fn set_duties(&mut self, duties: [f32; 3]) {
            black_box(duties);
        }

        fn enable(&mut self) {
            black_box(1u8);
        }

        fn disable(&mut self) {
            black_box(0u8);
        }
    }

    impl FaultInput for Opaque {
        fn is_tripped(&mut self) -> bool {
            black_box(false)
        }
    }

    impl InverterBoard for Opaque {
        fn load_torque(&mut self) -> Option<f32> {
            black_box(None)
        }

        fn temperature(&mut self) -> Option<f32> {
            black_box(None)
        }
    }

    #[entry]
    fn main() -> ! {
        let settings = black_box(DriveSettings::paper(black_box(2e-4)));
        let Ok(cfg) = settings.try_build() else {
            loop {
                black_box(());
            }
        };
        let mut drive = Drive::new(cfg);
        let mut board = Opaque;
        loop {
            let command = match black_box(0u8) {
                0 => Command::Run(ControlMode::Speed),
                1 => Command::Run(ControlMode::Position),
                2 => Command::Calibrate,
                3 => Command::ClearFault,
                _ => Command::Stop,
            };
            let _ = black_box(drive.command(command));
            let _ = black_box(drive.set_speed_reference(SpeedReference {
                omega: black_box(0.0),
                omega_dot: black_box(0.0),
            }));
            let _ = black_box(drive.set_position_reference(PositionReference {
                theta: black_box(0.0),
                theta_dot: black_box(0.0),
                theta_ddot: black_box(0.0),
            }));
            let now = Instant::from_nanos(black_box(0));
            let _ = black_box(control_period(&mut drive, &mut board, now));
        }
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        unsafe extern "Rust" {
            /// Defined nowhere: referencing it fails the link.
            fn the_control_step_can_panic() -> !;
        }
        // SAFETY: never runs: if this call survives optimization, the image
        // does not link.
        unsafe { the_control_step_can_panic() }
    }
}
