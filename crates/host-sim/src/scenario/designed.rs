//! `[controller] gains = "designed"`: the controller's gains from
//! [`erl_core::design`] instead of the file's gain tables.
//!
//! The design's inputs: the motor is `[controller.motor]` (what the
//! controller believes; its `psi_r_ref` is replaced by the designed flux),
//! the nameplate and the duty are `[controller.design]`, and the board is
//! what the scenario already says: the bus from `[plant.dc_link]`, the period
//! and the delay from `[sampling]`, the encoder counts from
//! `controller.encoder_counts_per_rev` or `[plant.encoder]`, the sensor
//! noise from `[plant.current_sensor]`, the dead time from
//! `[plant.inverter]`, the voltage circle from `[controller.voltage_limit]`
//! and the fault limits from `[controller.limits]`. The laws stay the
//! file's (`speed_law`, `current_law`); so do the keys the design does not
//! set (load compensation, flux model, modulator, calibration).

use erl_core::adapt::{MrasSettings, RotorAdaptation};
use erl_core::design::{self, Board, Duty, Nameplate};
use erl_core::weakening::FieldWeakeningSettings;
use erl_core::{ComputationDelay, DriveSettings, VoltageLimit};
use im_plant::plant::DcLink;
use serde::Deserialize;

use super::schema::ScenarioFile;
use super::validate::PlantParts;
use super::{ScenarioError, err};

/// Where the gains come from.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum GainsKind {
    /// The file's gain tables (the default).
    #[default]
    File,
    /// [`erl_core::design`] from the motor, `[controller.design]` and the
    /// board.
    Designed,
}

/// `[controller.design]`: what the design is for, and the nameplate when
/// the file has no `[nameplate]` (the five keys, all or none; the
/// scenario's `[nameplate]` is used when they are absent).
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSection {
    /// Rated output power (W).
    pub power: Option<f32>,
    /// Rated line-to-line voltage (V RMS).
    pub voltage: Option<f32>,
    /// Rated current (A RMS).
    pub current: Option<f32>,
    /// Rated frequency (Hz).
    pub frequency: Option<f32>,
    /// Rated speed (rpm).
    pub speed: Option<f32>,
    /// The inverter's continuous current limit (A peak); default
    /// `limits.i_phase_max`/1.5.
    pub i_max: Option<f32>,
    /// Design load, fraction of rated torque (default 2/3).
    pub load: Option<f32>,
    /// Largest position move (rad; default 480° in rad).
    pub travel: Option<f32>,
}

impl DesignSection {
    /// The nameplate: the section's own five keys, or `plate` (the
    /// scenario's `[nameplate]`) when it has none. `Err` names what is
    /// missing.
    pub fn nameplate(
        &self,
        plate: Option<&super::nameplate::NameplateSection>,
    ) -> Result<Nameplate, (String, String)> {
        let own = [
            self.power,
            self.voltage,
            self.current,
            self.frequency,
            self.speed,
        ];
        match (own, plate) {
            ([Some(power), Some(voltage), Some(current), Some(frequency), Some(speed)], _) => {
                Ok(Nameplate { power, voltage, current, frequency, speed })
            }
            ([None, None, None, None, None], Some(p)) => Ok(Nameplate {
                power: p.power as f32,
                voltage: p.voltage as f32,
                current: p.current as f32,
                frequency: p.frequency as f32,
                speed: p.speed as f32,
            }),
            ([None, None, None, None, None], None) => Err((
                "controller.design".into(),
                "gains = \"designed\" needs a nameplate: a [nameplate] table, or power, voltage, current, frequency and speed here".into(),
            )),
            _ => Err((
                "controller.design".into(),
                "give all five of power, voltage, current, frequency, speed, or none (then [nameplate] is used)".into(),
            )),
        }
    }
}

/// The board the design is given: the bus of `dc_link` (a capacitor's
/// source), the period, the voltage circle and the fault limits of
/// `settings`, the encoder `counts`, the delay, the sensor's noise over its
/// gain, the inverter's `dead_time` (s), and the continuous current limit
/// `i_max` (A, peak; default `limits.i_phase_max`/1.5). `commission` builds
/// its board with the same function, so that its `drive.toml` designs the
/// same drive.
#[allow(clippy::too_many_arguments)]
pub fn board(
    dc_link: DcLink,
    sensor: &im_plant::sensors::CurrentSensorParams,
    counts: u32,
    delayed: bool,
    settings: &DriveSettings,
    dead_time: f64,
    i_max: Option<f32>,
) -> Board {
    let u_dc = match dc_link {
        DcLink::Stiff(u) => u,
        DcLink::Capacitor { u_source, .. } => u_source,
    } as f32;
    Board {
        u_dc,
        i_max: i_max.unwrap_or(settings.limits.i_phase_max / 1.5),
        t_s: settings.t_s,
        delay: if delayed {
            ComputationDelay::OnePeriod
        } else {
            ComputationDelay::None
        },
        encoder_counts_per_rev: counts,
        current_noise_rms: (sensor.noise_rms / sensor.gain) as f32,
        voltage_fraction: match settings.voltage_limit {
            VoltageLimit::DPriority { fraction } => fraction,
            VoltageLimit::Hexagon => 1.0,
        },
        dead_time: dead_time as f32,
        limits: settings.limits,
    }
}

/// The designed settings for the file, or `None` when its gains are the
/// file's. The error names the design input by its key.
pub(super) fn settings(
    source: &str,
    f: &ScenarioFile,
    parts: &PlantParts,
) -> Result<Option<DriveSettings>, ScenarioError> {
    let c = &f.controller;
    if c.gains == GainsKind::File {
        return Ok(None);
    }
    let d = c.design.unwrap_or_default();
    let nameplate = d
        .nameplate(f.nameplate.as_ref())
        .map_err(|(key, reason)| err(source, key, reason))?;
    let t_s = f.sampling.t_s as f32;
    let file = c.settings(t_s);
    let enc = parts.encoder;
    let counts = c
        .encoder_counts_per_rev
        .unwrap_or(enc.lines * if enc.quadrature { 4 } else { 1 });
    let board = board(
        parts.plant.dc_link,
        &parts.current_sensors[0],
        counts,
        f.sampling.mode.delayed(),
        &file,
        parts.inverter.dead_time,
        d.i_max,
    );
    let duty = Duty {
        load: d.load.unwrap_or(Duty::DEFAULT.load),
        travel: d.travel.unwrap_or(Duty::DEFAULT.travel),
    };
    let designed = design::design_with(&file.motor, &nameplate, &board, &duty).map_err(|e| {
        let p = e.param();
        let key = match p.path.segments().first() {
            Some(&"nameplate") | Some(&"duty") => {
                format!("controller.design.{}", p.path.name())
            }
            Some(&"motor") => format!("controller.{}", p.path),
            _ => format!("controller.design ({})", p.path),
        };
        err(source, key, e.to_string())
    })?;
    let mut out = designed.settings;
    // The file's laws and the keys the design leaves alone.
    out.speed_law = file.speed_law;
    out.current_law = file.current_law;
    out.outer_decimation = file.outer_decimation;
    out.load = file.load;
    out.flux = file.flux;
    out.svm = file.svm;
    out.reference_derivative = file.reference_derivative;
    out.calibration_samples = file.calibration_samples;
    out.magnetized_fraction = file.magnetized_fraction;
    // The file's adaptation, with the design's frequency floor for the
    // board's dead time, its gains for the rotor's time constant and its
    // current floor for the rated d-current, unless the file gives values
    // other than the defaults (erl_core::design).
    out.rotor_adaptation = match (file.rotor_adaptation, designed.settings.rotor_adaptation) {
        (RotorAdaptation::Mras(f), RotorAdaptation::Mras(d)) => {
            let default = MrasSettings::DEFAULT;
            let own_gains = f.k_i != default.k_i || f.k_p != default.k_p;
            let (k_i, k_p) = if own_gains {
                (f.k_i, f.k_p)
            } else {
                (d.k_i, d.k_p)
            };
            // The design's current floor for the motor unless the file
            // gives its own.
            let i_sq_min = if f.i_sq_min != default.i_sq_min {
                f.i_sq_min
            } else {
                d.i_sq_min
            };
            // The design's transient gate for the motor's torque-limited
            // ramp unless the file gives its own.
            let omega_s_dot_max = if f.omega_s_dot_max != default.omega_s_dot_max {
                f.omega_s_dot_max
            } else {
                d.omega_s_dot_max
            };
            RotorAdaptation::Mras(MrasSettings {
                omega_s_min: f.omega_s_min.max(d.omega_s_min),
                omega_s_dot_max,
                k_i,
                k_p,
                i_sq_min,
                // The design's transient gate on the filtered lag unless
                // the file asks for it.
                filtered_gate: f.filtered_gate || d.filtered_gate,
                ..f
            })
        }
        (f, _) => f,
    };
    // The file's weakener, with the design's crossover and rate for the
    // rotor and the current, and its reserve for the current loops'
    // switching, unless the file gives its own.
    out.field_weakening = match (file.field_weakening, designed.settings.field_weakening) {
        (
            FieldWeakeningSettings::VoltageFeedback {
                reserve,
                bandwidth,
                filter_tau,
                rate,
                i_sd_min,
            },
            FieldWeakeningSettings::VoltageFeedback {
                reserve: m,
                bandwidth: b,
                rate: r,
                ..
            },
        ) => {
            let FieldWeakeningSettings::VoltageFeedback {
                reserve: m0,
                bandwidth: b0,
                rate: r0,
                ..
            } = FieldWeakeningSettings::DEFAULT
            else {
                unreachable!("DEFAULT is the voltage feedback")
            };
            let own = bandwidth != b0 || rate != r0;
            FieldWeakeningSettings::VoltageFeedback {
                reserve: if reserve != m0 { reserve } else { m },
                bandwidth: if own { bandwidth } else { b },
                filter_tau,
                rate: if own { rate } else { r },
                i_sd_min,
            }
        }
        (f, _) => f,
    };
    if c.speed_lead.is_some() {
        out.speed_lead = file.speed_lead;
    }
    if c.speed.anti_windup.is_some() {
        out.speed.anti_windup = file.speed.anti_windup;
    }
    if c.magnetizing_boost.is_some() {
        out.magnetizing_boost = file.magnetizing_boost;
    }
    if c.current_slew.is_some() {
        out.current_slew = file.current_slew;
    }
    if c.current_disturbance.is_some() {
        out.current_disturbance = file.current_disturbance;
    }
    if c.inverter_compensation.is_some() {
        // The file's own measurement wins over the board's dead time.
        out.inverter_compensation = file.inverter_compensation;
    }
    if out.outer_decimation != 1 {
        return Err(err(
            source,
            "controller.outer_decimation",
            "gains = \"designed\" designs for the outer loop at every period: 1",
        ));
    }
    Ok(Some(out))
}
