//! A fault's kind as the console prints it: the variant's name and its
//! phase or channel, `Overcurrent(B)`, `MeasurementStale(DcBus)`: the text
//! of `FaultKind`'s derived `Debug`, written without `core::fmt`'s
//! `Formatter` (the test below holds the two equal).

use core::fmt::Write;

use erl_core::{Channel, FaultKind, Phase};

/// Appends the kind (`Debug`'s text).
pub(super) fn kind(out: &mut dyn Write, k: FaultKind) {
    use FaultKind as K;
    let (name, arg) = match k {
        K::HardwareOvercurrent => ("HardwareOvercurrent", None),
        K::Overcurrent(p) => ("Overcurrent", Some(phase(p))),
        K::DcOvervoltage => ("DcOvervoltage", None),
        K::DcUndervoltage => ("DcUndervoltage", None),
        K::Overspeed => ("Overspeed", None),
        K::EncoderNoCounts => ("EncoderNoCounts", None),
        K::EncoderJump => ("EncoderJump", None),
        K::CurrentOffset(p) => ("CurrentOffset", Some(phase(p))),
        K::CurrentSaturation(p) => ("CurrentSaturation", Some(phase(p))),
        K::CurrentNonFinite(p) => ("CurrentNonFinite", Some(phase(p))),
        K::CurrentSum => ("CurrentSum", None),
        K::MeasurementMissing(c) => ("MeasurementMissing", Some(channel(c))),
        K::MeasurementStale(c) => ("MeasurementStale", Some(channel(c))),
        K::MeasurementNonFinite(c) => ("MeasurementNonFinite", Some(channel(c))),
        K::DeadlineMissed => ("DeadlineMissed", None),
        K::WatchdogReset => ("WatchdogReset", None),
        K::NonFiniteOutput => ("NonFiniteOutput", None),
        K::OverTemperature => ("OverTemperature", None),
        K::MagnetizingTimeout => ("MagnetizingTimeout", None),
        K::PhaseOpen(p) => ("PhaseOpen", Some(phase(p))),
    };
    let _ = out.write_str(name);
    if let Some(a) = arg {
        crate::put!(out, "(", a, ")");
    }
}

fn phase(p: Phase) -> &'static str {
    match p {
        Phase::A => "A",
        Phase::B => "B",
        Phase::C => "C",
    }
}

fn channel(c: Channel) -> &'static str {
    match c {
        Channel::Currents => "Currents",
        Channel::DcBus => "DcBus",
        Channel::Encoder => "Encoder",
        Channel::Speed => "Speed",
        Channel::LoadTorque => "LoadTorque",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::format;
    use std::string::String;

    #[test]
    fn the_text_is_the_derived_debug() {
        let phases = [Phase::A, Phase::B, Phase::C];
        let channels = [
            Channel::Currents,
            Channel::DcBus,
            Channel::Encoder,
            Channel::Speed,
            Channel::LoadTorque,
        ];
        let mut kinds = std::vec![
            FaultKind::HardwareOvercurrent,
            FaultKind::DcOvervoltage,
            FaultKind::DcUndervoltage,
            FaultKind::Overspeed,
            FaultKind::EncoderNoCounts,
            FaultKind::EncoderJump,
            FaultKind::CurrentSum,
            FaultKind::DeadlineMissed,
            FaultKind::WatchdogReset,
            FaultKind::NonFiniteOutput,
            FaultKind::OverTemperature,
            FaultKind::MagnetizingTimeout,
        ];
        for p in phases {
            kinds.extend([
                FaultKind::Overcurrent(p),
                FaultKind::CurrentOffset(p),
                FaultKind::CurrentSaturation(p),
                FaultKind::CurrentNonFinite(p),
                FaultKind::PhaseOpen(p),
            ]);
        }
        for c in channels {
            kinds.extend([
                FaultKind::MeasurementMissing(c),
                FaultKind::MeasurementStale(c),
                FaultKind::MeasurementNonFinite(c),
            ]);
        }
        for k in kinds {
            let mut s = String::new();
            kind(&mut s, k);
            assert_eq!(s, format!("{k:?}"));
        }
    }
}
