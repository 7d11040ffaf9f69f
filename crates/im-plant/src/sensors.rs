//! Sensors: phase-current ADC channels, the incremental encoder and the
//! DC-bus voltage, with gain and offset errors, 12-bit quantization and
//! seeded Gaussian noise. Everything is deterministic for a given seed.

use crate::error::{PlantParamError, check, finite, positive};
use crate::rng::Rng;

/// A raw ADC conversion result.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct AdcCode(pub u16);

/// An ADC: reference, resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Adc {
    /// Full-scale reference voltage (V).
    pub v_ref: f64,
    /// Resolution (bits), 1..=16.
    pub bits: u32,
}

impl Adc {
    /// The STM32G4's 12-bit ADC at 3.3 V.
    pub const STM32_12BIT: Self = Self {
        v_ref: 3.3,
        bits: 12,
    };

    /// Volts per least significant bit.
    pub fn volt_per_lsb(&self) -> f64 {
        self.v_ref / self.max_code() as f64
    }

    /// The largest code.
    pub fn max_code(&self) -> u32 {
        (1u32 << self.bits) - 1
    }

    /// Converts a pin voltage: rounds to the nearest code and clamps to the
    /// range (a saturated reading is a code at an end of the range).
    pub fn convert(&self, v: f64) -> AdcCode {
        let c = libm::round(v / self.volt_per_lsb());
        let c = if c.is_nan() {
            0.0
        } else {
            c.clamp(0.0, self.max_code() as f64)
        };
        AdcCode(c as u16)
    }

    /// Validates, naming `v_ref` and `bits` with the given keys.
    fn validate(&self, v_ref: &'static str, bits: &'static str) -> Result<(), PlantParamError> {
        positive(v_ref, self.v_ref)?;
        check(
            bits,
            self.bits as f64,
            (1..=16).contains(&self.bits),
            "an integer in 1..=16",
        )?;
        Ok(())
    }
}

/// A phase-current channel: shunt and amplifier with a bias at mid-scale.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CurrentSensorParams {
    /// Nominal transresistance: shunt × amplifier gain (V/A), signed: negative
    /// when the code falls as the phase current rises (low-side shunts into
    /// a non-inverting amplifier, as on ST's three-shunt boards).
    pub gain: f64,
    /// Relative gain error of this channel (e.g. 0.01 for +1 %).
    pub gain_error: f64,
    /// Bias voltage at zero current (V), nominally mid-scale.
    pub bias: f64,
    /// Offset error of this channel (V), added to the bias.
    pub offset: f64,
    /// RMS of the Gaussian noise at the ADC pin (V).
    pub noise_rms: f64,
    /// The converter.
    pub adc: Adc,
}

impl CurrentSensorParams {
    /// ±33 A over 3.3 V (0.05 V/A) around 1.65 V, exact, noiseless: a 12-bit
    /// step of 16 mA.
    pub const IDEAL_33A: Self = Self {
        gain: 0.05,
        gain_error: 0.0,
        bias: 1.65,
        offset: 0.0,
        noise_rms: 0.0,
        adc: Adc::STM32_12BIT,
    };

    /// Validates the settings.
    pub fn validate(&self) -> Result<(), PlantParamError> {
        self.adc
            .validate("current_sensor.adc.v_ref", "current_sensor.adc.bits")?;
        check(
            "current_sensor.gain",
            self.gain,
            self.gain != 0.0 && self.gain.abs() <= 100.0,
            "non-zero, |gain| <= 100 V/A (negative for an inverting sense)",
        )?;
        check(
            "current_sensor.gain_error",
            self.gain_error,
            self.gain_error > -0.5 && self.gain_error < 0.5,
            "in (-0.5, 0.5)",
        )?;
        check(
            "current_sensor.bias",
            self.bias,
            self.bias >= 0.0 && self.bias <= self.adc.v_ref,
            "in [0, v_ref] V",
        )?;
        finite("current_sensor.offset", self.offset)?;
        check(
            "current_sensor.noise_rms",
            self.noise_rms,
            self.noise_rms >= 0.0,
            "finite and >= 0",
        )?;
        Ok(())
    }

    /// The ADC code for the current `i` (A), with noise from `rng`.
    pub fn sample(&self, i: f64, rng: &mut Rng) -> AdcCode {
        let noise = if self.noise_rms > 0.0 {
            self.noise_rms * rng.gaussian()
        } else {
            0.0
        };
        let v = self.bias + self.offset + self.gain * (1.0 + self.gain_error) * i + noise;
        self.adc.convert(v)
    }

    /// The current (A) that a board with the *nominal* scaling reads from a
    /// code: what the firmware's board profile computes.
    pub fn nominal_amps(&self, code: AdcCode) -> f64 {
        (code.0 as f64 * self.adc.volt_per_lsb() - self.bias) / self.gain
    }
}

/// The DC-bus voltage channel: a divider into an ADC pin.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BusSensorParams {
    /// Divider ratio (V at the pin per V on the bus).
    pub ratio: f64,
    /// RMS of the noise at the pin (V).
    pub noise_rms: f64,
    /// The converter.
    pub adc: Adc,
}

impl BusSensorParams {
    /// 1000 V full scale on a 3.3 V, 12-bit ADC (0.24 V per code).
    pub const IDEAL_1000V: Self = Self {
        ratio: 3.3 / 1000.0,
        noise_rms: 0.0,
        adc: Adc::STM32_12BIT,
    };

    /// Validates the settings.
    pub fn validate(&self) -> Result<(), PlantParamError> {
        positive("bus_sensor.ratio", self.ratio)?;
        check(
            "bus_sensor.noise_rms",
            self.noise_rms,
            self.noise_rms >= 0.0,
            "finite and >= 0",
        )?;
        self.adc
            .validate("bus_sensor.adc.v_ref", "bus_sensor.adc.bits")
    }

    /// The ADC code for the bus voltage `u` (V).
    pub fn sample(&self, u: f64, rng: &mut Rng) -> AdcCode {
        let noise = if self.noise_rms > 0.0 {
            self.noise_rms * rng.gaussian()
        } else {
            0.0
        };
        self.adc.convert(self.ratio * u + noise)
    }

    /// The bus voltage (V) read with the nominal scaling.
    pub fn nominal_volts(&self, code: AdcCode) -> f64 {
        code.0 as f64 * self.adc.volt_per_lsb() / self.ratio
    }
}

/// Ringing of a low-side shunt reading after its switch turns on: the
/// board's T_noise + T_rise. A sample taken less than `settle` after the
/// low side started conducting reads `amplitude` (A) off, decaying linearly
/// to zero at `settle`; later samples are clean.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EdgeRinging {
    /// Error at the edge (A).
    pub amplitude: f64,
    /// Ringing plus amplifier settling (s).
    pub settle: f64,
}

impl EdgeRinging {
    /// The reading's error (A) `since_edge` seconds after the low side turned
    /// on (negative: the sample precedes the edge, the shunt carries nothing
    /// valid, the full amplitude).
    pub fn error(&self, since_edge: f64) -> f64 {
        if since_edge >= self.settle {
            0.0
        } else if since_edge <= 0.0 {
            self.amplitude
        } else {
            self.amplitude * (1.0 - since_edge / self.settle)
        }
    }

    /// How long the low side of a leg with high-side duty `duty` has
    /// conducted at the counter peak of centre-aligned PWM with period
    /// `t_s` (s) and dead time `dead_time` (s): (1 − d)·T/2 − t_dead.
    pub fn since_low_side_on(duty: f64, t_s: f64, dead_time: f64) -> f64 {
        (1.0 - duty) * 0.5 * t_s - dead_time
    }
}

impl CurrentSensorParams {
    /// [`sample`](Self::sample) of a reading taken `since_edge` seconds after
    /// the low side turned on, with the board's edge ringing.
    pub fn sample_after_edge(
        &self,
        i: f64,
        since_edge: f64,
        ringing: &EdgeRinging,
        rng: &mut Rng,
    ) -> AdcCode {
        self.sample(i + ringing.error(since_edge), rng)
    }
}

/// An incremental quadrature encoder with an index pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EncoderParams {
    /// Lines per revolution.
    pub lines: u32,
    /// Quadrature decoding ×4 (else ×1).
    pub quadrature: bool,
    /// Mechanical angle of the index pulse (rad).
    pub index_angle: f64,
    /// Count offset at θ = 0 (the counter's power-up value).
    pub count_offset: u32,
}

impl EncoderParams {
    /// 2500 lines, ×4: 10 000 counts per revolution.
    pub const DEFAULT: Self = Self {
        lines: 2500,
        quadrature: true,
        index_angle: 0.0,
        count_offset: 0,
    };

    /// Counts per revolution.
    pub fn counts_per_rev(&self) -> u32 {
        if self.quadrature {
            4 * self.lines
        } else {
            self.lines
        }
    }

    /// Validates the settings.
    pub fn validate(&self) -> Result<(), PlantParamError> {
        check(
            "encoder.lines",
            self.lines as f64,
            (1..=1 << 24).contains(&self.lines),
            "in 1..=2^24",
        )?;
        finite("encoder.index_angle", self.index_angle)?;
        Ok(())
    }

    /// The free-running 32-bit counter at the mechanical angle θ (rad): the
    /// number of count edges passed since θ = 0, plus the offset, wrapping.
    pub fn count(&self, theta: f64) -> u32 {
        let c = libm::floor(theta / core::f64::consts::TAU * self.counts_per_rev() as f64);
        (c as i64 as u32).wrapping_add(self.count_offset)
    }

    /// Number of index pulses passed between θ = 0 and θ (signed).
    pub fn index_pulses(&self, theta: f64) -> i64 {
        libm::floor((theta - self.index_angle) / core::f64::consts::TAU) as i64
            - libm::floor(-self.index_angle / core::f64::consts::TAU) as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_inside_the_settling_window_rings() {
        // STEVAL-IHM023V3-like: T_noise + T_rise = 4 µs, 1 µs dead time,
        // 5 kHz; 0.255 V/A inverted sense around 1.705 V.
        let r = EdgeRinging {
            amplitude: 3.0,
            settle: 4e-6,
        };
        let s = CurrentSensorParams {
            gain: -0.255,
            bias: 1.705,
            ..CurrentSensorParams::IDEAL_33A
        };
        let mut rng = Rng::new(7);
        // d = 0.97: 0.03·100 µs − 1 µs = 2 µs after the edge: half the
        // amplitude, 1.5 A off.
        let since = EdgeRinging::since_low_side_on(0.97, 2e-4, 1e-6);
        assert!((since - 2e-6).abs() < 1e-12);
        let read = s.nominal_amps(s.sample_after_edge(5.0, since, &r, &mut rng));
        assert!((read - 6.5).abs() < 0.01, "{read}");
        // d = 0.9: 9 µs, clean (within a code).
        let since = EdgeRinging::since_low_side_on(0.9, 2e-4, 1e-6);
        let read = s.nominal_amps(s.sample_after_edge(5.0, since, &r, &mut rng));
        assert!((read - 5.0).abs() < 0.004, "{read}");
        // The inverted sense: more current, a lower code.
        assert!(s.sample(1.0, &mut rng).0 < s.sample(0.0, &mut rng).0);
        assert_eq!(r.error(-1e-6), 3.0);
    }
}
