//! The motor-space property test at CI size: 40 generated motors (the
//! generator of `host_sim::motorspace`, 100 W–2 MW, 208 V–4.16 kV, 2–8
//! poles, 50/60 Hz), each commissioned from its nameplate on a board scaled
//! to it, and its designed drive checked on the speed steps and the
//! position square wave under 2/3 rated torque (`motorspace::sweep`'s
//! bounds). Every motor must pass; a failure prints its reproducible
//! scenario. `host-sim commission-sweep --count 1000` runs the full sample
//! (docs/commissioning.md, "The motor space").

use host_sim::motorspace::sweep::{self, SweepOptions, Verdict};

#[test]
fn forty_generated_motors_commission_and_meet_the_bounds() {
    let out = std::env::temp_dir().join(format!("host-sim-motor-space-{}", std::process::id()));
    let results = sweep::run(&SweepOptions {
        count: 40,
        seed: 7,
        first: 0,
        out: Some(out.clone()),
        progress: false,
        checks: sweep::Checks::Commission,
    });
    eprintln!("{}", sweep::table(&results));
    assert_eq!(results.len(), 40);
    // The sample spans the range it claims.
    let power =
        |f: fn(f64, f64) -> f64, init| results.iter().map(|r| r.motor.plate.power).fold(init, f);
    assert!(power(f64::min, f64::MAX) < 1e3 && power(f64::max, 0.0) > 1e5);
    assert!(results.iter().any(|r| r.motor.plate.voltage > 2000.0));
    let failed: Vec<String> = results
        .iter()
        .filter(|r| r.verdict != Verdict::Pass)
        .map(|r| {
            format!(
                "motor {}: {:?} (scenario in {})",
                r.index,
                r.verdict,
                out.display()
            )
        })
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
    for r in &results {
        // The commissioning current never above 1.1 × the test current.
        assert!(
            r.i_peak_ratio.0 <= 1.1,
            "motor {}: {:?}",
            r.index,
            r.i_peak_ratio
        );
        // Identification, as regression guards around what this sample
        // measures (worst R_s +0.05 %, L_σ −1.3 %, R_R −4.1 %, L_M +1.4 %,
        // J +6.3 %; docs/commissioning.md, "The motor space"): R_s within
        // 1 %, L_σ within 3 %, R_R within 6 %, L_M within 4 %, J within 8 %.
        for (k, bound) in [0.01, 0.03, 0.06, 0.04, 0.08].into_iter().enumerate() {
            let e = r.errors[k].expect("identified");
            assert!(
                e.abs() <= bound,
                "motor {}: {} {:+.2} %",
                r.index,
                sweep::ERROR_NAMES[k],
                100.0 * e
            );
        }
    }
}

/// Eight-pole rotors whose position moves once ended short: seed 1's 258
/// (62 kW, 690 V) and 713 (11 kW, 575 V), heavy against the torque left over
/// the load. On the paper's linear surface their λ was 2.1–2.2 1/s and a
/// 480° move ended 0.71–0.87° short after 3 s; the braking branch
/// (`PositionSmcSettings::braking`) brings them within 0.05°.
#[test]
fn heavy_eight_pole_rotors_end_their_moves_on_target() {
    for index in [258, 713] {
        let (m, b, tree) = sweep::scenario_of(1, index);
        let r = sweep::check(
            index,
            m,
            b,
            tree,
            &sweep::Bounds::DEFAULT,
            sweep::Checks::Commission,
        );
        assert_eq!(r.verdict, Verdict::Pass, "motor {index}");
        let (over, err) = r.position.expect("position check ran");
        assert!(
            over <= 0.1f64.to_radians(),
            "motor {index}: overshoot {over} rad"
        );
        assert!(
            err <= 0.05f64.to_radians(),
            "motor {index}: final error {err} rad"
        );
    }
}

/// Generated motors that once failed, each for a reason of its own, and
/// pass now: seed 3's 10 (1.34 MW, 3.3 kV, τ_r 2.1 s: its first DC level
/// never settled, the level history weighing a half-filled block) and 13
/// (543 kW: a level stopped on that bias, L_M 34 % low); seed 1's 121
/// (1.8 MW, 690 V, τ_r 2.9 s: levels above the first ended within one
/// rotor time constant, R_R 38 % high, and the encoder stage tripped
/// `PhaseOpen` on the flux model's stale frame speed); seed 3's 91 (922 kW:
/// its rotor hunted on the encoder stage's slow field, the counts read 2 %
/// off).
#[test]
fn motors_that_once_failed_commission_and_meet_the_bounds() {
    for (seed, index) in [(3, 10), (3, 13), (1, 121), (3, 91)] {
        let (m, b, tree) = sweep::scenario_of(seed, index);
        let r = sweep::check(
            index,
            m,
            b,
            tree,
            &sweep::Bounds::DEFAULT,
            sweep::Checks::Commission,
        );
        assert_eq!(r.verdict, Verdict::Pass, "seed {seed} motor {index}");
        assert!(
            r.i_peak_ratio.0 <= 1.1,
            "seed {seed} motor {index}: {:?}",
            r.i_peak_ratio
        );
        // R_R and L_M within 3 % (they were 38 % and 34 % off).
        for k in [2, 3] {
            let e = r.errors[k].expect("identified");
            assert!(
                e.abs() <= 0.03,
                "seed {seed} motor {index}: {} {:+.2} %",
                sweep::ERROR_NAMES[k],
                100.0 * e
            );
        }
    }
}

/// Generated motors whose designed drive once failed a duty of
/// `motorspace::duties` and holds them now, each checked on all of them
/// (the rotor warming at 1/3 and 2/3 rated speed, the cold start, the
/// weakening): seed 1's 80 (15.5 kW, 230 V: its q current loop, at
/// ρ = 1.5 for the dead time, and the speed loop ran a period-2 cycle at
/// 2/3 rated speed, the flux 9.6 % off under the warming), 197 (15 kW:
/// the scenario had dropped the designed MRAS's filtered gate, the estimate
/// held `settling` and the flux 7.7 % off) and 103 (its weakened current
/// peaked at 1.43 × the limit on a plant that let pulses narrower than the
/// dead time through).
#[test]
fn motors_that_once_failed_a_duty_hold_them() {
    for index in [80, 197, 103] {
        let (m, b, tree) = sweep::scenario_of(1, index);
        let r = sweep::check(
            index,
            m,
            b,
            tree,
            &sweep::Bounds::DEFAULT,
            sweep::Checks::All,
        );
        assert_eq!(r.verdict, Verdict::Pass, "motor {index}");
        let d = r.duties.expect("the duties ran");
        for (what, e) in [
            ("warming 1/3", d.warming[0]),
            ("warming 2/3", d.warming[1]),
            ("cold start", d.cold),
        ] {
            let e = e.expect("ran");
            assert!(e <= 3.0, "motor {index}: {what} flux {e:.2} %");
        }
        let (held, i_ratio) = d.weakening.expect("ran");
        assert!(
            held <= 0.01 && i_ratio <= 1.1,
            "motor {index}: {held} {i_ratio}"
        );
    }
}
