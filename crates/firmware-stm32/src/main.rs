//! The firmware image: an RTIC 2 application.
//!
//! | task | priority | what |
//! |---|---|---|
//! | `break_isr` (TIM1_BRK) | 16 | the hardware overcurrent tripped: note it, disarm (TIM1 has already cleared MOE) |
//! | `current_loop` (ADC1_2) | 15 | one `Drive::step` per PWM period, deadline check |
//! | `commission_poll` | 14 | while commissioning: the sequence's short part (`Sequence::advance`) once per PWM period, spawned by the current loop |
//! | LPUART1, SysTick | 3 | embassy's buffered UART, RTIC's timer queue |
//! | `supervisor` | 3 | watchdog (petted only while the current loop runs), LED, temperature conversion, inrush limiter |
//! | `console` | 2 | UART requests, replies, fault reports, telemetry; commissioning's lines |
//! | `idle` | 0 | commissioning's long evaluations (no lock held while they run) |
//!
//! The supervisor sits above the console, so no console work (a save, a
//! long reply) holds off the watchdog, which watches only the current
//! loop's liveness; the evaluations run below everything, so the console
//! keeps answering while they run.
//!
//! Every exception handler (HardFault, DefaultHandler, NMI, panic) puts the
//! inverter in its safe state first (`firmware_stm32::bridge::safe_state`),
//! records the cause for the next boot, and waits for the watchdog's reset.
//!
//! Commissioning (`firmware_stm32::commission`): the current loop never
//! runs any of it; `commission_poll` holds the drive's lock only for
//! `Sequence::advance` (copies and commands); the standstill fits and the
//! gain designs run in the idle task on a copy of the sequence, with no
//! lock held, so every task preempts them.
//!
//! On the host this file is a stub: build the image inside
//! `crates/firmware-stm32`.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!(
        "firmware-stm32: build the image with `cargo build --release --features <board>` in crates/firmware-stm32 (docs/boards.md)"
    );
}

#[cfg(target_os = "none")]
use defmt_rtt as _;

#[cfg(target_os = "none")]
rtic_monotonics::systick_monotonic!(Mono, 1_000);

/// Any panic: inverter off first, then report and stop (the watchdog then
/// resets the chip, and the reset is reported at boot).
#[cfg(target_os = "none")]
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    use firmware_stm32::bridge::CrashKind;
    firmware_stm32::hardware::enter_safe_state(CrashKind::Panic, 0);
    // The location and a message without arguments, through defmt: the
    // message's arguments would need core::fmt's Formatter (padding and
    // integer code, about 2 KB), which nothing else in the image links.
    let (file, line) = info.location().map_or(("?", 0), |l| (l.file(), l.line()));
    let message = info.message().as_str().unwrap_or("(formatted)");
    defmt::error!("panic at {=str}:{=u32}: {=str}", file, line, message);
    loop {
        cortex_m::asm::wfi();
    }
}

/// A HardFault (MemManage, BusFault and UsageFault are disabled and
/// escalate to it): the inverter off before anything else, as ST's G4
/// `HardFault_Handler` switches the PWM off first. cortex-m-rt's default
/// would loop with the bridge switching at its last duties until the
/// watchdog fired.
#[cfg(target_os = "none")]
#[cortex_m_rt::exception]
unsafe fn HardFault(ef: &cortex_m_rt::ExceptionFrame) -> ! {
    firmware_stm32::hardware::stop(firmware_stm32::bridge::CrashKind::HardFault, ef.pc())
}

/// An interrupt enabled without a handler: the same as a HardFault.
#[cfg(target_os = "none")]
#[cortex_m_rt::exception]
unsafe fn DefaultHandler(irqn: i16) {
    firmware_stm32::hardware::stop(firmware_stm32::bridge::CrashKind::Unhandled(irqn), 0)
}

/// The NMI: a double ECC error in a flash read (the settings store reading
/// a double word whose programming a power cut interrupted) is noted and
/// the read fails. The clock security system (the HSE failed: SYSCLK is on
/// HSI now, and TIM1 has had a system break) and any other source (SRAM
/// parity, an ECC error in code) stop the drive.
#[cfg(target_os = "none")]
#[cortex_m_rt::exception]
unsafe fn NonMaskableInt() {
    use embassy_stm32::pac;
    use firmware_stm32::bridge::CrashKind;
    if firmware_stm32::hardware::flash::on_nmi() {
        return;
    }
    let kind = if pac::RCC.cifr().read().cssf() {
        // Cleared, or the NMI would be taken again at once.
        pac::RCC.cicr().write(|w| w.set_cssc(true));
        CrashKind::ClockFailure
    } else {
        CrashKind::Nmi
    };
    firmware_stm32::hardware::stop(kind, 0);
}

#[cfg(target_os = "none")]
#[rtic::app(device = embassy_stm32, peripherals = false, dispatchers = [FDCAN2_IT0, FDCAN2_IT1, FDCAN3_IT0])]
mod app {
    use core::sync::atomic::{AtomicBool, AtomicU16, AtomicU32, Ordering};

    use cortex_m::peripheral::DWT;
    use embassy_stm32::pac;
    use embassy_stm32::usart::BufferedUart;
    use embassy_stm32::wdg::IndependentWatchdog;
    use embedded_io::{Read, ReadReady};
    use embedded_io_async::Write;
    use erl_core::hal::control_period;
    use erl_core::{Drive, FaultKind, Mode};
    use firmware_stm32::commission::Commissioning;
    use firmware_stm32::console::{Console, DriveAccess, LoopLoad};
    use firmware_stm32::hardware::board::{BUS_CODE, G474Board, NO_SAMPLE, TEMP_CODE, TEMPERATURE};
    use firmware_stm32::hardware::clock::{Clock, SYSCLK_HZ};
    use firmware_stm32::hardware::flash::{self as g4flash, G4Flash};
    use firmware_stm32::hardware::{self, init as setup_hw};
    use firmware_stm32::inrush::Inrush;
    use firmware_stm32::profile::{
        BoardProfile, IHM09M1_ON_NUCLEO_G474RE, SELECTED, TemperatureSensor,
    };
    use firmware_stm32::protocol::{MAX_LINE, OutLine};
    use firmware_stm32::store::{self, Store, format::board_id};
    use firmware_stm32::stream::{self, MAX_FRAME, Record};
    use heapless::Vec;
    use heapless::spsc::{Consumer, Producer, Queue};
    use rtic_monotonics::systick::prelude::*;

    use super::Mono;

    static PROFILE: BoardProfile = SELECTED;
    // `hardware::init::setup` wires exactly this routing: the profile the
    // image is built for must name it.
    const _: () = assert!(
        SELECTED.pins.same(&IHM09M1_ON_NUCLEO_G474RE),
        "the board profile's pin map is not the routing hardware::init implements"
    );
    /// The bus is charged and checked and the inrush limiter bypassed: the
    /// console lets the drive run.
    static POWER_READY: AtomicBool = AtomicBool::new(false);
    /// Current-loop runs, for the watchdog's liveness check.
    static HEARTBEAT: AtomicU32 = AtomicU32::new(0);
    /// Cycles of the last and of the longest current-loop run.
    static CYCLES_LAST: AtomicU32 = AtomicU32::new(0);
    static CYCLES_MAX: AtomicU32 = AtomicU32::new(0);
    /// The binary stream's decimation (0: off), set by the console's `b`
    /// request and read by the current loop.
    static STREAM_EVERY: AtomicU16 = AtomicU16::new(0);
    /// A commissioning is active: the current loop spawns
    /// `commission_poll` every period.
    static COMMISSIONING: AtomicBool = AtomicBool::new(false);
    /// The current loop's budget (cycles): 90 % of a PWM period, the rest
    /// for the UART interrupt and the tasks.
    const BUDGET: u32 = SYSCLK_HZ / PROFILE.pwm_hz * 9 / 10;

    #[shared]
    struct Shared {
        drive: Drive,
        /// The running commissioning (`commission_poll` and the console).
        commissioning: Commissioning,
    }

    #[local]
    struct Local {
        board: G474Board,
        clock: Clock,
        uart: BufferedUart<'static>,
        console: Console,
        wdg: IndependentWatchdog<'static, embassy_stm32::peripherals::IWDG>,
        led: embassy_stm32::gpio::Output<'static>,
        /// The inrush-limiter output.
        icl: embassy_stm32::gpio::Flex<'static>,
        /// Its controller.
        inrush: Inrush,
        /// Stream records from the current loop to the console: the loop
        /// only copies a record in (or drops it when the UART is behind);
        /// the console encodes and sends.
        stream_tx: Producer<'static, Record>,
        stream_rx: Consumer<'static, Record>,
        /// Periods until the next stream record.
        stream_count: u16,
        /// The settings store (flash bank 2).
        store: Store<G4Flash>,
        /// The store's boot report, sent when the console starts.
        boot_line: OutLine,
        /// The previous run's crash, if any, sent after it.
        crash_line: OutLine,
        /// The drivers that must outlive `init` (dropping one stops it).
        _hw: setup_hw::Hardware,
    }

    /// The drive through the RTIC lock.
    struct Locked<'a, L>(&'a mut L);

    impl<L: rtic::Mutex<T = Drive>> DriveAccess for Locked<'_, L> {
        fn with<R>(&mut self, f: impl FnOnce(&mut Drive) -> R) -> R {
            self.0.lock(f)
        }
    }

    /// The console's view: the drive and the commissioning, each through
    /// its own lock, each taken only for the closure.
    #[cfg_attr(not(feature = "board-commissioning"), allow(dead_code))]
    struct ConsoleLocks<'a, L, C>(&'a mut L, &'a mut C);

    impl<L: rtic::Mutex<T = Drive>, C: rtic::Mutex<T = Commissioning>> DriveAccess
        for ConsoleLocks<'_, L, C>
    {
        fn with<R>(&mut self, f: impl FnOnce(&mut Drive) -> R) -> R {
            self.0.lock(f)
        }

        fn commissioning<R>(&mut self, f: impl FnOnce(&mut Commissioning) -> R) -> Option<R> {
            // Without the feature the image holds no sequence: the console
            // answers `err commission unavailable`.
            #[cfg(feature = "board-commissioning")]
            return Some(self.1.lock(f));
            #[cfg(not(feature = "board-commissioning"))]
            {
                let _ = f;
                None
            }
        }
    }

    #[init(local = [
        tx: [u8; 512] = [0; 512],
        rx: [u8; 256] = [0; 256],
        stream: Queue<Record, 32> = Queue::new(),
    ])]
    fn init(cx: init::Context) -> (Shared, Local) {
        // The reset cause, before anything else touches it.
        let csr = pac::RCC.csr().read();
        let watchdog_reset = csr.iwdgrstf() || csr.wwdgrstf();
        pac::RCC.csr().modify(|w| w.set_rmvf(true));
        let crash = hardware::take_crash();

        let p = embassy_stm32::init(setup_hw::config());
        setup_hw::finish_clock_switch();
        // Halted by the debugger: TIM1 and the watchdog freeze too.
        pac::DBGMCU.apb2fzr().modify(|w| w.set_tim1(true));
        pac::DBGMCU.apb1lfzr().modify(|w| w.set_iwdg(true));

        let mut core = cx.core;
        core.DCB.enable_trace();
        DWT::unlock();
        core.DWT.enable_cycle_counter();
        Mono::start(core.SYST, SYSCLK_HZ);
        // The timer queue's SysTick handler below the interrupts (RTIC sets
        // only the priorities of the tasks it binds; SysTick would stay at 0,
        // above the current loop). NVIC 0xD0 is RTIC priority 3.
        // SAFETY: changing a priority cannot break a critical section here:
        // interrupts are disabled during `init`, and no lock is held.
        unsafe {
            core.SCB
                .set_priority(cortex_m::peripheral::scb::SystemHandler::SysTick, 0xD0);
        }

        let setup_hw::Setup {
            hw,
            uart,
            led,
            iwdg,
            icl,
            flash,
        } = setup_hw::setup(p, &PROFILE, cx.local.tx, cx.local.rx);

        // The settings: the newest valid slot of the store (checked and
        // built like a console `s`), or the built-in defaults with a warning.
        let pages = store::Pages::of(g4flash::flash_kib(), g4flash::dual_bank());
        let mut store = Store::new(G4Flash::new(flash, pages), board_id(&PROFILE), pages);
        let loaded = store.load();
        let mut boot_line = OutLine::new();
        if store::boot_report(&mut boot_line, &loaded, pages) {
            defmt::warn!("{=str}", boot_line.as_str());
        } else {
            defmt::info!("{=str}", boot_line.as_str());
        }
        // The drive, validated and built before any interrupt runs.
        let settings = loaded.settings.unwrap_or_else(|| PROFILE.drive_settings());
        let nameplate = loaded.nameplate;
        let cfg = match settings.try_build() {
            Ok(c) => c,
            // The shipped profile builds (a host test checks it), and the
            // store returns only settings that build.
            Err(_) => hardware::fatal(),
        };
        let mut drive = Drive::new(cfg);
        if watchdog_reset {
            drive.trip(FaultKind::WatchdogReset, erl_core::Instant::ZERO, 0.0, 0.0);
        }
        let mut crash_line = OutLine::new();
        if let Some(c) = crash {
            c.report(&mut crash_line);
            defmt::warn!("{=str}", crash_line.as_str());
        }
        defmt::info!(
            "erl-drive firmware: board {} ({}) at {} Hz PWM, watchdog reset: {}",
            PROFILE.id,
            PROFILE.name,
            PROFILE.pwm_hz,
            watchdog_reset
        );

        // The watchdog: 50 ms; petted only while the current loop runs.
        let mut wdg = IndependentWatchdog::new(iwdg, 50_000);
        wdg.unleash();

        let board = G474Board::new(&PROFILE, hw.arr);
        let (stream_tx, stream_rx) = cx.local.stream.split();
        console::spawn().ok();
        supervisor::spawn().ok();
        (
            Shared {
                drive,
                commissioning: Commissioning::new(),
            },
            Local {
                board,
                clock: Clock::new(),
                uart,
                console: {
                    let mut c = Console::new(&PROFILE, settings);
                    c.set_power_ready(false);
                    if let Some(n) = nameplate {
                        c.set_nameplate(n);
                    }
                    c
                },
                wdg,
                led,
                icl,
                inrush: Inrush::new(&PROFILE),
                stream_tx,
                stream_rx,
                stream_count: 0,
                store,
                boot_line,
                crash_line,
                _hw: hw,
            },
        )
    }

    /// The hardware overcurrent: TIM1 has cleared MOE already. BIF cannot
    /// be cleared while the break input stays active, so the interrupt
    /// disables itself; the board re-arms it once the input has released
    /// (`G474Board::is_tripped`).
    #[task(binds = TIM1_BRK_TIM15, priority = 16)]
    fn break_isr(_: break_isr::Context) {
        pac::TIM1.dier().modify(|w| w.set_bie(false));
        firmware_stm32::hardware::board::BREAK_SEEN.store(true, Ordering::Relaxed);
    }

    /// One PWM period: samples in, `Drive::step`, duties out, deadline.
    #[task(binds = ADC1_2, priority = 15, shared = [drive], local = [board, clock, stream_tx, stream_count])]
    fn current_loop(mut cx: current_loop::Context) {
        let t0 = DWT::cycle_count();
        let board = cx.local.board;
        board.read_adcs();
        let now = cx.local.clock.at(t0);
        board.now = now;
        let every = STREAM_EVERY.load(Ordering::Relaxed);
        let count = cx.local.stream_count;
        let tx = cx.local.stream_tx;
        cx.shared.drive.lock(|d| {
            let _ = control_period(d, board, now);
            // The bridge held this period's duties for its bootstrap
            // charge: the start begins again once it switches.
            if board.held() {
                d.restart_start();
            }
            // The stream: one record every `every` periods, copied, never
            // waited for (a full queue drops it; the gap in `k` shows it).
            if every != 0 {
                if *count == 0 {
                    *count = every;
                    let k = HEARTBEAT.load(Ordering::Relaxed);
                    let _ = tx.enqueue(Record::from_telemetry(k, &d.telemetry()));
                }
                *count -= 1;
            } else {
                *count = 0;
            }
        });
        let used = DWT::cycle_count().wrapping_sub(t0);
        if used > BUDGET || board.overrun() {
            use erl_core::hal::ThreePhasePwm;
            board.disable();
            let limit = BUDGET as f32 / SYSCLK_HZ as f32;
            cx.shared.drive.lock(|d| {
                d.trip(
                    FaultKind::DeadlineMissed,
                    now,
                    used as f32 / SYSCLK_HZ as f32,
                    limit,
                )
            });
        }
        CYCLES_LAST.store(used, Ordering::Relaxed);
        CYCLES_MAX.fetch_max(used, Ordering::Relaxed);
        HEARTBEAT.fetch_add(1, Ordering::Relaxed);
        // After the deadline check: the poll is not the loop's cost. A poll
        // still running (it cannot be: it is far shorter than a period)
        // makes the spawn fail, and the next period polls.
        if COMMISSIONING.load(Ordering::Relaxed) {
            let _ = commission_poll::spawn();
        }
    }

    /// While commissioning: the sequence's drive part, once per PWM period,
    /// below the current loop. The drive's lock is held for
    /// `Sequence::advance` only (copies, a stage's step, commands); the long
    /// evaluations run in the console task.
    #[task(priority = 14, shared = [drive, commissioning])]
    async fn commission_poll(cx: commission_poll::Context) {
        #[cfg(feature = "board-commissioning")]
        let running = (cx.shared.commissioning, cx.shared.drive).lock(|c, d| c.poll(d));
        #[cfg(not(feature = "board-commissioning"))]
        let running = {
            let _ = cx;
            false
        };
        if !running {
            COMMISSIONING.store(false, Ordering::Relaxed);
        }
    }

    /// Sends `line` and CRLF whole, once the previous line has left the
    /// UART; drops it if the UART does not drain within 50 ms.
    ///
    /// embassy-stm32 0.6's buffered `write` returns `Pending` without
    /// registering a waker when the ring lacks room for the whole slice, so
    /// a task that writes into a full ring would sleep forever. `flush`
    /// registers one and completes when the ring is empty; a line (at most
    /// 162 bytes) then fits the 512-byte ring at once.
    async fn send(uart: &mut BufferedUart<'static>, line: &OutLine) {
        let mut bytes: Vec<u8, 164> = Vec::new();
        let _ = bytes.extend_from_slice(line.as_bytes());
        let _ = bytes.extend_from_slice(b"\r\n");
        send_bytes(uart, &bytes).await;
    }

    /// The UART console.
    #[task(priority = 2, shared = [drive, commissioning], local = [uart, console, stream_rx, store, boot_line, crash_line])]
    async fn console(mut cx: console::Context) {
        let uart = cx.local.uart;
        let console = cx.local.console;
        let store = cx.local.store;
        send(uart, cx.local.boot_line).await;
        if !cx.local.crash_line.is_empty() {
            send(uart, cx.local.crash_line).await;
        }
        let mut line: Vec<u8, MAX_LINE> = Vec::new();
        let mut discarding = false;
        let mut out = OutLine::new();
        let mut next_telemetry = Mono::now();
        // Uptime (ms) in 64 bits: the 1 kHz SysTick instant is 32 bits and
        // wraps after 49.7 days; its differences do not.
        let mut uptime_ms: u64 = 0;
        let mut last = Mono::now();
        loop {
            // 1 kHz ticks are milliseconds; the wrapping difference is exact
            // across the 32-bit wrap (and fugit's `-` would panic there).
            let now = Mono::now();
            uptime_ms +=
                now.duration_since_epoch()
                    .as_millis()
                    .wrapping_sub(last.duration_since_epoch().as_millis()) as u64;
            last = now;
            console.set_power_ready(POWER_READY.load(Ordering::Relaxed));
            while uart.read_ready().unwrap_or(false) {
                let mut buf = [0u8; 32];
                let n = uart.read(&mut buf).unwrap_or(0);
                for &b in buf.iter().take(n) {
                    match b {
                        b'\n' | b'\r' => {
                            if discarding {
                                Console::too_long(&mut out);
                                discarding = false;
                            } else if line.is_empty() {
                                continue;
                            } else {
                                console.set_load(LoopLoad {
                                    last: CYCLES_LAST.load(Ordering::Relaxed),
                                    max: CYCLES_MAX.load(Ordering::Relaxed),
                                    budget: BUDGET,
                                });
                                console.handle_line_with(
                                    &line,
                                    &mut ConsoleLocks(
                                        &mut cx.shared.drive,
                                        &mut cx.shared.commissioning,
                                    ),
                                    Some(&mut *store),
                                    &mut out,
                                );
                                STREAM_EVERY.store(console.stream_decimation(), Ordering::Relaxed);
                            }
                            line.clear();
                            send(uart, &out).await;
                        }
                        _ if discarding => {}
                        _ => {
                            if line.push(b).is_err() {
                                discarding = true;
                                line.clear();
                            }
                        }
                    }
                }
            }
            if console.poll_fault(&mut Locked(&mut cx.shared.drive), &mut out) {
                send(uart, &out).await;
            }
            // Commissioning (its long evaluations run in `idle`): its
            // progress and result lines.
            {
                let mut both = ConsoleLocks(&mut cx.shared.drive, &mut cx.shared.commissioning);
                let active = both.commissioning(|c| c.is_active()).unwrap_or(false);
                COMMISSIONING.store(active, Ordering::Relaxed);
            }
            while console.poll_commission(
                &mut ConsoleLocks(&mut cx.shared.drive, &mut cx.shared.commissioning),
                &mut out,
            ) {
                send(uart, &out).await;
            }
            let hz = console.telemetry_hz();
            if hz > 0 && Mono::now() >= next_telemetry {
                next_telemetry = Mono::now() + (1000 / hz as u32).max(1).millis();
                Console::telemetry(&mut Locked(&mut cx.shared.drive), uptime_ms, &mut out);
                send(uart, &out).await;
            }
            while let Some(rec) = cx.local.stream_rx.dequeue() {
                let mut frame = [0u8; MAX_FRAME];
                let n = stream::encode(&rec, &mut frame);
                send_bytes(uart, &frame[..n]).await;
            }
            Mono::delay(1.millis()).await;
        }
    }

    /// Sends `bytes` (a line with its CRLF, or one binary stream frame: COBS,
    /// its own delimiters) once the UART has drained, as [`send`] says.
    async fn send_bytes(uart: &mut BufferedUart<'static>, bytes: &[u8]) {
        if Mono::timeout_after(50.millis(), uart.flush())
            .await
            .is_err()
        {
            return;
        }
        let _ = Mono::timeout_after(50.millis(), uart.write_all(bytes)).await;
    }

    /// Commissioning's long evaluations (the standstill fits, the gain
    /// design), on a copy of the sequence with no lock held, below every
    /// task: the console answers and the supervisor pets the watchdog while
    /// they run. Sleeps otherwise.
    #[idle(shared = [commissioning])]
    fn idle(cx: idle::Context) -> ! {
        #[cfg(feature = "board-commissioning")]
        let mut c = cx.shared.commissioning;
        #[cfg(not(feature = "board-commissioning"))]
        let _ = cx;
        loop {
            #[cfg(feature = "board-commissioning")]
            if let Some((generation, mut seq)) = c.lock(|c| c.job()) {
                seq.evaluate();
                c.lock(|c| c.finish_job(generation, seq));
                continue;
            }
            cortex_m::asm::wfi();
        }
    }

    /// The watchdog (petted only while the current loop runs), the LED, the
    /// temperature conversion, the inrush limiter. Above the console: no
    /// console work holds it off.
    #[task(priority = 3, shared = [drive], local = [wdg, led, icl, inrush])]
    async fn supervisor(mut cx: supervisor::Context) {
        let mut last_beat = HEARTBEAT.load(Ordering::Relaxed);
        let mut tick = 0u32;
        loop {
            Mono::delay(10.millis()).await;
            let beat = HEARTBEAT.load(Ordering::Relaxed);
            if beat != last_beat {
                cx.local.wdg.pet();
            }
            last_beat = beat;
            // The heatsink sensor: NaN (no reading) without a sensor or before the
            // first conversion; +∞ for a code at a rail (open or shorted
            // sensor), which trips OverTemperature.
            let code = TEMP_CODE.load(Ordering::Relaxed);
            let no_sensor = PROFILE.temperature_sensor == TemperatureSensor::None;
            let t = if no_sensor || code == NO_SAMPLE {
                f32::NAN
            } else {
                PROFILE.temperature(code as u16).unwrap_or(f32::INFINITY)
            };
            TEMPERATURE.store(t.to_bits(), Ordering::Relaxed);
            // The inrush limiter: bypassed only once the bus is charged and
            // checked; the drive may run after the relay has settled.
            let bus = BUS_CODE.load(Ordering::Relaxed);
            let u_dc = (bus != NO_SAMPLE).then(|| PROFILE.bus_voltage(bus as u16));
            let inrush = &mut *cx.local.inrush;
            inrush.step(u_dc, 10);
            match inrush.pin_high() {
                Some(true) => cx.local.icl.set_high(),
                Some(false) => cx.local.icl.set_low(),
                None => {}
            }
            POWER_READY.store(inrush.ready(), Ordering::Relaxed);
            // LD2: off idle, on running, 2.5 Hz blink on a fault.
            tick = tick.wrapping_add(1);
            let mode = cx.shared.drive.lock(|d| d.mode());
            let on = match mode {
                Mode::Idle => false,
                Mode::Fault => (tick / 20).is_multiple_of(2),
                _ => true,
            };
            if on {
                cx.local.led.set_high();
            } else {
                cx.local.led.set_low();
            }
        }
    }
}
