//! `[nameplate]`: the motor's rating plate, what a user can read off the
//! motor. `run` ignores it; commissioning starts from it.
//!
//! The pole pairs are derived: the synchronous speed 60·f/n_p (rpm) is the
//! first one above the rated speed, so n_p is the integer nearest below
//! 60·f/speed, and the rated slip 1 − n_p·speed/(60 f) must be plausible
//! for an induction motor (in (0, [`MAX_SLIP`]]); otherwise the speed
//! contradicts the frequency.

use serde::Deserialize;

/// The largest plausible rated slip (small motors reach 10–12 %).
pub const MAX_SLIP: f64 = 0.15;

/// `[nameplate]` as written.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NameplateSection {
    /// Rated (shaft) power (W).
    pub power: f64,
    /// Rated line-to-line voltage (V RMS).
    pub voltage: f64,
    /// Rated line current (A RMS).
    pub current: f64,
    /// Rated frequency (Hz).
    pub frequency: f64,
    /// Rated speed (rpm).
    pub speed: f64,
}

/// A validated nameplate with its derived pole pairs and slip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nameplate {
    /// Rated (shaft) power (W).
    pub power: f64,
    /// Rated line-to-line voltage (V RMS).
    pub voltage: f64,
    /// Rated line current (A RMS).
    pub current: f64,
    /// Rated frequency (Hz).
    pub frequency: f64,
    /// Rated speed (rpm).
    pub speed: f64,
    /// Pole pairs, derived from the frequency and the speed.
    pub pole_pairs: u32,
    /// Rated slip, derived.
    pub slip: f64,
}

impl Nameplate {
    /// Rated mechanical speed (rad/s).
    pub fn omega(&self) -> f64 {
        self.speed * std::f64::consts::TAU / 60.0
    }

    /// Rated torque P/Ω (N·m).
    pub fn torque(&self) -> f64 {
        self.power / self.omega()
    }

    /// Rated phase voltage, peak (V): the amplitude-invariant space vector.
    pub fn phase_peak_voltage(&self) -> f64 {
        self.voltage * (2.0f64 / 3.0).sqrt()
    }
}

impl NameplateSection {
    /// Validates and derives; an error names the key (`nameplate.speed`).
    pub fn validate(&self) -> Result<Nameplate, (String, String)> {
        let bad = |k: &str, r: String| Err((format!("nameplate.{k}"), r));
        for (k, v) in [
            ("power", self.power),
            ("voltage", self.voltage),
            ("current", self.current),
            ("frequency", self.frequency),
            ("speed", self.speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(k, format!("{v} must be finite and > 0"));
            }
        }
        let apparent = 3f64.sqrt() * self.voltage * self.current;
        if self.power > apparent {
            return bad(
                "power",
                format!(
                    "{} W exceeds sqrt(3)·voltage·current = {apparent:.1} VA (efficiency × power factor > 1)",
                    self.power
                ),
            );
        }
        let ratio = 60.0 * self.frequency / self.speed;
        // The integer strictly below: at 60·f/speed exactly the slip is 0.
        let n_p = ratio.ceil() - 1.0;
        if !(1.0..=64.0).contains(&n_p) {
            return bad(
                "speed",
                format!(
                    "{} rpm is not below a synchronous speed 60·f/n_p of {} Hz with 1 to 64 pole pairs",
                    self.speed, self.frequency
                ),
            );
        }
        let slip = 1.0 - n_p / ratio;
        if !(slip > 0.0 && slip <= MAX_SLIP) {
            return bad(
                "speed",
                format!(
                    "{} rpm contradicts {} Hz: {n_p} pole pairs give a rated slip of {:.1} %, not in (0, {:.0} %]",
                    self.speed,
                    self.frequency,
                    100.0 * slip,
                    100.0 * MAX_SLIP
                ),
            );
        }
        Ok(Nameplate {
            power: self.power,
            voltage: self.voltage,
            current: self.current,
            frequency: self.frequency,
            speed: self.speed,
            pole_pairs: n_p as u32,
            slip,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plate(speed: f64) -> NameplateSection {
        NameplateSection {
            power: 2238.0,
            voltage: 220.0,
            current: 8.0,
            frequency: 60.0,
            speed,
        }
    }

    #[test]
    fn pole_pairs_and_slip_are_derived() {
        let n = plate(1710.0).validate().unwrap();
        assert_eq!(n.pole_pairs, 2);
        assert!((n.slip - 0.05).abs() < 1e-12);
        let n = plate(3450.0).validate().unwrap();
        assert_eq!(n.pole_pairs, 1);
        let n = plate(1164.0).validate().unwrap();
        assert_eq!(n.pole_pairs, 3);
        assert!((n.torque() - 2238.0 / (1164.0 * std::f64::consts::TAU / 60.0)).abs() < 1e-9);
    }

    #[test]
    fn a_contradicting_speed_is_refused_by_key() {
        // 1800 rpm at 60 Hz is synchronous for 2 pole pairs: slip 0 is no
        // induction motor, and the next pair count gives 33 %.
        for speed in [1800.0, 1200.0 * 1.2, 3700.0, 0.5] {
            let (k, r) = plate(speed).validate().unwrap_err();
            assert_eq!(k, "nameplate.speed", "{speed}: {r}");
        }
    }

    #[test]
    fn values_and_power_are_checked_by_key() {
        let mut p = plate(1710.0);
        p.current = f64::NAN;
        assert_eq!(p.validate().unwrap_err().0, "nameplate.current");
        let mut p = plate(1710.0);
        p.frequency = -50.0;
        assert_eq!(p.validate().unwrap_err().0, "nameplate.frequency");
        let mut p = plate(1710.0);
        p.current = 5.0; // √3·220·5 = 1905 VA < 2238 W
        assert_eq!(p.validate().unwrap_err().0, "nameplate.power");
    }
}
