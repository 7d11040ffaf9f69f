//! Board profiles: everything that depends on the inverter board, as data.
//!
//! Another inverter is a new [`BoardProfile`], not new code: its current and
//! bus scaling (with the sign of the current sense), temperature sensor,
//! dead time, sampling window, limits, inrush limiter and its pin map.
//!
//! Sources (each value below names its own):
//! - `[WB-HV]`, `[WB-LV]`: ST's Motor Control Workbench power-board
//!   descriptions in X-CUBE-MCSDK 5.4.3,
//!   `Utilities/PC_Software/STMCWB/assets/xml/board/power/STEVAL-IHM023V3-3Sh-HV.xml`
//!   and `…-3Sh-LV.xml` (public mirror: github.com/anyway-blows/ST_MCSDK_FULL_5.4.3).
//! - `[WB-IPM15B]`: `…/board/power/STEVAL-IPM15B-3Sh.xml`, same tree.
//! - `[PROF]`: ST Motor Profiler database,
//!   `Utilities/PC_Software/STMotorProfiler/resources/assets/db/db.xml`.
//! - `[R3G4]`: ST's three-shunt driver for G4,
//!   `Middlewares/ST/MotorControl/MCSDK/MCLib/G4xx/Src/r3_2_g4xx_pwm_curr_fdbk.c`:
//!   "Ia = PhaseAOffset - ADC converted value".
//! - `[DEMO]`: ST's G474 demo for this inverter,
//!   `Projects/STM32G474E-EVAL/Demonstration/EvalG474E_3Shunt_IHM23v3_HAL/`.
//! - `[ICL]`: `Middlewares/ST/MotorControl/MCSDK/MCLib/Any/Src/inrush_current_limiter.c`.
//! - `[UM1823]`: ST UM1823 (STEVAL-IHM023V3), introduction: "125 VDC to
//!   400 VDC … low-voltage DC applications up to 35 VDC".
//! - `[G431RB]`: `…/STMCWB/assets/xml/board/control/NUCLEO-G431RB.xml` (the
//!   MB1367 Nucleo-64 board, shared with the NUCLEO-G474RE).
//!
//! `docs/boards.md` lists every fact with its source and what could not be
//! confirmed.

use core::fmt;

use erl_core::{CurrentSensing, DriveSettings};

/// A raw ADC conversion result (right-aligned, 0..=`adc_max`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct AdcCode(pub u16);

/// A heatsink temperature sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TemperatureSensor {
    /// No sensor on the board.
    None,
    /// A linear sensor as ST's Workbench describes it: `v0` volts at `t0`
    /// °C, rising `slope` volts per °C (T = T0 + (V − V0)/slope).
    Linear {
        /// Output at `t0` (V).
        v0: f32,
        /// Reference temperature (°C).
        t0: f32,
        /// Sensitivity (V/°C), > 0: the voltage rises with temperature.
        slope: f32,
    },
}

/// The inrush-current limiter (NTC bypass relay) driven from the MC
/// connector. In ST's terms the limiter is *active* while it limits (relay
/// open, NTC in series) and *inactive* once bypassed `[ICL]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InrushLimiter {
    /// The limiter is active (limiting) with its pin low: bypass is the pin
    /// high.
    pub active_low: bool,
    /// Time the relay needs after the bypass command before the drive may
    /// start (ms).
    pub settle_ms: u32,
}

/// Which NUCLEO-G474RE pin carries each signal, as text (for the docs, the
/// `i` reply and host-sim's `boards`); `hw::init` implements exactly
/// [`IHM09M1_ON_NUCLEO_G474RE`] and checks it at compile time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PinMap {
    /// TIM1_CH1 / CH2 / CH3: U, V, W high-side inputs.
    pub pwm_high: [&'static str; 3],
    /// TIM1_CH1N / CH2N / CH3N: U, V, W low-side inputs.
    pub pwm_low: [&'static str; 3],
    /// TIM1_BKIN (break 1) input for the overcurrent / emergency stop.
    pub fault_bkin: &'static str,
    /// TIM1_BKIN2 (break 2) input, armed too: the routing of the MC
    /// connector's pin 1 to the morpho header is not confirmed.
    pub fault_bkin2: &'static str,
    /// Phase-current ADC inputs a, b, c.
    pub current: [&'static str; 3],
    /// DC-bus voltage ADC input.
    pub bus_voltage: &'static str,
    /// Heatsink temperature ADC input.
    pub temperature: &'static str,
    /// Encoder A, B (TIM2_CH1/CH2) and Z (not used by the drive).
    pub encoder: [&'static str; 3],
    /// Inrush-limiter (NTC bypass relay) output.
    pub inrush: &'static str,
    /// Pins the routing of a previous version drove and that must stay
    /// inputs with pull-ups until continuity is checked.
    pub held_inputs: [&'static str; 4],
}

/// The routing of the NUCLEO-G474RE to the 34-pin MC connector through the
/// X-NUCLEO-IHM09M1, as far as ST's data supports it (`docs/boards.md`,
/// "Pin routing": UM1970's own table was not available; continuity-check
/// before power).
pub const IHM09M1_ON_NUCLEO_G474RE: PinMap = PinMap {
    // [G431RB] "DIO - MCT - Pin - CH1/CH2/CH3" default A8, A9, A10.
    pwm_high: ["PA8", "PA9", "PA10"],
    // [G431RB] "DIO - MCT - Pin - CH1N" A7, "CH2N" B0, "CH3N" B1 (the same
    // defaults in NUCLEO-F303RE/F401RE/F446RE/L476RG.xml).
    pwm_low: ["PA7", "PB0", "PB1"],
    // NUCLEO-F401RE/F446RE.xml default BKIN "A6"; ST's NUCLEO-G431RB +
    // IHM08M1 demo: "PA6 … TIM1_BKIN".
    fault_bkin: "PA6",
    // [G431RB] "DIO - MCT - Pin - BKIN" default A11 (TIM1_BKIN2 on G4).
    fault_bkin2: "PA11",
    // NUCLEO-F303RE.xml: phase U "ADC1_IN1 (A0)", V "ADC12_IN7 (C1)",
    // W "ADC12_IN6 (C0)".
    current: ["PA0", "PC1", "PC0"],
    // NUCLEO-F303RE.xml: bus "ADC1_IN2 (A1)".
    bus_voltage: "PA1",
    // NUCLEO-F303RE.xml: temperature "ADC12_IN8 (C2)".
    temperature: "PC2",
    // [G431RB] encoder TIM2 "A15", "B3"; Hall CH3 "B10".
    encoder: ["PA15", "PB3", "PB10"],
    // [G431RB] "DIO - ICL - Port" GPIOC, "Pin" C10.
    inrush: "PC10",
    held_inputs: ["PB12", "PB13", "PB14", "PB15"],
};

impl PinMap {
    /// Every signal and its pin, in a fixed order.
    pub const fn signals(&self) -> [(&'static str, &'static str); 17] {
        [
            ("pwm_u_high", self.pwm_high[0]),
            ("pwm_v_high", self.pwm_high[1]),
            ("pwm_w_high", self.pwm_high[2]),
            ("pwm_u_low", self.pwm_low[0]),
            ("pwm_v_low", self.pwm_low[1]),
            ("pwm_w_low", self.pwm_low[2]),
            ("fault_bkin", self.fault_bkin),
            ("fault_bkin2", self.fault_bkin2),
            ("current_a", self.current[0]),
            ("current_b", self.current[1]),
            ("current_c", self.current[2]),
            ("bus_voltage", self.bus_voltage),
            ("temperature", self.temperature),
            ("encoder_a", self.encoder[0]),
            ("encoder_b", self.encoder[1]),
            ("encoder_z", self.encoder[2]),
            ("inrush_limiter", self.inrush),
        ]
    }

    /// Field-for-field equality, usable in `const` checks.
    pub const fn same(&self, other: &PinMap) -> bool {
        let a = self.signals();
        let b = other.signals();
        let mut i = 0;
        while i < a.len() {
            if !str_eq(a[i].1, b[i].1) {
                return false;
            }
            i += 1;
        }
        true
    }
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The scaling, ratings and limits of one inverter board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardProfile {
    /// Name, reported by `i`.
    pub name: &'static str,
    /// Short name for host-sim's `--board`.
    pub id: &'static str,
    /// Shunt resistance (Ω).
    pub shunt: f32,
    /// Amplifier gain magnitude (V/V), as the vendor documents it.
    pub amp_gain: f32,
    /// The code falls as the phase current (into the motor) rises: low-side
    /// shunts into a non-inverting amplifier, ST's `Ia = offset − code`.
    pub sense_inverted: bool,
    /// Amplifier output at zero current (V). The drive calibrates the real
    /// offset at start; this sets the measurable range.
    pub amp_bias: f32,
    /// ADC reference (V).
    pub v_ref: f32,
    /// Largest ADC code (4095 for 12 bits).
    pub adc_max: u16,
    /// DC-bus divider ratio: pin voltage per bus volt.
    pub bus_divider: f32,
    /// Dead time (ns).
    pub dead_time_ns: u32,
    /// The board's minimum dead time (ns).
    pub min_dead_time_ns: u32,
    /// Ringing after a switching edge (ns, ST's Tnoise).
    pub t_noise_ns: u32,
    /// Settling of the current amplifier (ns, ST's Trise).
    pub t_rise_ns: u32,
    /// The gate driver's low-side inputs are active low (the L6390's `LIN`
    /// is): TIM1 then inverts CHxN and holds them high while off.
    pub low_side_active_low: bool,
    /// PWM frequency (Hz).
    pub pwm_hz: u32,
    /// The board's hardware overcurrent trip (A).
    pub i_hw_trip: f32,
    /// The board's rated peak output current (A).
    pub i_rated_peak: f32,
    /// Software overcurrent threshold (A): below the hardware trip.
    pub i_phase_max: f32,
    /// DC-bus overvoltage trip (V): at or below the rated maximum.
    pub u_dc_max: f32,
    /// DC-bus undervoltage trip while running (V).
    pub u_dc_min: f32,
    /// The board's rated bus range (V): [min, max].
    pub u_dc_rated: [f32; 2],
    /// Heatsink sensor.
    pub temperature_sensor: TemperatureSensor,
    /// Over-temperature threshold (°C): at or below the vendor's maximum.
    pub temperature_max: f32,
    /// Inrush limiter on the MC connector, if the board has one in use.
    pub inrush: Option<InrushLimiter>,
    /// Encoder lines per revolution (×4 decoding).
    pub encoder_lines: u32,
    /// Which MCU pin carries each signal.
    pub pins: &'static PinMap,
}

/// The profile the firmware is built with (cargo features pick another).
#[cfg(not(any(feature = "board-ihm023v3-lv", feature = "board-ipm15b")))]
pub const DEFAULT: BoardProfile = STEVAL_IHM023V3;
/// The profile the firmware is built with (cargo features pick another).
#[cfg(feature = "board-ihm023v3-lv")]
pub const DEFAULT: BoardProfile = STEVAL_IHM023V3_LV;
/// The profile the firmware is built with (cargo features pick another).
#[cfg(all(feature = "board-ipm15b", not(feature = "board-ihm023v3-lv")))]
pub const DEFAULT: BoardProfile = STEVAL_IPM15B;

/// Every shipped profile.
pub const ALL: [BoardProfile; 3] = [STEVAL_IHM023V3, STEVAL_IHM023V3_LV, STEVAL_IPM15B];

// The shipped profiles are checked when the firmware compiles.
const _: () = {
    let mut i = 0;
    while i < ALL.len() {
        if ALL[i].check().is_err() {
            panic!("a board profile is invalid: run `cargo test -p firmware-stm32`");
        }
        i += 1;
    }
};

/// A board profile that the firmware cannot use: the field, and what it
/// must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProfileError {
    /// The field of [`BoardProfile`].
    pub field: &'static str,
    /// What it must be.
    pub requirement: &'static str,
}

/// The system clock, which TIM1 runs from (Hz). Its period register is 16
/// bits, counting up and down.
pub const F_TIM_HZ: u32 = 170_000_000;

/// ST's STEVAL-IHM023V3 (1 kW, STGP10H60DF IGBTs with L6390 drivers, three
/// shunts) in its high-voltage configuration, behind the X-NUCLEO-IHM09M1
/// on a NUCLEO-G474RE. Values from ST's data, not measured on a board.
pub const STEVAL_IHM023V3: BoardProfile = BoardProfile {
    name: "STEVAL-IHM023V3 (HV) + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ihm023v3",
    // [WB-HV] "Shunt resistor(s) value" = "0.15"; [DEMO] .stmcx "0.15".
    shunt: 0.15,
    // [WB-HV] "Amplifying network gain" = "1.7".
    amp_gain: 1.7,
    // [R3G4] "Ia = PhaseAOffset - ADC converted value".
    sense_inverted: true,
    // Derived from [WB-HV] "SettParamGain" R1 = 1000, R2 = 3300, R3 = 820,
    // R4 = 1000, R5 = 3300, Vm = 3.3: V+ = (Vs/R1 + Vm/R2)/(1/R1 + 1/R2 +
    // 1/R3), ×(1 + R5/R4) = 1.705·Vs + 1.705 V (gain 1.705 ≈ ST's 1.7).
    amp_bias: 1.705,
    // NUCLEO-G474RE: VDDA = VREF+ = 3.3 V; 12-bit ADC.
    v_ref: 3.3,
    adc_max: 4095,
    // [WB-HV] "R1" = "940" (kΩ), "R2" = "7.5" (kΩ): 7.5/947.5 = 1/126.33;
    // [DEMO] .stmcx "Bus voltage divider" = "126.33333333333333".
    bus_divider: 7.5 / 947.5,
    // [WB-HV] "Min dead-time" = "700" ns; [DEMO] "Dead time" = "800". 1 µs
    // keeps 300 ns of margin.
    dead_time_ns: 1000,
    min_dead_time_ns: 700,
    // [WB-HV] "Tnoise" = "2000", "Trise" = "2000" (ns).
    t_noise_ns: 2000,
    t_rise_ns: 2000,
    // [WB-HV] "U/V/W Driver Low side driving signal polarity" = 0 "Active
    // low", high side = 1 "Active high"; [DEMO] OCNPolarity LOW.
    low_side_active_low: true,
    pwm_hz: 5000,
    // [WB-HV] "Expected over-current threshold" = "6.25" (A).
    i_hw_trip: 6.25,
    // [PROF] "Output peak current" max "6.5" (A).
    i_rated_peak: 6.5,
    // 90 % of the hardware trip: the software trip acts first.
    i_phase_max: 5.6,
    // [WB-HV] "Max rated voltage" = "350" V; the trip is at ST's rating,
    // inside UM1823's 400 V.
    u_dc_max: 350.0,
    // [WB-HV] "Min rated voltage" = "125" V, less 10 % for ripple.
    u_dc_min: 112.0,
    // [UM1823] / [WB-HV] dc_input_voltage min "125" max "400"; [PROF] "Bus
    // voltage" 125..400.
    u_dc_rated: [125.0, 400.0],
    // [WB-HV] "Temperature sensing - V0" = "875" mV, "T0" = "25", "Ratio
    // V/T" = "28" mV/°C.
    temperature_sensor: TemperatureSensor::Linear {
        v0: 0.875,
        t0: 25.0,
        slope: 0.028,
    },
    // [WB-HV] "Max working temperature on sensor" = "70" °C.
    temperature_max: 70.0,
    // [WB-HV] "Inrush current limiter enable" = "true", polarity = 0 "Active
    // low"; [DEMO] drives M1_ICL_SHUT_OUT low at init. The settle time is
    // this project's choice (not found in ST's data).
    inrush: Some(InrushLimiter {
        active_low: true,
        settle_ms: 100,
    }),
    encoder_lines: 2500,
    pins: &IHM09M1_ON_NUCLEO_G474RE,
};

/// The STEVAL-IHM023V3 reconfigured for low-voltage DC ([UM1823]: "up to
/// 35 VDC"); ST's LV description rates it 18–32 V, nominal 24 V. Everything
/// else as [`STEVAL_IHM023V3`] ([WB-LV] repeats the HV values).
pub const STEVAL_IHM023V3_LV: BoardProfile = BoardProfile {
    name: "STEVAL-IHM023V3 (LV, <=35 V) + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ihm023v3-lv",
    // [WB-LV] "Max rated voltage" = "32".
    u_dc_max: 32.0,
    // [WB-LV] "Min rated voltage" = "18", less 10 %.
    u_dc_min: 16.2,
    // [WB-LV] "Min rated voltage" = "18"; [WB-LV] dc_input_voltage max "35"
    // and [UM1823] "up to 35 VDC".
    u_dc_rated: [18.0, 35.0],
    ..STEVAL_IHM023V3
};

/// ST's STEVAL-IPM15B (STGIB15CH60TS-L, 15 A / 600 V SLLIMM IPM, three
/// shunts) behind the X-NUCLEO-IHM09M1 on a NUCLEO-G474RE: the board that
/// can drive the paper's 3 kW motor. Values from ST's data, not measured.
pub const STEVAL_IPM15B: BoardProfile = BoardProfile {
    name: "STEVAL-IPM15B + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    id: "steval-ipm15b",
    // [WB-IPM15B] "Shunt resistor(s) value" = "0.04".
    shunt: 0.04,
    // [WB-IPM15B] "Amplifying network gain" = "2.1".
    amp_gain: 2.1,
    // [R3G4]: the same driver, the same low-side shunts.
    sense_inverted: true,
    // Derived from [WB-IPM15B] "SettParamGain" R1 = 1000, R2 = 2100, R4 =
    // 1000, R5 = 2100, R3 unused, Vm = 1.6: (Vs·R2 + Vm·R1)/(R1 + R2)·(1 +
    // R5/R4) = 2.1·Vs + 1.6 V (gain exactly ST's 2.1).
    amp_bias: 1.6,
    v_ref: 3.3,
    adc_max: 4095,
    // [WB-IPM15B] "R1" = "940", "R2" = "7.5", "Bus voltage divider" "126".
    bus_divider: 7.5 / 947.5,
    // [WB-IPM15B] "Min dead-time" = "700" ns.
    dead_time_ns: 1000,
    min_dead_time_ns: 700,
    // [WB-IPM15B] "Tnoise" = "2000", "Trise" = "1500" (ns).
    t_noise_ns: 2000,
    t_rise_ns: 1500,
    // [WB-IPM15B] "U/V/W Driver High side" and "Low side driving signal
    // polarity" = 1 "Active high".
    low_side_active_low: false,
    pwm_hz: 5000,
    // [WB-IPM15B] "Expected over-current threshold" = "13" (comparator
    // "0.52" V over "Over current network gain" "0.04" V/A).
    i_hw_trip: 13.0,
    // [WB-IPM15B] features output_current max "15"; [PROF] "Output peak
    // current" max "20" A. The IPM's 15 A is the rating used.
    i_rated_peak: 15.0,
    // Below the 13 A hardware trip.
    i_phase_max: 12.0,
    // [WB-IPM15B] "Max rated voltage" = "400"; dc_input_voltage max "400".
    u_dc_max: 400.0,
    // [WB-IPM15B] dc_input_voltage min "125", less 10 %.
    u_dc_min: 112.0,
    // [WB-IPM15B] dc_input_voltage 125..400; [PROF] "Bus voltage" 125..400.
    u_dc_rated: [125.0, 400.0],
    // [WB-IPM15B] "Temperature sensing - V0" = "1400" mV, "T0" = "25",
    // "Ratio V/T" = "19" mV/°C.
    temperature_sensor: TemperatureSensor::Linear {
        v0: 1.4,
        t0: 25.0,
        slope: 0.019,
    },
    // [WB-IPM15B] "Max working temperature on sensor" = "70" °C.
    temperature_max: 70.0,
    // [WB-IPM15B] "Inrush current limiter enable" = "false".
    inrush: None,
    encoder_lines: 2500,
    pins: &IHM09M1_ON_NUCLEO_G474RE,
};

const fn err(field: &'static str, requirement: &'static str) -> Result<(), ProfileError> {
    Err(ProfileError { field, requirement })
}

const fn positive(v: f32) -> bool {
    v.is_finite() && v > 0.0
}

impl BoardProfile {
    /// Checks the profile: every field in a range the hardware set-up and the
    /// scaling can use, and the limits inside the board's ratings. `const`,
    /// so that the shipped profiles are checked at compile time.
    pub const fn check(&self) -> Result<(), ProfileError> {
        // Centre-aligned: ARR = f_tim / (2 f_pwm) must fit 16 bits.
        if self.pwm_hz < 1_300 || self.pwm_hz > 40_000 {
            return err(
                "pwm_hz",
                "in 1300..=40000 Hz (TIM1's 16-bit period at 170 MHz; the fastest loop)",
            );
        }
        // Dead time: at least the board's minimum, at most 10 µs and 5 % of
        // the period.
        let period_ns = 1_000_000_000 / self.pwm_hz;
        if self.dead_time_ns < self.min_dead_time_ns
            || self.dead_time_ns == 0
            || self.dead_time_ns > 10_000
            || self.dead_time_ns * 20 > period_ns
        {
            return err(
                "dead_time_ns",
                "at least min_dead_time_ns, in 1..=10000 ns and at most 5 % of the PWM period",
            );
        }
        // The sampling window must leave most of the period usable.
        if self.min_low_side_window_ns() * 8 > period_ns {
            return err(
                "t_noise_ns",
                "dead time + Tnoise + Trise at most 1/8 of the PWM period",
            );
        }
        if !positive(self.shunt) {
            return err("shunt", "finite and > 0 Ω");
        }
        if !positive(self.amp_gain) {
            return err("amp_gain", "finite and > 0 (the sign is sense_inverted)");
        }
        if !positive(self.v_ref) || self.v_ref > 3.6 {
            return err("v_ref", "in (0, 3.6] V");
        }
        if !(self.amp_bias > 0.0 && self.amp_bias < self.v_ref) {
            return err("amp_bias", "in (0, v_ref) V");
        }
        if self.adc_max < 255 {
            return err("adc_max", "at least 255 (8 bits)");
        }
        if !(self.bus_divider > 0.0 && self.bus_divider <= 1.0) {
            return err("bus_divider", "in (0, 1]");
        }
        if !(positive(self.i_hw_trip) && positive(self.i_rated_peak)) {
            return err("i_hw_trip", "i_hw_trip and i_rated_peak finite and > 0 A");
        }
        if !(positive(self.i_phase_max)
            && self.i_phase_max < self.i_hw_trip
            && self.i_phase_max <= self.i_rated_peak
            && self.i_phase_max < self.current_full_scale())
        {
            return err(
                "i_phase_max",
                "> 0 A, below the hardware trip and the measurable range, at most the rated peak",
            );
        }
        if !(positive(self.u_dc_rated[0]) && self.u_dc_rated[0] < self.u_dc_rated[1]) {
            return err("u_dc_rated", "0 < min < max V");
        }
        if !(positive(self.u_dc_max)
            && self.u_dc_max <= self.u_dc_rated[1]
            && self.u_dc_max <= self.bus_full_scale())
        {
            return err(
                "u_dc_max",
                "> 0 V, at most the rated maximum and the measurable bus voltage",
            );
        }
        if !(positive(self.u_dc_min) && self.u_dc_min < self.u_dc_max) {
            return err("u_dc_min", "in (0, u_dc_max) V");
        }
        if let TemperatureSensor::Linear { v0, t0, slope } = self.temperature_sensor
            && !(v0 > 0.0 && v0 < self.v_ref && t0.is_finite() && positive(slope))
        {
            return err(
                "temperature_sensor",
                "v0 in (0, v_ref) V, t0 finite, slope finite and > 0 V/°C",
            );
        }
        if !positive(self.temperature_max) {
            return err("temperature_max", "finite and > 0 °C");
        }
        if self.encoder_lines == 0 || self.encoder_lines > 1 << 28 {
            return err("encoder_lines", "in 1..=2^28");
        }
        Ok(())
    }

    /// TIM1's auto-reload value: half the period in timer ticks.
    pub const fn arr(&self) -> u16 {
        (F_TIM_HZ / (2 * self.pwm_hz)) as u16
    }

    /// Volts per ADC code.
    const fn volts_per_code(&self) -> f32 {
        self.v_ref / self.adc_max as f32
    }

    /// The signed sense transresistance (V at the ADC pin per A into the
    /// motor): negative for an inverting current sense.
    pub const fn sense_volts_per_amp(&self) -> f32 {
        let r = self.shunt * self.amp_gain;
        if self.sense_inverted { -r } else { r }
    }

    /// Amperes per ADC code, signed as the firmware converts (negative: the
    /// code falls as the current rises).
    pub const fn amps_per_code(&self) -> f32 {
        self.volts_per_code() / self.sense_volts_per_amp()
    }

    /// The phase current (A, positive into the motor) of an ADC code, offset
    /// not removed (the drive calibrates it): (V − bias)/(±R·G).
    pub fn current(&self, code: u16) -> f32 {
        let v = code as f32 * self.volts_per_code();
        (v - self.amp_bias) / self.sense_volts_per_amp()
    }

    /// The measurable current range (A): the currents at the codes 0 and
    /// `adc_max`, smaller first.
    pub const fn current_range(&self) -> [f32; 2] {
        let at0 = -self.amp_bias / self.sense_volts_per_amp();
        let at_max = (self.v_ref - self.amp_bias) / self.sense_volts_per_amp();
        if at0 < at_max {
            [at0, at_max]
        } else {
            [at_max, at0]
        }
    }

    /// The largest |current| measurable in both directions (A).
    pub const fn current_full_scale(&self) -> f32 {
        let [lo, hi] = self.current_range();
        let lo = -lo;
        if lo < hi { lo } else { hi }
    }

    /// The DC-bus voltage of an ADC code (V).
    pub fn bus_voltage(&self, code: u16) -> f32 {
        code as f32 * self.volts_per_code() / self.bus_divider
    }

    /// The largest measurable bus voltage (V).
    pub const fn bus_full_scale(&self) -> f32 {
        self.v_ref / self.bus_divider
    }

    /// The temperature (°C) of a sensor code, `None` without a sensor or for
    /// a code at a rail (open or shorted sensor).
    pub fn temperature(&self, code: u16) -> Option<f32> {
        if code == 0 || code >= self.adc_max {
            return None;
        }
        self.temperature_at_volts(code as f32 * self.volts_per_code())
    }

    /// The temperature (°C) at the sensor voltage `v` (V): T0 + (V − V0)/slope.
    pub fn temperature_at_volts(&self, v: f32) -> Option<f32> {
        match self.temperature_sensor {
            TemperatureSensor::None => None,
            TemperatureSensor::Linear { v0, t0, slope } => Some(t0 + (v - v0) / slope),
        }
    }

    /// The sensor voltage (V) at `t` °C (the inverse of
    /// [`temperature_at_volts`](Self::temperature_at_volts)).
    pub fn temperature_volts(&self, t: f32) -> Option<f32> {
        match self.temperature_sensor {
            TemperatureSensor::None => None,
            TemperatureSensor::Linear { v0, t0, slope } => Some(v0 + (t - t0) * slope),
        }
    }

    /// The shortest low-side conduction before the sample that gives a
    /// valid shunt reading (ns): dead time + Tnoise + Trise.
    pub const fn min_low_side_window_ns(&self) -> u32 {
        self.dead_time_ns + self.t_noise_ns + self.t_rise_ns
    }

    /// The shortest low-side conduction, as a fraction of the PWM period,
    /// for a valid sample at the counter peak: the low side conducts
    /// (1 − d)·T centred on the peak, so half of it, less the dead time,
    /// precedes the sample; it must cover Tnoise + Trise. The result is
    /// 2·(t_dead + Tnoise + Trise)/T.
    pub fn min_low_side_window(&self) -> f32 {
        2.0 * self.min_low_side_window_ns() as f32 * 1e-9 * self.pwm_hz as f32
    }

    /// The PWM period (s).
    pub fn t_s(&self) -> f32 {
        1.0 / self.pwm_hz as f32
    }

    /// The drive's settings for this board: the shipped digital drive
    /// ([`DriveSettings::digital`]) with this board's period, limits,
    /// encoder and sampling window. The three shunts are sampled at the
    /// counter peak every period, and the drive uses the two phases whose
    /// low-side windows are widest ([`CurrentSensing::Selected`] with
    /// [`min_low_side_window`](Self::min_low_side_window)), so the duty is
    /// not limited: the full range 0…1 (the linear range u_dc/√3 and, with
    /// the drive's hexagon limit, beyond).
    pub fn drive_settings(&self) -> DriveSettings {
        let mut s = DriveSettings::digital(self.t_s());
        s.encoder_counts_per_rev = 4 * self.encoder_lines;
        s.limits.i_phase_max = self.i_phase_max;
        s.limits.i_sense_full_scale = self.current_full_scale() * 0.98;
        s.limits.u_dc_max = self.u_dc_max;
        s.limits.u_dc_min = self.u_dc_min;
        s.limits.temperature_max = self.temperature_max;
        s.svm.duty_max = 1.0;
        s.sensing = CurrentSensing::Selected {
            min_window: self.min_low_side_window(),
        };
        s
    }

    /// Checks a motor and its drive against this board at settings
    /// validation: the peak phase current the drive can command (√(i_sd² +
    /// i_sq_max²), with i_sd = ψ_r*/L_m) must fit the board's software
    /// trip, and the steady-state voltage at `omega_m` (rad/s, mechanical)
    /// with that current must fit the modulator's linear range at the
    /// board's largest allowed bus (u_dc_max/√3 per phase).
    pub fn check_motor(&self, s: &DriveSettings, omega_m: f32) -> Result<(), BoardMismatch> {
        let need = MotorDemand::of(s, omega_m);
        if need.i_sd >= self.i_phase_max {
            return Err(BoardMismatch::Magnetizing {
                i_sd: need.i_sd,
                i_board: self.i_phase_max,
                i_hw_trip: self.i_hw_trip,
            });
        }
        if need.i_peak > self.i_phase_max {
            let i_sq_allowed = libm::sqrtf(
                self.i_phase_max * self.i_phase_max * 0.95 * 0.95 - need.i_sd * need.i_sd,
            );
            return Err(BoardMismatch::Current {
                i_sd: need.i_sd,
                i_sq: need.i_sq,
                i_peak: need.i_peak,
                i_board: self.i_phase_max,
                i_hw_trip: self.i_hw_trip,
                i_sq_allowed,
            });
        }
        if need.u_dc > self.u_dc_max {
            return Err(BoardMismatch::Voltage {
                omega_m,
                u_dc_needed: need.u_dc,
                u_dc_board: self.u_dc_max,
            });
        }
        Ok(())
    }

    /// [`check_motor`](Self::check_motor), derating what can be derated:
    /// a torque-current limit that does not fit is lowered to what does
    /// (5 % below the trip); a magnetizing current or a voltage that does
    /// not fit is refused.
    pub fn derate(&self, s: &DriveSettings, omega_m: f32) -> Result<DriveSettings, BoardMismatch> {
        match self.check_motor(s, omega_m) {
            Ok(()) => Ok(*s),
            Err(BoardMismatch::Current { i_sq_allowed, .. }) => {
                let mut d = *s;
                d.speed.i_sq_max = d.speed.i_sq_max.min(i_sq_allowed);
                d.position.i_sq_max = d.position.i_sq_max.min(i_sq_allowed);
                self.check_motor(&d, omega_m).map(|()| d)
            }
            Err(e) => Err(e),
        }
    }
}

/// What a motor and its drive settings ask of a board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorDemand {
    /// Magnetizing current ψ_r*/L_m (A).
    pub i_sd: f32,
    /// The largest torque current the drive commands (A).
    pub i_sq: f32,
    /// Peak phase current √(i_sd² + i_sq²) (A).
    pub i_peak: f32,
    /// Bus voltage for the steady-state voltage at the speed asked (V).
    pub u_dc: f32,
}

impl MotorDemand {
    /// The demand of `s` at `omega_m` (rad/s): steady state in the rotor-flux
    /// frame, u_sd = R_s·i_sd − ω_e·σL_s·i_sq, u_sq = R_s·i_sq + ω_e·L_s·i_sd
    /// with ω_e ≈ n_p·ω_m (slip neglected), and u_dc = √3·|u_s|.
    pub fn of(s: &DriveSettings, omega_m: f32) -> Self {
        let m = &s.motor;
        let i_sd = m.psi_r_ref / m.l_m;
        let i_sq = s.speed.i_sq_max.max(s.position.i_sq_max);
        let i_peak = libm::sqrtf(i_sd * i_sd + i_sq * i_sq);
        let sigma = 1.0 - m.l_m * m.l_m / (m.l_s * m.l_r);
        let w = m.n_p as f32 * omega_m;
        let u_d = m.r_s * i_sd - w * sigma * m.l_s * i_sq;
        let u_q = m.r_s * i_sq + w * m.l_s * i_sd;
        let u_dc = libm::sqrtf(3.0 * (u_d * u_d + u_q * u_q));
        Self {
            i_sd,
            i_sq,
            i_peak,
            u_dc,
        }
    }
}

/// A motor that this board cannot drive as set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoardMismatch {
    /// The magnetizing current alone reaches the board's current limit.
    Magnetizing {
        /// ψ_r*/L_m (A).
        i_sd: f32,
        /// The board's software trip (A).
        i_board: f32,
        /// The board's hardware trip (A).
        i_hw_trip: f32,
    },
    /// Magnetizing plus torque current exceeds the board's limit.
    Current {
        /// ψ_r*/L_m (A).
        i_sd: f32,
        /// The torque-current limit (A).
        i_sq: f32,
        /// √(i_sd² + i_sq²) (A).
        i_peak: f32,
        /// The board's software trip (A).
        i_board: f32,
        /// The board's hardware trip (A).
        i_hw_trip: f32,
        /// The torque-current limit that fits (A).
        i_sq_allowed: f32,
    },
    /// The voltage at the speed asked needs more bus than the board allows.
    Voltage {
        /// The speed (rad/s).
        omega_m: f32,
        /// The bus the motor needs (V).
        u_dc_needed: f32,
        /// The board's overvoltage trip (V).
        u_dc_board: f32,
    },
}

impl fmt::Display for BoardMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Magnetizing {
                i_sd,
                i_board,
                i_hw_trip,
            } => write!(
                f,
                "the motor's magnetizing current i_sd = {i_sd:.2} A reaches the board's \
                 {i_board:.2} A current limit (hardware trip {i_hw_trip:.2} A): refused"
            ),
            Self::Current {
                i_sd,
                i_sq,
                i_peak,
                i_board,
                i_hw_trip,
                i_sq_allowed,
            } => write!(
                f,
                "the drive commands up to {i_peak:.2} A peak (i_sd = {i_sd:.2} A, i_sq = \
                 {i_sq:.2} A) but the board allows {i_board:.2} A (hardware trip \
                 {i_hw_trip:.2} A): i_sq_max derates to {i_sq_allowed:.2} A"
            ),
            Self::Voltage {
                omega_m,
                u_dc_needed,
                u_dc_board,
            } => write!(
                f,
                "at {omega_m:.1} rad/s the motor needs a {u_dc_needed:.0} V bus but the \
                 board allows {u_dc_board:.0} V: refused"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn every_profile_builds_a_valid_drive() {
        for p in ALL {
            assert_eq!(p.check(), Ok(()), "{}", p.id);
            p.drive_settings()
                .try_build()
                .unwrap_or_else(|e| panic!("{}: {e:?}", p.id));
            assert!((p.t_s() - 2e-4).abs() < 1e-9);
        }
        assert_eq!(DEFAULT.check(), Ok(()));
    }

    #[test]
    fn a_bad_profile_names_its_field() {
        assert_eq!(STEVAL_IHM023V3.arr(), 17_000);
        type Spoil = fn(&mut BoardProfile);
        let cases: [(Spoil, &str); 13] = [
            (|p| p.pwm_hz = 1_299, "pwm_hz"),
            (|p| p.pwm_hz = 50_000, "pwm_hz"),
            (|p| p.dead_time_ns = 20_000, "dead_time_ns"),
            (|p| p.dead_time_ns = 600, "dead_time_ns"),
            (|p| p.shunt = -0.1, "shunt"),
            (|p| p.amp_gain = f32::NAN, "amp_gain"),
            (|p| p.amp_bias = 3.3, "amp_bias"),
            (|p| p.u_dc_min = 500.0, "u_dc_min"),
            (|p| p.u_dc_max = 410.0, "u_dc_max"),
            (|p| p.i_phase_max = 14.0, "i_phase_max"),
            (|p| p.i_phase_max = 6.3, "i_phase_max"),
            (|p| p.encoder_lines = 0, "encoder_lines"),
            (
                |p| {
                    p.temperature_sensor = TemperatureSensor::Linear {
                        v0: 0.875,
                        t0: 25.0,
                        slope: -0.028,
                    }
                },
                "temperature_sensor",
            ),
        ];
        for (spoil, field) in cases {
            let mut p = STEVAL_IHM023V3;
            spoil(&mut p);
            assert_eq!(p.check().map_err(|e| e.field), Err(field));
        }
        // 40 kHz: ARR 2125; the 5 µs window is 1/5 of the 25 µs period.
        let fast = BoardProfile {
            pwm_hz: 40_000,
            ..STEVAL_IHM023V3
        };
        assert_eq!(fast.check().map_err(|e| e.field), Err("t_noise_ns"));
        let fast = BoardProfile {
            pwm_hz: 40_000,
            t_noise_ns: 500,
            t_rise_ns: 500,
            ..STEVAL_IHM023V3
        };
        assert_eq!(fast.check(), Ok(()));
        assert_eq!(fast.arr(), 2_125);
        fast.drive_settings()
            .try_build()
            .expect("a 40 kHz drive builds");
    }

    #[test]
    fn the_limits_sit_inside_the_ratings() {
        for p in ALL {
            assert!(p.i_phase_max < p.i_hw_trip, "{}", p.id);
            assert!(p.i_phase_max < p.current_full_scale(), "{}", p.id);
            assert!(p.u_dc_max <= p.u_dc_rated[1], "{}", p.id);
            assert!(p.temperature_max <= 70.0, "{}", p.id);
            assert!(p.dead_time_ns >= p.min_dead_time_ns, "{}", p.id);
        }
        // IHM023V3: 0.255 V/A around 1.705 V: −6.25 A … +6.69 A.
        let [lo, hi] = STEVAL_IHM023V3.current_range();
        assert!(
            (lo + 6.255).abs() < 0.01 && (hi - 6.686).abs() < 0.01,
            "{lo} {hi}"
        );
    }

    #[test]
    fn the_sampling_window_selects_the_phases_and_leaves_the_duty_free() {
        // IHM023V3 at 5 kHz: 2·(1 + 2 + 2) µs / 200 µs = 5 %.
        let p = STEVAL_IHM023V3;
        assert!((p.min_low_side_window() - 0.05).abs() < 1e-6);
        // IPM15B: 2·(1 + 2 + 1.5)/200 = 4.5 %.
        let q = STEVAL_IPM15B;
        assert!((q.min_low_side_window() - 0.045).abs() < 1e-6);
        for (b, w) in [(p, 0.05), (STEVAL_IHM023V3_LV, 0.05), (q, 0.045)] {
            let s = b.drive_settings();
            assert_eq!(s.svm.duty_max, 1.0, "{}", b.id);
            match s.sensing {
                CurrentSensing::Selected { min_window } => {
                    assert!((min_window - w).abs() < 1e-6, "{}: {min_window}", b.id)
                }
                other => panic!("{}: {other:?}", b.id),
            }
            assert!(s.try_build().is_ok(), "{}", b.id);
        }
    }

    #[test]
    fn the_paper_motor_is_refused_on_the_ihm023v3_and_fits_the_ipm15b() {
        let s = DriveSettings::digital(2e-4);
        let need = MotorDemand::of(&s, 100.0);
        // ψ_r*/L_m = 0.99/0.16 = 6.19 A; with i_sq 7 A: 9.34 A peak.
        assert!((need.i_sd - 6.1875).abs() < 1e-3, "{need:?}");
        assert!((need.i_peak - 9.344).abs() < 1e-2, "{need:?}");
        for p in [STEVAL_IHM023V3, STEVAL_IHM023V3_LV] {
            let e = p.check_motor(&s, 100.0).unwrap_err();
            let text = e.to_string();
            assert!(text.contains("6.19 A") && text.contains("5.60 A"), "{text}");
            assert!(p.derate(&s, 100.0).is_err());
        }
        STEVAL_IPM15B
            .check_motor(&s, 100.0)
            .expect("the IPM15B drives the paper's motor at 100 rad/s");
        // 100 rad/s needs about 375 V: inside the IPM15B's 400 V.
        assert!(need.u_dc > 330.0 && need.u_dc < 400.0, "{need:?}");
        // 150 rad/s would need more bus than 400 V.
        let e = STEVAL_IPM15B.check_motor(&s, 150.0).unwrap_err();
        assert!(matches!(e, BoardMismatch::Voltage { .. }), "{e}");
        assert!(e.to_string().contains("400 V"), "{e}");
    }

    #[test]
    fn a_torque_current_that_does_not_fit_is_derated() {
        // A weaker-field motor (i_sd 3 A) with 7 A torque current on the
        // IHM023V3: derated to √((0.95·5.6)² − 3²) = 4.39 A.
        let mut s = DriveSettings::digital(2e-4);
        s.motor.psi_r_ref = 0.48;
        let e = STEVAL_IHM023V3.check_motor(&s, 10.0).unwrap_err();
        assert!(e.to_string().contains("derates to 4.39 A"), "{e}");
        let d = STEVAL_IHM023V3.derate(&s, 10.0).expect("derated");
        assert!(
            (d.speed.i_sq_max - 4.393).abs() < 0.01,
            "{}",
            d.speed.i_sq_max
        );
        assert_eq!(STEVAL_IHM023V3.check_motor(&d, 10.0), Ok(()));
    }

    #[test]
    fn the_pin_map_is_one_routing() {
        let m = IHM09M1_ON_NUCLEO_G474RE;
        assert!(m.same(&m));
        let other = PinMap {
            pwm_low: ["PB13", "PB14", "PB15"],
            ..m
        };
        assert!(!m.same(&other));
        // No pin carries two signals.
        let s = m.signals();
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                assert_ne!(s[i].1, s[j].1, "{} and {}", s[i].0, s[j].0);
            }
        }
        for p in ALL {
            assert!(p.pins.same(&m));
        }
    }
}
