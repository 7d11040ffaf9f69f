//! The processor-in-the-loop image: the closed loop of [`closed_loop::run`] on QEMU's
//! emulated Cortex-M4F (`mps2-an386`), every `Drive::step` counted in
//! instructions.
//!
//! Over semihosting, in QEMU's working directory, it reads `case.bin` (a
//! postcard [`closed_loop::Case`]) and writes
//! - `rows.bin`: one row per period, the 29 values of [`closed_loop::COLUMNS`] as
//!   little-endian `f64`;
//! - `cost.bin`: one record per period, the instructions of that period's
//!   `Drive::step` and the drive's mode after it, as two little-endian `u32`.
//!
//! It exits with status 0 once the run is complete, 1 if the case cannot run
//! and 2 on a panic or a hard fault. `cargo xtask pil` prepares the case,
//! runs QEMU and reads the results.
//!
//! # Counting instructions
//! QEMU runs with `-icount shift=10`: each instruction advances virtual time
//! by 2¹⁰ ns, and SysTick, clocked at this machine's 25 MHz, by exactly
//! 25.6 ticks. Reading SysTick around the step gives its instructions, minus
//! the reads' own (measured at boot and subtracted).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!("pil: the image runs on QEMU: `cargo xtask pil`");
}

#[cfg(target_os = "none")]
mod image {
    use core::fmt::Write as _;

    use closed_loop::run::{Meter, Sink};
    use closed_loop::{Case, Row};
    use cortex_m::peripheral::SYST;
    use cortex_m::peripheral::syst::SystClkSource;
    use cortex_m_rt::{ExceptionFrame, entry, exception};
    use cortex_m_semihosting::{debug, hprintln, nr, syscall};
    use erl_core::Mode;

    /// SysTick ticks per instruction ×10 (25 MHz × 1.024 µs = 25.6).
    const TICKS_PER_10_INSTRUCTIONS: u32 = 256;

    /// A host file, over semihosting.
    struct HostFile(usize);

    impl HostFile {
        /// Opens `name` (NUL-terminated) with a semihosting mode.
        fn open(name: &str, mode: usize) -> Option<Self> {
            // SAFETY: SYS_OPEN reads `name.len() - 1` bytes from a live,
            // NUL-terminated string.
            let fd = unsafe { syscall!(OPEN, name.as_ptr(), mode, name.len() - 1) };
            (fd != usize::MAX).then_some(Self(fd))
        }

        /// Reads into `buf`; the bytes read.
        fn read(&self, buf: &mut [u8]) -> usize {
            // SAFETY: SYS_READ writes at most `buf.len()` bytes into `buf`;
            // it returns the number it did not read.
            let left = unsafe { syscall!(READ, self.0, buf.as_mut_ptr(), buf.len()) };
            buf.len().saturating_sub(left)
        }

        /// Writes all of `bytes`; false on a host error.
        fn write(&self, bytes: &[u8]) -> bool {
            // SAFETY: SYS_WRITE reads `bytes.len()` bytes from `bytes`; it
            // returns the number it did not write.
            (unsafe { syscall!(WRITE, self.0, bytes.as_ptr(), bytes.len()) }) == 0
        }
    }

    impl Drop for HostFile {
        fn drop(&mut self) {
            // SAFETY: closes a descriptor SYS_OPEN returned.
            unsafe {
                syscall!(CLOSE, self.0);
            }
        }
    }

    /// Writes through a buffer of `N` bytes.
    struct Buffered<const N: usize> {
        file: HostFile,
        buf: [u8; N],
        len: usize,
        ok: bool,
    }

    impl<const N: usize> Buffered<N> {
        fn new(file: HostFile) -> Self {
            Self {
                file,
                buf: [0; N],
                len: 0,
                ok: true,
            }
        }

        fn put(&mut self, bytes: &[u8]) {
            if self.len + bytes.len() > N {
                self.flush();
            }
            self.buf[self.len..self.len + bytes.len()].copy_from_slice(bytes);
            self.len += bytes.len();
        }

        fn flush(&mut self) {
            self.ok &= self.file.write(&self.buf[..self.len]);
            self.len = 0;
        }
    }

    /// SysTick's current value (it counts down, 24 bits).
    #[inline(always)]
    fn ticks() -> u32 {
        SYST::get_current()
    }

    /// Instructions between two SysTick readings.
    #[inline(always)]
    fn instructions(from: u32, to: u32) -> u32 {
        let ticks = from.wrapping_sub(to) & 0x00ff_ffff;
        (ticks * 10 + TICKS_PER_10_INSTRUCTIONS / 2) / TICKS_PER_10_INSTRUCTIONS
    }

    /// Counts each step into `cost.bin`.
    struct Counter {
        out: Buffered<8192>,
        start: u32,
        overhead: u32,
    }

    impl Meter for Counter {
        #[inline(always)]
        fn start(&mut self) {
            self.start = ticks();
        }

        #[inline(always)]
        fn stop(&mut self, mode: Mode) {
            let end = ticks();
            let n = instructions(self.start, end).saturating_sub(self.overhead);
            self.out.put(&n.to_le_bytes());
            self.out.put(&(mode as u32).to_le_bytes());
        }
    }

    /// Rows into `rows.bin`.
    struct Rows(Buffered<16384>);

    impl Sink for Rows {
        fn row(&mut self, row: &Row) {
            for v in row.values() {
                self.0.put(&v.to_le_bytes());
            }
        }
    }

    fn fail(code: u32, what: &str) -> ! {
        hprintln!("pil: {}", what);
        exit(code)
    }

    fn exit(code: u32) -> ! {
        if code == 0 {
            debug::exit(debug::EXIT_SUCCESS);
        } else {
            // Semihosting's exit carries 0 or 1; the message says which.
            debug::exit(debug::EXIT_FAILURE);
        }
        loop {
            cortex_m::asm::wfi();
        }
    }

    #[entry]
    fn main() -> ! {
        let Some(mut cp) = cortex_m::Peripherals::take() else {
            fail(2, "core peripherals taken twice");
        };
        cp.SYST.set_clock_source(SystClkSource::Core);
        cp.SYST.set_reload(0x00ff_ffff);
        cp.SYST.clear_current();
        cp.SYST.enable_counter();

        // The cost of the two readings themselves: the least of a few.
        let mut overhead = u32::MAX;
        for _ in 0..8 {
            let a = ticks();
            let b = ticks();
            overhead = overhead.min(instructions(a, b));
        }

        let mut bytes = [0u8; closed_loop::case::MAX_ENCODED];
        let n = match HostFile::open("case.bin\0", nr::open::R_BINARY) {
            Some(f) => f.read(&mut bytes),
            None => fail(1, "cannot open case.bin"),
        };
        let case = match Case::decode(&bytes[..n]) {
            Ok(c) => c,
            Err(e) => {
                hprintln!("pil: case.bin ({} bytes): {:?}", n, e);
                exit(1)
            }
        };
        let (Some(rows), Some(cost)) = (
            HostFile::open("rows.bin\0", nr::open::W_TRUNC_BINARY),
            HostFile::open("cost.bin\0", nr::open::W_TRUNC_BINARY),
        ) else {
            fail(1, "cannot create rows.bin or cost.bin");
        };
        let mut rows = Rows(Buffered::new(rows));
        let mut counter = Counter {
            out: Buffered::new(cost),
            start: 0,
            overhead,
        };
        let outcome = closed_loop::run::run(&case, &mut (), &mut counter, &mut rows);
        rows.0.flush();
        counter.out.flush();
        if !(rows.0.ok && counter.out.ok) {
            fail(1, "writing the results failed");
        }
        match outcome {
            Ok(o) => {
                let mut fault: heapless::String<96> = heapless::String::new();
                let _ = match o.fault {
                    Some(f) => write!(fault, "{:?} at {} ns", f.kind, f.t.nanos()),
                    None => write!(fault, "none"),
                };
                hprintln!(
                    "pil: {} periods, reading overhead {} instructions, fault: {}",
                    o.periods,
                    overhead,
                    fault.as_str()
                );
                exit(0)
            }
            Err(e) => {
                hprintln!("pil: the case cannot run: {:?}", e);
                exit(1)
            }
        }
    }

    #[panic_handler]
    fn panic(info: &core::panic::PanicInfo) -> ! {
        hprintln!("pil: panic: {}", info);
        exit(2)
    }

    #[exception]
    unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
        hprintln!("pil: hard fault at pc {:#010x}", ef.pc());
        exit(2)
    }
}
