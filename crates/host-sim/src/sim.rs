//! One closed-loop run: erl-core's `Drive` against im-plant through the
//! hardware traits, period by period, and the plant-only `dol` run.

use closed_loop::case::{Case, Cursor, Event, Start, Step};
pub use closed_loop::row::{COLUMNS, Row};
pub use closed_loop::run::Hook;
use closed_loop::run::Sink;
use erl_core::{ControlMode, Fault};
use im_plant::plant::{Excitation, LoadTorque, Mechanics, MechanicsParams, PlantParams};

use crate::scenario::{
    Initial, ReferenceKind, SamplingMode, Scenario, apply_machine_patch, scale_machine,
};

/// The result of a drive run.
#[derive(Clone, Debug)]
pub struct DriveRun {
    /// One row per control period.
    pub rows: Vec<Row>,
    /// The first fault the drive reported, if any.
    pub fault: Option<Fault>,
    /// Control period (s).
    pub t_s: f64,
    /// Which loop the reference drives.
    pub kind: ReferenceKind,
}

/// The scenario as a [`Case`]: the plain data the closed loop runs on,
/// here and on the emulated target. Events are resolved in time order to
/// the full machine and mechanics that apply from each instant.
pub fn case(sc: &Scenario) -> Case {
    let f = &sc.file;
    let t_s = f.sampling.t_s;
    let steps = |v: &[[f64; 2]]| -> heapless::Vec<Step, { closed_loop::case::MAX_STEPS }> {
        v.iter()
            .map(|[at, value]| Step {
                at: *at,
                value: *value,
            })
            .collect()
    };
    let mut events: Vec<_> = f.events.iter().collect();
    events.sort_by(|a, b| a.at.total_cmp(&b.at));
    let mut machine = sc.machine;
    let mut mechanics = sc.mechanics;
    let events = events
        .into_iter()
        .map(|ev| {
            machine = scale_machine(
                apply_machine_patch(machine, ev.machine.as_ref()),
                ev.machine_scale.as_ref(),
            );
            let changed = match (&ev.mechanics, mechanics) {
                (Some(mp), Mechanics::Free(old)) => {
                    let m = MechanicsParams {
                        j: mp.j.unwrap_or(old.j),
                        f_v: mp.f_v.unwrap_or(old.f_v),
                    };
                    mechanics = Mechanics::Free(m);
                    Some(m)
                }
                _ => None,
            };
            Event {
                at: ev.at,
                machine,
                mechanics: changed,
            }
        })
        .collect();
    Case {
        t_s,
        periods: (f.duration / t_s).round() as u32,
        drive: sc.drive,
        mode: match f.reference.kind {
            ReferenceKind::Speed => ControlMode::Speed,
            ReferenceKind::Position => ControlMode::Position,
        },
        start: match f.plant.initial {
            Initial::Magnetized => Start::Magnetized {
                psi_r0: f.plant.psi_r0,
            },
            Initial::Rest => Start::Rest,
        },
        plant: PlantParams {
            machine: sc.machine,
            mechanics: sc.mechanics,
            load: LoadTorque {
                t0: 0.0,
                k1: f.load.k1,
                k2: f.load.k2,
            },
            dc_link: sc.dc_link,
        },
        inverter: sc.inverter,
        current_sensors: sc.current_sensors,
        bus_sensor: sc.bus_sensor,
        encoder: sc.encoder,
        digital: f.sampling.mode == SamplingMode::Digital,
        seed: f.seed,
        reference: steps(&f.reference.steps),
        load: steps(&f.load.steps),
        events,
    }
}

/// Rows into a `Vec`, or nowhere.
struct Rows {
    rows: Vec<Row>,
    record: bool,
}

impl Sink for Rows {
    fn wants_rows(&self) -> bool {
        self.record
    }

    fn row(&mut self, row: &Row) {
        self.rows.push(*row);
    }
}

/// Runs a drive scenario.
pub fn run_drive(sc: &Scenario) -> DriveRun {
    run_drive_with(sc, &mut (), true)
}

/// Runs a drive scenario with a hook; `record` keeps the rows.
pub fn run_drive_with(sc: &Scenario, hook: &mut impl Hook, record: bool) -> DriveRun {
    let case = case(sc);
    let mut rows = Rows {
        rows: Vec::with_capacity(if record { case.periods as usize } else { 0 }),
        record,
    };
    let outcome = closed_loop::run::run(&case, hook, &mut (), &mut rows).expect("validated");
    DriveRun {
        rows: rows.rows,
        fault: outcome.fault,
        t_s: case.t_s,
        kind: sc.file.reference.kind,
    }
}

/// The CSV columns of the `dol` run.
pub const DOL_COLUMNS: [&str; 13] = [
    "t",
    "u_a",
    "u_b",
    "u_c",
    "i_a",
    "i_b",
    "i_c",
    "flux_r_alpha",
    "flux_r_beta",
    "speed",
    "pos",
    "torque",
    "load_torque",
];

/// Runs the `dol` scenario: the plant alone on the grid; rows every
/// `grid.output_interval`.
pub fn run_dol(sc: &Scenario) -> Vec<[f64; 13]> {
    let f = &sc.file;
    let g = &f.grid;
    let c = case(sc);
    let mut plant = closed_loop::run::initial_plant(&c).expect("validated");
    let omega = std::f64::consts::TAU * g.frequency;
    let exc = Excitation::Grid {
        amplitude: g.amplitude,
        omega,
        phase: 0.0,
    };
    let mut load = Cursor::new(&c.load);
    let n = (f.duration / g.output_interval).round() as usize;
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * g.output_interval;
        let t_l = load.value(t);
        if t_l != plant.params().load.t0 {
            plant
                .set_load(LoadTorque {
                    t0: t_l,
                    k1: f.load.k1,
                    k2: f.load.k2,
                })
                .expect("validated");
        }
        let ua = g.amplitude * (omega * t).cos();
        let ub = g.amplitude * (omega * t - std::f64::consts::TAU / 3.0).cos();
        let uc = g.amplitude * (omega * t - 2.0 * std::f64::consts::TAU / 3.0).cos();
        let i = plant.phase_currents();
        let psi = plant.fluxes().psi_r;
        out.push([
            t,
            ua,
            ub,
            uc,
            i[0],
            i[1],
            i[2],
            psi[0],
            psi[1],
            plant.speed(),
            plant.position(),
            plant.torque(),
            plant.load_torque(),
        ]);
        if k < n {
            plant.integrate(&exc, g.output_interval, g.h);
        }
    }
    out
}
