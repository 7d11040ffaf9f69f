use super::format::{self, MAX_RECORD, Rejected};
use super::model::ModelFlash;
use super::*;
use crate::profile::STEVAL_IHM023V3 as DEFAULT;

fn board() -> u32 {
    format::board_id(&DEFAULT)
}

fn store(seed: u64) -> Store<ModelFlash> {
    Store::new(ModelFlash::new(seed), board(), Pages::Usable)
}

/// A set that differs from the defaults in a gain and a motor parameter.
fn set(i: u32) -> DriveSettings {
    let mut s = DEFAULT.drive_settings();
    s.speed.k_omega = -100.0 - 37.0 * i as f32;
    s.motor.r_s *= 1.0 + 0.01 * i as f32;
    assert!(s.try_build().is_ok());
    s
}

/// Writes a raw record into slot `i` of the model (bypassing `save`).
fn put(st: &mut Store<ModelFlash>, i: usize, s: &DriveSettings, seq: u32, board: u32) {
    let mut rec = [0u8; MAX_RECORD];
    let n = format::encode(s, None, seq, board, &mut rec).unwrap();
    let page = st.flash().page_mut(i);
    page.fill(0xFF);
    page[..n].copy_from_slice(&rec[..n]);
}

#[test]
fn an_empty_store_loads_nothing_and_says_why() {
    let mut st = store(1);
    let l = st.load();
    assert_eq!(l.settings, None);
    assert_eq!(l.from, None);
    assert_eq!(l.slots, [Slot::Unusable(Rejected::Empty); 2]);
}

#[test]
fn a_save_round_trips_and_alternates_slots() {
    let mut st = store(2);
    let mut last = None;
    for i in 0..5 {
        let saved = st.save(&set(i)).unwrap();
        assert_eq!(saved.seq, i + 1);
        assert_eq!(saved.slot, i as usize % 2, "alternating");
        assert!(saved.bytes <= PAGE);
        let l = st.load();
        assert_eq!(l.settings, Some(set(i)), "save {i}");
        assert_eq!(l.from, Some((saved.slot, saved.seq)));
        // The other slot still holds the previous set.
        if let Some(prev) = last {
            assert_eq!(l.slots[1 - saved.slot], Slot::Valid { seq: prev });
        }
        last = Some(saved.seq);
    }
}

#[test]
fn the_newest_of_two_valid_slots_wins_across_the_wrap() {
    let mut st = store(3);
    put(&mut st, 0, &set(1), 9, board());
    put(&mut st, 1, &set(2), 8, board());
    assert_eq!(st.load().settings, Some(set(1)));
    assert_eq!(st.load().from, Some((0, 9)));
    // Slot 1 at u32::MAX, slot 0 wrapped to 0: slot 0 is the newer.
    put(&mut st, 1, &set(2), u32::MAX, board());
    put(&mut st, 0, &set(3), 0, board());
    assert_eq!(st.load().settings, Some(set(3)));
    // A save after u32::MAX wraps to 0 and is the newest.
    let mut st = store(4);
    put(&mut st, 0, &set(1), u32::MAX - 1, board());
    put(&mut st, 1, &set(2), u32::MAX, board());
    let s = st.save(&set(5)).unwrap();
    assert_eq!((s.slot, s.seq), (0, 0));
    assert_eq!(st.load().settings, Some(set(5)));
    let s = st.save(&set(6)).unwrap();
    assert_eq!((s.slot, s.seq), (1, 1));
    assert_eq!(st.load().settings, Some(set(6)));
}

/// A way to damage a page.
type Corrupt = fn(&mut [u8]);

#[test]
fn a_bad_newest_record_falls_back_to_the_other_slot_or_the_defaults() {
    // (what is wrong with the newer slot 1, the reason reported)
    let bad: [(&str, Corrupt, Rejected); 3] = [
        ("crc", |p| p[40] ^= 0x10, Rejected::Crc),
        ("magic", |p| p[0] = b'X', Rejected::Magic),
        ("erased", |p| p.fill(0xFF), Rejected::Empty),
    ];
    for (what, corrupt, why) in bad {
        let mut st = store(5);
        put(&mut st, 0, &set(1), 4, board());
        put(&mut st, 1, &set(2), 5, board());
        corrupt(st.flash().page_mut(1));
        let l = st.load();
        assert_eq!(l.settings, Some(set(1)), "{what}");
        assert_eq!(l.slots[1], Slot::Unusable(why), "{what}");
        // Both bad: the defaults, with both reasons.
        corrupt(st.flash().page_mut(0));
        let l = st.load();
        assert_eq!(l.settings, None, "{what}");
        assert_eq!(l.slots, [Slot::Unusable(why); 2], "{what}");
    }
    // A record of another version, another board, or settings that do not
    // build: CRC-valid, not used, reported with its sequence number.
    let mut st = store(6);
    put(&mut st, 0, &set(1), 4, board());
    let mut invalid = set(2);
    invalid.speed.k_omega = 10.0; // must be < 0
    put(&mut st, 1, &invalid, 5, board());
    let l = st.load();
    assert_eq!(l.settings, Some(set(1)));
    match l.slots[1] {
        Slot::Checked {
            seq: 5,
            why: Rejected::Invalid(e),
        } => assert_eq!(std::format!("{}", e.path), "speed.k_omega"),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        l.newest_rejected().map(|(i, r)| (i, r.name())),
        Some((1, "invalid-settings"))
    );
    put(&mut st, 1, &set(2), 5, board() ^ 1);
    assert_eq!(
        st.load().slots[1],
        Slot::Checked {
            seq: 5,
            why: Rejected::Board
        }
    );
    // Another version: rewrite the version field and the CRC.
    put(&mut st, 1, &set(2), 5, board());
    let page = st.flash().page_mut(1);
    page[4..6].copy_from_slice(&(format::VERSION + 1).to_le_bytes());
    let n = usize::from(u16::from_le_bytes([page[6], page[7]]));
    let at = format::HEADER + format::padded(n);
    let crc = format::crc32(&page[..at]);
    page[at..at + 4].copy_from_slice(&crc.to_le_bytes());
    page[at + 4..at + 8].copy_from_slice(&(!crc).to_le_bytes());
    let l = st.load();
    assert_eq!(l.settings, Some(set(1)));
    assert_eq!(
        l.slots[1],
        Slot::Checked {
            seq: 5,
            why: Rejected::Version(format::VERSION + 1)
        }
    );
    // The next save keeps the slot in use and numbers past every record.
    let s = st.save(&set(3)).unwrap();
    assert_eq!((s.slot, s.seq), (1, 6));
    assert_eq!(st.load().settings, Some(set(3)));
}

/// Records of the previous format (version 3, postcard's encoding) in both
/// slots, as an image before the fixed-layout codec left them: refused as
/// `version:3`, the built-in defaults used, and the boot line a warning.
#[test]
fn records_of_the_previous_format_are_refused_and_the_defaults_used() {
    let mut st = store(5);
    for (i, seq) in [(0, 4), (1, 5)] {
        put(&mut st, i, &set(i as u32), seq, board());
        let page = st.flash().page_mut(i);
        page[4..6].copy_from_slice(&3u16.to_le_bytes());
        let n = usize::from(u16::from_le_bytes([page[6], page[7]]));
        let at = format::HEADER + format::padded(n);
        let crc = format::crc32(&page[..at]);
        page[at..at + 4].copy_from_slice(&crc.to_le_bytes());
        page[at + 4..at + 8].copy_from_slice(&(!crc).to_le_bytes());
    }
    let l = st.load();
    assert_eq!(l.settings, None);
    let mut out = crate::protocol::OutLine::new();
    assert!(boot_report(&mut out, &l, Pages::Usable), "a warning");
    assert_eq!(
        out.as_str(),
        "warn store defaults: no valid slot (slot0=version:3 slot1=version:3)"
    );
}

#[test]
fn nothing_is_written_while_the_inverter_is_on_or_on_a_single_bank_chip() {
    let mut st = store(7);
    st.save(&set(1)).unwrap();
    st.flash().power_on();
    st.flash().inverter = true;
    assert_eq!(st.save(&set(2)), Err(SaveError::InverterOn));
    assert_eq!(st.flash().ops(), 0);
    assert_eq!(st.load().settings, Some(set(1)));
    // The inverter turning on in the middle of a save stops it before the
    // next operation; the previous set stays.
    for k in 1..=10 {
        let mut st = store(8);
        st.save(&set(1)).unwrap();
        st.flash().power_on();
        st.flash().inverter_on_at = Some(k);
        assert_eq!(st.save(&set(2)), Err(SaveError::InverterOn), "{k}");
        assert_eq!(st.flash().ops(), k - 1);
        assert_eq!(st.load().settings, Some(set(1)));
    }
    // Without the store's pages (single-bank, or a part with less flash
    // than the store's top address) nothing is read or written.
    assert_eq!(Pages::of(512, true), Pages::Usable);
    assert_eq!(Pages::of(512, false), Pages::SingleBank);
    assert_eq!(Pages::of(256, true), Pages::TooSmall(256));
    assert_eq!(Pages::of(128, false), Pages::TooSmall(128));
    for pages in [Pages::SingleBank, Pages::TooSmall(128)] {
        let mut st = Store::new(ModelFlash::new(9), board(), pages);
        assert_eq!(st.save(&set(1)), Err(SaveError::SingleBank));
        assert_eq!(st.flash().ops(), 0);
        let l = st.load();
        assert_eq!(l.settings, None);
        assert_eq!(l.slots, [Slot::Unusable(Rejected::Read); 2]);
        assert_eq!(st.flash().reads(), 0, "{pages:?}: no read");
    }
    // Settings that do not build are never saved.
    let mut st = store(10);
    let mut bad = set(1);
    bad.observer.bandwidth = f32::NAN;
    assert_eq!(st.save(&bad), Err(SaveError::Invalid));
    assert_eq!(st.flash().ops(), 0);
}

/// One save cut by a power failure during operation `k` (or not, if `k`
/// is beyond its operations), then a reboot: the loaded set is exactly
/// `old` or `new`, and `new` only if the save reached its commit.
fn cut_and_boot(
    st: &mut Store<ModelFlash>,
    old: Option<&DriveSettings>,
    new: &DriveSettings,
    k: u32,
) -> Option<DriveSettings> {
    st.flash().power_on();
    st.flash().cut_during(k);
    let r = st.save(new);
    let cut = st.flash().is_dead();
    st.flash().power_on();
    let loaded = st.load().settings;
    if cut {
        assert!(r.is_err(), "cut during op {k} but the save succeeded");
        assert!(
            loaded.as_ref() == old || loaded.as_ref() == Some(new),
            "cut during op {k}: loaded a set that is neither the old nor the new"
        );
    } else {
        assert!(r.is_ok(), "op {k}: {r:?}");
        assert_eq!(loaded.as_ref(), Some(new));
    }
    loaded
}

#[test]
fn a_power_cut_during_any_operation_of_a_save_leaves_the_old_or_the_new_set() {
    for ecc in [false, true] {
        let mut st = store(11);
        st.flash().ecc_on_damage = ecc;
        // The operations of one whole save: one erase and one program per unit.
        let mut probe = Store::new(st.flash().clone(), board(), Pages::Usable);
        probe.save(&set(0)).unwrap();
        let ops = probe.flash().ops();
        assert!(ops > 10, "{ops}");
        // Several consecutive saves; before each, every cut point.
        let mut current: Option<DriveSettings> = None;
        let mut new_seen = 0;
        for i in 0..6 {
            let new = set(i);
            for k in 1..=ops + 1 {
                let mut trial = Store::new(st.flash().clone(), board(), Pages::Usable);
                let got = cut_and_boot(&mut trial, current.as_ref(), &new, k);
                if got == Some(new) {
                    new_seen += 1;
                }
                // After the cut the store still saves and loads.
                let after = set(100 + i);
                trial.save(&after).unwrap();
                assert_eq!(trial.load().settings, Some(after), "save {i}, cut {k}");
            }
            st.save(&new).unwrap();
            current = Some(new);
        }
        // Only the save that was not cut loads the new set: a cut during the
        // commit unit leaves an arbitrary pattern, which matches the CRC and
        // its complement with a probability of 2^-64.
        assert_eq!(new_seen, 6);
    }
}

mod props {
    use super::*;
    use proptest::prelude::*;

    fn settings() -> impl Strategy<Value = DriveSettings> {
        (-2000.0f32..-10.0, 0.5f32..2.0, 0.5f32..2.0, 50.0f32..1000.0)
            .prop_map(|(k_omega, rs, lm, bw)| {
                let mut s = DEFAULT.drive_settings();
                s.speed.k_omega = k_omega;
                s.motor.r_s *= rs;
                s.motor.l_m *= lm;
                s.observer.bandwidth = bw;
                s
            })
            .prop_filter("builds", |s| s.try_build().is_ok())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A chain of saves, each cut at a random operation (or not cut):
        /// after every reboot the set is the last one loaded or the new one.
        #[test]
        fn chained_cut_saves_never_mix(
            seed in any::<u64>(),
            ecc in any::<bool>(),
            steps in proptest::collection::vec((settings(), 1u32..80), 1..12),
        ) {
            let mut st = Store::new(ModelFlash::new(seed), board(), Pages::Usable);
            st.flash().ecc_on_damage = ecc;
            let mut current = None;
            for (new, k) in &steps {
                current = cut_and_boot(&mut st, current.as_ref(), new, *k);
            }
        }
    }
}

#[test]
fn the_link_guard_matches_the_layout() {
    // store.x (added to the image's link by build.rs) keeps the image in
    // bank 1, below bank 2 and so below the slots.
    let script = include_str!("../../store.x");
    let bank2 = std::format!("{:#010X}", FLASH_BASE + BANK2).replace("0X", "0x");
    assert_eq!(bank2, "0x08040000");
    let guard = std::format!("<= {bank2}");
    assert_eq!(script.matches(&*guard).count(), 2, "{script}");
    assert_eq!(STORE_START, 0x0807_F000);
}
