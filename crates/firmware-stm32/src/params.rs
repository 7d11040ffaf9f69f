//! The parameters a user can read and set over the UART, by name.
//!
//! Names are the paths of erl-core's `DriveSettings` (the same as host-sim's
//! `[controller]` keys), so an error from `try_build` names the same thing
//! the user typed. A `set` changes a copy of the settings, builds it outside
//! the interrupt, and only then swaps the new configuration in; a refused
//! value changes nothing.

use erl_core::DriveSettings;
use erl_core::adapt::{MrasSettings, RotorAdaptation};
use erl_core::design::Nameplate;
use erl_core::reaching::{Shape, Switching};

macro_rules! params {
    ($( $id:ident = $name:literal, $unit:literal: |$s:ident| $get:expr, |$t:ident, $v:ident| $set:expr; )*) => {
        /// A settable parameter.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum ParamId {
            $(
                #[doc = concat!("`", $name, "` (", $unit, ")")]
                $id,
            )*
        }

        impl ParamId {
            /// Every parameter, in table order.
            pub const ALL: &'static [ParamId] = &[$(ParamId::$id),*];

            /// The parameter's name.
            pub fn name(self) -> &'static str {
                match self { $(ParamId::$id => $name,)* }
            }

            /// Its unit.
            pub fn unit(self) -> &'static str {
                match self { $(ParamId::$id => $unit,)* }
            }

            /// The parameter of a name.
            pub fn from_name(name: &[u8]) -> Option<Self> {
                Self::ALL.iter().copied().find(|p| p.name().as_bytes() == name)
            }

            /// Its value in `s`.
            pub fn get(self, s: &DriveSettings) -> f32 {
                match self { $(ParamId::$id => { let $s = s; $get },)* }
            }

            /// `s` with the parameter set to `v` (not validated: build it).
            pub fn set(self, s: &DriveSettings, v: f32) -> DriveSettings {
                let mut out = *s;
                match self { $(ParamId::$id => { let $t = &mut out; let $v = v; $set; },)* }
                out
            }
        }
    };
}

fn erl_field(shape: &Shape, which: usize) -> f32 {
    match *shape {
        Shape::Exponential { delta0, alpha, p } => match which {
            0 => delta0,
            1 => alpha,
            _ => p as f32,
        },
        Shape::ConstantRate => 0.0,
    }
}

fn set_erl_field(shape: &mut Shape, which: usize, v: f32) {
    let (mut d, mut a, mut p) = match *shape {
        Shape::Exponential { delta0, alpha, p } => (delta0, alpha, p),
        Shape::ConstantRate => (0.01, 3.0, 2),
    };
    match which {
        0 => d = v,
        1 => a = v,
        // A non-integer or negative p maps to 0, which try_build refuses.
        _ => {
            p = if v >= 1.0 && v == (v as u32) as f32 {
                v as u32
            } else {
                0
            }
        }
    }
    *shape = Shape::Exponential {
        delta0: d,
        alpha: a,
        p,
    };
}

fn epsilon(sw: &Switching) -> f32 {
    match *sw {
        Switching::Saturation { epsilon } => epsilon,
        Switching::Sign => 0.0,
    }
}

/// Sets ε; 0 selects sign switching.
fn set_epsilon(sw: &mut Switching, v: f32) {
    *sw = if v == 0.0 {
        Switching::Sign
    } else {
        Switching::Saturation { epsilon: v }
    };
}

/// k_i of the rotor adaptation, 0 when it is off.
fn adaptation_k_i(a: &RotorAdaptation) -> f32 {
    match a {
        RotorAdaptation::Mras(m) => m.k_i,
        RotorAdaptation::Off => 0.0,
    }
}

/// Sets k_i; 0 turns the adaptation off, any other value turns it on (with
/// the shipped settings if it was off).
fn set_adaptation_k_i(a: &mut RotorAdaptation, v: f32) {
    *a = if v == 0.0 {
        RotorAdaptation::Off
    } else {
        let m = match *a {
            RotorAdaptation::Mras(m) => m,
            RotorAdaptation::Off => MrasSettings::DEFAULT,
        };
        RotorAdaptation::Mras(MrasSettings { k_i: v, ..m })
    };
}

params! {
    SpeedKOmega = "speed.k_omega", "1/s": |s| s.speed.k_omega, |t, v| t.speed.k_omega = v;
    SpeedK = "speed.reaching.k", "rad/s^2": |s| s.speed.reaching.k, |t, v| t.speed.reaching.k = v;
    SpeedDelta0 = "speed.reaching.delta0", "1": |s| erl_field(&s.speed.reaching.shape, 0), |t, v| set_erl_field(&mut t.speed.reaching.shape, 0, v);
    SpeedAlpha = "speed.reaching.alpha", "1/(rad/s)^p": |s| erl_field(&s.speed.reaching.shape, 1), |t, v| set_erl_field(&mut t.speed.reaching.shape, 1, v);
    SpeedEpsilon = "speed.reaching.epsilon", "rad/s, 0 = sign": |s| epsilon(&s.speed.reaching.switching), |t, v| set_epsilon(&mut t.speed.reaching.switching, v);
    SpeedIsqMax = "speed.i_sq_max", "A": |s| s.speed.i_sq_max, |t, v| t.speed.i_sq_max = v;
    PositionLambda = "position.lambda", "1/s": |s| s.position.lambda, |t, v| t.position.lambda = v;
    PositionBraking = "position.braking", "rad/s^2, 0 = linear": |s| s.position.braking, |t, v| t.position.braking = v;
    PositionK = "position.reaching.k", "A": |s| s.position.reaching.k, |t, v| t.position.reaching.k = v;
    PositionEpsilon = "position.reaching.epsilon", "rad/s, 0 = sign": |s| epsilon(&s.position.reaching.switching), |t, v| set_epsilon(&mut t.position.reaching.switching, v);
    CurrentKd = "current_speed.reaching_d.k", "V": |s| s.current_speed.reaching_d.k, |t, v| t.current_speed.reaching_d.k = v;
    CurrentKq = "current_speed.reaching_q.k", "V": |s| s.current_speed.reaching_q.k, |t, v| t.current_speed.reaching_q.k = v;
    CurrentEpsD = "current_speed.reaching_d.epsilon", "A, 0 = sign": |s| epsilon(&s.current_speed.reaching_d.switching), |t, v| set_epsilon(&mut t.current_speed.reaching_d.switching, v);
    CurrentEpsQ = "current_speed.reaching_q.epsilon", "A, 0 = sign": |s| epsilon(&s.current_speed.reaching_q.switching), |t, v| set_epsilon(&mut t.current_speed.reaching_q.switching, v);
    CurrentAlphaQ = "current_speed.reaching_q.alpha", "1/A^p": |s| erl_field(&s.current_speed.reaching_q.shape, 1), |t, v| set_erl_field(&mut t.current_speed.reaching_q.shape, 1, v);
    ObserverBandwidth = "observer.bandwidth", "rad/s": |s| s.observer.bandwidth, |t, v| t.observer.bandwidth = v;
    MotorRs = "motor.r_s", "ohm": |s| s.motor.r_s, |t, v| t.motor.r_s = v;
    MotorRr = "motor.r_r", "ohm": |s| s.motor.r_r, |t, v| t.motor.r_r = v;
    MotorLm = "motor.l_m", "H": |s| s.motor.l_m, |t, v| t.motor.l_m = v;
    MotorJ = "motor.j", "kg m^2": |s| s.motor.j, |t, v| t.motor.j = v;
    MotorPsi = "motor.psi_r_ref", "Wb": |s| s.motor.psi_r_ref, |t, v| t.motor.psi_r_ref = v;
    LimitIphase = "limits.i_phase_max", "A": |s| s.limits.i_phase_max, |t, v| t.limits.i_phase_max = v;
    LimitUdcMax = "limits.u_dc_max", "V": |s| s.limits.u_dc_max, |t, v| t.limits.u_dc_max = v;
    LimitUdcMin = "limits.u_dc_min", "V": |s| s.limits.u_dc_min, |t, v| t.limits.u_dc_min = v;
    LimitOmega = "limits.omega_max", "rad/s": |s| s.limits.omega_max, |t, v| t.limits.omega_max = v;
    LimitTemp = "limits.temperature_max", "degC": |s| s.limits.temperature_max, |t, v| t.limits.temperature_max = v;
    LimitPhaseOpen = "limits.phase_open_current", "A": |s| s.limits.phase_open_current, |t, v| t.limits.phase_open_current = v;
    AdaptKi = "rotor_adaptation.mras.k_i", "1/s, 0 = off": |s| adaptation_k_i(&s.rotor_adaptation), |t, v| set_adaptation_k_i(&mut t.rotor_adaptation, v);
    OuterDecimation = "outer_decimation", "steps": |s| s.outer_decimation as f32, |t, v| t.outer_decimation = if v >= 1.0 && v == (v as u32) as f32 { v as u32 } else { 0 };
}

/// A field of the motor's nameplate (`nameplate.*`), the input of `m
/// commission`. Each value is checked when set (finite, positive, the
/// frequency in [1, 1000] Hz); the plate as a whole (its speed against a
/// synchronous speed, its current against its power) when commissioning
/// starts. 0 reads as "not set".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NameplateField {
    /// `nameplate.power` (W): rated mechanical output.
    Power,
    /// `nameplate.voltage` (V RMS, line to line) of the connection used.
    Voltage,
    /// `nameplate.current` (A RMS, line) at that voltage.
    Current,
    /// `nameplate.frequency` (Hz): rated supply frequency.
    Frequency,
    /// `nameplate.speed` (rpm): rated speed.
    Speed,
}

impl NameplateField {
    /// Every field, in the plate's order.
    pub const ALL: [NameplateField; 5] = [
        Self::Power,
        Self::Voltage,
        Self::Current,
        Self::Frequency,
        Self::Speed,
    ];

    /// The name a request uses.
    pub fn name(self) -> &'static str {
        match self {
            Self::Power => "nameplate.power",
            Self::Voltage => "nameplate.voltage",
            Self::Current => "nameplate.current",
            Self::Frequency => "nameplate.frequency",
            Self::Speed => "nameplate.speed",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Self::Power => "W",
            Self::Voltage => "V",
            Self::Current => "A",
            Self::Frequency => "Hz",
            Self::Speed => "rpm",
        }
    }

    /// The field of a name.
    pub fn from_name(name: &[u8]) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name().as_bytes() == name)
    }

    /// Its value in `n` (0: not set).
    pub fn get(self, n: &Nameplate) -> f32 {
        match self {
            Self::Power => n.power,
            Self::Voltage => n.voltage,
            Self::Current => n.current,
            Self::Frequency => n.frequency,
            Self::Speed => n.speed,
        }
    }

    /// `n` with the field set to `v`, or what `v` must be.
    pub fn set(self, n: &Nameplate, v: f32) -> Result<Nameplate, &'static str> {
        let ok = match self {
            Self::Frequency => (1.0..=1000.0).contains(&v),
            _ => v.is_finite() && v > 0.0,
        };
        if !ok {
            return Err(match self {
                Self::Frequency => "in [1, 1000]",
                _ => "finite and > 0",
            });
        }
        let mut out = *n;
        match self {
            Self::Power => out.power = v,
            Self::Voltage => out.voltage = v,
            Self::Current => out.current = v,
            Self::Frequency => out.frequency = v,
            Self::Speed => out.speed = v,
        }
        Ok(out)
    }

    /// The first field of `n` not set.
    pub fn unset(n: &Nameplate) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.get(n) == 0.0)
    }
}

/// A path `g` and `s` accept: one of the settings ([`ParamId`]) or a
/// nameplate field. This is the one list of them: the console's parser and
/// the host tool both read it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Path {
    /// A drive setting.
    Setting(ParamId),
    /// A nameplate field.
    Nameplate(NameplateField),
}

impl Path {
    /// Every path: the settings in table order, then the nameplate.
    pub fn all() -> impl Iterator<Item = Path> {
        let settings = ParamId::ALL.iter().map(|&p| Path::Setting(p));
        settings.chain(NameplateField::ALL.into_iter().map(Path::Nameplate))
    }

    /// The path of a name.
    pub fn from_name(name: &[u8]) -> Option<Self> {
        match ParamId::from_name(name) {
            Some(p) => Some(Path::Setting(p)),
            None => NameplateField::from_name(name).map(Path::Nameplate),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Path::Setting(p) => p.name(),
            Path::Nameplate(f) => f.name(),
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Path::Setting(p) => p.unit(),
            Path::Nameplate(f) => f.unit(),
        }
    }
}

/// A nameplate with no field set.
pub const NO_NAMEPLATE: Nameplate = Nameplate {
    power: 0.0,
    voltage: 0.0,
    current: 0.0,
    frequency: 0.0,
    speed: 0.0,
};

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn names_are_unique_and_round_trip() {
        for (i, p) in ParamId::ALL.iter().enumerate() {
            assert_eq!(ParamId::from_name(p.name().as_bytes()), Some(*p));
            for q in &ParamId::ALL[i + 1..] {
                assert_ne!(p.name(), q.name());
            }
        }
    }

    #[test]
    fn nameplate_fields_round_trip_and_refuse_bad_values() {
        let mut n = NO_NAMEPLATE;
        assert_eq!(NameplateField::unset(&n), Some(NameplateField::Power));
        for (f, v) in NameplateField::ALL
            .into_iter()
            .zip([2238.0, 220.0, 8.5, 60.0, 1710.0])
        {
            assert_eq!(NameplateField::from_name(f.name().as_bytes()), Some(f));
            n = f.set(&n, v).unwrap();
            assert_eq!(f.get(&n), v);
            assert_eq!(
                f.set(&n, f32::NAN),
                Err(if f == NameplateField::Frequency {
                    "in [1, 1000]"
                } else {
                    "finite and > 0"
                })
            );
            assert!(f.set(&n, 0.0).is_err(), "{}", f.name());
        }
        assert_eq!(NameplateField::unset(&n), None);
        assert!(NameplateField::Frequency.set(&n, 1001.0).is_err());
        assert!(ParamId::from_name(b"nameplate.power").is_none());
    }

    #[test]
    fn every_path_is_named_once_and_found_by_its_name() {
        let all: std::vec::Vec<Path> = Path::all().collect();
        assert_eq!(all.len(), ParamId::ALL.len() + NameplateField::ALL.len());
        for (i, p) in all.iter().enumerate() {
            assert_eq!(Path::from_name(p.name().as_bytes()), Some(*p));
            assert!(all[i + 1..].iter().all(|q| q.name() != p.name()));
        }
        assert_eq!(
            Path::from_name(b"nameplate.speed"),
            Some(Path::Nameplate(NameplateField::Speed))
        );
        assert_eq!(Path::from_name(b"nameplate.torque"), None);
    }

    #[test]
    fn set_then_get_returns_the_value_and_builds_or_names_itself() {
        let base = DriveSettings::paper(2e-4);
        for p in ParamId::ALL {
            let v = p.get(&base);
            // Setting the present value changes nothing.
            assert_eq!(p.set(&base, v), base, "{}", p.name());
            // A non-finite value is refused by try_build, naming this parameter.
            let bad = p.set(&base, f32::NAN);
            let err = bad.try_build().expect_err(p.name());
            assert_eq!(err.path.to_string(), p.name());
        }
    }
}
