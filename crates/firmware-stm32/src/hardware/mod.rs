//! Board support for the NUCLEO-G474RE: only for the target.
//!
//! # Design
//! The current loop is the ADC1_2 interrupt on the end of the injected
//! sequence, which TIM1's TRGO2 (OC4REF, just before the counter peak)
//! starts. The interrupt reads the conversion results, runs
//! `erl_core::hal::control_period` over [`board::G474Board`], which writes
//! the compare registers (preloaded: they take effect at the next update
//! event, one PWM period later) or clears MOE, and checks its own deadline.
//! Everything else (UART, LED, watchdog) runs at lower priority and reaches
//! the drive through RTIC's locks.

pub mod board;
pub mod clock;
pub mod flash;
pub mod init;
pub mod pins;

/// An unrecoverable set-up error: the inverter off (MOE cleared), stop.
/// The watchdog, if started, resets the chip; the reset is then reported.
pub fn fatal() -> ! {
    cortex_m::interrupt::disable();
    embassy_stm32::pac::TIM1.bdtr().modify(|w| w.set_moe(false));
    loop {
        cortex_m::asm::wfi();
    }
}
