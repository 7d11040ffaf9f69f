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

use core::mem::MaybeUninit;

use embassy_stm32::pac;

use crate::bridge::{self, CrashKind, CrashRecord, Tim1};

/// TIM1's registers for [`crate::bridge`].
pub struct Tim1Regs;

impl Tim1 for Tim1Regs {
    #[inline(always)]
    fn set_main_output(&mut self, on: bool) {
        pac::TIM1.bdtr().modify(|w| w.set_moe(on));
    }

    #[inline(always)]
    fn set_compare(&mut self, ccr: [u16; 3]) {
        for (ch, c) in ccr.iter().enumerate() {
            pac::TIM1.ccr(ch).write(|w| w.set_ccr(*c));
        }
    }

    #[inline(always)]
    fn software_break(&mut self) {
        pac::TIM1.egr().write(|w| w.set_bg(0, true));
    }
}

/// The crash record: in `.uninit`, which cortex-m-rt neither zeroes nor
/// initializes, so a reset (the watchdog's) leaves it for the next boot.
#[unsafe(link_section = ".uninit.crash")]
static mut CRASH: MaybeUninit<[u32; 4]> = MaybeUninit::uninit();

/// Writes the crash record (volatile: the next boot reads it).
fn record(kind: CrashKind, pc: u32) {
    let w = CrashRecord { kind, pc }.encode();
    // SAFETY: called with interrupts disabled, from the handler that stops
    // the firmware: nothing else accesses CRASH then.
    unsafe { core::ptr::write_volatile(&raw mut CRASH, MaybeUninit::new(w)) };
}

/// The previous run's crash record, if the reset left one; cleared.
pub fn take_crash() -> Option<CrashRecord> {
    // SAFETY: called once in `init`, interrupts disabled; any bit pattern
    // is a valid `[u32; 4]` (the record's check word rejects noise).
    let w = unsafe {
        let w = core::ptr::read_volatile(&raw const CRASH).assume_init();
        core::ptr::write_volatile(&raw mut CRASH, MaybeUninit::new([0; 4]));
        w
    };
    CrashRecord::decode(&w)
}

/// Interrupts off (the current loop must not run again and set MOE), the
/// inverter in its safe state, the cause recorded for the next boot.
#[inline(always)]
pub fn enter_safe_state(kind: CrashKind, pc: u32) {
    cortex_m::interrupt::disable();
    bridge::safe_state(&mut Tim1Regs);
    record(kind, pc);
}

/// Stops the firmware: [`enter_safe_state`], then waits for the watchdog's
/// reset (if it was started; before it, the pins stay at their off levels
/// until a manual reset).
#[inline(always)]
pub fn stop(kind: CrashKind, pc: u32) -> ! {
    enter_safe_state(kind, pc);
    loop {
        cortex_m::asm::wfi();
    }
}

/// An unrecoverable set-up error: [`stop`].
pub fn fatal() -> ! {
    stop(CrashKind::Setup, 0)
}
