//! One closed-loop run: erl-core's `Drive` against im-plant through the
//! hardware traits, period by period, and the plant-only `dol` run.

pub use closed_loop::case::CaseError;
use closed_loop::case::Cursor;
pub use closed_loop::row::{COLUMNS, Row};
pub use closed_loop::run::Hook;
use closed_loop::run::Sink;
use erl_core::Fault;
use im_plant::plant::{Excitation, LoadTorque};

use crate::scenario::{ReferenceKind, Scenario};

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
pub fn run_drive(sc: &Scenario) -> Result<DriveRun, CaseError> {
    run_drive_with(sc, &mut (), true)
}

/// Runs a drive scenario with a hook; `record` keeps the rows. A scenario
/// that loaded does not fail here (its events were applied once already);
/// a hook's or a typed edit's bad parameter does, with its cause.
pub fn run_drive_with(
    sc: &Scenario,
    hook: &mut impl Hook,
    record: bool,
) -> Result<DriveRun, CaseError> {
    let case = &sc.case;
    let mut rows = Rows {
        rows: Vec::with_capacity(if record { case.periods as usize } else { 0 }),
        record,
    };
    let outcome = closed_loop::run::run(case, hook, &mut (), &mut rows)?;
    Ok(DriveRun {
        rows: rows.rows,
        fault: outcome.fault,
        t_s: case.t_s,
        kind: sc.meta.reference,
    })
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
pub fn run_dol(sc: &Scenario) -> Result<Vec<[f64; 13]>, CaseError> {
    let g = &sc.meta.grid;
    let c = &sc.case;
    let mut plant = closed_loop::run::initial_plant(c)?;
    let omega = std::f64::consts::TAU * g.frequency;
    let exc = Excitation::Grid {
        amplitude: g.amplitude,
        omega,
        phase: 0.0,
    };
    let mut load = Cursor::new(&c.load);
    let (k1, k2) = (c.plant.load.k1, c.plant.load.k2);
    let n = (sc.meta.duration / g.output_interval).round() as usize;
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * g.output_interval;
        let t_l = load.value(t);
        if t_l != plant.params().load.t0 {
            plant
                .set_load(LoadTorque { t0: t_l, k1, k2 })
                .map_err(|error| CaseError::Plant { event: None, error })?;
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
    Ok(out)
}
