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
//! measurements are exact. With a [`ShuntRinging`] model a sampled phase
//! whose low side conducted less than the board's T_noise + T_rise before
//! the sample (in the period that ends at it) reads the ringing's error.

use erl_core::Instant;
use erl_core::hal::{
    CurrentSample, DcBusSensor, FaultInput, InverterBoard, PhaseCurrentSensor, PositionEncoder,
    ThreePhasePwm,
};
use im_plant::Rng;
use im_plant::inverter::Inverter;
use im_plant::plant::Plant;
use im_plant::sensors::{BusSensorParams, CurrentSensorParams, EdgeRinging, EncoderParams};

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
    /// The shunts' ringing after a low-side turn-on, if modelled.
    pub ringing: Option<ShuntRinging>,
    /// Duties that reached the legs in the period that ended at this
    /// sample (`None`: switches off): the low-side turn-on edge before the
    /// sample is in that period.
    pub last_period: Option<[f64; 3]>,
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

/// Ringing of the low-side shunt readings, at the board's sampling point
/// (the counter peak of centre-aligned PWM).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShuntRinging {
    /// The error after the low side turns on.
    pub ringing: EdgeRinging,
    /// The PWM period (s).
    pub t_s: f64,
    /// The inverter's dead time (s): the low side turns on this long after
    /// the high side turned off.
    pub dead_time: f64,
}

impl ShuntRinging {
    /// The reading error (A) of a leg that ran with duty `d` over the period
    /// ending at the sample: its low side has conducted (1 − d)·T/2 − t_dead.
    pub fn error(&self, d: f64) -> f64 {
        self.ringing
            .error(EdgeRinging::since_low_side_on(d, self.t_s, self.dead_time))
    }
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
        self.last_period = self.active;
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
                let ringing = match (self.ringing, self.last_period) {
                    (Some(r), Some(d)) => Some((r, d)),
                    _ => None,
                };
                for (k, o) in out.iter_mut().enumerate() {
                    let s = &self.current_sensors[k];
                    let code = match ringing {
                        Some((r, d)) => s.sample(i[k] + r.error(d[k]), &mut self.rng),
                        None => s.sample(i[k], &mut self.rng),
                    };
                    *o = s.nominal_amps(code) as f32;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{Case, Start};
    use erl_core::{ControlMode, DriveSettings};
    use im_plant::inverter::InverterParams;
    use im_plant::plant::PlantParams;

    /// A board at rest (zero currents) whose shunts ring 3 A over 3.5 µs
    /// after the low side turns on, 1 µs dead time, 5 kHz.
    fn board(sampling: Sampling, ringing: bool) -> HostBoard {
        let case: Case = Case {
            t_s: 2e-4,
            periods: 10,
            drive: DriveSettings::digital(2e-4),
            mode: ControlMode::Speed,
            start: Start::Rest,
            plant: PlantParams::PAPER,
            inverter: InverterParams {
                dead_time: 1e-6,
                ..InverterParams::IDEAL_AVERAGED
            },
            current_sensors: [CurrentSensorParams::IDEAL_33A; 3],
            shunt_ringing: ringing.then_some(EdgeRinging {
                amplitude: 3.0,
                settle: 3.5e-6,
            }),
            bus_sensor: BusSensorParams::IDEAL_1000V,
            encoder: EncoderParams::DEFAULT,
            sampling,
            seed: 1,
            reference: heapless::Vec::new(),
            load: heapless::Vec::new(),
            events: heapless::Vec::new(),
        };
        let plant = crate::run::initial_plant(&case).unwrap();
        crate::run::board(&case, plant).unwrap()
    }

    #[test]
    fn a_reading_rings_when_its_low_side_conducted_less_than_the_settling_time() {
        let mut b = board(Sampling::Digital, true);
        assert_eq!(b.last_period, None, "at rest the switches are off");
        // Off in the last period: clean.
        let i = b.sample_currents().unwrap().i_abc;
        assert!(i.iter().all(|x| x.abs() < 0.01), "{i:?}");
        // d = 0.99: (1 − 0.99)·100 µs − 1 µs = 0, at the edge: 3 A. d = 0.97:
        // 2 µs into the 3.5 µs: 3·(1 − 2/3.5) = 1.29 A. d = 0.955: 3.5 µs,
        // clean.
        b.last_period = Some([0.99, 0.97, 0.955]);
        let i = b.sample_currents().unwrap().i_abc;
        let want = [3.0, 3.0 * (1.0 - 2.0 / 3.5), 0.0];
        for k in 0..3 {
            assert!((i[k] as f64 - want[k]).abs() < 0.01, "{i:?}");
        }
        // The period that just ran is what the next sample sees: the duties
        // written apply one period later.
        b.enable();
        b.set_duties([0.5, 0.5, 0.5]);
        b.advance(2e-4);
        assert_eq!(b.last_period, None);
        b.advance(2e-4);
        assert_eq!(b.last_period, Some([0.5, 0.5, 0.5]));
        // Without the model, or with exact sensing, nothing rings.
        for mut b in [
            board(Sampling::Digital, false),
            board(Sampling::Ideal, true),
        ] {
            b.last_period = Some([0.99, 0.97, 0.955]);
            let i = b.sample_currents().unwrap().i_abc;
            assert!(i.iter().all(|x| x.abs() < 0.01), "{i:?}");
        }
    }
}
