//! The bridge's safe state, its start and the record a crash leaves for the
//! next boot, as logic over a model of TIM1's registers, so that the host
//! tests exactly what the target runs.
//!
//! - [`safe_state`]: what every exception handler (HardFault,
//!   DefaultHandler, NMI, panic, `hardware::fatal`) does first: MOE cleared
//!   (with OSSI = 1 every output at its idle level, all six switches off)
//!   and a software break, which clears MOE in hardware as well and, with
//!   AOE = 0, keeps it cleared. ST's G4 `HardFault_Handler` does the same
//!   first (`TSK_HardwareFaultTask` → `R3_2_SwitchOffPWM`, in MCSDK 5.4.3's
//!   `stm32g4xx_mc_it.c` and `mc_tasks.c` templates).
//! - [`Bootstrap`]: every switching run starts with the low sides on, the
//!   high-side bootstrap capacitors charging, as ST's three-shunt driver
//!   does (`R3_2_TurnOnLowSides` in MCSDK 5.4.3's
//!   `r3_2_g4xx_pwm_curr_fdbk.c`: all compare values 0, wait for the update
//!   event, then MOE; the generated `mc_tasks.c` charges for
//!   `CHARGE_BOOT_CAP_MS` = 10 ms before each start). MOE is set only in a
//!   period whose compare values were loaded at the update event that
//!   started it, so the outputs come on with known duties.
//! - [`CrashRecord`]: the cause and the program counter of a fault, kept in
//!   RAM that the reset does not clear, and reported on the next boot.

/// The TIM1 registers the bridge logic writes. The target implements it
/// over the peripheral; the tests over a model with preloaded compare
/// registers.
pub trait Tim1 {
    /// BDTR.MOE: the outputs follow the compare units (true) or sit at
    /// their idle levels (false; OSSI = 1).
    fn set_main_output(&mut self, on: bool);
    /// The three phase compare values (CCR1..3), preloaded: they take
    /// effect at the next update event.
    fn set_compare(&mut self, ccr: [u16; 3]);
    /// EGR.BG: a break event, which clears MOE in hardware and latches the
    /// break flag.
    fn software_break(&mut self);
}

/// The inverter's safe state: outputs off before anything else. Writes
/// only; no lock, no allocation, callable from any handler.
#[inline(always)]
pub fn safe_state(t: &mut impl Tim1) {
    t.set_main_output(false);
    t.software_break();
}

/// Where a start's bootstrap charge is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// The bridge is off; the next switching run charges first.
    Off,
    /// Zero compare values written; they load at the next update event.
    Arming,
    /// MOE set with every low side on, for this many periods so far.
    Charging(u16),
    /// Switching at the drive's duties.
    Running,
}

/// What the bridge does in one period, as [`Bootstrap::period`] decides it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bridge {
    /// Off: MOE cleared, zero compare values preloaded for the next start.
    Off,
    /// Held for the bootstrap charge: the drive's duties are not applied.
    Held,
    /// The drive's duties are applied (from the next update event).
    Applied,
}

/// The bootstrap pre-charge before each switching run.
#[derive(Clone, Copy, Debug)]
pub struct Bootstrap {
    phase: Phase,
    /// Periods with every low side on before the first active period.
    charge_periods: u16,
}

impl Bootstrap {
    /// A sequencer that charges for `charge_periods` PWM periods (one if 0)
    /// before each switching run.
    pub const fn new(charge_periods: u16) -> Self {
        Self {
            phase: Phase::Off,
            charge_periods,
        }
    }

    /// The bridge is switching at the drive's duties.
    pub fn running(&self) -> bool {
        self.phase == Phase::Running
    }

    /// The `n`-th period of the charge is running: in its last one the
    /// drive's values are preloaded, to apply from the next update event.
    fn charged(&mut self, t: &mut impl Tim1, n: u16, ccr: [u16; 3]) -> Bridge {
        if n >= self.charge_periods {
            t.set_compare(ccr);
            self.phase = Phase::Running;
            Bridge::Applied
        } else {
            t.set_compare([0; 3]);
            self.phase = Phase::Charging(n);
            Bridge::Held
        }
    }

    /// One period, called right after its update event (the current loop's
    /// interrupt): the drive asks for the compare values `ccr`, or for the
    /// bridge off (`None`). Writes the registers and says what the bridge
    /// does. From off, a run goes: zero compare values preloaded (MOE still
    /// clear); at the next period, loaded, MOE set, every low side on; after
    /// `charge_periods` periods the drive's values are preloaded and apply
    /// from the next update event.
    pub fn period(&mut self, t: &mut impl Tim1, ccr: Option<[u16; 3]>) -> Bridge {
        let Some(ccr) = ccr else {
            // Zeros, the values every start begins with: whenever the bridge
            // has been off over an update event, they are the ones loaded,
            // even if a late period's writes straddled an update. (A restart
            // never replays the duties from before the stop.)
            t.set_main_output(false);
            t.set_compare([0; 3]);
            self.phase = Phase::Off;
            return Bridge::Off;
        };
        match self.phase {
            Phase::Running => {
                t.set_compare(ccr);
                Bridge::Applied
            }
            Phase::Off => {
                t.set_compare([0; 3]);
                self.phase = Phase::Arming;
                Bridge::Held
            }
            Phase::Arming => {
                // The zero values loaded at this period's update event: the
                // first period of the charge.
                t.set_main_output(true);
                self.charged(t, 1, ccr)
            }
            Phase::Charging(n) => self.charged(t, n + 1, ccr),
        }
    }
}

/// What stopped the firmware.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrashKind {
    /// A HardFault (or a configurable fault escalated to it).
    HardFault,
    /// An interrupt with no handler; its IRQ number (negative: a system
    /// exception).
    Unhandled(i16),
    /// The clock security system: the HSE failed.
    ClockFailure,
    /// An NMI from another source (SRAM parity, a flash ECC error outside
    /// the store's reads).
    Nmi,
    /// A panic.
    Panic,
    /// An unrecoverable set-up error (`hardware::fatal`).
    Setup,
}

impl CrashKind {
    /// The name in the boot report.
    pub fn name(self) -> &'static str {
        match self {
            Self::HardFault => "hard-fault",
            Self::Unhandled(_) => "unhandled-interrupt",
            Self::ClockFailure => "clock-failure",
            Self::Nmi => "nmi",
            Self::Panic => "panic",
            Self::Setup => "setup",
        }
    }

    fn code(self) -> u32 {
        match self {
            Self::HardFault => 1,
            Self::Unhandled(irq) => 2 | (u32::from(irq as u16) << 16),
            Self::ClockFailure => 3,
            Self::Nmi => 4,
            Self::Panic => 5,
            Self::Setup => 6,
        }
    }

    fn from_code(c: u32) -> Option<Self> {
        Some(match c & 0xffff {
            1 => Self::HardFault,
            2 => Self::Unhandled((c >> 16) as u16 as i16),
            3 => Self::ClockFailure,
            4 => Self::Nmi,
            5 => Self::Panic,
            6 => Self::Setup,
            _ => return None,
        })
    }
}

/// A crash's cause and where it happened, as four words in RAM that the
/// reset leaves alone (a power cycle leaves noise, which the check word
/// rejects).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CrashRecord {
    /// The cause.
    pub kind: CrashKind,
    /// The program counter of the faulting instruction (0 when unknown).
    pub pc: u32,
}

const MAGIC: u32 = 0x4352_4153; // "CRAS"

impl CrashRecord {
    /// The four words: a magic number, the cause, the PC, and a check word.
    pub fn encode(&self) -> [u32; 4] {
        let code = self.kind.code();
        [MAGIC, code, self.pc, check(code, self.pc)]
    }

    /// The record the words hold, if they hold one.
    pub fn decode(w: &[u32; 4]) -> Option<Self> {
        if w[0] != MAGIC || w[3] != check(w[1], w[2]) {
            return None;
        }
        Some(Self {
            kind: CrashKind::from_code(w[1])?,
            pc: w[2],
        })
    }

    /// The boot line: `warn reset after hard-fault pc=0x080012ab`; for an
    /// unhandled interrupt its exception number (IRQ + 16) instead of the
    /// PC: `warn reset after unhandled-interrupt exception=0x0061`.
    pub fn report(&self, out: &mut crate::protocol::OutLine) {
        let _ = out.push_str("warn reset after ");
        let _ = out.push_str(self.kind.name());
        let (label, value, digits) = match self.kind {
            CrashKind::Unhandled(irq) => (" exception=", (irq as i32 + 16) as u32, 4),
            _ => (" pc=", self.pc, 8),
        };
        let _ = out.push_str(label);
        let _ = out.push_str("0x");
        for i in (0..digits).rev() {
            let n = ((value >> (4 * i)) & 0xf) as u8;
            let _ = out.push(char::from(if n < 10 { b'0' + n } else { b'a' + n - 10 }));
        }
    }
}

fn check(code: u32, pc: u32) -> u32 {
    (code ^ pc.rotate_left(7) ^ MAGIC).wrapping_mul(0x9e37_79b1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::OutLine;
    use std::vec;
    use std::vec::Vec;

    /// TIM1 as far as the bridge needs it: MOE, preloaded and active
    /// compare values (loaded at each update event), the break flag, and
    /// what each leg's two switches did in each period.
    #[derive(Default)]
    struct Model {
        moe: bool,
        preload: [u16; 3],
        active: [u16; 3],
        break_flag: bool,
        /// Per period, from the update event on: MOE and the active values.
        log: Vec<(bool, [u16; 3])>,
    }

    impl Tim1 for Model {
        fn set_main_output(&mut self, on: bool) {
            self.moe = on;
        }
        fn set_compare(&mut self, ccr: [u16; 3]) {
            self.preload = ccr;
        }
        fn software_break(&mut self) {
            self.moe = false;
            self.break_flag = true;
        }
    }

    impl Model {
        /// The update event at a period's start: the preloaded values apply.
        fn update(&mut self) {
            self.active = self.preload;
        }
        /// The period as it ran (MOE and values after the interrupt's
        /// writes; MOE takes effect at once, the values only at the update).
        fn close(&mut self) {
            self.log.push((self.moe, self.active));
        }
        /// A high side can conduct: MOE set and a compare value above 0 (in
        /// PWM mode 1 the high side is on while CNT < CCR).
        fn high_side_on(p: &(bool, [u16; 3])) -> bool {
            p.0 && p.1.iter().any(|&c| c > 0)
        }
    }

    const HALF: u16 = 8500;

    /// The drive asks for `want` in each period; the model runs them.
    fn run(b: &mut Bootstrap, m: &mut Model, want: &[Option<[u16; 3]>]) -> Vec<Bridge> {
        want.iter()
            .map(|w| {
                m.update();
                let r = b.period(m, *w);
                m.close();
                r
            })
            .collect()
    }

    #[test]
    fn the_safe_state_clears_the_outputs_from_any_state() {
        for moe in [false, true] {
            let mut m = Model {
                moe,
                preload: [17_000, 0, 4000],
                active: [17_000, 0, 4000],
                ..Default::default()
            };
            safe_state(&mut m);
            assert!(!m.moe, "MOE cleared (outputs at their idle, off levels)");
            assert!(
                m.break_flag,
                "the break latched: MOE stays cleared (AOE = 0)"
            );
        }
    }

    #[test]
    fn the_charge_runs_before_the_first_active_period() {
        for charge in [0u16, 1, 2, 50] {
            let mut b = Bootstrap::new(charge);
            let mut m = Model::default();
            let duty = [12_000, 5000, 9000];
            let mut want = vec![None; 5];
            want.extend(std::iter::repeat_n(Some(duty), 100));
            let r = run(&mut b, &mut m, &want);
            // The first period a high side could conduct.
            let first = m.log.iter().position(Model::high_side_on).unwrap();
            // Before it: exactly `charge` periods with MOE set and every
            // compare value 0 (all low sides on), preceded by the arming
            // period (MOE clear, the zero values preloaded).
            // A charge of 0 periods is one.
            let c = usize::from(charge.max(1));
            for p in &m.log[first - c..first] {
                assert_eq!(*p, (true, [0, 0, 0]));
            }
            assert!(!m.log[first - c - 1].0, "armed with MOE clear");
            assert!(
                m.log[..first - c].iter().all(|p| !p.0),
                "MOE only from the charge on"
            );
            // The drive's values from then on.
            assert_eq!(m.log[first], (true, duty));
            // The drive is told which of its periods were held.
            let held = r.iter().filter(|&&x| x == Bridge::Held).count();
            assert_eq!(held, c);
            assert!(b.running());
        }
    }

    #[test]
    fn every_run_after_an_off_period_charges_again() {
        let mut b = Bootstrap::new(3);
        let mut m = Model::default();
        let d = Some([HALF; 3]);
        let want = [d, d, d, d, d, d, None, d, d, d, d, d, d];
        let r = run(&mut b, &mut m, &want);
        use Bridge::*;
        assert_eq!(
            r,
            [
                Held, Held, Held, Applied, Applied, Applied, Off, Held, Held, Held, Applied,
                Applied, Applied
            ]
        );
        // Off: MOE clear, zeros preloaded for the next start.
        assert!(!m.log[6].0);
        let mut b2 = Bootstrap::new(3);
        let mut m2 = Model::default();
        run(&mut b2, &mut m2, &[d, d, d, d, d, None]);
        assert_eq!(m2.preload, [0; 3]);
        // A stop during the charge aborts it; the next run charges in full.
        let mut b = Bootstrap::new(3);
        let mut m = Model::default();
        let r = run(&mut b, &mut m, &[d, d, None, d, d, d, d, d]);
        assert_eq!(r, [Held, Held, Off, Held, Held, Held, Applied, Applied]);
        assert!(!m.log[2].0);
    }

    #[test]
    fn a_crash_record_survives_only_intact() {
        let kinds = [
            CrashKind::HardFault,
            CrashKind::Unhandled(-5),
            CrashKind::Unhandled(81),
            CrashKind::ClockFailure,
            CrashKind::Nmi,
            CrashKind::Panic,
            CrashKind::Setup,
        ];
        for kind in kinds {
            let r = CrashRecord {
                kind,
                pc: 0x0800_12ab,
            };
            let w = r.encode();
            assert_eq!(CrashRecord::decode(&w), Some(r));
            for i in 0..4 {
                for bit in [0, 13, 31] {
                    let mut bad = w;
                    bad[i] ^= 1 << bit;
                    assert_eq!(CrashRecord::decode(&bad), None, "word {i} bit {bit}");
                }
            }
        }
        assert_eq!(CrashRecord::decode(&[0; 4]), None);
        let mut out = OutLine::new();
        CrashRecord {
            kind: CrashKind::HardFault,
            pc: 0x0800_12ab,
        }
        .report(&mut out);
        assert_eq!(out.as_str(), "warn reset after hard-fault pc=0x080012ab");
        out.clear();
        CrashRecord {
            kind: CrashKind::Unhandled(-5),
            pc: 0,
        }
        .report(&mut out);
        assert_eq!(
            out.as_str(),
            "warn reset after unhandled-interrupt exception=0x000b"
        );
    }
}
