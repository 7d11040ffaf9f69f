//! erl-core's hardware traits over the STM32G474's registers.
//!
//! The current-loop interrupt fills [`Samples`] from the ADCs' injected data
//! registers, then `control_period` reads them through this board; the PWM
//! methods write TIM1 directly. Nothing here allocates, blocks or logs.

use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use embassy_stm32::pac;
use erl_core::Instant;
use erl_core::hal::{
    CurrentSample, DcBusSensor, FaultInput, InverterBoard, PhaseCurrentSensor, PositionEncoder,
    ThreePhasePwm,
};

use super::Tim1Regs;
use crate::bridge::{Bootstrap, Bridge};
use crate::profile::BoardProfile;

/// Set by the break interrupt: the hardware overcurrent tripped.
pub static BREAK_SEEN: AtomicBool = AtomicBool::new(false);
/// The latest heatsink temperature (°C, `f32` bits; NaN: none), converted by
/// the supervisor from [`TEMP_CODE`] outside the interrupt.
pub static TEMPERATURE: AtomicU32 = AtomicU32::new(0x7fc0_0000);
/// The latest raw temperature code, for the supervisor; [`NO_SAMPLE`] until
/// the first conversion.
pub static TEMP_CODE: AtomicU32 = AtomicU32::new(NO_SAMPLE);
/// The latest raw bus-voltage code, for the supervisor's inrush control;
/// [`NO_SAMPLE`] until the first conversion.
pub static BUS_CODE: AtomicU32 = AtomicU32::new(NO_SAMPLE);
/// [`TEMP_CODE`] before the first conversion.
pub const NO_SAMPLE: u32 = u32::MAX;

/// The raw results of one injected sequence.
#[derive(Clone, Copy, Debug, Default)]
pub struct Samples {
    /// The sequence completed (JEOS was set).
    pub ok: bool,
    /// Phase a, b, c codes.
    pub i_abc: [u16; 3],
    /// Bus-voltage code.
    pub u_dc: u16,
}

/// The inverter board.
pub struct G474Board {
    profile: &'static BoardProfile,
    /// This period's samples.
    pub samples: Samples,
    /// This period's time.
    pub now: Instant,
    arr: f32,
    /// The compare values of the drive's last duties.
    ccr: [u16; 3],
    /// The bootstrap pre-charge before each switching run.
    boot: Bootstrap,
    /// What the bridge did in the last period.
    last: Bridge,
}

impl G474Board {
    /// The board for `profile`, with TIM1's auto-reload value `arr`.
    pub fn new(profile: &'static BoardProfile, arr: u16) -> Self {
        Self {
            profile,
            samples: Samples::default(),
            now: Instant::ZERO,
            arr: arr as f32,
            ccr: [arr / 2; 3],
            boot: Bootstrap::new(profile.bootstrap_charge_periods()),
            last: Bridge::Off,
        }
    }

    /// The bridge held this period's duties for its bootstrap charge: the
    /// caller restarts the drive's start (`Drive::restart_start`).
    #[inline(always)]
    pub fn held(&self) -> bool {
        self.last == Bridge::Held
    }

    /// Reads and acknowledges the injected results of ADC1 (a, c, bus) and
    /// ADC2 (b, temperature). `ok` is false unless both sequences have ended
    /// (ADC2's, the shorter, ends first when the timing is right); both
    /// flags are cleared either way, so that a missing ADC2 result is
    /// reported by the drive as a missing measurement, not as a re-entered
    /// interrupt and a missed deadline.
    #[inline(always)]
    pub fn read_adcs(&mut self) {
        let adc1 = pac::ADC1;
        let adc2 = pac::ADC2;
        let ok = adc1.isr().read().jeos() && adc2.isr().read().jeos();
        // Write-1-to-clear JEOS only (a modify would clear other flags).
        adc1.isr().write(|w| w.set_jeos(true));
        adc2.isr().write(|w| w.set_jeos(true));
        if ok {
            let a = adc1.jdr(0).read().jdata();
            let c = adc1.jdr(1).read().jdata();
            let u = adc1.jdr(2).read().jdata();
            let b = adc2.jdr(0).read().jdata();
            let t = adc2.jdr(1).read().jdata();
            self.samples = Samples {
                ok,
                i_abc: [a, b, c],
                u_dc: u,
            };
            TEMP_CODE.store(t as u32, Ordering::Relaxed);
            BUS_CODE.store(u as u32, Ordering::Relaxed);
        } else {
            self.samples.ok = false;
        }
    }

    /// True if a new injected sequence ended while this period's work ran:
    /// the loop missed its deadline.
    #[inline(always)]
    pub fn overrun(&self) -> bool {
        pac::ADC1.isr().read().jeos()
    }
}

impl PhaseCurrentSensor for G474Board {
    #[inline(always)]
    fn sample_currents(&mut self) -> Option<CurrentSample> {
        if !self.samples.ok {
            return None;
        }
        let p = self.profile;
        let [a, b, c] = self.samples.i_abc;
        Some(CurrentSample {
            i_abc: [p.current(a), p.current(b), p.current(c)],
            t: self.now,
        })
    }
}

impl DcBusSensor for G474Board {
    #[inline(always)]
    fn u_dc(&mut self) -> Option<f32> {
        self.samples
            .ok
            .then(|| self.profile.bus_voltage(self.samples.u_dc))
    }
}

impl PositionEncoder for G474Board {
    #[inline(always)]
    fn count(&mut self) -> Option<u32> {
        // TIM2 is a 32-bit counter in encoder mode with ARR = 2³² − 1.
        Some(pac::TIM2.cnt().read())
    }
}

impl ThreePhasePwm for G474Board {
    #[inline(always)]
    fn set_duties(&mut self, duties: [f32; 3]) {
        for (c, d) in self.ccr.iter_mut().zip(duties.iter()) {
            // Duties are in [0, 1] from the modulator; `as` saturates anyway.
            *c = (d * self.arr) as u16;
        }
    }

    /// The duties go out through the bootstrap sequencer: from off, every
    /// low side on first (`crate::bridge::Bootstrap`), MOE set just after
    /// an update event with the zero compare values loaded.
    #[inline(always)]
    fn enable(&mut self) {
        self.last = self.boot.period(&mut Tim1Regs, Some(self.ccr));
    }

    /// MOE = 0 with OSSI = 1: every output at its idle level (the
    /// profile's), all six switches off; zero compare values preloaded, the
    /// values the next start's charge begins with, so that it never applies
    /// the duties from before this stop.
    #[inline(always)]
    fn disable(&mut self) {
        self.last = self.boot.period(&mut Tim1Regs, None);
    }
}

impl FaultInput for G474Board {
    #[inline(always)]
    fn is_tripped(&mut self) -> bool {
        // The break interrupt has fired (it then disables itself: BIF cannot
        // be cleared while the break input is active, and it would re-enter
        // without end). Then the break's own filtered state: clearing BIF is
        // ignored while the input is active, so BIF still set after a clear
        // means the inverter still signals overcurrent. Once it has
        // released, the interrupt is armed again.
        let seen = BREAK_SEEN.swap(false, Ordering::Relaxed);
        let tim = pac::TIM1;
        // BIF set is a trip this period even if the interrupt did not run
        // (it was disarmed) and the input has released since.
        // Break 1 (PA6) and break 2 (PA11) alike.
        let sr = tim.sr().read();
        let latched = sr.bif(0) || sr.bif(1);
        let active = if latched {
            tim.sr().write(|w| {
                w.0 = !0;
                w.set_bif(0, false);
                w.set_bif(1, false);
            });
            let sr = tim.sr().read();
            sr.bif(0) || sr.bif(1)
        } else {
            false
        };
        if !active && !tim.dier().read().bie() {
            tim.dier().modify(|w| w.set_bie(true));
        }
        seen || latched
    }
}

impl InverterBoard for G474Board {
    /// NaN bits in [`TEMPERATURE`] mean no reading (no sensor, or none
    /// converted yet); a failed sensor is stored as +∞ by the supervisor, so
    /// that the drive trips `OverTemperature` instead of running unprotected.
    #[inline(always)]
    fn temperature(&mut self) -> Option<f32> {
        let t = f32::from_bits(TEMPERATURE.load(Ordering::Relaxed));
        (!t.is_nan()).then_some(t)
    }
}
