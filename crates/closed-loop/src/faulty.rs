//! Fault injection as a board: [`FaultyBoard`] wraps any [`SimBoard`] and
//! implements the same hardware traits, adding the faults that the real
//! board model does not carry (smoltcp's `FaultInjector` wraps a device in
//! the same way): the power stage's (the overcurrent comparator, a stuck
//! gate signal) and the readings' ([`SensorFault`], a heatsink temperature).
//! Faults of the plant (an open phase, a bus step, a jammed shaft) are the
//! plant's own methods.

use erl_core::hal::{
    CurrentSample, DcBusSensor, FaultInput, InverterBoard, PhaseCurrentSensor, PositionEncoder,
    ThreePhasePwm,
};

use erl_core::Instant;
use im_plant::Rng;

use crate::board::{HostBoard, SimBoard};

/// A fault of a reading, as the drive receives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// Phase `k`'s current reading frozen at its value when the fault
    /// starts.
    CurrentStuck(usize),
    /// Phase `k`'s current reading offset by this (A).
    CurrentOffset(usize, f32),
    /// Phase `k`'s current reading NaN.
    CurrentNonFinite(usize),
    /// The current samples keep the timestamp of the first faulty one (the
    /// ADC stopped).
    StaleSample,
    /// Every current reading scaled by this (an amplifier reference drift).
    Gain(f32),
    /// The encoder lines cut: the count stops.
    EncoderCut,
    /// Spurious encoder counts each reading, uniform in ±n.
    EncoderNoise(i32),
    /// The encoder counts backwards (its A and B channels swapped).
    EncoderReversed,
}

/// What a frozen reading froze at.
#[derive(Clone, Copy, Debug, Default)]
struct Frozen {
    current: Option<f32>,
    sampled_at: Option<Instant>,
    count: Option<u32>,
}

/// A board with injectable power-stage faults.
pub struct FaultyBoard<B> {
    /// The board underneath.
    pub inner: B,
    /// The inverter's overcurrent comparator (A): the break input is active
    /// while a phase current exceeds it (or is not a number) at a sampling
    /// instant; `None`: no comparator.
    pub comparator: Option<f64>,
    /// A leg whose gate signal is stuck at a duty (0 or 1) while the
    /// outputs are enabled (a failed gate driver); `None` normally.
    pub stuck_leg: Option<(usize, f64)>,
    /// The heatsink temperature the board reads (°C), if it has a sensor.
    pub temperature: Option<f32>,
    sensor: Option<SensorFault>,
    frozen: Frozen,
    rng: Rng,
}

impl<B> FaultyBoard<B> {
    /// `inner` with no fault injected and no comparator; `seed` seeds the
    /// spurious encoder counts.
    pub fn new(inner: B, seed: u64) -> Self {
        Self {
            inner,
            comparator: None,
            stuck_leg: None,
            temperature: None,
            sensor: None,
            frozen: Frozen {
                current: None,
                sampled_at: None,
                count: None,
            },
            rng: Rng::new(seed),
        }
    }

    /// Starts a reading fault (`None`: the readings are true again).
    pub fn set_sensor_fault(&mut self, fault: Option<SensorFault>) {
        self.sensor = fault;
        self.frozen = Frozen::default();
    }

    /// The reading fault in effect.
    pub const fn sensor_fault(&self) -> Option<SensorFault> {
        self.sensor
    }
}

impl<B: SimBoard> PhaseCurrentSensor for FaultyBoard<B> {
    fn sample_currents(&mut self) -> Option<CurrentSample> {
        let mut s = self.inner.sample_currents()?;
        let i = &mut s.i_abc;
        match self.sensor {
            Some(SensorFault::CurrentStuck(k)) => {
                i[k] = *self.frozen.current.get_or_insert(i[k]);
            }
            Some(SensorFault::CurrentOffset(k, a)) => i[k] += a,
            Some(SensorFault::CurrentNonFinite(k)) => i[k] = f32::NAN,
            Some(SensorFault::StaleSample) => {
                s.t = *self.frozen.sampled_at.get_or_insert(s.t);
            }
            Some(SensorFault::Gain(g)) => {
                for x in i.iter_mut() {
                    *x *= g;
                }
            }
            _ => {}
        }
        Some(s)
    }
}

impl<B: SimBoard> DcBusSensor for FaultyBoard<B> {
    fn u_dc(&mut self) -> Option<f32> {
        self.inner.u_dc()
    }
}

impl<B: SimBoard> PositionEncoder for FaultyBoard<B> {
    fn count(&mut self) -> Option<u32> {
        let c = self.inner.count()?;
        Some(match self.sensor {
            Some(SensorFault::EncoderCut) => *self.frozen.count.get_or_insert(c),
            Some(SensorFault::EncoderNoise(n)) => {
                let noise = (self.rng.uniform() * 2.0 - 1.0) * n as f64;
                c.wrapping_add(noise as i32 as u32)
            }
            Some(SensorFault::EncoderReversed) => 0u32.wrapping_sub(c),
            _ => c,
        })
    }

    fn speed(&mut self) -> Option<f32> {
        self.inner.speed()
    }
}

impl<B: SimBoard> ThreePhasePwm for FaultyBoard<B> {
    fn set_duties(&mut self, duties: [f32; 3]) {
        self.inner.set_duties(duties);
    }

    fn enable(&mut self) {
        self.inner.enable();
    }

    fn disable(&mut self) {
        self.inner.disable();
    }
}

impl<B: SimBoard> FaultInput for FaultyBoard<B> {
    fn is_tripped(&mut self) -> bool {
        let comparator = self.comparator.is_some_and(|level| {
            self.inner
                .host()
                .plant
                .phase_currents()
                .iter()
                .any(|i| i.is_nan() || i.abs() > level)
        });
        self.inner.is_tripped() || comparator
    }
}

impl<B: SimBoard> InverterBoard for FaultyBoard<B> {
    fn load_torque(&mut self) -> Option<f32> {
        self.inner.load_torque()
    }

    fn temperature(&mut self) -> Option<f32> {
        self.temperature.or_else(|| self.inner.temperature())
    }
}

impl<B: SimBoard> SimBoard for FaultyBoard<B> {
    fn host(&self) -> &HostBoard {
        self.inner.host()
    }

    fn host_mut(&mut self) -> &mut HostBoard {
        self.inner.host_mut()
    }

    fn advance_with<F: FnOnce(&mut Option<[f64; 3]>)>(&mut self, t_s: f64, gate: F) {
        let stuck = self.stuck_leg;
        self.inner.advance_with(t_s, |active| {
            gate(active);
            if let (Some((k, d)), Some(a)) = (stuck, active.as_mut()) {
                a[k.min(2)] = d;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{Case, Sampling, Start};
    use erl_core::{ControlMode, DriveSettings};
    use im_plant::inverter::InverterParams;
    use im_plant::plant::PlantParams;
    use im_plant::sensors::{BusSensorParams, CurrentSensorParams, EncoderParams};

    fn host() -> HostBoard {
        let case: Case = Case {
            t_s: 2e-4,
            periods: 10,
            drive: DriveSettings::digital(2e-4),
            mode: ControlMode::Speed,
            start: Start::Rest,
            plant: PlantParams::PAPER,
            inverter: InverterParams::IDEAL_AVERAGED,
            current_sensors: [CurrentSensorParams::IDEAL_33A; 3],
            shunt_ringing: None,
            bus_sensor: BusSensorParams::IDEAL_1000V,
            encoder: EncoderParams::DEFAULT,
            sampling: Sampling::Ideal,
            seed: 1,
            reference: heapless::Vec::new(),
            load: heapless::Vec::new(),
            events: heapless::Vec::new(),
        };
        let plant = crate::run::initial_plant(&case).unwrap();
        crate::run::board(&case, plant).unwrap()
    }

    #[test]
    fn a_stuck_leg_overrides_only_its_own_duty_while_switching() {
        let mut b = FaultyBoard::new(host(), 1);
        b.stuck_leg = Some((1, 1.0));
        b.set_duties([0.5, 0.5, 0.5]);
        b.enable();
        let mut seen = None;
        b.advance_with(2e-4, |a| seen = *a);
        // The ideal board applies the written duties at once; the gate
        // sees them before the stuck leg overrides leg b.
        assert_eq!(seen, Some([0.5, 0.5, 0.5]));
        assert_eq!(b.host().active, Some([0.5, 1.0, 0.5]));
        // Off is off: a stuck gate signal does not switch a disabled stage.
        b.disable();
        b.advance(2e-4);
        assert_eq!(b.host().active, None);
    }

    #[test]
    fn a_reading_fault_changes_what_the_drive_reads_until_it_is_removed() {
        let mut b = FaultyBoard::new(host(), 1);
        let f = b.host().plant.machine().fluxes_of([2.0, 0.0], [0.0, 0.0]);
        b.host_mut().plant.set_fluxes(f);
        let true_a = b.sample_currents().unwrap().i_abc[0];
        assert!((true_a - 2.0).abs() < 1e-6, "{true_a}");
        b.set_sensor_fault(Some(SensorFault::CurrentStuck(0)));
        let f = b.host().plant.machine().fluxes_of([5.0, 0.0], [0.0, 0.0]);
        b.host_mut().plant.set_fluxes(f);
        // Frozen at the first faulty reading's value.
        assert!((b.sample_currents().unwrap().i_abc[0] - 5.0).abs() < 1e-6);
        let f = b.host().plant.machine().fluxes_of([1.0, 0.0], [0.0, 0.0]);
        b.host_mut().plant.set_fluxes(f);
        assert!((b.sample_currents().unwrap().i_abc[0] - 5.0).abs() < 1e-6);
        b.set_sensor_fault(Some(SensorFault::Gain(2.0)));
        let i = b.sample_currents().unwrap().i_abc;
        assert!(
            (i[0] - 2.0).abs() < 1e-6 && (i[1] + 1.0).abs() < 1e-6,
            "{i:?}"
        );
        b.set_sensor_fault(None);
        assert!((b.sample_currents().unwrap().i_abc[0] - 1.0).abs() < 1e-6);
        // The encoder: cut holds the count, the plain board's moves on.
        b.set_sensor_fault(Some(SensorFault::EncoderCut));
        let c0 = b.count().unwrap();
        b.host_mut().plant.set_fluxes(f);
        assert_eq!(b.count(), Some(c0));
        assert_eq!(b.temperature(), None);
        b.temperature = Some(90.0);
        assert_eq!(b.temperature(), Some(90.0));
    }

    #[test]
    fn the_comparator_trips_above_its_level_and_the_plain_board_never_does() {
        let mut b = FaultyBoard::new(host(), 1);
        assert!(!b.is_tripped(), "no comparator: never tripped");
        // i_sα = 10 A: 10 A on phase a, −5 A on b and c.
        let f = b.host().plant.machine().fluxes_of([10.0, 0.0], [0.0, 0.0]);
        b.host_mut().plant.set_fluxes(f);
        let i_a = b.host().plant.phase_currents()[0];
        assert!((i_a - 10.0).abs() < 1e-9, "{i_a}");
        b.comparator = Some(12.0);
        assert!(!b.is_tripped());
        b.comparator = Some(9.0);
        assert!(b.is_tripped());
        assert!(!b.inner.is_tripped());
    }
}
