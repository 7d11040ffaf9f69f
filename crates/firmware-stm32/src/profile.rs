//! Board profiles: everything that depends on the inverter board, as data.
//!
//! Another inverter is a new [`BoardProfile`], not new code: its current and
//! bus scaling, dead time, PWM frequency, limits and the ADC channel of each
//! signal. The pin routing of the NUCLEO-G474RE to ST's 34-pin motor-control
//! connector through the X-NUCLEO-IHM09M1 is fixed by those boards and lives
//! in `hw::pins` (README, "Wiring").

use erl_core::DriveSettings;

/// An NTC thermistor on a divider to the ADC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ntc {
    /// Resistance at 25 °C (Ω).
    pub r25: f32,
    /// β (K).
    pub beta: f32,
    /// Pull-up resistor to the ADC reference (Ω), NTC to ground.
    pub r_pullup: f32,
}

/// The scaling and limits of one inverter board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardProfile {
    /// Name, reported by `i`.
    pub name: &'static str,
    /// Shunt resistance (Ω).
    pub shunt: f32,
    /// Amplifier gain (V/V); negative for an inverting stage.
    pub amp_gain: f32,
    /// Amplifier output at zero current (V).
    pub amp_bias: f32,
    /// ADC reference (V) and full-scale code.
    pub v_ref: f32,
    /// Largest ADC code (4095 for 12 bits).
    pub adc_max: u16,
    /// DC-bus divider ratio: pin voltage per bus volt.
    pub bus_divider: f32,
    /// Dead time (ns).
    pub dead_time_ns: u32,
    /// The gate driver's low-side inputs are active low (the L6390's `LIN`
    /// is): TIM1 then inverts CHxN and holds them high while off.
    pub low_side_active_low: bool,
    /// PWM frequency (Hz).
    pub pwm_hz: u32,
    /// Software overcurrent threshold (A).
    pub i_phase_max: f32,
    /// DC-bus limits (V).
    pub u_dc_max: f32,
    /// DC-bus undervoltage (V).
    pub u_dc_min: f32,
    /// Heatsink NTC, if the board has one.
    pub ntc: Option<Ntc>,
    /// Over-temperature threshold (°C).
    pub temperature_max: f32,
    /// Encoder lines per revolution (×4 decoding).
    pub encoder_lines: u32,
}

/// The profile the firmware is built with.
pub const DEFAULT: BoardProfile = STEVAL_IHM023V3;

// The shipped profile is checked when the firmware compiles.
const _: () = match DEFAULT.check() {
    Ok(()) => (),
    Err(_) => panic!("the default board profile is invalid: run `cargo test -p firmware-stm32`"),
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

/// ST's STEVAL-IHM023V3 (1 kW, IGBTs with L6390 drivers, three shunts) behind
/// the X-NUCLEO-IHM09M1. **The scaling values below are this project's
/// reading of the board's documentation and have not been measured on a
/// board**: check the shunt, the amplifier network, the bus divider and the
/// NTC against ST's user manual and the schematic before powering anything
/// (README, "What was and was not verified").
pub const STEVAL_IHM023V3: BoardProfile = BoardProfile {
    name: "STEVAL-IHM023V3 + X-NUCLEO-IHM09M1 + NUCLEO-G474RE",
    shunt: 0.1,
    amp_gain: 1.0,
    amp_bias: 1.65,
    v_ref: 3.3,
    adc_max: 4095,
    bus_divider: 1.0 / 125.0,
    dead_time_ns: 1000,
    low_side_active_low: true,
    pwm_hz: 5000,
    i_phase_max: 14.0,
    u_dc_max: 410.0,
    u_dc_min: 100.0,
    ntc: Some(Ntc {
        r25: 10_000.0,
        beta: 3950.0,
        r_pullup: 4_700.0,
    }),
    temperature_max: 90.0,
    encoder_lines: 2500,
};

const fn err(field: &'static str, requirement: &'static str) -> Result<(), ProfileError> {
    Err(ProfileError { field, requirement })
}

const fn positive(v: f32) -> bool {
    v.is_finite() && v > 0.0
}

impl BoardProfile {
    /// Checks the profile: every field in a range the hardware set-up and the
    /// scaling can use. `const`, so that the shipped profile is checked at
    /// compile time.
    pub const fn check(&self) -> Result<(), ProfileError> {
        // Centre-aligned: ARR = f_tim / (2 f_pwm) must fit 16 bits.
        if self.pwm_hz < 1_300 || self.pwm_hz > 40_000 {
            return err(
                "pwm_hz",
                "in 1300..=40000 Hz (TIM1's 16-bit period at 170 MHz; the fastest loop)",
            );
        }
        // Dead time: at most 10 µs and 5 % of the period.
        let period_ns = 1_000_000_000 / self.pwm_hz;
        if self.dead_time_ns == 0
            || self.dead_time_ns > 10_000
            || self.dead_time_ns * 20 > period_ns
        {
            return err(
                "dead_time_ns",
                "in 1..=10000 ns and at most 5 % of the PWM period",
            );
        }
        if !positive(self.shunt) {
            return err("shunt", "finite and > 0 Ω");
        }
        if !self.amp_gain.is_finite() || self.amp_gain == 0.0 {
            return err("amp_gain", "finite and non-zero");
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
        if !positive(self.i_phase_max) {
            return err("i_phase_max", "finite and > 0 A");
        }
        if !(positive(self.u_dc_min) && self.u_dc_min < self.u_dc_max && self.u_dc_max.is_finite())
        {
            return err("u_dc_min", "in (0, u_dc_max) V");
        }
        if let Some(ntc) = self.ntc
            && !(positive(ntc.r25) && positive(ntc.beta) && positive(ntc.r_pullup))
        {
            return err("ntc", "r25, beta and r_pullup finite and > 0");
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

    /// Amperes per ADC code (signed by the amplifier's sense).
    pub fn amps_per_code(&self) -> f32 {
        self.v_ref / self.adc_max as f32 / (self.shunt * self.amp_gain)
    }

    /// The phase current of an ADC code (A), offset not removed (the drive
    /// calibrates it).
    pub fn current(&self, code: u16) -> f32 {
        let v = code as f32 * (self.v_ref / self.adc_max as f32);
        (v - self.amp_bias) / (self.shunt * self.amp_gain)
    }

    /// The largest measurable |current| (A): the nearer rail from the bias.
    pub fn current_full_scale(&self) -> f32 {
        let span = if self.amp_bias < self.v_ref - self.amp_bias {
            self.amp_bias
        } else {
            self.v_ref - self.amp_bias
        };
        span / (self.shunt * self.amp_gain.abs())
    }

    /// The DC-bus voltage of an ADC code (V).
    pub fn bus_voltage(&self, code: u16) -> f32 {
        code as f32 * (self.v_ref / self.adc_max as f32) / self.bus_divider
    }

    /// The temperature of an NTC code (°C), `None` without an NTC or for a
    /// code at a rail (open or shorted sensor).
    pub fn temperature(&self, code: u16) -> Option<f32> {
        let ntc = self.ntc?;
        if code == 0 || code >= self.adc_max {
            return None;
        }
        let x = code as f32 / self.adc_max as f32;
        // Divider: V = V_ref·R/(R + R_pullup) ⇒ R = R_pullup·x/(1 − x).
        let r = ntc.r_pullup * x / (1.0 - x);
        let inv_t = 1.0 / 298.15 + ln(r / ntc.r25) / ntc.beta;
        Some(1.0 / inv_t - 273.15)
    }

    /// The PWM period (s).
    pub fn t_s(&self) -> f32 {
        1.0 / self.pwm_hz as f32
    }

    /// The drive's settings for this board: the shipped digital drive
    /// ([`DriveSettings::digital`]) with this board's period, limits and
    /// encoder.
    pub fn drive_settings(&self) -> DriveSettings {
        let mut s = DriveSettings::digital(self.t_s());
        s.encoder_counts_per_rev = 4 * self.encoder_lines;
        s.limits.i_phase_max = self.i_phase_max;
        s.limits.i_sense_full_scale = self.current_full_scale() * 0.98;
        s.limits.u_dc_max = self.u_dc_max;
        s.limits.u_dc_min = self.u_dc_min;
        s.limits.temperature_max = self.temperature_max;
        s
    }
}

/// ln x for x > 0 without std (libm's logf runs in f32 on the M4F).
fn ln(x: f32) -> f32 {
    libm::logf(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_profile_builds_a_valid_drive() {
        DEFAULT
            .drive_settings()
            .try_build()
            .expect("the shipped profile is valid");
        assert!((DEFAULT.t_s() - 2e-4).abs() < 1e-9);
    }

    #[test]
    fn a_bad_profile_names_its_field() {
        assert_eq!(DEFAULT.check(), Ok(()));
        assert_eq!(DEFAULT.arr(), 17_000);
        type Spoil = fn(&mut BoardProfile);
        let cases: [(Spoil, &str); 8] = [
            (|p| p.pwm_hz = 1_299, "pwm_hz"),
            (|p| p.pwm_hz = 50_000, "pwm_hz"),
            (|p| p.dead_time_ns = 20_000, "dead_time_ns"),
            (|p| p.shunt = -0.1, "shunt"),
            (|p| p.amp_gain = f32::NAN, "amp_gain"),
            (|p| p.amp_bias = 3.3, "amp_bias"),
            (|p| p.u_dc_min = 500.0, "u_dc_min"),
            (|p| p.encoder_lines = 0, "encoder_lines"),
        ];
        for (spoil, field) in cases {
            let mut p = DEFAULT;
            spoil(&mut p);
            assert_eq!(p.check().map_err(|e| e.field), Err(field));
        }
        // 40 kHz, the fastest carrier: ARR 2125, dead time 1 µs is 4 %.
        let fast = BoardProfile {
            pwm_hz: 40_000,
            ..DEFAULT
        };
        assert_eq!(fast.check(), Ok(()));
        assert_eq!(fast.arr(), 2_125);
        fast.drive_settings()
            .try_build()
            .expect("a 40 kHz drive builds");
    }

    #[test]
    fn scaling_round_trips() {
        let p = STEVAL_IHM023V3;
        // Mid-scale is zero current; one code is V_ref/4095/(R·G).
        assert!(p.current(2048).abs() < p.amps_per_code());
        let a = p.current(3000) - p.current(2000);
        assert!((a - 1000.0 * p.amps_per_code()).abs() < 1e-3);
        assert!((p.current_full_scale() - 16.5).abs() < 1e-3);
        // 1.65 V at the pin is 206.25 V on a 1/125 divider.
        let code = (1.65 / 3.3 * 4095.0) as u16;
        assert!((p.bus_voltage(code) - 206.25).abs() < 0.2);
    }

    #[test]
    fn ntc_reads_25_degrees_at_its_nominal_resistance() {
        let p = STEVAL_IHM023V3;
        let ntc = p.ntc.unwrap();
        let x = ntc.r25 / (ntc.r25 + ntc.r_pullup);
        let code = (x * 4095.0).round() as u16;
        let t = p.temperature(code).unwrap();
        assert!((t - 25.0).abs() < 0.2, "{t}");
        assert_eq!(p.temperature(0), None);
        assert_eq!(p.temperature(4095), None);
        // Hotter: lower NTC resistance, lower code, higher temperature.
        // Hotter: lower NTC resistance, lower code: 500 codes lower is
        // R = 5.93 kΩ, 37.2 °C.
        let hot = p.temperature(code - 500).unwrap();
        assert!((hot - 37.2).abs() < 0.3, "{hot}");
    }
}
