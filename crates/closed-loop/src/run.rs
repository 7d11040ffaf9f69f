//! The closed loop: erl-core's `Drive` against im-plant through the
//! hardware traits, period by period. host-sim runs it on the PC, the PIL
//! image on the emulated Cortex-M4F.

use core::hint::black_box;

use erl_core::hal::{apply, read_measurements};
use erl_core::{
    Command, ControlMode, Drive, Fault, Instant, Measurements, Mode, PositionReference, PwmCommand,
    SpeedReference,
};
use im_plant::Rng;
use im_plant::plant::{DcLink, LoadTorque, Mechanics, Plant};

use crate::board::{HostBoard, ShuntRinging, SimBoard};
use crate::case::{Case, CaseError, Cursor, Event, Start, Step};
use crate::row::{Row, record};

/// What a run does between the plant and the drive: the fault harness's
/// plant faults, reading faults and command sequence (the power stage's
/// faults are on the board, [`crate::faulty::FaultyBoard`]).
pub trait Hook<B = HostBoard> {
    /// Called before period `k` (time `t`): may change the board and the
    /// plant (a disconnected phase, a bus sag, a jammed shaft) or the drive
    /// (a reset).
    fn before_step(&mut self, _k: usize, _t: f64, _board: &mut B, _drive: &mut Drive) {}

    /// True to skip the drive's step in period `k`: the interrupt did not
    /// run (a missed deadline, a hung processor). The PWM keeps its last
    /// duties, as the hardware does.
    fn skip_step(&mut self, _k: usize, _t: f64) -> bool {
        false
    }

    /// The step's outcome in period `k`.
    fn after_step(&mut self, _k: usize, _t: f64, _outcome: &Result<PwmCommand, Fault>) {}
}

/// No hook.
impl<B> Hook<B> for () {}

/// Measures each `Drive::step` (the PIL image counts instructions).
pub trait Meter {
    /// Just before the step.
    fn start(&mut self) {}
    /// Just after it; `mode` is the drive's mode after the step.
    fn stop(&mut self, _mode: Mode) {}
}

/// No measurement.
impl Meter for () {}

/// Where the rows go.
pub trait Sink {
    /// Whether rows are wanted at all (recording costs a little).
    fn wants_rows(&self) -> bool {
        true
    }
    /// One period's row.
    fn row(&mut self, row: &Row);
}

/// No rows.
impl Sink for () {
    fn wants_rows(&self) -> bool {
        false
    }
    fn row(&mut self, _: &Row) {}
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// The first fault the drive reported, if any.
    pub fault: Option<Fault>,
    /// Periods run.
    pub periods: u32,
}

/// The plant of a case in its initial state.
pub fn initial_plant<S, E>(case: &Case<S, E>) -> Result<Plant, CaseError> {
    let mut plant = Plant::new(case.plant).map_err(CaseError::plant)?;
    if let Start::Magnetized { psi_r0 } = case.start {
        plant.set_fluxes(plant.machine().magnetized(psi_r0));
    }
    Ok(plant)
}

/// Applies a parameter event to the plant, as the run does at its instant
/// (host-sim validates a scenario's events with the same function).
pub fn apply_event(plant: &mut Plant, ev: &Event) -> Result<(), im_plant::PlantParamError> {
    plant.set_machine(ev.machine)?;
    if let (Some(m), Mechanics::Free(_)) = (ev.mechanics, plant.params().mechanics) {
        plant.set_mechanics(Mechanics::Free(m))?;
    }
    if let Some(u) = ev.u_dc {
        plant.set_dc_link(match plant.params().dc_link {
            DcLink::Stiff(_) => DcLink::Stiff(u),
            DcLink::Capacitor { c, r_source, .. } => DcLink::Capacitor {
                c,
                u_source: u,
                r_source,
            },
        })?;
    }
    Ok(())
}

/// The board of a case around `plant`.
pub fn board<S, E>(case: &Case<S, E>, plant: Plant) -> Result<HostBoard, CaseError> {
    // A magnetized start is switching already: the steady voltage R_s·i_sd
    // on α.
    let active = match case.start {
        Start::Magnetized { psi_r0 } => {
            let m = &case.plant.machine;
            let v = m.r_s * psi_r0 / m.l_m;
            let x = v / (2.0 * plant.u_dc());
            Some([0.5 + 2.0 * x, 0.5 - x, 0.5 - x])
        }
        Start::Rest => None,
    };
    Ok(HostBoard {
        plant,
        inverter: case.inverter.try_build().map_err(CaseError::plant)?,
        current_sensors: case.current_sensors,
        ringing: case.shunt_ringing.map(|ringing| ShuntRinging {
            ringing,
            t_s: case.t_s,
            dead_time: case.inverter.dead_time,
        }),
        last_period: active,
        bus_sensor: case.bus_sensor,
        encoder: case.encoder,
        sensing: case.sampling.sensing(),
        active,
        pending: active,
        enabled: active.is_some(),
        delayed: case.sampling.delayed(),
        now: Instant::ZERO,
        rng: Rng::new(case.seed),
    })
}

/// `Drive::step` as the firmware calls it: on a drive reached through a
/// pointer (the firmware's is a static), not on a drive inlined into the
/// loop's large stack frame, whose far offsets would cost the PIL count
/// address arithmetic that the firmware does not pay.
#[inline(never)]
pub fn step(drive: &mut Drive, m: &Measurements) -> Result<PwmCommand, Fault> {
    drive.step(m)
}

/// Runs `case`: `hook` before each step, `meter` around each `Drive::step`,
/// every period's row to `sink`.
pub fn run<S: AsRef<[Step]>, E: AsRef<[Event]>>(
    case: &Case<S, E>,
    hook: &mut impl Hook,
    meter: &mut impl Meter,
    sink: &mut impl Sink,
) -> Result<Outcome, CaseError> {
    run_on(case, |b| b, hook, meter, sink)
}

/// [`run`] on the board `wrap` makes of the case's [`HostBoard`] (a
/// [`crate::faulty::FaultyBoard`] around it, say).
pub fn run_on<S: AsRef<[Step]>, E: AsRef<[Event]>, B: SimBoard>(
    case: &Case<S, E>,
    wrap: impl FnOnce(HostBoard) -> B,
    hook: &mut impl Hook<B>,
    meter: &mut impl Meter,
    sink: &mut impl Sink,
) -> Result<Outcome, CaseError> {
    let t_s = case.t_s;
    let cfg = case.drive.try_build().map_err(CaseError::Drive)?;
    let mut drive = Drive::new(cfg);
    let mut b = wrap(board(case, initial_plant(case)?)?);
    match case.start {
        Start::Magnetized { .. } => drive.start_magnetized(case.mode),
        Start::Rest => drive.command(Command::Run(case.mode)),
    }
    .map_err(|_| CaseError::Start)?;
    let mut reference = Cursor::new(case.reference.as_ref());
    let mut load = Cursor::new(case.load.as_ref());
    let events = case.events.as_ref();
    let mut next_event = 0;
    let mut fault = None;
    let mut t_l_now = f64::NAN;
    let rows = sink.wants_rows();
    for k in 0..case.periods as usize {
        let t = k as f64 * t_s;
        let now = Instant::from_nanos(libm::round(t * 1e9) as u64);
        b.host_mut().now = now;
        while let Some(ev) = events.get(next_event)
            && ev.at <= t + 1e-12
        {
            apply_event(&mut b.host_mut().plant, ev).map_err(|error| CaseError::Plant {
                event: Some(next_event),
                error,
            })?;
            next_event += 1;
        }
        let t_l = load.value(t);
        if t_l != t_l_now {
            b.host_mut()
                .plant
                .set_load(LoadTorque {
                    t0: t_l,
                    k1: case.plant.load.k1,
                    k2: case.plant.load.k2,
                })
                .map_err(CaseError::plant)?;
            t_l_now = t_l;
        }
        let r = reference.value(t) as f32;
        // References are validated finite; out-of-range ones are refused by
        // the drive and keep the last one.
        let _ = match case.mode {
            ControlMode::Speed => drive.set_speed_reference(SpeedReference {
                omega: r,
                omega_dot: 0.0,
            }),
            ControlMode::Position => drive.set_position_reference(PositionReference {
                theta: r,
                theta_dot: 0.0,
                theta_ddot: 0.0,
            }),
        };
        hook.before_step(k, t, &mut b, &mut drive);
        if !hook.skip_step(k, t) {
            // `control_period`, with the meter around the step alone. The `black_box`es
            // are compiler barriers (opaque asm): the measurements are
            // complete before the first reading, the step cannot start
            // before it (its input passes through a barrier after it), and
            // its result and stores are complete before the second.
            let m = black_box(read_measurements(&mut b, now));
            meter.start();
            let outcome = black_box(step(&mut drive, black_box(&m)));
            meter.stop(drive.mode());
            apply(&mut b, &outcome);
            hook.after_step(k, t, &outcome);
            if let Err(e) = outcome
                && fault.is_none()
            {
                fault = Some(e);
            }
        }
        if rows {
            sink.row(&record(t, &drive, b.host()));
        }
        b.advance(t_s);
    }
    Ok(Outcome {
        fault,
        periods: case.periods,
    })
}
