//! The simulated inverter board: erl-core's hardware traits over im-plant.
//!
//! # Design
//! This is the software-in-the-loop counterpart of the firmware's board
//! support: the drive sees only the traits, exactly as on the STM32. The
//! board samples the plant at the carrier peak (the start of each PWM
//! period), converts through the sensor models with the *nominal* board
//! scaling, and holds the duties the drive writes until the next period
//! starts (the hardware's preload), so a digital drive sees one period of
//! computation delay. In the ideal setting the duties apply at once and the
//! measurements are exact.

use erl_core::Instant;
use erl_core::hal::{
    CurrentSample, DcBusSensor, FaultInput, InverterBoard, PhaseCurrentSensor, PositionEncoder,
    ThreePhasePwm,
};
use im_plant::Rng;
use im_plant::inverter::Inverter;
use im_plant::plant::Plant;
use im_plant::sensors::{BusSensorParams, CurrentSensorParams, EncoderParams};

/// How measurements are taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensing {
    /// Through the ADC and encoder models.
    Sampled,
    /// Exact plant values: currents, speed, position at 2²⁴ counts/rev.
    Exact,
}

/// The board around a plant.
pub struct HostBoard {
    /// The plant.
    pub plant: Plant,
    /// The inverter model.
    pub inverter: Inverter,
    /// Current channels a, b, c.
    pub current_sensors: [CurrentSensorParams; 3],
    /// Bus channel.
    pub bus_sensor: BusSensorParams,
    /// Encoder.
    pub encoder: EncoderParams,
    /// Measurement mode.
    pub sensing: Sensing,
    /// Duties applied in the present period (`None`: switches off).
    pub active: Option<[f64; 3]>,
    /// Duties written by the drive, applied at the next period start.
    pub pending: Option<[f64; 3]>,
    /// Whether the drive enabled the outputs.
    pub enabled: bool,
    /// One period of delay (digital) or none (ideal).
    pub delayed: bool,
    /// The time of this period's sample.
    pub now: Instant,
    /// The random source of the sensor noise.
    pub rng: Rng,
}

/// A board the closed loop can run: the hardware traits, the simulated
/// board underneath, and the plant's advance over one period.
pub trait SimBoard: InverterBoard {
    /// The simulated board underneath (the plant, the time, the outputs).
    fn host(&self) -> &HostBoard;

    /// The same, mutable.
    fn host_mut(&mut self) -> &mut HostBoard;

    /// Runs the plant over one period of `t_s` seconds; `gate` may change
    /// the duties that reach the legs in this period (`None`: switches off).
    fn advance_with<F: FnOnce(&mut Option<[f64; 3]>)>(&mut self, t_s: f64, gate: F);

    /// Runs the plant over one period with the duties as written.
    fn advance(&mut self, t_s: f64) {
        self.advance_with(t_s, |_| {});
    }
}

/// Counts per revolution of the exact position in the ideal setting (2²⁴).
pub const EXACT_COUNTS_PER_REV: u32 = 1 << 24;

/// How the drive samples the plant: the one switch between the paper's
/// continuous setting and a real digital drive. The board implements it
/// ([`Sampling::sensing`], [`Sampling::delayed`]), and the drive settings
/// it implies are set here ([`Sampling::configure`]), so the two cannot
/// disagree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Sampling {
    /// The paper's continuous setting emulated: the controller at the plant
    /// step, no delay, exact currents, speed and position.
    Ideal,
    /// A real digital drive: control at the PWM rate, sampled currents
    /// through the ADC model, encoder counts, one-period delay.
    Digital,
}

impl Sampling {
    /// The drive settings this mode fixes, as (key, what it is set to):
    /// a scenario may not set them itself.
    pub const IDEAL_OVERRIDES: [(&'static str, &'static str); 2] = [
        ("encoder_counts_per_rev", "2^24, the exact position"),
        ("speed_source", "the exact speed"),
    ];

    /// How the board measures in this mode.
    pub const fn sensing(self) -> Sensing {
        match self {
            Self::Ideal => Sensing::Exact,
            Self::Digital => Sensing::Sampled,
        }
    }

    /// Whether the duties apply one period after they are written.
    pub const fn delayed(self) -> bool {
        matches!(self, Self::Digital)
    }

    /// Sets what this mode implies in the drive's settings: the computation
    /// delay, and in the ideal setting the exact speed and the 2²⁴-count
    /// position the board delivers.
    pub fn configure(self, d: &mut erl_core::DriveSettings) {
        match self {
            Self::Ideal => {
                d.delay = erl_core::ComputationDelay::None;
                d.speed_source = erl_core::SpeedSource::Sensor;
                d.encoder_counts_per_rev = EXACT_COUNTS_PER_REV;
            }
            Self::Digital => {
                d.delay = erl_core::ComputationDelay::OnePeriod;
                d.speed_source = erl_core::SpeedSource::Observer;
            }
        }
    }
}

impl SimBoard for HostBoard {
    fn host(&self) -> &HostBoard {
        self
    }

    fn host_mut(&mut self) -> &mut HostBoard {
        self
    }

    /// Runs the plant over one period of `t_s` seconds with the duties that
    /// apply now, then moves the pending duties in (digital) — or applies the
    /// latest duties at once (ideal).
    #[inline]
    fn advance_with<F: FnOnce(&mut Option<[f64; 3]>)>(&mut self, t_s: f64, gate: F) {
        if !self.delayed {
            self.active = if self.enabled { self.pending } else { None };
        }
        gate(&mut self.active);
        self.inverter.run_period(&mut self.plant, self.active, t_s);
        if self.delayed {
            self.active = if self.enabled { self.pending } else { None };
        }
    }
}

impl PhaseCurrentSensor for HostBoard {
    fn sample_currents(&mut self) -> Option<CurrentSample> {
        let i = self.plant.phase_currents();
        let i_abc = match self.sensing {
            Sensing::Exact => [i[0] as f32, i[1] as f32, i[2] as f32],
            Sensing::Sampled => {
                let mut out = [0.0f32; 3];
                for (k, o) in out.iter_mut().enumerate() {
                    let s = &self.current_sensors[k];
                    *o = s.nominal_amps(s.sample(i[k], &mut self.rng)) as f32;
                }
                out
            }
        };
        Some(CurrentSample { i_abc, t: self.now })
    }
}

impl DcBusSensor for HostBoard {
    fn u_dc(&mut self) -> Option<f32> {
        let u = self.plant.u_dc();
        Some(match self.sensing {
            Sensing::Exact => u as f32,
            Sensing::Sampled => {
                self.bus_sensor
                    .nominal_volts(self.bus_sensor.sample(u, &mut self.rng)) as f32
            }
        })
    }
}

impl PositionEncoder for HostBoard {
    fn count(&mut self) -> Option<u32> {
        let th = self.plant.position();
        Some(match self.sensing {
            Sensing::Exact => {
                let c = libm::floor(th / core::f64::consts::TAU * EXACT_COUNTS_PER_REV as f64);
                c as i64 as u32
            }
            Sensing::Sampled => self.encoder.count(th),
        })
    }

    fn speed(&mut self) -> Option<f32> {
        Some(self.plant.speed() as f32)
    }
}

impl ThreePhasePwm for HostBoard {
    fn set_duties(&mut self, duties: [f32; 3]) {
        self.pending = Some([duties[0] as f64, duties[1] as f64, duties[2] as f64]);
    }

    fn enable(&mut self) {
        self.enabled = true;
    }

    fn disable(&mut self) {
        // The safe state acts at once (the break input, MOE cleared).
        self.enabled = false;
        self.pending = None;
        self.active = None;
    }
}

/// No overcurrent comparator is modelled on the plain board
/// ([`crate::faulty::FaultyBoard`] adds one).
impl FaultInput for HostBoard {
    fn is_tripped(&mut self) -> bool {
        false
    }
}

impl InverterBoard for HostBoard {
    fn load_torque(&mut self) -> Option<f32> {
        Some(self.plant.load_torque() as f32)
    }
}
