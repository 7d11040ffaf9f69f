//! The one conversion from a validated file to the run: the drive's
//! settings, the plant, the profiles and the events resolved in time order
//! to the full machine and mechanics that apply from each instant.

use closed_loop::case::{Case, Event, Start, Step};
use erl_core::ControlMode;
use im_plant::machine::MachineParams;
use im_plant::plant::{DcLink, Mechanics, MechanicsParams};

use super::schema::{Initial, MachinePatch, ReferenceKind, ScenarioFile};
use super::{ActiveLaws, RunMeta, ScenarioError, validate};

/// A case as the host holds it: profiles and events of any length.
pub type HostCase = Case<Vec<Step>, Vec<Event>>;

/// The file as a case and its metadata, or the first error.
pub(super) fn resolve(
    source: &str,
    f: &ScenarioFile,
) -> Result<(HostCase, RunMeta), ScenarioError> {
    validate::run(source, f)?;
    validate::controller(source, f)?;
    let parts = validate::plant(source, f)?;
    let c = &f.controller;
    let mut drive = c.settings(f.sampling.t_s as f32);
    let designed = super::designed::settings(source, f, &parts)?;
    if let Some(d) = designed {
        drive = d;
    }
    f.sampling.mode.configure(&mut drive);
    let pi = (c.speed_pi, c.current_pi);
    validate::drive_with_pi(source, &drive, pi)?;
    validate::sensor_ranges(source, &parts, &drive)?;

    let (order, events) = events(f, parts.plant.machine, parts.plant.mechanics);
    validate::events(source, &f.events, &order, parts.plant, &events)?;
    let steps =
        |v: &[[f64; 2]]| -> Vec<Step> { v.iter().map(|&[at, value]| Step { at, value }).collect() };
    let t_s = f.sampling.t_s;
    let mut case = Case {
        t_s,
        periods: (f.duration / t_s).round() as u32,
        drive,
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
        plant: parts.plant,
        inverter: parts.inverter,
        current_sensors: parts.current_sensors,
        shunt_ringing: None,
        bus_sensor: parts.bus_sensor,
        encoder: parts.encoder,
        sampling: f.sampling.mode,
        seed: f.seed,
        reference: steps(&f.reference.steps),
        load: steps(&f.load.steps),
        events,
    };
    if let Some(id) = &f.board {
        apply_board(source, id, f, &mut case)?;
    }
    if f.kind == super::schema::Kind::Drive && case.mode == ControlMode::Speed {
        validate::speed_reference(source, &f.reference.steps, case.drive.limits.omega_max)?;
    }
    let (outer, cur) = match f.reference.kind {
        ReferenceKind::Speed => (c.speed.reaching, c.current_speed),
        ReferenceKind::Position => (c.position.reaching, c.current_position),
    };
    // Designed gains: the laws the run uses are the design's.
    let (outer, cur) = match designed {
        None => (outer, cur),
        Some(d) => match f.reference.kind {
            ReferenceKind::Speed => (d.speed.reaching.into(), d.current_speed.into()),
            ReferenceKind::Position => (d.position.reaching.into(), d.current_position.into()),
        },
    };
    let nameplate = match &f.nameplate {
        Some(n) => Some(
            n.validate()
                .map_err(|(key, reason)| super::err(source, key, reason))?,
        ),
        None => None,
    };
    let meta = RunMeta {
        name: f.name.clone(),
        description: f.description.clone(),
        kind: f.kind,
        duration: f.duration,
        reference: f.reference.kind,
        reference_steps: f.reference.steps.clone(),
        load_steps: f.load.steps.clone(),
        laws: ActiveLaws {
            outer,
            d: cur.reaching_d,
            q: cur.reaching_q,
        },
        pi,
        compare: f.compare.clone(),
        variants: f.variants.clone(),
        grid: f.grid,
        nameplate,
        commission: f.commission.clone().unwrap_or_default(),
    };
    Ok((case, meta))
}

/// The board `id` in the case: its sensors, dead time and limits, after
/// checking that the scenario's bus is inside the board's range and that the
/// board can drive the motor at the top speed the speed reference asks (a
/// position reference is checked for current only: its peak speed depends on
/// the run).
fn apply_board(
    source: &str,
    id: &str,
    f: &ScenarioFile,
    case: &mut HostCase,
) -> Result<(), ScenarioError> {
    let p = crate::board_profile::find(id).map_err(|r| super::err(source, "board", r))?;
    let omega_top = match f.reference.kind {
        ReferenceKind::Speed => f
            .reference
            .steps
            .iter()
            .fold(0.0f64, |m, &[_, w]| m.max(w.abs())),
        ReferenceKind::Position => 0.0,
    };
    crate::board_profile::simulated_board(p)
        .apply(case, omega_top as f32)
        .map_err(|e| super::err(source, "board", format!("{id}: {e}")))?;
    let (key, u_dc) = match case.plant.dc_link {
        DcLink::Stiff(u) => ("plant.dc_link.u_dc", u),
        DcLink::Capacitor { u_source, .. } => ("plant.dc_link.u_source", u_source),
    };
    let (lo, hi) = (p.u_dc_rated[0] as f64, p.u_dc_max as f64);
    if !(u_dc >= lo && u_dc <= hi) {
        return Err(super::err(
            source,
            key,
            format!(
                "{u_dc} V is outside what board {id} allows: {lo}–{hi} V (rated {}–{} V, \
                 overvoltage trip {} V)",
                p.u_dc_rated[0], p.u_dc_rated[1], p.u_dc_max
            ),
        ));
    }
    Ok(())
}

/// The events in time order (stable: equal times keep the file's order),
/// each resolved to the machine and mechanics from then on; and the file
/// index of each.
fn events(
    f: &ScenarioFile,
    mut machine: MachineParams,
    mut mechanics: Mechanics,
) -> (Vec<usize>, Vec<Event>) {
    let mut order: Vec<usize> = (0..f.events.len()).collect();
    order.sort_by(|&a, &b| f.events[a].at.total_cmp(&f.events[b].at));
    let events = order
        .iter()
        .map(|&k| {
            let ev = &f.events[k];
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
                u_dc: ev.u_dc,
            }
        })
        .collect();
    (order, events)
}

/// The machine with a patch applied.
pub fn apply_machine_patch(m: MachineParams, p: Option<&MachinePatch>) -> MachineParams {
    let Some(p) = p else { return m };
    MachineParams {
        r_s: p.r_s.unwrap_or(m.r_s),
        r_r: p.r_r.unwrap_or(m.r_r),
        l_s: p.l_s.unwrap_or(m.l_s),
        l_r: p.l_r.unwrap_or(m.l_r),
        l_m: p.l_m.unwrap_or(m.l_m),
        n_p: m.n_p,
        saturation: m.saturation,
    }
}

/// The machine with each given parameter multiplied.
pub fn scale_machine(m: MachineParams, p: Option<&MachinePatch>) -> MachineParams {
    let Some(p) = p else { return m };
    MachineParams {
        r_s: m.r_s * p.r_s.unwrap_or(1.0),
        r_r: m.r_r * p.r_r.unwrap_or(1.0),
        l_s: m.l_s * p.l_s.unwrap_or(1.0),
        l_r: m.l_r * p.l_r.unwrap_or(1.0),
        l_m: m.l_m * p.l_m.unwrap_or(1.0),
        n_p: m.n_p,
        saturation: m.saturation,
    }
}
