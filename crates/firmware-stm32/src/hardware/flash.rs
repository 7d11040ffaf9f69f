//! The settings store's flash on the STM32G474RE, over embassy-stm32 0.6's
//! blocking driver (`embassy_stm32::flash::Flash<Blocking>`).
//!
//! embassy's `blocking_erase(from, to)`, `blocking_write(offset, bytes)` and
//! `blocking_read(offset, bytes)` take offsets from 0x0800_0000, the
//! store's convention. Erase sets the page's bank (BKER) and number (PNB)
//! from the chip's region table, in a critical section only around the
//! start; programming writes one 8-byte double word at a time outside any
//! critical section; both then poll BSY. The current-loop interrupt thus
//! keeps running during a save (the drive is idle then), fetching from bank
//! 1 while bank 2 is busy. embassy disables the flash data cache during an
//! operation and restores it after.
//!
//! embassy's driver, built with the `dual-bank` feature, panics if the chip
//! is single-bank, and a read beyond the part's flash is a bus fault: it is
//! constructed only on a chip with the store's pages ([`Pages`], from DBANK
//! and the FLASHSIZE word, [`flash_kib`]). Every erase and program is
//! refused while TIM1's MOE bit is set (the inverter on).
//!
//! The watchdog is not reloaded here: the supervisor, which reloads it
//! while the current loop runs, preempts the console task that saves, and
//! the current loop keeps running from bank 1 during a bank-2 operation.
//!
//! A double ECC error on a flash read (a double word whose programming a
//! power cut interrupted) raises the NMI (RM0440, "Error code correction":
//! ECCD in FLASH_ECCR); the firmware's NMI handler calls [`on_nmi`], which
//! clears the flag and marks the read as failed.

use core::sync::atomic::{AtomicBool, Ordering, compiler_fence};

use embassy_stm32::Peri;
use embassy_stm32::flash::{Blocking, Flash as Driver};
use embassy_stm32::pac;
use embassy_stm32::peripherals::FLASH;

use crate::store::format::UNIT;
use crate::store::{Flash, FlashError, PAGE, Pages};

static ECC_SEEN: AtomicBool = AtomicBool::new(false);
/// A read of the store's pages is in progress.
static READING: AtomicBool = AtomicBool::new(false);

/// The chip is dual-bank (FLASH_OPTR.DBANK, RM0440: set by default).
pub fn dual_bank() -> bool {
    pac::FLASH.optr().read().dbank()
}

/// The part's flash size (KiB): RM0440, "Flash size data register",
/// FLASHSIZE at 0x1FFF_75E0 (16 bits, in the system memory's engineering
/// bytes).
pub fn flash_kib() -> u16 {
    // SAFETY: a read-only word of the system memory, present on every
    // STM32G4.
    unsafe { core::ptr::read_volatile(0x1FFF_75E0 as *const u16) }
}

/// TIM1's main output enable: the inverter's gates can switch.
fn inverter_on() -> bool {
    pac::TIM1.bdtr().read().moe()
}

/// The NMI came from a double ECC error in the flash while the store was
/// reading its pages: clear it (ECCD is write-1-to-clear) and mark the read
/// as failed. False for any other NMI (another source, or an ECC error
/// outside a store read, in code or constants: the caller stops).
pub fn on_nmi() -> bool {
    if READING.load(Ordering::SeqCst) && pac::FLASH.eccr().read().eccd() {
        pac::FLASH.eccr().modify(|w| w.set_eccd(true));
        ECC_SEEN.store(true, Ordering::SeqCst);
        true
    } else {
        false
    }
}

/// The store's flash: embassy's driver on a chip with the store's pages,
/// nothing otherwise (every operation fails; the store neither reads nor
/// writes then).
pub struct G4Flash {
    driver: Option<Driver<'static, Blocking>>,
}

impl G4Flash {
    /// Takes the FLASH peripheral, on a chip whose flash is `pages`.
    pub fn new(p: Peri<'static, FLASH>, pages: Pages) -> Self {
        Self {
            driver: pages.usable().then(|| Driver::new_blocking(p)),
        }
    }

    fn driver(&mut self) -> Result<&mut Driver<'static, Blocking>, FlashError> {
        self.driver.as_mut().ok_or(FlashError::Driver)
    }
}

impl Flash for G4Flash {
    fn erase_page(&mut self, offset: u32) -> Result<(), FlashError> {
        if inverter_on() {
            return Err(FlashError::Driver);
        }
        self.driver()?
            .blocking_erase(offset, offset + PAGE as u32)
            .map_err(|_| FlashError::Driver)
    }

    fn program(&mut self, offset: u32, unit: &[u8; UNIT]) -> Result<(), FlashError> {
        if inverter_on() {
            return Err(FlashError::Driver);
        }
        self.driver()?
            .blocking_write(offset, unit)
            .map_err(|_| FlashError::Driver)
    }

    fn read(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), FlashError> {
        let driver = self.driver()?;
        ECC_SEEN.store(false, Ordering::SeqCst);
        READING.store(true, Ordering::SeqCst);
        compiler_fence(Ordering::SeqCst);
        let r = driver.blocking_read(offset, buf);
        // The reads complete (and a pending NMI is taken) before the flag
        // drops.
        cortex_m::asm::dsb();
        cortex_m::asm::isb();
        compiler_fence(Ordering::SeqCst);
        READING.store(false, Ordering::SeqCst);
        r.map_err(|_| FlashError::Driver)?;
        if ECC_SEEN.load(Ordering::SeqCst) {
            return Err(FlashError::Ecc);
        }
        Ok(())
    }

    fn inverter_on(&mut self) -> bool {
        inverter_on()
    }
}
