//! The encoder stage: the increment since the last step across the
//! counter's wrap, the impossible-jump check, the unwrapped position and the
//! rotor's electrical angle as a count modulo the counts per revolution.

use super::config::DriveConfig;
use super::state::DriveState;
use crate::fault::{FaultKind, Trip};

/// What the encoder gave this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Shaft {
    /// Counts since the last step.
    pub(super) d_count: i32,
    /// The same in radians (mechanical).
    pub(super) d_theta: f32,
    /// Position since power-up (rad, mechanical, unwrapped).
    pub(super) theta: f32,
}

/// The increment from `last` to `count` of a free-running counter that
/// wraps at 2³²: the shortest signed distance.
#[inline(always)]
pub(super) fn increment(last: u32, count: u32) -> i32 {
    count.wrapping_sub(last) as i32
}

/// |d| > max, as one unsigned comparison (`max` ≥ 0).
#[inline(always)]
pub(super) fn is_jump(d: i32, max: i32) -> bool {
    (d.wrapping_add(max) as u32) > 2 * max as u32
}

/// The electrical count `e` (in [0, cpr)) advanced by n_p·d, wrapped into
/// [0, cpr) once: needs |n_p·d| < cpr, which the build checks.
#[inline(always)]
pub(super) fn electrical(e: i32, n_p: i32, d: i32, cpr: i32) -> i32 {
    let e = e + n_p * d;
    if e >= cpr {
        e - cpr
    } else if e < 0 {
        e + cpr
    } else {
        e
    }
}

/// The angle (rad) of `pos` counts. i64 → f32 is a library call on the
/// Cortex-M (≈40 instructions); within ±2³¹ counts (214 000 revolutions at
/// 10 000 counts) the count converts from i32 in one instruction, to the same
/// value.
#[inline(always)]
pub(super) fn angle(pos: i64, rad_per_count: f32) -> f32 {
    let counts = if pos as i32 as i64 == pos {
        pos as i32 as f32
    } else {
        pos as f32
    };
    counts * rad_per_count
}

/// Stage 3: reads the counter, refuses an impossible jump, advances the
/// position and the electrical angle, and moves the flux angle with it.
#[inline(always)]
pub(super) fn read(cfg: &DriveConfig, st: &mut DriveState, count: u32) -> Result<Shaft, Trip> {
    let d_count = if st.primed {
        increment(st.last_count, count)
    } else {
        0
    };
    st.last_count = count;
    st.primed = true;
    if is_jump(d_count, cfg.max_counts_per_step) {
        return Err(Trip::new(
            FaultKind::EncoderJump,
            d_count as f32,
            cfg.max_counts_per_step as f32,
        ));
    }
    st.pos_counts = st.pos_counts.wrapping_add(d_count as i64);
    let theta = angle(st.pos_counts, cfg.rad_per_count);
    st.elec_count = electrical(st.elec_count, cfg.n_p, d_count, cfg.cpr);
    cfg.flux
        .update_angle(&mut st.flux, st.elec_count as f32 * cfg.rad_per_count);
    Ok(Shaft {
        d_count,
        d_theta: d_count as f32 * cfg.rad_per_count,
        theta,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::DriveSettings;

    #[test]
    fn increments_cross_the_counter_wrap() {
        assert_eq!(increment(u32::MAX - 2, 3), 6);
        assert_eq!(increment(3, u32::MAX - 2), -6);
        assert_eq!(increment(u32::MAX, 0), 1);
        assert_eq!(increment(0, u32::MAX), -1);
        assert_eq!(increment(1000, 1127), 127);
    }

    #[test]
    fn a_jump_is_beyond_the_limit_in_either_direction() {
        for (d, jump) in [
            (0, false),
            (10, false),
            (-10, false),
            (11, true),
            (-11, true),
            (i32::MAX, true),
            (i32::MIN, true),
        ] {
            assert_eq!(is_jump(d, 10), jump, "d = {d}");
        }
    }

    #[test]
    fn the_electrical_count_stays_modulo_the_counts_per_revolution() {
        // 10 000 counts, 2 pole pairs.
        assert_eq!(electrical(9990, 2, 10, 10_000), 10);
        assert_eq!(electrical(5, 2, -10, 10_000), 9985);
        assert_eq!(electrical(9999, 2, 0, 10_000), 9999);
        assert_eq!(electrical(4999, 2, 1, 10_000), 5001);
        assert_eq!(electrical(5000, 2, 2500, 10_000), 0);
        // A mechanical revolution in steps of 16 counts is n_p electrical
        // revolutions: back to the start.
        let mut e = 1234;
        for _ in 0..(10_000 / 16) {
            e = electrical(e, 2, 16, 10_000);
            assert!((0..10_000).contains(&e));
        }
        assert_eq!(e, 1234);
    }

    #[test]
    fn the_angle_converts_beyond_the_i32_range() {
        let rpc = core::f32::consts::TAU / 10_000.0;
        assert_eq!(angle(10_000, rpc), 10_000.0 * rpc);
        assert_eq!(angle(-2, rpc), -2.0 * rpc);
        let big = i32::MAX as i64 + 1;
        assert_eq!(angle(big, rpc), 2_147_483_648.0 * rpc);
        assert_eq!(angle(-big, rpc), -2_147_483_648.0 * rpc);
    }

    #[test]
    fn the_stage_counts_across_the_wrap_and_refuses_an_impossible_jump() {
        let cfg = DriveSettings::paper(2e-4).try_build().unwrap();
        // 2·200 rad/s·200 µs at 10 000 counts/rev: 127 counts per step.
        assert_eq!(cfg.max_counts_per_step, 127);
        let mut st = DriveState::new(0.05);
        // The first count only primes the reference.
        let first = read(&cfg, &mut st, u32::MAX - 99).unwrap();
        assert_eq!((first.d_count, st.pos_counts, st.elec_count), (0, 0, 0));
        // +120 counts across the wrap.
        let s = read(&cfg, &mut st, 20).unwrap();
        assert_eq!(s.d_count, 120);
        assert_eq!(s.d_theta, 120.0 * cfg.rad_per_count);
        assert_eq!(st.pos_counts, 120);
        assert_eq!(st.elec_count, 240);
        // −125 counts back across it: the electrical count wraps below 0.
        let s = read(&cfg, &mut st, u32::MAX - 104).unwrap();
        assert_eq!((s.d_count, st.pos_counts, st.elec_count), (-125, -5, 9990));
        assert_eq!(s.theta, -5.0 * cfg.rad_per_count);
        // 128 counts in one step is beyond twice the overspeed limit.
        let t = read(&cfg, &mut st, (u32::MAX - 104).wrapping_add(128)).unwrap_err();
        assert_eq!(
            (t.kind, t.value, t.limit),
            (FaultKind::EncoderJump, 128.0, 127.0)
        );
        assert_eq!((st.pos_counts, st.elec_count), (-5, 9990), "not counted");
    }
}
