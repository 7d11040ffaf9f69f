//! The settings store: the drive settings in two alternating flash pages,
//! so that a power cut during a save leaves the previous set or the new one,
//! never a mix.
//!
//! # Design
//! - [`Flash`]: what the store needs of the chip: erase a page, program one
//!   [`format::UNIT`] (a 64-bit double word on the STM32G4), read, and
//!   whether the inverter is on. The firmware implements it on
//!   embassy-stm32's blocking flash driver; [`model::ModelFlash`] is a RAM
//!   model that can cut the power in the middle of any operation.
//! - [`format`]: one record (magic, version, sequence, board id, payload
//!   length, the [`DriveSettings`] and the motor's nameplate in a fixed
//!   little-endian layout, CRC-32), valid only once
//!   its last unit, the commit, is programmed.
//! - Two slots of one page each ([`SLOTS`]). [`Store::load`] takes the
//!   newest slot (in wrap-safe sequence order) whose record checks and whose
//!   settings build, else the other, else none. [`Store::save`] erases and
//!   writes the slot that does not hold the newest valid record, with the
//!   next sequence number, so the newest valid record is never touched while
//!   a save runs. Before every erase and every program it asks the flash
//!   whether the inverter is on and stops if it is.
//!
//! # The chip (STM32G474RE)
//! 512 KiB of flash, dual-bank when the DBANK option bit is set (its factory
//! default): two banks of 256 KiB, bank 1 at 0x0800_0000 and bank 2 at
//! 0x0804_0000, pages of 2 KiB (128 per bank), programmed in double words
//! of 64 bits plus 8 ECC bits; in dual-bank mode one bank can be read (code
//! fetched) while the other is erased or programmed ("read-while-write").
//! With DBANK clear the chip is one bank of 4 KiB pages programmed in
//! 128-bit rows, and the store refuses to write. Sources: ST RM0440
//! (STM32G4 reference manual), "Embedded Flash memory": flash memory
//! organization (dual-bank and single-bank tables), read-while-write, the
//! DBANK bit of FLASH_OPTR; ST DS12288 (STM32G474xB/xC/xE datasheet),
//! "read-while-write in dual bank mode"; ST's HAL `stm32g4xx_hal_flash.h`
//! (`FLASH_PAGE_SIZE` 0x800 and `FLASH_PAGE_SIZE_128_BITS` 0x1000,
//! `FLASH_BANK_SIZE` half the flash, `FLASH_TYPEPROGRAM_DOUBLEWORD`); the
//! STM32G474RE memory map of `stm32-metapac` 21 (BANK_1 0x0800_0000 and
//! BANK_2 0x0804_0000, 256 KiB each, erase 2048 B, write 8 B, erased value
//! 0xFF), which embassy-stm32 0.6's driver uses.
//!
//! The slots are the last two pages of bank 2 (page 126 and 127 of bank 2).
//! The image runs from bank 1 (its budget is 128 KiB, and a link-time
//! assertion keeps it below [`STORE_START`]), so the current-loop interrupt
//! keeps fetching code and constants while bank 2 is erased or programmed.

mod codec;
pub mod format;
pub mod model;
mod report;

pub use report::{boot_report, slots_text};

#[cfg(test)]
mod tests;

use erl_core::DriveSettings;
use erl_core::design::Nameplate;

use format::{MAX_RECORD, Rejected, UNIT};

/// The flash's base address.
pub const FLASH_BASE: u32 = 0x0800_0000;
/// A flash page (bytes) in dual-bank mode.
pub const PAGE: usize = 2048;
/// Start of bank 2 (offset from [`FLASH_BASE`]).
pub const BANK2: u32 = 0x4_0000;
/// The flash size (bytes).
pub const FLASH_SIZE: u32 = 0x8_0000;
/// The two slots (offsets from [`FLASH_BASE`]): the last two pages of bank 2.
pub const SLOTS: [u32; 2] = [FLASH_SIZE - 2 * PAGE as u32, FLASH_SIZE - PAGE as u32];
/// The lowest address of the store (absolute): the image must end below.
pub const STORE_START: u32 = FLASH_BASE + SLOTS[0];

const _: () = assert!(SLOTS[0] >= BANK2 && SLOTS[1] + PAGE as u32 == FLASH_SIZE);

/// Whether the chip has the store's pages, checked at boot before the store
/// is touched: a read of an address the part does not have is a bus fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pages {
    /// Dual-bank, [`FLASH_SIZE`] or more: the store reads and writes.
    Usable,
    /// DBANK clear (RM0440: the pages are 4 KiB, the layout differs): the
    /// store neither reads nor writes.
    SingleBank,
    /// The part has this many KiB of flash (its FLASHSIZE word, RM0440
    /// "Flash size data register" at 0x1FFF_75E0), less than the store's
    /// top address needs (a NUCLEO-G474RE fitted with a 128 KiB G474RB, for
    /// one): the store neither reads nor writes.
    TooSmall(u16),
}

impl Pages {
    /// The chip's flash: `kib` from its FLASHSIZE word, `dual_bank` its
    /// DBANK bit.
    pub fn of(kib: u16, dual_bank: bool) -> Self {
        if u32::from(kib) * 1024 < FLASH_SIZE {
            Self::TooSmall(kib)
        } else if !dual_bank {
            Self::SingleBank
        } else {
            Self::Usable
        }
    }

    /// The store may read and write.
    pub fn usable(self) -> bool {
        self == Self::Usable
    }
}
const _: () = assert!(MAX_RECORD <= PAGE);
// The image budget (128 KiB, checked by .ci/run) fits bank 1.
const _: () = assert!(128 * 1024 <= BANK2);
const _: () = assert!(SLOTS[0].is_multiple_of(PAGE as u32));

/// A flash operation that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlashError {
    /// The driver refused or the chip reported an error (protection,
    /// alignment, programming a unit that is not erased, …).
    Driver,
    /// The power was lost (the model's cut; on the chip the code stops).
    PowerLost,
    /// A read hit an uncorrectable (double) ECC error.
    Ecc,
}

/// The flash, as the store uses it. Offsets are from [`FLASH_BASE`].
pub trait Flash {
    /// Erases the page that starts at `offset` (every byte reads 0xFF).
    fn erase_page(&mut self, offset: u32) -> Result<(), FlashError>;
    /// Programs one erased unit at `offset` (a multiple of [`UNIT`]).
    fn program(&mut self, offset: u32, unit: &[u8; UNIT]) -> Result<(), FlashError>;
    /// Reads `buf.len()` bytes at `offset`.
    fn read(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), FlashError>;
    /// The inverter is on (on the board: TIM1's MOE bit): the store then
    /// writes nothing.
    fn inverter_on(&mut self) -> bool;
}

/// What one slot held at the last scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Slot {
    /// A record that checks and settings that build.
    Valid {
        /// Its sequence number.
        seq: u32,
    },
    /// A record whose CRC matches, but which is not used (version, board,
    /// decode or invalid settings): its sequence number still counts for
    /// the next save.
    Checked {
        /// Its sequence number.
        seq: u32,
        /// Why it is not used.
        why: Rejected,
    },
    /// Nothing usable.
    Unusable(Rejected),
}

impl Slot {
    /// The reason it was not used, if any.
    pub fn rejected(&self) -> Option<Rejected> {
        match *self {
            Self::Valid { .. } => None,
            Self::Checked { why, .. } | Self::Unusable(why) => Some(why),
        }
    }

    fn checked_seq(&self) -> Option<u32> {
        match *self {
            Self::Valid { seq } | Self::Checked { seq, .. } => Some(seq),
            Self::Unusable(_) => None,
        }
    }
}

/// The result of [`Store::load`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Loaded {
    /// The settings of the newest valid slot, or `None`.
    pub settings: Option<DriveSettings>,
    /// The nameplate saved with them, if any.
    pub nameplate: Option<Nameplate>,
    /// The slot they came from and its sequence number.
    pub from: Option<(usize, u32)>,
    /// What each slot held.
    pub slots: [Slot; 2],
}

impl Loaded {
    /// The newest slot that was checked (by sequence) was not the one
    /// used: its reason (for example a newer record that does not build).
    pub fn newest_rejected(&self) -> Option<(usize, Rejected)> {
        let (a, b) = (self.slots[0], self.slots[1]);
        let newest = match (a.checked_seq(), b.checked_seq()) {
            (Some(x), Some(y)) => Some(if format::newer(y, x) { 1 } else { 0 }),
            (Some(_), None) => Some(0),
            (None, Some(_)) => Some(1),
            (None, None) => None,
        }?;
        self.slots[newest].rejected().map(|r| (newest, r))
    }
}

/// Why a save did not complete. The slot holding the previous settings was
/// not touched in any case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SaveError {
    /// The chip lacks the store's pages (single-bank, or too little
    /// flash: [`Pages`]): the store does not write.
    SingleBank,
    /// The inverter is on (checked before every flash operation).
    InverterOn,
    /// The settings do not build: not saved.
    Invalid,
    /// The encoded settings exceed a record.
    TooLarge,
    /// An erase, program or read failed.
    Flash(FlashError),
    /// The record read back differs from what was written.
    Verify,
}

impl SaveError {
    /// The reason word of the console's `err`.
    pub fn name(self) -> &'static str {
        match self {
            Self::SingleBank => "single-bank-flash",
            Self::InverterOn => "inverter-on",
            Self::Invalid => "invalid-settings",
            Self::TooLarge => "too-large",
            Self::Flash(FlashError::Driver) => "flash-error",
            Self::Flash(FlashError::PowerLost) => "power-lost",
            Self::Flash(FlashError::Ecc) => "flash-ecc",
            Self::Verify => "verify",
        }
    }
}

/// A completed save.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Saved {
    /// The slot written.
    pub slot: usize,
    /// Its sequence number.
    pub seq: u32,
    /// The record's length (bytes).
    pub bytes: usize,
}

/// The store over a [`Flash`].
pub struct Store<F> {
    flash: F,
    board: u32,
    pages: Pages,
}

impl<F: Flash> Store<F> {
    /// A store for the image whose board id is `board`
    /// ([`format::board_id`]) on a chip whose flash is `pages`.
    pub fn new(flash: F, board: u32, pages: Pages) -> Self {
        Self {
            flash,
            board,
            pages,
        }
    }

    /// The flash (the tests' model).
    pub fn flash(&mut self) -> &mut F {
        &mut self.flash
    }

    /// Whether the chip has the store's pages (the store reads and writes
    /// only then).
    pub fn pages(&self) -> Pages {
        self.pages
    }

    /// Reads and checks slot `i`: its state and, if valid, its settings.
    fn scan(&mut self, i: usize, buf: &mut [u8; MAX_RECORD]) -> (Slot, Option<format::Contents>) {
        let at = SLOTS[i];
        if !self.pages.usable() {
            return (Slot::Unusable(Rejected::Read), None);
        }
        let mut head = [0u8; format::HEADER];
        if self.flash.read(at, &mut head).is_err() {
            return (Slot::Unusable(Rejected::Read), None);
        }
        let h = match format::header(&head) {
            Ok(h) => h,
            Err(r) => return (Slot::Unusable(r), None),
        };
        let n = format::record_len(usize::from(h.len));
        if self.flash.read(at, &mut buf[..n]).is_err() {
            return (Slot::Unusable(Rejected::Read), None);
        }
        let (h, payload) = match format::check(&buf[..n]) {
            Ok(x) => x,
            Err(Rejected::Version(v)) => {
                let why = Rejected::Version(v);
                return (Slot::Checked { seq: h.seq, why }, None);
            }
            Err(r) => return (Slot::Unusable(r), None),
        };
        match format::settings(&h, payload, self.board) {
            Ok(s) => (Slot::Valid { seq: h.seq }, Some(s)),
            Err(why) => (Slot::Checked { seq: h.seq, why }, None),
        }
    }

    /// The settings of the newest valid slot, or none, with what each slot
    /// held. Reads only.
    pub fn load(&mut self) -> Loaded {
        let mut buf = [0u8; MAX_RECORD];
        let (a, sa) = self.scan(0, &mut buf);
        let (b, sb) = self.scan(1, &mut buf);
        let pick = match (a, b) {
            (Slot::Valid { seq: x }, Slot::Valid { seq: y }) => {
                Some(if format::newer(y, x) { (1, y) } else { (0, x) })
            }
            (Slot::Valid { seq }, _) => Some((0, seq)),
            (_, Slot::Valid { seq }) => Some((1, seq)),
            _ => None,
        };
        let contents = match pick {
            Some((0, _)) => sa,
            Some(_) => sb,
            None => None,
        };
        Loaded {
            settings: contents.map(|c| c.0),
            nameplate: contents.and_then(|c| c.1),
            from: pick,
            slots: [a, b],
        }
    }

    fn writable(&mut self) -> Result<(), SaveError> {
        if !self.pages.usable() {
            return Err(SaveError::SingleBank);
        }
        if self.flash.inverter_on() {
            return Err(SaveError::InverterOn);
        }
        Ok(())
    }

    /// Saves `s` (which must build) into the slot that does not hold the
    /// newest valid record, with the next sequence number, and reads it
    /// back. Checks before every flash operation that the inverter is off.
    pub fn save(&mut self, s: &DriveSettings) -> Result<Saved, SaveError> {
        self.save_with(s, None)
    }

    /// [`save`](Self::save) with the motor's nameplate.
    pub fn save_with(
        &mut self,
        s: &DriveSettings,
        nameplate: Option<&Nameplate>,
    ) -> Result<Saved, SaveError> {
        self.writable()?;
        if s.try_build().is_err() {
            return Err(SaveError::Invalid);
        }
        let now = self.load();
        // The slot to keep: the one in use (the newest valid); the next
        // number follows every record whose CRC matched.
        let keep = now.from.map(|(i, _)| i);
        let target = match keep {
            Some(i) => 1 - i,
            // Nothing valid: overwrite the older checked record, if any.
            None => match (now.slots[0].checked_seq(), now.slots[1].checked_seq()) {
                (Some(x), Some(y)) if format::newer(y, x) => 0,
                (Some(_), Some(_)) => 1,
                (Some(_), None) => 1,
                _ => 0,
            },
        };
        let last = [now.slots[0].checked_seq(), now.slots[1].checked_seq()]
            .into_iter()
            .flatten()
            .reduce(|x, y| if format::newer(y, x) { y } else { x });
        let seq = last.map_or(1, |n| n.wrapping_add(1));
        let mut rec = [0u8; MAX_RECORD];
        let n = format::encode(s, nameplate, seq, self.board, &mut rec)
            .map_err(|_| SaveError::TooLarge)?;
        let at = SLOTS[target];
        self.writable()?;
        self.flash.erase_page(at).map_err(SaveError::Flash)?;
        // In address order: the commit unit, the last, goes last.
        for (k, unit) in rec[..n].chunks_exact(UNIT).enumerate() {
            self.writable()?;
            let mut u = [0u8; UNIT];
            u.copy_from_slice(unit);
            self.flash
                .program(at + (k * UNIT) as u32, &u)
                .map_err(SaveError::Flash)?;
        }
        for (k, unit) in rec[..n].chunks_exact(UNIT).enumerate() {
            let mut back = [0u8; UNIT];
            self.flash
                .read(at + (k * UNIT) as u32, &mut back)
                .map_err(SaveError::Flash)?;
            if back != unit {
                return Err(SaveError::Verify);
            }
        }
        Ok(Saved {
            slot: target,
            seq,
            bytes: n,
        })
    }
}

/// The store as the console uses it (object-safe: the console takes
/// `Option<&mut dyn SettingsStore>`).
pub trait SettingsStore {
    /// [`Store::save_with`].
    fn save(
        &mut self,
        s: &DriveSettings,
        nameplate: Option<&Nameplate>,
    ) -> Result<Saved, SaveError>;
    /// [`Store::load`].
    fn load(&mut self) -> Loaded;
}

impl<F: Flash> SettingsStore for Store<F> {
    fn save(
        &mut self,
        s: &DriveSettings,
        nameplate: Option<&Nameplate>,
    ) -> Result<Saved, SaveError> {
        Store::save_with(self, s, nameplate)
    }
    fn load(&mut self) -> Loaded {
        Store::load(self)
    }
}
