//! The parameters a user can read and set over the UART, by name.
//!
//! Names are the paths of erl-core's `DriveSettings` (the same as host-sim's
//! `[controller]` keys), so an error from `try_build` names the same thing
//! the user typed. A `set` changes a copy of the settings, builds it outside
//! the interrupt, and only then swaps the new configuration in; a refused
//! value changes nothing.

use erl_core::DriveSettings;
use erl_core::adapt::{MrasSettings, RotorAdaptation};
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
