//! The store's report lines, for the console (and defmt) at boot and for
//! `load`.

use super::format::Rejected;
use super::{Loaded, Pages, Slot};
use crate::protocol::OutLine;

fn slot_text(out: &mut OutLine, s: &Slot) {
    match *s {
        Slot::Valid { seq } => put!(out, "seq", seq),
        Slot::Checked {
            why: Rejected::Invalid(e),
            ..
        } => put!(out, "invalid-settings:", e.path),
        Slot::Checked {
            why: Rejected::Version(v),
            ..
        } => put!(out, "version:", v),
        Slot::Checked { why, .. } | Slot::Unusable(why) => put!(out, why.name()),
    }
}

/// ` (slot0=<state> slot1=<state>)`: `seq<N>` for a valid record, else the
/// reason (`empty`, `crc`, `magic`, `version:<v>`, `board`, `decode`,
/// `invalid-settings:<path>`, `read-error`, `length`).
pub fn slots_text(out: &mut OutLine, l: &Loaded) {
    for (i, s) in l.slots.iter().enumerate() {
        put!(out, if i == 0 { " (" } else { " " }, "slot", i, "=");
        slot_text(out, s);
    }
    let _ = out.push(')');
}

/// The boot line into `out`; true if it is a warning (built-in defaults
/// used, a newer record not used, or a single-bank chip):
/// - `store loaded slot=1 seq=6 (slot0=seq5 slot1=seq6)`;
/// - `warn store loaded slot=0 seq=5 (slot0=seq5 slot1=crc)`: the newer
///   record was not used;
/// - `warn store defaults: no valid slot (slot0=empty slot1=empty)`;
/// - ` single-bank: save disabled` appended when DBANK is clear;
/// - ` flash 128 KiB, the store needs 512: save disabled` on a smaller part.
pub fn boot_report(out: &mut OutLine, l: &Loaded, pages: Pages) -> bool {
    out.clear();
    let warn = l.from.is_none() || l.newest_rejected().is_some() || !pages.usable();
    if warn {
        let _ = out.push_str("warn ");
    }
    match l.from {
        Some((slot, seq)) => {
            put!(out, "store loaded slot=", slot, " seq=", seq);
        }
        None => {
            let _ = out.push_str("store defaults: no valid slot");
        }
    }
    slots_text(out, l);
    match pages {
        Pages::Usable => {}
        Pages::SingleBank => {
            let _ = out.push_str(" single-bank: save disabled");
        }
        Pages::TooSmall(kib) => put!(
            out,
            " flash ",
            kib,
            " KiB, the store needs ",
            super::FLASH_SIZE / 1024,
            ": save disabled"
        ),
    }
    warn
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_name_the_slot_and_the_reason() {
        let mut out = OutLine::new();
        let mut l = Loaded {
            settings: None,
            nameplate: None,
            from: None,
            slots: [
                Slot::Unusable(Rejected::Empty),
                Slot::Unusable(Rejected::Crc),
            ],
        };
        assert!(boot_report(&mut out, &l, Pages::Usable));
        assert_eq!(
            out.as_str(),
            "warn store defaults: no valid slot (slot0=empty slot1=crc)"
        );
        l.from = Some((1, 6));
        l.slots = [Slot::Valid { seq: 5 }, Slot::Valid { seq: 6 }];
        assert!(!boot_report(&mut out, &l, Pages::Usable));
        assert_eq!(
            out.as_str(),
            "store loaded slot=1 seq=6 (slot0=seq5 slot1=seq6)"
        );
        let e = erl_core::DriveSettings::paper(2e-4);
        let mut bad = e;
        bad.speed.k_omega = 1.0;
        let err = bad.try_build().unwrap_err();
        l.from = Some((0, 5));
        l.slots = [
            Slot::Valid { seq: 5 },
            Slot::Checked {
                seq: 6,
                why: Rejected::Invalid(err),
            },
        ];
        assert!(boot_report(&mut out, &l, Pages::SingleBank));
        assert_eq!(
            out.as_str(),
            "warn store loaded slot=0 seq=5 (slot0=seq5 slot1=invalid-settings:speed.k_omega) single-bank: save disabled"
        );
        l.from = None;
        l.slots = [Slot::Unusable(Rejected::Read); 2];
        assert!(boot_report(&mut out, &l, Pages::of(128, true)));
        assert_eq!(
            out.as_str(),
            "warn store defaults: no valid slot (slot0=read-error slot1=read-error) flash 128 KiB, the store needs 512: save disabled"
        );
    }
}
