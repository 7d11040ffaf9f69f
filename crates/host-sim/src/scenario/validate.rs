//! Validation of a scenario file, by section: the run (times, profiles,
//! grid, comparison), the plant, the controller and the events. Each check
//! names the key it refuses.

use closed_loop::board::Sampling;
use closed_loop::case::Event;
use erl_core::DriveSettings;
use im_plant::PlantParamPath;
use im_plant::inverter::{InverterModel, InverterParams};
use im_plant::machine::MachineParams;
use im_plant::plant::{DcLink, LoadTorque, Mechanics, MechanicsParams, Plant, PlantParams};
use im_plant::sensors::{Adc, BusSensorParams, CurrentSensorParams, EncoderParams};

use super::schema::{DcLinkKind, EventSection, InverterKind, ScenarioFile};
use super::{ScenarioError, err};

/// Most periods (rows) of a run.
const MAX_PERIODS: f64 = 1e7;

/// The plant's parameters, validated.
pub(super) struct PlantParts {
    pub plant: PlantParams,
    pub inverter: InverterParams,
    pub current_sensors: [CurrentSensorParams; 3],
    pub bus_sensor: BusSensorParams,
    pub encoder: EncoderParams,
}

/// The run's own keys: duration, period, profiles, event times, the grid,
/// the comparison and the variants' names.
pub(super) fn run(source: &str, file: &ScenarioFile) -> Result<(), ScenarioError> {
    let e = |key: &str, reason: String| err(source, key, reason);
    if !(file.duration > 0.0 && file.duration.is_finite() && file.duration <= 1.0e4) {
        return Err(e(
            "duration",
            format!("{} s: must be in (0, 1e4]", file.duration),
        ));
    }
    let s = &file.sampling;
    if !(s.t_s >= 1e-6 && s.t_s <= 1e-2) {
        return Err(e(
            "sampling.t_s",
            format!("{} s: must be in [1e-6, 1e-2]", s.t_s),
        ));
    }
    // Every period is a row in memory (about 0.2 kB).
    if file.duration / s.t_s > MAX_PERIODS {
        return Err(e(
            "duration",
            format!(
                "{} s at sampling.t_s = {} s is {:.3e} periods: at most {MAX_PERIODS:e}",
                file.duration,
                s.t_s,
                file.duration / s.t_s
            ),
        ));
    }
    steps(
        source,
        "reference.steps",
        &file.reference.steps,
        file.duration,
    )?;
    steps(source, "load.steps", &file.load.steps, file.duration)?;
    for (k, ev) in file.events.iter().enumerate() {
        if !(ev.at >= 0.0 && ev.at <= file.duration) {
            return Err(e(
                &format!("events[{k}].at"),
                format!("{}: must be in [0, duration]", ev.at),
            ));
        }
    }
    for (name, v) in [("load.k1", file.load.k1), ("load.k2", file.load.k2)] {
        if !v.is_finite() {
            return Err(e(name, format!("{v}: must be finite")));
        }
    }
    let psi_r0 = file.plant.psi_r0;
    if !(0.0..=10.0).contains(&psi_r0) {
        return Err(e(
            "plant.psi_r0",
            format!("{psi_r0} Wb: must be in [0, 10]"),
        ));
    }
    // Every section is checked, used by this run or not (a file is valid
    // or it is not; a variant or a --set may switch a section on).
    let g = &file.grid;
    for (name, v, ok, req) in [
        (
            "grid.amplitude",
            g.amplitude,
            g.amplitude >= 0.0 && g.amplitude <= 1e5,
            "in [0, 1e5] V",
        ),
        (
            "grid.frequency",
            g.frequency,
            g.frequency.abs() <= 1e4,
            "in [-1e4, 1e4] Hz",
        ),
        (
            "grid.output_interval",
            g.output_interval,
            g.output_interval > 0.0 && g.output_interval <= file.duration,
            "in (0, duration] s",
        ),
        (
            "grid.h",
            g.h,
            g.h >= 1e-9 && g.h <= 1e-3,
            "in [1e-9, 1e-3] s",
        ),
    ] {
        if !ok {
            return Err(e(name, format!("{v}: must be {req}")));
        }
    }
    if file.duration / g.output_interval > MAX_PERIODS {
        return Err(e(
            "grid.output_interval",
            format!(
                "{} s over {} s is more than {MAX_PERIODS:e} rows",
                g.output_interval, file.duration
            ),
        ));
    }
    let cmp = &file.compare;
    for (name, v) in [
        ("compare.s0_speed", cmp.s0_speed),
        ("compare.s0_position", cmp.s0_position),
        ("compare.s0_d", cmp.s0_d),
        ("compare.s0_q", cmp.s0_q),
    ] {
        if !(v > 0.0 && v <= 1e6) {
            return Err(e(name, format!("{v}: must be in (0, 1e6]")));
        }
    }
    let mut names = std::collections::BTreeSet::new();
    for (k, v) in file.variants.iter().enumerate() {
        if v.name.is_empty() || v.name.contains(['/', '\\']) || !names.insert(v.name.clone()) {
            return Err(e(
                &format!("variants[{k}].name"),
                format!("`{}`: must be a unique folder name", v.name),
            ));
        }
    }
    Ok(())
}

/// A speed reference the drive would refuse (|Ω*| at or above
/// `controller.limits.omega_max`, after any board) is an error naming the
/// step: the drive keeps its last reference on a refusal, so the run would
/// not be the one the file asks.
pub(super) fn speed_reference(
    source: &str,
    steps: &[[f64; 2]],
    omega_max: f32,
) -> Result<(), ScenarioError> {
    for (k, [_, w]) in steps.iter().enumerate() {
        if w.abs() >= f64::from(omega_max) {
            return Err(err(
                source,
                format!("reference.steps[{k}][1]"),
                format!(
                    "{w} rad/s: the drive refuses speeds at or above \
                     controller.limits.omega_max = {omega_max} rad/s"
                ),
            ));
        }
    }
    Ok(())
}

fn steps(source: &str, key: &str, steps: &[[f64; 2]], duration: f64) -> Result<(), ScenarioError> {
    if steps.is_empty() {
        return Err(err(source, key, "needs at least one [t, value] step"));
    }
    let mut last = f64::NEG_INFINITY;
    for (k, [t, v]) in steps.iter().enumerate() {
        if !(t.is_finite() && *t >= 0.0 && *t <= duration) {
            return Err(err(
                source,
                format!("{key}[{k}][0]"),
                format!("time {t}: must be in [0, duration]"),
            ));
        }
        if *t < last {
            return Err(err(
                source,
                format!("{key}[{k}][0]"),
                format!("time {t} goes back from {last}"),
            ));
        }
        if !v.is_finite() {
            return Err(err(
                source,
                format!("{key}[{k}][1]"),
                format!("value {v}: must be finite"),
            ));
        }
        last = *t;
    }
    Ok(())
}

/// The file's key of an im-plant parameter: `plant.` and its path, where
/// the file's tables differ from im-plant's structs: the capacitor's source
/// voltage is `dc_link.u_dc` as the stiff bus's, the ADC's fields sit in
/// the current sensor's table, and the channel's own errors are indexed.
fn plant_key(path: &PlantParamPath, channel: Option<usize>) -> String {
    match (path.segments(), channel) {
        (["load", f], _) => format!("load.{f}"),
        (["dc_link", "u_source"], _) => "plant.dc_link.u_dc".into(),
        (["current_sensor", "adc", f], _) => format!("plant.current_sensor.{f}"),
        (["current_sensor", f @ ("gain_error" | "offset")], Some(k)) => {
            format!("plant.current_sensor.{f}[{k}]")
        }
        _ => format!("plant.{path}"),
    }
}

fn plant_reason(x: &im_plant::PlantParamError) -> String {
    format!("{} must be {}", x.value, x.requirement)
}

/// The plant: machine, mechanics, DC link, inverter and sensors.
pub(super) fn plant(source: &str, file: &ScenarioFile) -> Result<PlantParts, ScenarioError> {
    let e = |key: &str, reason: String| err(source, key, reason);
    let p = &file.plant;
    let machine: MachineParams = p.machine.params();
    machine.try_build().map_err(|x| {
        let x = x.within("machine");
        e(&plant_key(&x.path, None), plant_reason(&x))
    })?;
    let mechanics = Mechanics::Free(MechanicsParams {
        j: p.mechanics.j,
        f_v: p.mechanics.f_v,
    });
    let dc_link = match p.dc_link.kind {
        DcLinkKind::Stiff => DcLink::Stiff(p.dc_link.u_dc),
        DcLinkKind::Capacitor => DcLink::Capacitor {
            c: p.dc_link.c,
            u_source: p.dc_link.u_dc,
            r_source: p.dc_link.r_source,
        },
    };
    let plant = PlantParams {
        machine,
        mechanics,
        load: LoadTorque {
            t0: 0.0,
            k1: file.load.k1,
            k2: file.load.k2,
        },
        dc_link,
    };
    Plant::new(plant).map_err(|x| e(&plant_key(&x.path, None), plant_reason(&x)))?;
    let inverter = InverterParams {
        model: match p.inverter.model {
            InverterKind::Switching => InverterModel::Switching,
            InverterKind::Averaged => InverterModel::Averaged,
        },
        dead_time: p.inverter.dead_time,
        v_device: p.inverter.v_device,
        h_max: p.inverter.h_max,
    };
    inverter
        .try_build()
        .map_err(|x| e(&plant_key(&x.path, None), plant_reason(&x)))?;
    let cs = &p.current_sensor;
    let mut current_sensors = [CurrentSensorParams::IDEAL_33A; 3];
    for (k, c) in current_sensors.iter_mut().enumerate() {
        *c = CurrentSensorParams {
            gain: cs.gain,
            gain_error: cs.gain_error[k],
            bias: cs.bias,
            offset: cs.offset[k],
            noise_rms: cs.noise_rms,
            adc: Adc {
                v_ref: cs.v_ref,
                bits: cs.bits,
            },
        };
        c.validate()
            .map_err(|x| e(&plant_key(&x.path, Some(k)), plant_reason(&x)))?;
    }
    let bus_sensor = BusSensorParams {
        ratio: p.bus_sensor.ratio,
        noise_rms: p.bus_sensor.noise_rms,
        adc: Adc::STM32_12BIT,
    };
    bus_sensor
        .validate()
        .map_err(|x| e(&plant_key(&x.path, None), plant_reason(&x)))?;
    let encoder = EncoderParams {
        lines: p.encoder.lines,
        quadrature: p.encoder.quadrature,
        index_angle: 0.0,
        count_offset: 0,
    };
    encoder
        .validate()
        .map_err(|x| e(&plant_key(&x.path, None), plant_reason(&x)))?;
    Ok(PlantParts {
        plant,
        inverter,
        current_sensors,
        bus_sensor,
        encoder,
    })
}

/// The controller's own keys: every field of every reaching-law table
/// (whichever law and switching it selects), and the keys the sampling mode
/// fixes.
pub(super) fn controller(source: &str, file: &ScenarioFile) -> Result<(), ScenarioError> {
    let ctl = &file.controller;
    for (section, r) in ctl.reaching_laws() {
        r.every_field().try_build().map_err(|x| {
            err(
                source,
                format!("{section}.{}", x.path),
                format!("{} must be {}", x.value, x.requirement),
            )
        })?;
    }
    if file.sampling.mode == Sampling::Ideal && ctl.encoder_counts_per_rev.is_some() {
        return Err(err(
            source,
            "controller.encoder_counts_per_rev",
            "the ideal sampling mode fixes it (2^24 counts, the exact position): \
             remove it, or use sampling.mode = \"digital\"",
        ));
    }
    Ok(())
}

/// erl-core's settings: they build, and so do the PI sections whichever
/// law is selected.
pub(super) fn drive_with_pi(
    source: &str,
    settings: &DriveSettings,
    pi: (
        erl_core::pi::SpeedPiSettings,
        erl_core::pi::CurrentPiSettings,
    ),
) -> Result<(), ScenarioError> {
    drive(source, settings)?;
    let mut with_pi = *settings;
    with_pi.speed_law = erl_core::SpeedLaw::Pi(pi.0);
    with_pi.current_law = erl_core::CurrentLaw::Pi(pi.1);
    self::drive(source, &with_pi)
}

/// erl-core's settings build; the error is named by the file's key.
pub(super) fn drive(source: &str, drive: &DriveSettings) -> Result<(), ScenarioError> {
    drive.try_build().map(|_| ()).map_err(|x| {
        let path = x.path.to_string();
        let key = if path == "t_s" {
            "sampling.t_s".to_string()
        } else {
            format!("controller.{path}")
        };
        err(
            source,
            key,
            format!("{} must be {}", x.value, x.requirement),
        )
    })
}

/// The events, applied to the plant exactly as the run applies them:
/// cumulatively, in time order (`order[i]` is the file index of the `i`-th
/// event in time order).
pub(super) fn events(
    source: &str,
    file: &[EventSection],
    order: &[usize],
    plant: PlantParams,
    resolved: &[Event],
) -> Result<(), ScenarioError> {
    let mut p = Plant::new(plant).map_err(|x| err(source, "plant", plant_reason(&x)))?;
    for (ev, &k) in resolved.iter().zip(order) {
        closed_loop::run::apply_event(&mut p, ev).map_err(|x| {
            let f = &file[k];
            let name = x.name();
            let sets = |m: &Option<super::schema::MachinePatch>| {
                m.as_ref().is_some_and(|m| m.get(name).is_some())
            };
            let key = match x.path.segments() {
                ["mechanics", field] => format!("events[{k}].mechanics.{field}"),
                _ if name.starts_with("dc_link") && f.u_dc.is_some() => format!("events[{k}].u_dc"),
                _ if sets(&f.machine_scale) => format!("events[{k}].machine_scale.{name}"),
                _ if sets(&f.machine) => format!("events[{k}].machine.{name}"),
                _ => format!("events[{k}]"),
            };
            err(
                source,
                key,
                format!(
                    "the plant's {} becomes {}, but must be {} (events apply cumulatively, in time order)",
                    x.path, x.value, x.requirement
                ),
            )
        })?;
    }
    Ok(())
}

/// The sensors can represent the motor and the bus: the bus sensor's full
/// scale reaches above the bus and the overvoltage threshold (a divider
/// ranged for a lower bus reads the bus saturated, and the drive would trip
/// on undervoltage, or never see an overvoltage), and each current channel's
/// full scale is at least what `controller.limits.i_sense_full_scale`
/// claims (the drive's saturation check and its trip would otherwise rest
/// on readings the ADC cannot make). Checked before anything runs, so that
/// the error names the key instead of a trip naming a symptom.
pub(super) fn sensor_ranges(
    source: &str,
    parts: &PlantParts,
    drive: &DriveSettings,
) -> Result<(), ScenarioError> {
    let e = |key: &str, reason: String| err(source, key, reason);
    let b = &parts.bus_sensor;
    let bus_fs = b.adc.v_ref / b.ratio;
    let u_dc = match parts.plant.dc_link {
        im_plant::plant::DcLink::Stiff(u) => u,
        im_plant::plant::DcLink::Capacitor { u_source, .. } => u_source,
    };
    // Above any inverter's bus (a 13.8 kV drive's is under 20 kV): the
    // value, not the sensor, is wrong.
    const U_DC_MAX: f64 = 2.0e4;
    let (bus_key, _) = match parts.plant.dc_link {
        im_plant::plant::DcLink::Stiff(_) => ("plant.dc_link.u_dc", ()),
        im_plant::plant::DcLink::Capacitor { .. } => ("plant.dc_link.u_source", ()),
    };
    if u_dc.is_nan() || u_dc > U_DC_MAX {
        return Err(e(bus_key, format!("{u_dc} V: must be at most 20 kV")));
    }
    if drive.limits.u_dc_max.is_nan() || f64::from(drive.limits.u_dc_max) > U_DC_MAX {
        return Err(e(
            "controller.limits.u_dc_max",
            format!("{} V: must be at most 20 kV", drive.limits.u_dc_max),
        ));
    }
    if bus_fs.is_nan() || bus_fs <= 1.02 * u_dc {
        return Err(e(
            "plant.bus_sensor.ratio",
            format!(
                "{}: its full scale {bus_fs:.0} V does not reach above the {u_dc:.0} V bus \
                 (the drive would read the bus saturated); range it for the bus",
                b.ratio
            ),
        ));
    }
    let u_max = f64::from(drive.limits.u_dc_max);
    if bus_fs < u_max {
        return Err(e(
            "plant.bus_sensor.ratio",
            format!(
                "{}: its full scale {bus_fs:.0} V is below controller.limits.u_dc_max = {u_max:.0} V \
                 (an overvoltage could never be seen)",
                b.ratio
            ),
        ));
    }
    let claimed = f64::from(drive.limits.i_sense_full_scale);
    for (k, c) in parts.current_sensors.iter().enumerate() {
        let bias = c.bias + c.offset;
        let gain = (c.gain * (1.0 + c.gain_error)).abs();
        let fs = bias.min(c.adc.v_ref - bias) / gain;
        if fs.is_nan() || fs < 0.99 * claimed {
            return Err(e(
                "controller.limits.i_sense_full_scale",
                format!(
                    "{claimed} A: above what current sensor {k} can read ({fs:.4} A from \
                     plant.current_sensor's gain, bias and ADC reference)"
                ),
            ));
        }
    }
    Ok(())
}
