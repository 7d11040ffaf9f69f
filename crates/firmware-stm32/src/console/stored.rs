//! The console's `save`, `load` and `defaults`: the settings store
//! ([`crate::store`]) seen from the UART. `save` writes the settings in use
//! and the nameplate (if any field is set); `load` applies both; `defaults`
//! changes the settings only.
//!
//! All three need the drive idle or faulted (the inverter off): `err
//! not-idle` otherwise. The store checks the inverter again before every
//! flash operation; and while a save runs the console does nothing else, so
//! no request can start the drive until it has finished.

use erl_core::{DriveSettings, Mode, ReconfigureError};

use super::{Console, DriveAccess};
use crate::protocol::{OutLine, Request};
use crate::store::{SettingsStore, slots_text};

impl Console {
    pub(super) fn stored(
        &mut self,
        req: Request,
        drive: &mut impl DriveAccess,
        store: Option<&mut dyn SettingsStore>,
        out: &mut OutLine,
    ) {
        let mode = drive.with(|d| d.mode());
        if !matches!(mode, Mode::Idle | Mode::Fault) {
            let _ = out.push_str("err not-idle: stop the drive first (x)");
            return;
        }
        if req == Request::Defaults {
            if self.apply(self.profile.drive_settings(), drive, out) {
                let _ = out.push_str("ok defaults (not saved: save keeps them)");
            }
            return;
        }
        let Some(store) = store else {
            let _ = out.push_str("err no-store");
            return;
        };
        if req == Request::Save {
            let plate = (self.nameplate != crate::params::NO_NAMEPLATE).then_some(&self.nameplate);
            match store.save(&self.settings, plate) {
                Ok(s) => put!(
                    out,
                    "ok saved slot=",
                    s.slot,
                    " seq=",
                    s.seq,
                    " bytes=",
                    s.bytes
                ),
                Err(e) => put!(out, "err save ", e.name()),
            }
            return;
        }
        let l = store.load();
        match (l.settings, l.from) {
            (Some(s), Some((slot, seq))) => {
                if self.apply(s, drive, out) {
                    self.nameplate = l.nameplate.unwrap_or(crate::params::NO_NAMEPLATE);
                    put!(out, "ok loaded slot=", slot, " seq=", seq);
                }
            }
            _ => {
                let _ = out.push_str("err load no valid slot");
                slots_text(out, &l);
            }
        }
    }

    /// Builds `s` and swaps it in; false (and the `err` written) if refused.
    fn apply(&mut self, s: DriveSettings, drive: &mut impl DriveAccess, out: &mut OutLine) -> bool {
        match s.try_build() {
            Ok(cfg) => match drive.with(|d| d.reconfigure(cfg)) {
                Ok(()) => {
                    self.settings = s;
                    true
                }
                Err(ReconfigureError::Structural { field }) => {
                    put!(
                        out,
                        "err param ",
                        field,
                        " must be unchanged while the inverter runs"
                    );
                    false
                }
            },
            Err(e) => {
                put!(out, "err param ", e.path, " must be ", e.requirement);
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use erl_core::{Drive, Mode};

    use crate::console::Console;
    use crate::profile::STEVAL_IPM15B as BOARD;
    use crate::protocol::OutLine;
    use crate::store::format::board_id;
    use crate::store::model::ModelFlash;
    use crate::store::{SettingsStore, Store};

    fn ask(c: &mut Console, d: &mut Drive, st: &mut Store<ModelFlash>, line: &str) -> OutLine {
        let mut out = OutLine::new();
        c.handle_line_with(
            line.as_bytes(),
            d,
            Some(st as &mut dyn SettingsStore),
            &mut out,
        );
        out
    }

    #[test]
    fn save_load_and_defaults_from_the_console() {
        let s = BOARD.drive_settings();
        let mut d = Drive::new(s.try_build().unwrap());
        let mut c = Console::new(&BOARD, s);
        let mut st = Store::new(
            ModelFlash::new(1),
            board_id(&BOARD),
            crate::store::Pages::Usable,
        );
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "load").as_str(),
            "err load no valid slot (slot0=empty slot1=empty)"
        );
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "s speed.k_omega -321").as_str(),
            "ok"
        );
        let r = ask(&mut c, &mut d, &mut st, "save");
        assert!(r.starts_with("ok saved slot=0 seq=1 bytes="), "{r}");
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "defaults").as_str(),
            "ok defaults (not saved: save keeps them)"
        );
        assert_eq!(
            c.settings().speed.k_omega,
            BOARD.drive_settings().speed.k_omega
        );
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "load").as_str(),
            "ok loaded slot=0 seq=1"
        );
        assert_eq!(c.settings().speed.k_omega, -321.0);
        assert_eq!(d.config().speed_smc().map(|s| s.k_omega()), Some(-321.0));
        assert_eq!(*c.nameplate(), crate::params::NO_NAMEPLATE, "none saved");
        // The nameplate is saved with the settings and loaded back.
        for line in ["s nameplate.power 2238", "s nameplate.speed 1710"] {
            assert_eq!(ask(&mut c, &mut d, &mut st, line).as_str(), "ok");
        }
        let r = ask(&mut c, &mut d, &mut st, "save");
        assert!(r.starts_with("ok saved slot=1 seq=2 bytes="), "{r}");
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "s nameplate.power 1000").as_str(),
            "ok"
        );
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "load").as_str(),
            "ok loaded slot=1 seq=2"
        );
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "g nameplate.power").as_str(),
            "ok 2.238e3"
        );
        assert_eq!(c.nameplate().speed, 1710.0);
        // Without a store.
        let mut out = OutLine::new();
        c.handle_line(b"save", &mut d, &mut out);
        assert_eq!(out.as_str(), "err no-store");
        // Running: refused, nothing written, nothing changed.
        assert_eq!(ask(&mut c, &mut d, &mut st, "m speed").as_str(), "ok");
        assert_ne!(d.mode(), Mode::Idle);
        st.flash().power_on();
        for line in ["save", "load", "defaults"] {
            assert_eq!(
                ask(&mut c, &mut d, &mut st, line).as_str(),
                "err not-idle: stop the drive first (x)"
            );
        }
        assert_eq!(st.flash().ops(), 0);
        assert_eq!(c.settings().speed.k_omega, -321.0);
        // The store's own interlock: the inverter on (as TIM1's MOE would
        // say) refuses even from idle.
        assert_eq!(ask(&mut c, &mut d, &mut st, "x").as_str(), "ok");
        st.flash().inverter = true;
        assert_eq!(
            ask(&mut c, &mut d, &mut st, "save").as_str(),
            "err save inverter-on"
        );
        assert_eq!(st.flash().ops(), 0);
    }
}
