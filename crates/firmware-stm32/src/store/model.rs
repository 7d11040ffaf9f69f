//! A RAM model of the store's two flash pages that can lose its power in
//! the middle of any operation: for the host tests (and for a virtual
//! board).
//!
//! What it models of the STM32G4's flash: erasing sets a page to 0xFF;
//! programming writes one erased 8-byte unit and refuses a unit that is not
//! erased (the chip's PROGERR). A power cut during operation `k` (counted
//! from 1 since power-on) leaves:
//! - during a program: the unit in an arbitrary pattern (it may also read
//!   with an uncorrectable ECC error, if [`ModelFlash::ecc_on_damage`]);
//! - during an erase: the page partially erased: each unit erased,
//!   untouched, or in an arbitrary pattern.
//!
//! Every operation after the cut fails with [`FlashError::PowerLost`] until
//! [`ModelFlash::power_on`] (the reboot).

use super::format::UNIT;
use super::{Flash, FlashError, PAGE, SLOTS};

const SIZE: usize = 2 * PAGE;
const UNITS: usize = SIZE / UNIT;

/// The model.
#[derive(Clone)]
pub struct ModelFlash {
    mem: [u8; SIZE],
    /// Units left by an interrupted operation in an arbitrary pattern.
    damaged: [bool; UNITS],
    /// A damaged unit reads with an ECC error instead of its pattern.
    pub ecc_on_damage: bool,
    ops: u32,
    reads: u32,
    cut_at: Option<u32>,
    dead: bool,
    rng: u64,
    /// The inverter is on.
    pub inverter: bool,
    /// The inverter turns on just before operation `k` (a test of the
    /// interlock inside a save).
    pub inverter_on_at: Option<u32>,
}

impl ModelFlash {
    /// Two erased pages; `seed` drives the arbitrary patterns.
    pub fn new(seed: u64) -> Self {
        Self {
            mem: [0xFF; SIZE],
            damaged: [false; UNITS],
            ecc_on_damage: false,
            ops: 0,
            reads: 0,
            cut_at: None,
            dead: false,
            rng: seed | 1,
            inverter: false,
            inverter_on_at: None,
        }
    }

    /// The power fails during operation `k` (1-based) from now on.
    pub fn cut_during(&mut self, k: u32) {
        self.cut_at = Some(self.ops + k);
    }

    /// Power back on: the operation count restarts, no cut is pending.
    pub fn power_on(&mut self) {
        self.ops = 0;
        self.cut_at = None;
        self.dead = false;
        self.inverter_on_at = None;
    }

    /// Operations (erase or program) since power-on.
    pub fn ops(&self) -> u32 {
        self.ops
    }

    /// Reads so far.
    pub fn reads(&self) -> u32 {
        self.reads
    }

    /// The power was lost.
    pub fn is_dead(&self) -> bool {
        self.dead
    }

    /// The raw bytes of slot `i` (for tests that corrupt a page).
    pub fn page_mut(&mut self, i: usize) -> &mut [u8] {
        &mut self.mem[i * PAGE..(i + 1) * PAGE]
    }

    fn next(&mut self) -> u64 {
        // xorshift64* (Vigna, "An experimental exploration of Marsaglia's
        // xorshift generators, scrambled", 2016).
        let mut x = self.rng;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.rng = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn index(offset: u32, len: usize) -> Result<usize, FlashError> {
        let at = offset.checked_sub(SLOTS[0]).ok_or(FlashError::Driver)? as usize;
        if at + len > SIZE {
            return Err(FlashError::Driver);
        }
        Ok(at)
    }

    /// Counts an operation; true if the power fails during it.
    fn begin(&mut self) -> Result<bool, FlashError> {
        if self.dead {
            return Err(FlashError::PowerLost);
        }
        self.ops += 1;
        Ok(self.cut_at == Some(self.ops))
    }

    fn scramble(&mut self, unit: usize) {
        let v = self.next().to_le_bytes();
        self.mem[unit * UNIT..(unit + 1) * UNIT].copy_from_slice(&v);
        self.damaged[unit] = true;
    }
}

impl Flash for ModelFlash {
    fn erase_page(&mut self, offset: u32) -> Result<(), FlashError> {
        if !offset.is_multiple_of(PAGE as u32) {
            return Err(FlashError::Driver);
        }
        let at = Self::index(offset, PAGE)?;
        let cut = self.begin()?;
        let first = at / UNIT;
        for u in first..first + PAGE / UNIT {
            let erase = !cut || {
                match self.next() % 3 {
                    0 => true,
                    1 => false,
                    _ => {
                        self.scramble(u);
                        false
                    }
                }
            };
            if erase {
                self.mem[u * UNIT..(u + 1) * UNIT].fill(0xFF);
                self.damaged[u] = false;
            }
        }
        if cut {
            self.dead = true;
            return Err(FlashError::PowerLost);
        }
        Ok(())
    }

    fn program(&mut self, offset: u32, unit: &[u8; UNIT]) -> Result<(), FlashError> {
        if !offset.is_multiple_of(UNIT as u32) {
            return Err(FlashError::Driver);
        }
        let at = Self::index(offset, UNIT)?;
        let u = at / UNIT;
        if self.dead {
            return Err(FlashError::PowerLost);
        }
        if self.damaged[u] || self.mem[at..at + UNIT].iter().any(|&b| b != 0xFF) {
            return Err(FlashError::Driver);
        }
        if self.begin()? {
            self.scramble(u);
            self.dead = true;
            return Err(FlashError::PowerLost);
        }
        self.mem[at..at + UNIT].copy_from_slice(unit);
        Ok(())
    }

    fn read(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), FlashError> {
        self.reads += 1;
        if self.dead {
            return Err(FlashError::PowerLost);
        }
        let at = Self::index(offset, buf.len())?;
        if self.ecc_on_damage && !buf.is_empty() {
            let (a, b) = (at / UNIT, (at + buf.len() - 1) / UNIT);
            if self.damaged[a..=b].iter().any(|&d| d) {
                return Err(FlashError::Ecc);
            }
        }
        buf.copy_from_slice(&self.mem[at..at + buf.len()]);
        Ok(())
    }

    fn inverter_on(&mut self) -> bool {
        if self.inverter_on_at == Some(self.ops + 1) {
            self.inverter = true;
        }
        self.inverter
    }
}
