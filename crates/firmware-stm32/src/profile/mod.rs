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
//! - `[MCT]`: the `mc_tasks.c` that ST's MCSDK generates for a project:
//!   `#define CHARGE_BOOT_CAP_MS 10`, the low-side-on time before each
//!   start (with `R3_2_TurnOnLowSides` in `[R3G4]`).
//! - `[L6390]`: ST L6390 datasheet (Doc ID 14493 Rev 7), Table 8 "Logic
//!   inputs": the LIN input bias current at logic 0 (a pull-up) and HIN's at
//!   logic 1 (a pull-down).
//! - `[SLLIMM]`: ST STGIPS20C60T-H datasheet (DocID026322), Table 10: the
//!   SLLIMM inputs' bias current at 15 V (40 µA, a pull-down of about
//!   375 kΩ); the STEVAL-IPM15B's STGIB15CH60TS-L lists no interlock
//!   (DS10424).
//! - `[G431RB]`: `…/STMCWB/assets/xml/board/control/NUCLEO-G431RB.xml` (the
//!   MB1367 Nucleo-64 board, shared with the NUCLEO-G474RE).
//!
//! `docs/boards.md` lists every fact with its source and what could not be
//! confirmed.

use erl_core::adapt::RotorAdaptation;
use erl_core::motor::MotorParams;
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

/// A pin's logic level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PinLevel {
    /// 0 V.
    Low,
    /// VDD.
    High,
}

/// What the firmware does with a pin that must never turn a switch on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeldPin {
    /// Analog mode, as after reset: not driven, no MCU pull, the input
    /// buffer off; the driver's own pull decides.
    Analog,
    /// An input with the MCU's pull to this level.
    Pulled(PinLevel),
}

/// The safe (off) levels of a board's gate-drive inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GateLevels {
    /// The high-side inputs' off level (TIM1 OISx).
    pub high_off: PinLevel,
    /// The low-side inputs' off level (TIM1 OISxN).
    pub low_off: PinLevel,
    /// The held pins (PB12–PB15).
    pub held: HeldPin,
}

/// TIM2's encoder input filter (ns): ICF = fDTS/16, N = 8 at 170 MHz,
/// 8 × 16 / 170 MHz = 753 ns. ST's default "Input Capture filter duration"
/// is 0.7 µs (the Workbench project of ST's G474 + STEVAL-IHM023V3 demo,
/// `EvalG474E_3Shunt_IHM23v3_HAL.stmcx`); ST's code rounds it to the same
/// setting.
pub const ENCODER_FILTER_NS: u32 = 753;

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
    /// Every gate-driver input has its own pull to its off level inside the
    /// driver (the L6390's `LIN` pull-up and `HIN` pull-down, the SLLIMM's
    /// input pull-downs): a pin the MCU does not drive is off. The held pins
    /// are then left in analog mode (no MCU pull, input buffer off), as
    /// after reset; otherwise they are pulled to the low-side off level
    /// ([`BoardProfile::gate_levels`]).
    pub gate_inputs_pulled_off: bool,
    /// The bootstrap pre-charge before each switching run (ms): every low
    /// side on, the high-side supplies charging (`crate::bridge`).
    pub bootstrap_charge_ms: u16,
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

/// The boards an image can be built for, as `--features` names them (the
/// build error and the docs list the same).
pub const BOARD_FEATURES: [(&str, &str); 4] = [
    ("board-ihm023v3", "steval-ihm023v3"),
    ("board-ihm023v3-lv", "steval-ihm023v3-lv"),
    ("board-ipm15b", "steval-ipm15b"),
    ("board-ipm15b-lv", "steval-ipm15b-lv"),
];

// The image has no default board: an image for one inverter flashed onto
// another can turn every low side on (the IHM023V3's active-low low-side
// inputs are the IPM15B's active-high ones). Exactly one board feature.
#[cfg(all(
    target_os = "none",
    not(any(
        feature = "board-ihm023v3",
        feature = "board-ihm023v3-lv",
        feature = "board-ipm15b",
        feature = "board-ipm15b-lv"
    ))
))]
compile_error!(
    "no inverter board chosen: build with exactly one of --features board-ihm023v3 \
     (STEVAL-IHM023V3, 125-400 V), board-ihm023v3-lv (STEVAL-IHM023V3, <=35 V), \
     board-ipm15b (STEVAL-IPM15B, 125-400 V), board-ipm15b-lv (STEVAL-IPM15B, \
     bench supply 20-60 V); docs/boards.md"
);
#[cfg(all(
    target_os = "none",
    any(
        all(feature = "board-ihm023v3", feature = "board-ihm023v3-lv"),
        all(feature = "board-ihm023v3", feature = "board-ipm15b"),
        all(feature = "board-ihm023v3", feature = "board-ipm15b-lv"),
        all(feature = "board-ihm023v3-lv", feature = "board-ipm15b"),
        all(feature = "board-ihm023v3-lv", feature = "board-ipm15b-lv"),
        all(feature = "board-ipm15b", feature = "board-ipm15b-lv")
    )
))]
compile_error!(
    "more than one inverter board chosen: build with exactly one of --features \
     board-ihm023v3, board-ihm023v3-lv, board-ipm15b, board-ipm15b-lv"
);

/// The profile the image is built for (its `board-*` feature).
#[cfg(feature = "board-ihm023v3")]
pub const SELECTED: BoardProfile = STEVAL_IHM023V3;
/// The profile the image is built for (its `board-*` feature).
#[cfg(feature = "board-ihm023v3-lv")]
pub const SELECTED: BoardProfile = STEVAL_IHM023V3_LV;
/// The profile the image is built for (its `board-*` feature).
#[cfg(feature = "board-ipm15b")]
pub const SELECTED: BoardProfile = STEVAL_IPM15B;
/// The profile the image is built for (its `board-*` feature).
#[cfg(feature = "board-ipm15b-lv")]
pub const SELECTED: BoardProfile = STEVAL_IPM15B_LV;

/// Every shipped profile.
pub const ALL: [BoardProfile; 4] = [
    STEVAL_IHM023V3,
    STEVAL_IHM023V3_LV,
    STEVAL_IPM15B,
    STEVAL_IPM15B_LV,
];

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
        if self.bootstrap_charge_ms == 0 || self.bootstrap_charge_ms > 100 {
            return err("bootstrap_charge_ms", "in 1..=100 ms");
        }
        Ok(())
    }

    /// The bootstrap pre-charge in PWM periods (at least one for a profile
    /// that passes [`check`](Self::check): 1 ms at 1.3 kHz or more).
    pub const fn bootstrap_charge_periods(&self) -> u16 {
        (self.bootstrap_charge_ms as u32 * self.pwm_hz / 1000) as u16
    }

    /// The off level of every gate-drive pin, and what the held pins are.
    /// TIM1's idle levels (OISx, OISxN with MOE = 0 and OSSI = 1) are these
    /// pin levels; the held pins, which the previous routing drove as low
    /// sides, are left to the driver's own pulls when it has them, or pulled
    /// to the low-side off level.
    pub const fn gate_levels(&self) -> GateLevels {
        let low_off = if self.low_side_active_low {
            PinLevel::High
        } else {
            PinLevel::Low
        };
        GateLevels {
            // Both boards' high-side inputs are active high ([WB-HV],
            // [WB-IPM15B] "High side driving signal polarity" = 1).
            high_off: PinLevel::Low,
            low_off,
            held: if self.gate_inputs_pulled_off {
                HeldPin::Analog
            } else {
                HeldPin::Pulled(low_off)
            },
        }
    }

    /// The fastest shaft speed (rad/s) at which each encoder channel's
    /// pulses (two counts of the ×4 decoding) last at least twice TIM2's
    /// input filter ([`ENCODER_FILTER_NS`]).
    pub fn encoder_speed_limit(&self) -> f32 {
        let filter = ENCODER_FILTER_NS as f32 * 1e-9;
        // A channel is high for 2 of the 4·lines counts per revolution.
        let counts_per_rad = 4.0 * self.encoder_lines as f32 / (2.0 * core::f32::consts::PI);
        2.0 / (counts_per_rad * 2.0 * filter)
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
        s.rotor_adaptation = self.rotor_adaptation(&s.motor, s.rotor_adaptation);
        s
    }

    /// `a` with its frequency threshold raised for this board's
    /// uncompensated dead time: t_d/T_s·u_dc_max of voltage error
    /// (`MrasSettings::with_voltage_error`).
    pub fn rotor_adaptation(&self, motor: &MotorParams, a: RotorAdaptation) -> RotorAdaptation {
        match a {
            RotorAdaptation::Mras(m) => {
                let v_error = self.dead_time_ns as f32 * 1e-9 * self.pwm_hz as f32 * self.u_dc_max;
                RotorAdaptation::Mras(m.with_voltage_error(motor, v_error))
            }
            RotorAdaptation::Off => RotorAdaptation::Off,
        }
    }
}

mod boards;
mod motor;
#[cfg(test)]
mod tests;

pub use boards::*;
pub use motor::*;
