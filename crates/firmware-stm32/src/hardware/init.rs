//! Peripheral set-up, in one place, before any interrupt is enabled.
//!
//! Order: the safe state first (TIM1 with MOE = 0, all outputs at their
//! inactive idle level, the break input armed), then the ADCs, the encoder,
//! the UART, the LED. The watchdog is started last, by the caller.

use embassy_stm32::adc::{Adc, AdcChannel, AdcConfig, Exten, InjectedAdc, SampleTime};
use embassy_stm32::gpio::{AfType, Flex, Level, Output, OutputType, Pull, Speed};
use embassy_stm32::interrupt::{self, InterruptExt, Priority};
use embassy_stm32::peripherals::{ADC1, ADC2, IWDG, LPUART1, TIM1, TIM2};
use embassy_stm32::time::Hertz;
use embassy_stm32::timer::complementary_pwm::{
    BreakInputPolarity, ComplementaryPwm, ComplementaryPwmPin, Mms2, Ossi, Ossr,
};
use embassy_stm32::timer::low_level::{CountingMode, FilterValue};
use embassy_stm32::timer::qei::{Qei, QeiMode};
use embassy_stm32::timer::simple_pwm::PwmPin;
use embassy_stm32::timer::{BkIn1, BkIn2, BreakInputPin, Channel};
use embassy_stm32::usart::{self, BufferedUart};
use embassy_stm32::{Peri, Peripherals, bind_interrupts, pac, triggers};

use super::clock::SYSCLK_HZ;
use super::pins::{ADC1_RANKS, ADC2_RANKS};
use crate::profile::{BoardProfile, HeldPin, PinLevel};

bind_interrupts!(
    /// The UART's interrupt, serviced by embassy's buffered driver.
    pub struct Irqs {
        LPUART1 => usart::BufferedInterruptHandler<LPUART1>;
    }
);

/// The clock tree: 24 MHz HSE → PLL 340 MHz → 170 MHz system clock, boost
/// mode; the ADC and LPUART1 kernel clocks from SYSCLK.
///
/// The switch to 170 MHz follows RM0440's boost sequence and ST's HAL
/// (`HAL_RCC_ClockConfig`: "Intermediate step with HCLK prescaler 2
/// necessary before to go over 80Mhz"): embassy switches SYSCLK with the
/// AHB prescaler this config gives, /2 (HCLK 85 MHz, wait states for
/// 85 MHz), and [`finish_clock_switch`] then sets the wait states for
/// 170 MHz, waits over 1 µs and sets AHB /1. embassy records the bus clocks
/// at 85 MHz; nothing in the image uses them: TIM1's period and dead time
/// are written in ticks of 170 MHz, the ADCs and LPUART1 run from SYSCLK
/// (which both views agree on), SysTick and the DWT are given 170 MHz.
/// A later driver that computes from embassy's bus clocks (a timer's
/// `set_frequency`, a PCLK-clocked UART or SPI, an embassy time driver)
/// would run twice too fast: embassy offers no way to correct them.
pub fn config() -> embassy_stm32::Config {
    use embassy_stm32::rcc::*;
    let mut c = embassy_stm32::Config::default();
    c.rcc.hse = Some(Hse {
        freq: Hertz::mhz(24),
        mode: HseMode::Oscillator,
    });
    c.rcc.pll = Some(Pll {
        source: PllSource::HSE,
        prediv: PllPreDiv::DIV6,
        mul: PllMul::MUL85,
        divp: None,
        divq: None,
        divr: Some(PllRDiv::DIV2),
    });
    c.rcc.sys = Sysclk::PLL1_R;
    c.rcc.ahb_pre = AHBPrescaler::DIV2;
    c.rcc.apb1_pre = APBPrescaler::DIV1;
    c.rcc.apb2_pre = APBPrescaler::DIV1;
    c.rcc.boost = true;
    c.rcc.mux.adc12sel = mux::Adcsel::SYS;
    c.rcc.mux.lpuart1sel = mux::Uartsel::SYS;
    c.bdma_interrupt_priority = Priority::P14;
    c
}

/// The second half of the boost switch ([`config`]): flash wait states for
/// 170 MHz (RM0440, 4 WS in range 1 boost above 136 MHz), then, at least
/// 1 µs after the switch to the PLL, the AHB prescaler to /1. Then the
/// clock security system: an HSE failure switches SYSCLK to HSI, raises the
/// NMI (`CSSF`) and breaks TIM1 (ST's demo enables it too:
/// `HAL_RCC_EnableCSS()` in its `SystemClock_Config`).
pub fn finish_clock_switch() {
    use pac::flash::vals::Latency;
    use pac::rcc::vals::Hpre;
    pac::FLASH.acr().modify(|w| w.set_latency(Latency::WS4));
    while pac::FLASH.acr().read().latency() != Latency::WS4 {}
    // 1 µs is 85 cycles at 85 MHz: 200 is well over it.
    cortex_m::asm::delay(200);
    pac::RCC.cfgr().modify(|w| w.set_hpre(Hpre::DIV1));
    while pac::RCC.cfgr().read().hpre() != Hpre::DIV1 {}
    pac::RCC.cr().modify(|w| w.set_csson(true));
}

/// The drivers that must stay alive (dropping one stops its peripheral).
pub struct Hardware {
    /// TIM1.
    pub pwm: ComplementaryPwm<'static, TIM1>,
    /// ADC1's injected group: a, c, bus.
    pub adc1: InjectedAdc<'static, ADC1, ADC1_RANKS>,
    /// ADC2's injected group: b, temperature.
    pub adc2: InjectedAdc<'static, ADC2, ADC2_RANKS>,
    /// TIM2 in encoder mode.
    pub encoder: Qei<'static, TIM2>,
    /// The break-input pins (TIM1_BKIN on PA6, TIM1_BKIN2 on PA11), held in
    /// their alternate function.
    pub break_pins: [Flex<'static>; 2],
    /// PB12–PB15, never driven (a previous routing drove PB13–PB15; ST's
    /// Nucleo-64 shields put a break line on PB14): as the profile's
    /// [`GateLevels::held`](crate::profile::GateLevels) says.
    pub held: [Flex<'static>; 4],
    /// TIM1's auto-reload value.
    pub arr: u16,
}

/// What [`setup`] returns: the drivers to keep, and the parts that go to
/// their own tasks.
pub struct Setup {
    /// Drivers kept alive.
    pub hw: Hardware,
    /// The console UART.
    pub uart: BufferedUart<'static>,
    /// LD2.
    pub led: Output<'static>,
    /// The independent watchdog, not started.
    pub iwdg: Peri<'static, IWDG>,
    /// The inrush-limiter output (PC10) at its limiting level, or an input
    /// without pull if the profile has no limiter in use.
    pub icl: Flex<'static>,
    /// The flash controller, for the settings store.
    pub flash: Peri<'static, embassy_stm32::peripherals::FLASH>,
}

/// Waits for TIM1's next update event (busy, with a bound far above one
/// period at the slowest carrier) and returns the counting direction just
/// after it: down after an overflow (the peak), up after an underflow.
fn next_update() -> Option<pac::timer::vals::Dir> {
    let tim = pac::TIM1;
    // UIF is rc_w0: write 0 to it only.
    tim.sr().write(|w| {
        w.0 = !0;
        w.set_uif(false);
    });
    // Each poll is a few cycles: 10⁷ polls are well over 10 ms.
    for _ in 0..10_000_000u32 {
        if tim.sr().read().uif() {
            return Some(tim.cr1().read().dir());
        }
    }
    None
}

/// Makes TIM1's once-per-period update event fall on the counter peak and
/// checks it twice; false if it cannot (the caller stops).
///
/// With RCR = N the update comes every N + 1 counter extremes counted from
/// the extreme at which RCR was loaded (at an update event). If it falls on
/// the valley: run with RCR = 0 (an update at every extreme), and write
/// RCR = 1 just after a valley update, so that it loads at the next update,
/// a peak. Runs before interrupts are enabled, well within half a period of
/// each update.
fn phase_updates_to_the_peak() -> bool {
    use pac::timer::vals::Dir;
    let tim = pac::TIM1;
    if next_update() == Some(Dir::UP) {
        // A valley update: RCR = 0 loads at the next one (a valley too).
        tim.rcr().write(|w| w.set_rep(0));
        if next_update() != Some(Dir::UP) {
            return false;
        }
        // Now one update per extreme; the next is the peak, and RCR = 1
        // loads there.
        tim.rcr().write(|w| w.set_rep(1));
        if next_update() != Some(Dir::DOWN) {
            return false;
        }
    }
    next_update() == Some(Dir::DOWN) && next_update() == Some(Dir::DOWN)
}

/// Sets the peripherals up for `profile`. The inverter stays off.
pub fn setup(
    p: Peripherals,
    profile: &BoardProfile,
    tx: &'static mut [u8],
    rx: &'static mut [u8],
) -> Setup {
    // --- TIM1: centre-aligned, complementary, dead time, break. ---------
    let mut pwm = ComplementaryPwm::new(
        p.TIM1,
        Some(PwmPin::new(p.PA8, OutputType::PushPull)),
        Some(ComplementaryPwmPin::new(p.PA7, OutputType::PushPull)),
        Some(PwmPin::new(p.PA9, OutputType::PushPull)),
        Some(ComplementaryPwmPin::new(p.PB0, OutputType::PushPull)),
        Some(PwmPin::new(p.PA10, OutputType::PushPull)),
        Some(ComplementaryPwmPin::new(p.PB1, OutputType::PushPull)),
        None,
        None,
        Hertz::hz(profile.pwm_hz),
        CountingMode::CenterAlignedBothInterrupts,
    );
    // `new` sets MOE: clear it before anything else.
    pwm.set_master_output_enable(false);
    let tim = pac::TIM1;
    // Idle (MOE = 0) and off-state levels: every switch off, driven. The
    // idle levels are pin levels (RM0440, OCx = OISx with MOE = 0, OSSI = 1),
    // so an active-low low-side input idles high; its polarity bit makes the
    // running output match.
    pwm.set_off_state_selection_idle(Ossi::IDLE_LEVEL);
    pwm.set_off_state_selection_run(Ossr::IDLE_LEVEL);
    let levels = profile.gate_levels();
    tim.cr2().modify(|w| {
        for i in 0..3 {
            w.set_ois(i, levels.high_off == PinLevel::High);
            w.set_oisn(i, levels.low_off == PinLevel::High);
        }
    });
    tim.ccer().modify(|w| {
        for i in 0..3 {
            w.set_ccp(i, false);
            w.set_ccnp(i, profile.low_side_active_low);
        }
    });
    // Dead time in timer ticks (1/170 MHz).
    let ticks = (profile.dead_time_ns as u64 * SYSCLK_HZ as u64 / 1_000_000_000) as u16;
    pwm.set_dead_time(ticks);
    // Exact period: ARR = f_tim/(2 f_pwm) in centre-aligned mode.
    let arr = profile.arr();
    tim.cr1().modify(|w| w.set_cen(false));
    tim.arr().write(|w| w.set_arr(arr));
    for ch in 0..3 {
        tim.ccr(ch).write(|w| w.set_ccr(arr / 2));
    }
    // CH4: PWM mode 2 with CCR4 just below ARR: OC4REF rises just before
    // the counter peak, where the low-side shunts conduct; TRGO2 = OC4REF
    // starts the ADCs' injected sequences.
    tim.ccmr_output(1)
        .modify(|w| w.set_ocm(1, pac::timer::vals::Ocm::PWM_MODE2));
    tim.ccr(3).write(|w| w.set_ccr(arr - 8));
    pwm.set_mms2(Mms2::COMPARE_OC4);
    // One update event per period (RCR = 1), which must fall on the overflow
    // (the counter peak) so that the preloaded compare values computed from
    // a peak's samples apply from the next peak: one period of delay, as the
    // drive assumes. Which extreme RCR = 1 picks depends on the phase at
    // which it was loaded; `phase_updates_to_the_peak` checks and fixes it
    // once the counter runs.
    pwm.set_repetition_counter(1);
    tim.cnt().write(|w| w.set_cnt(0));
    tim.egr().write(|w| w.set_ug(true));
    // The break inputs: PA6 as TIM1_BKIN (AF6) and PA11 as TIM1_BKIN2
    // (AF12), both active low with pull-ups and filtered. Which of them the
    // adapter routes MC connector pin 1 to is not confirmed; a low on
    // either clears MOE.
    let af1 = BreakInputPin::<TIM1, BkIn1>::af_num(&*p.PA6);
    let mut bkin = Flex::new(p.PA6);
    bkin.set_as_af_unchecked(af1, AfType::input(Pull::Up));
    let af2 = BreakInputPin::<TIM1, BkIn2>::af_num(&*p.PA11);
    let mut bkin2 = Flex::new(p.PA11);
    bkin2.set_as_af_unchecked(af2, AfType::input(Pull::Up));
    pwm.set_break_input_pin_enable(true);
    // AF2.BK2INE: its reset value is not confirmed for the G4; ST's demo
    // enables it (`HAL_TIMEx_ConfigBreakInput(…, TIM_BREAKINPUT_BRK2, …)`).
    pwm.set_break2_input_pin_enable(true);
    pwm.set_break_polarity(BreakInputPolarity::ACTIVE_LOW);
    pwm.set_break_filter(FilterValue::FDTS_DIV8_N8);
    pwm.set_break2_polarity(BreakInputPolarity::ACTIVE_LOW);
    pwm.set_break2_filter(FilterValue::FDTS_DIV8_N8);
    pwm.set_break2_enable(true);
    pwm.set_automatic_output_enable(false);
    pwm.set_break_enable(true);
    // Clear pending break flags (rc_w0: write 0 to BIF and B2IF only),
    // enable the break interrupt (both flags raise it).
    tim.sr().write(|w| {
        w.0 = !0;
        w.set_bif(0, false);
        w.set_bif(1, false);
    });
    tim.dier().modify(|w| w.set_bie(true));
    // The core's LOCKUP (a fault inside HardFault or NMI) breaks TIM1 in
    // hardware (RM0440, SYSCFG_CFGR2.CLL: "connects the lockup output of
    // the Cortex-M4 to the break input of TIM1/8/15/16/17/20"); set once,
    // cleared only by a reset.
    pac::SYSCFG.cfgr2().modify(|w| w.set_cll(true));
    pwm.enable(Channel::Ch1);
    pwm.enable(Channel::Ch2);
    pwm.enable(Channel::Ch3);
    tim.cr1().modify(|w| w.set_cen(true));
    if !phase_updates_to_the_peak() {
        super::fatal();
    }
    // TIM1's LOCK is not used. ST's demo sets `TIM_LOCKLEVEL_1`, but the LOCK
    // bits can be written only once after reset, and any write of BDTR
    // freezes them (RM0440, TIMx_BDTR): `ComplementaryPwm::new` writes BDTR
    // first (it sets MOE), so a LOCK written here would be ignored.
    // Writing BDTR once with LOCK would mean configuring TIM1 without
    // embassy's PWM driver.

    // --- ADCs: injected sequences on TIM1_TRGO2, rising edge. -----------
    // Sampling times at 42.5 MHz, at least ST's demo's (6.5 cycles at
    // 17 MHz, 382 ns, for the currents; 24.5 cycles at 17 MHz, 1.44 µs, for
    // the bus and the heatsink): 24.5 cycles (576 ns) and 92.5 cycles
    // (2.18 µs), the next settings up. ADC1's sequence then ends 179 cycles
    // (4.2 µs) after the trigger, ADC2's (b, temperature: 142 cycles) before
    // it; phase C's sample ends 1.45 µs after the trigger, inside the
    // low-side window's 5 µs half (`min_low_side_window_ns`).
    let adc1 = Adc::new(p.ADC1, AdcConfig::default());
    let adc1 = adc1.setup_injected_conversions(
        [
            (p.PA0.degrade_adc(), SampleTime::CYCLES24_5),
            (p.PC0.degrade_adc(), SampleTime::CYCLES24_5),
            (p.PA1.degrade_adc(), SampleTime::CYCLES92_5),
        ],
        triggers::TIM1_TRGO2,
        Exten::RISING_EDGE,
        true,
    );
    let adc2 = Adc::new(p.ADC2, AdcConfig::default());
    let adc2 = adc2.setup_injected_conversions(
        [
            (p.PC1.degrade_adc(), SampleTime::CYCLES24_5),
            (p.PC2.degrade_adc(), SampleTime::CYCLES92_5),
        ],
        triggers::TIM1_TRGO2,
        Exten::RISING_EDGE,
        false,
    );

    // --- TIM2: quadrature encoder, ×4, 32-bit free-running counter. -----
    let qcfg = embassy_stm32::timer::qei::Config {
        mode: QeiMode::Mode3,
        ch1_pull: Pull::Up,
        ch2_pull: Pull::Up,
        ..Default::default()
    };
    let encoder = Qei::new(p.TIM2, p.PA15, p.PB3, qcfg);
    pac::TIM2.arr().write_value(u32::MAX);
    // Input filter: 8 samples at fDTS/16 (CKD = /1: 10.6 MHz), 753 ns, as
    // ST's default 0.7 µs (`crate::profile::ENCODER_FILTER_NS`): pulses
    // shorter than that (switching noise) are not counts. A 2500-line
    // encoder's channel pulses last twice that up to 834 rad/s
    // (`BoardProfile::encoder_speed_limit`).
    pac::TIM2.ccmr_input(0).modify(|w| {
        w.set_icf(0, pac::timer::vals::FilterValue::FDTS_DIV16_N8);
        w.set_icf(1, pac::timer::vals::FilterValue::FDTS_DIV16_N8);
    });

    // --- LPUART1 on the ST-LINK virtual COM port. -----------------------
    let mut ucfg = usart::Config::default();
    ucfg.baudrate = 115_200;
    let uart = match BufferedUart::new(p.LPUART1, p.PA3, p.PA2, tx, rx, Irqs, ucfg) {
        Ok(u) => u,
        // 115 200 Bd from a 170 MHz clock is always reachable.
        Err(_) => super::fatal(),
    };
    interrupt::LPUART1.set_priority(Priority::P13);

    // The inrush limiter (MC connector "NTC bypass relay"): at its active,
    // limiting level from the start; the supervisor bypasses it once the
    // bus is charged and checked (`crate::inrush`).
    let mut icl = Flex::new(p.PC10);
    match profile.inrush {
        Some(i) => {
            if i.active_low {
                icl.set_low();
            } else {
                icl.set_high();
            }
            icl.set_as_output(Speed::Low);
        }
        None => icl.set_as_input(Pull::None),
    }
    let mut held = [
        Flex::new(p.PB12),
        Flex::new(p.PB13),
        Flex::new(p.PB14),
        Flex::new(p.PB15),
    ];
    for pin in &mut held {
        match levels.held {
            HeldPin::Analog => pin.set_as_analog(),
            HeldPin::Pulled(PinLevel::High) => pin.set_as_input(Pull::Up),
            HeldPin::Pulled(PinLevel::Low) => pin.set_as_input(Pull::Down),
        }
    }

    let led = Output::new(p.PA5, Level::Low, Speed::Low);
    Setup {
        hw: Hardware {
            pwm,
            adc1,
            adc2,
            encoder,
            break_pins: [bkin, bkin2],
            held,
            arr,
        },
        uart,
        led,
        iwdg: p.IWDG,
        icl,
        flash: p.FLASH,
    }
}
