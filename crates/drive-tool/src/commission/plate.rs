//! The nameplate `erl-drive commission` sends: from flags, from a file
//! (`motor.toml` as `host-sim commission` writes it, or a commission
//! scenario), or the one the board holds; and the time each stage is
//! expected to take on a motor of that plate.

use std::path::Path;

use host_sim::scenario::Scenario;
use host_sim::scenario::nameplate::NameplateSection;

/// The five fields of a nameplate, in the console's units (W, V line to
/// line RMS, A RMS, Hz, rpm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plate {
    /// Rated shaft power (W).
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

/// The console's names of the fields, in the plate's order.
pub const FIELDS: [&str; 5] = ["power", "voltage", "current", "frequency", "speed"];

impl Plate {
    /// The fields in [`FIELDS`]' order.
    pub fn values(&self) -> [f64; 5] {
        [
            self.power,
            self.voltage,
            self.current,
            self.frequency,
            self.speed,
        ]
    }

    /// A plate of [`FIELDS`]' values.
    pub fn from_values(v: [f64; 5]) -> Self {
        Self {
            power: v[0],
            voltage: v[1],
            current: v[2],
            frequency: v[3],
            speed: v[4],
        }
    }

    /// Checked as host-sim checks a scenario's `[nameplate]` (finite and
    /// positive, the power within √3·V·I, pole pairs and a plausible slip
    /// from the frequency and the speed); the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let section = NameplateSection {
            power: self.power,
            voltage: self.voltage,
            current: self.current,
            frequency: self.frequency,
            speed: self.speed,
        };
        section
            .validate()
            .map(|_| ())
            .map_err(|(key, why)| format!("{key}: {why}"))
    }

    /// The rated slip (after [`Plate::validate`]): the pole pairs are the
    /// integer below 60·f/speed.
    fn slip(&self) -> f64 {
        let ratio = 60.0 * self.frequency / self.speed;
        let n_p = (ratio.ceil() - 1.0).max(1.0);
        1.0 - n_p / ratio
    }
}

/// The `[nameplate]` of `path`: a `motor.toml` or any scenario with the
/// table (a scenario that `extends` another is resolved as host-sim
/// resolves it). Errors name the file and the key.
pub fn from_file(path: &Path) -> Result<Plate, String> {
    let name = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
    let tree: toml::Table = text.parse().map_err(|e| format!("{name}: {e}"))?;
    let section: NameplateSection = match tree.get("nameplate") {
        Some(v) => v
            .clone()
            .try_into()
            .map_err(|e| format!("{name}: [nameplate]: {e}"))?,
        None if tree.contains_key("extends") => {
            let sc = Scenario::load(&path.display().to_string(), &[])
                .map_err(|e| format!("{name}: {e}"))?;
            let n = sc
                .meta
                .nameplate
                .ok_or_else(|| format!("{name}: no [nameplate] here or in what it extends"))?;
            NameplateSection {
                power: n.power,
                voltage: n.voltage,
                current: n.current,
                frequency: n.frequency,
                speed: n.speed,
            }
        }
        None => return Err(format!("{name}: no [nameplate] table")),
    };
    let plate = Plate {
        power: section.power,
        voltage: section.voltage,
        current: section.current,
        frequency: section.frequency,
        speed: section.speed,
    };
    plate.validate().map_err(|e| format!("{name}: {e}"))?;
    Ok(plate)
}

/// The time (s of board time) a stage is expected to take on a motor of
/// `plate`, for the progress bar: a power law in a time scale of the plate
/// ([`STAGE_RULES`]), fitted to the stages' durations over generated
/// motors. `None` for a stage the rules do not know.
pub fn expected_seconds(stage: &str, plate: &Plate) -> Option<f64> {
    let rule = STAGE_RULES.iter().find(|r| r.stage == stage)?;
    let slip = plate.slip();
    let omega_n = std::f64::consts::TAU * plate.frequency;
    let omega = plate.speed * std::f64::consts::TAU / 60.0;
    let x = match rule.scale {
        // The rated slip's time 1/(s·ω_n): the rotor time constant is a
        // few of them (τ_r = (i_q/i_d)/ω_slip at the rated point).
        Scale::SlipTime => 1.0 / (slip.max(1e-3) * omega_n),
        // The rated power (W).
        Scale::Power => plate.power,
        // The inertia the sequence guesses, 2·10⁻⁴·T^1.25 kg·m², brought to
        // the rated speed by the rated torque: J·Ω/T (s).
        Scale::MechanicalTime => {
            let torque = plate.power / omega;
            2e-4 * torque.powf(0.25) * omega
        }
    };
    Some(rule.constant + rule.factor * x.powf(rule.exponent))
}

/// What a stage's duration scales with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// 1/(s·ω_n) (s).
    SlipTime,
    /// The rated power (W).
    Power,
    /// J_guess·Ω_n/T_n (s).
    MechanicalTime,
}

/// A stage's expected duration: `constant + factor·x^exponent` (s) of its
/// [`Scale`] x.
#[derive(Clone, Copy, Debug)]
pub struct StageRule {
    /// The console's stage name.
    pub stage: &'static str,
    /// What it scales with.
    pub scale: Scale,
    /// s.
    pub constant: f64,
    /// s per unit of x^exponent.
    pub factor: f64,
    /// The power of x.
    pub exponent: f64,
}

/// The rules: least-squares fits (relative error for the DC levels,
/// log-log for the others) to the durations of the 300 generated motors of
/// `host-sim commission-sweep --count 300 --seed 5 --checks commission`;
/// docs/drive-tool.md gives their spread there and on another sample. The
/// DC levels follow the rotor time constant; the encoder check hardly
/// varies; the mechanical stage depends on the true inertia, which the
/// plate does not give (a factor of two either way).
pub const STAGE_RULES: [StageRule; 3] = [
    StageRule {
        stage: "dc-levels",
        scale: Scale::SlipTime,
        constant: 3.2,
        factor: 106.8,
        exponent: 1.0,
    },
    StageRule {
        stage: "encoder",
        scale: Scale::Power,
        constant: 0.0,
        factor: 1.626,
        exponent: 0.122,
    },
    StageRule {
        stage: "mechanics",
        scale: Scale::MechanicalTime,
        constant: 0.0,
        factor: 59.7,
        exponent: 0.514,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expected_stage_times_follow_the_plates_time_scales() {
        // 2238 W, 60 Hz, 1710 rpm: slip 5 %, 1/(s·ω_n) = 53.05 ms; rated
        // torque 12.50 N·m, the guessed J·Ω/T = 67.3 ms.
        let p = Plate::from_values([2238.0, 220.0, 8.1, 60.0, 1710.0]);
        let e = |s| expected_seconds(s, &p).unwrap();
        assert!((e("dc-levels") - (3.2 + 106.8 * 0.053052)).abs() < 1e-3);
        assert!((e("encoder") - 1.626 * 2238f64.powf(0.122)).abs() < 1e-9);
        let t_m: f64 = 2e-4 * 12.4977f64.powf(0.25) * 179.071;
        assert!((e("mechanics") - 59.7 * t_m.powf(0.514)).abs() < 1e-3);
        // A slower rotor (slip halved) takes longer at its DC levels.
        let slow = Plate::from_values([2238.0, 220.0, 8.1, 60.0, 1755.0]);
        assert!(expected_seconds("dc-levels", &slow).unwrap() > 1.8 * e("dc-levels") - 3.2);
        assert_eq!(expected_seconds("nameplate", &p), None);
    }

    #[test]
    fn a_file_names_the_key_that_is_wrong() {
        let dir = std::env::temp_dir().join(format!("plate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ok = dir.join("motor.toml");
        std::fs::write(
            &ok,
            "[nameplate]\npower = 2238.0\nvoltage = 220.0\ncurrent = 8.1\nfrequency = 60.0\nspeed = 1710.0\n",
        )
        .unwrap();
        let p = from_file(&ok).unwrap();
        assert_eq!(p.values(), [2238.0, 220.0, 8.1, 60.0, 1710.0]);
        let bad = dir.join("bad.toml");
        std::fs::write(
            &bad,
            "[nameplate]\npower = 2238.0\nvoltage = 220.0\ncurrent = 8.1\nfrequency = 60.0\nspeed = 1900.0\n",
        )
        .unwrap();
        let e = from_file(&bad).unwrap_err();
        assert!(e.contains("nameplate.speed"), "{e}");
        std::fs::write(&bad, "[nameplate]\npower = 2238.0\nvolts = 220.0\n").unwrap();
        let e = from_file(&bad).unwrap_err();
        assert!(e.contains("volts"), "{e}");
        std::fs::write(&bad, "[plant]\n").unwrap();
        assert!(from_file(&bad).unwrap_err().contains("no [nameplate]"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
