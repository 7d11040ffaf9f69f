//! Phase selection for three low-side shunts: in each PWM period, sample
//! the two phases whose low-side switches conduct longest around the
//! sampling instant and reconstruct the third from Kirchhoff's current law,
//! i_x = −i_y − i_z.
//!
//! # Design
//! With centre-aligned PWM sampled at the counter peak, phase k's low side
//! conducts (1 − d_k)·T centred on the sample. A shunt reading is valid
//! when that window is at least `min_window` (a fraction of the period: the
//! board's dead time, ringing and amplifier settling, before and after the
//! sample, e.g. 2·(t_dead + T_noise + T_rise)/T). The phase with the largest
//! duty has the narrowest window: it is the one reconstructed, so that high
//! modulation keeps two valid readings everywhere on the inscribed circle
//! and on most of the hexagon. Where even the second-narrowest window is
//! too short (near the hexagon vertices with two legs at full duty) the
//! selection says so (`valid == false`): the caller holds its previous
//! sample or limits the duty there.
//!
//! With min–max zero-sequence SVM ([`crate::svm`]) the largest duty is the
//! phase with the largest reference voltage, which the voltage sector
//! fixes: sectors 1 and 6 (−60°…60°) phase a, 2 and 3 phase b, 4 and 5
//! phase c ([`select_by_sector`]).
//!
//! Pure functions, allocation-free, no division.

use crate::transforms::AlphaBeta;

/// The phases to read and the one to reconstruct (indices 0 = a, 1 = b,
/// 2 = c).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseSelection {
    /// The two phases whose shunt readings are used.
    pub sampled: [usize; 2],
    /// The phase computed as the negative sum of the other two.
    pub reconstructed: usize,
    /// Both sampled phases have at least the minimum low-side window.
    pub valid: bool,
}

/// Chooses the two phases with the widest low-side windows (the smallest
/// duties) for the duties `d` (fractions of the period the high side is on)
/// and the minimum low-side window `min_window` (a fraction of the period).
/// Ties keep the lower index among the sampled phases.
pub fn select_phases(d: [f32; 3], min_window: f32) -> PhaseSelection {
    // The reconstructed phase: the largest duty (the narrowest window); on a
    // tie, the higher index, so that a and b are read when all are equal.
    let mut x = 2;
    if d[1] > d[x] {
        x = 1;
    }
    if d[0] > d[x] {
        x = 0;
    }
    let sampled = match x {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    };
    let valid = sampled.iter().all(|&k| 1.0 - d[k] >= min_window);
    PhaseSelection {
        sampled,
        reconstructed: x,
        valid,
    }
}

/// The voltage sector (1..=6, 60° each from the α axis) of `v`.
pub fn sector(v: AlphaBeta) -> u8 {
    // Boundaries at 0°, 60°, 120°: sign of β, and of β ∓ √3·α.
    const SQRT_3: f32 = 1.732_050_8;
    let a = v.beta >= 0.0;
    let b = v.beta - SQRT_3 * v.alpha >= 0.0;
    let c = v.beta + SQRT_3 * v.alpha >= 0.0;
    match (a, b, c) {
        (true, false, true) => 1,
        (true, true, true) => 2,
        (true, true, false) => 3,
        (false, true, false) => 4,
        (false, false, false) => 5,
        _ => 6,
    }
}

/// The selection for a voltage sector (1..=6) under min–max SVM, without
/// the window check (`valid` is true): the phase with the largest reference
/// voltage is reconstructed.
pub fn select_by_sector(sector: u8) -> PhaseSelection {
    let (sampled, reconstructed) = match sector {
        2 | 3 => ([0, 2], 1),
        4 | 5 => ([0, 1], 2),
        _ => ([1, 2], 0),
    };
    PhaseSelection {
        sampled,
        reconstructed,
        valid: true,
    }
}

/// The phase currents from the readings `i` (A) under `sel`: the two sampled
/// readings as they are, the third −(sum of the two); its own reading is
/// ignored.
pub fn reconstruct(i: [f32; 3], sel: PhaseSelection) -> [f32; 3] {
    let [y, z] = sel.sampled;
    let mut out = i;
    out[sel.reconstructed] = -(i[y] + i[z]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::svm::SvmSettings;
    use std::vec::Vec;

    /// 5 % of the period: the STEVAL-IHM023V3's 2·(1 + 2 + 2) µs at 5 kHz.
    const W: f32 = 0.05;

    #[test]
    fn the_largest_duty_is_reconstructed() {
        let s = select_phases([0.9, 0.3, 0.1], W);
        assert_eq!((s.sampled, s.reconstructed, s.valid), ([1, 2], 0, true));
        let s = select_phases([0.2, 0.97, 0.5], W);
        assert_eq!((s.sampled, s.reconstructed, s.valid), ([0, 2], 1, true));
        let s = select_phases([0.5, 0.5, 0.5], W);
        assert_eq!((s.sampled, s.reconstructed), ([0, 1], 2));
        // Two legs above 1 − W: no valid pair.
        let s = select_phases([0.99, 0.97, 0.0], W);
        assert!(!s.valid);
        // Exactly the minimum window is valid.
        assert!(select_phases([1.0, 0.95, 0.0], W).valid);
    }

    #[test]
    fn reconstruction_satisfies_kirchhoff() {
        let i = [3.0, -1.25, 99.0];
        let r = reconstruct(i, select_phases([0.1, 0.2, 0.99], W));
        assert_eq!(r, [3.0, -1.25, -1.75]);
        assert_eq!(r.iter().sum::<f32>(), 0.0);
    }

    /// Duties from the shipped modulator with the full duty range.
    fn duties(v: AlphaBeta, u_dc: f32) -> ([f32; 3], bool) {
        let svm = SvmSettings {
            duty_min: 0.0,
            duty_max: 1.0,
        }
        .try_build()
        .unwrap();
        let o = svm.modulate(v, u_dc);
        (o.duties, o.saturated)
    }

    fn ring(i: [f32; 3], d: [f32; 3]) -> [f32; 3] {
        // A reading inside the ringing after a switching edge (its low-side
        // window below W) is off by 4 A.
        let mut m = i;
        for k in 0..3 {
            if 1.0 - d[k] < W {
                m[k] += 4.0;
            }
        }
        m
    }

    #[test]
    fn on_the_inscribed_circle_two_readings_are_always_valid_and_ringing_is_avoided() {
        let u_dc = 400.0;
        let r = u_dc / 1.732_050_8 * 0.9999;
        let mut worst_naive = 0.0f32;
        for k in 0..720 {
            let th = k as f32 * core::f32::consts::TAU / 720.0;
            let v = AlphaBeta::new(r * libm::cosf(th), r * libm::sinf(th));
            let (d, sat) = duties(v, u_dc);
            assert!(!sat);
            let sel = select_phases(d, W);
            assert!(sel.valid, "{th} {d:?}");
            // The sector's rule agrees with the duties' rule.
            let by = select_by_sector(sector(v));
            let (mx, _) = d.iter().enumerate().fold(
                (0, -1.0),
                |(i, m), (j, &x)| if x > m { (j, x) } else { (i, m) },
            );
            if d[mx] - d[by.reconstructed] > 1e-4 {
                panic!("sector {} at {th}: {d:?}", sector(v));
            }
            // Balanced currents lagging the voltage by 30°.
            let p = th - 0.52;
            let i = [
                10.0 * libm::cosf(p),
                10.0 * libm::cosf(p - 2.094_395),
                10.0 * libm::cosf(p + 2.094_395),
            ];
            let read = ring(i, d);
            let rec = reconstruct(read, sel);
            for q in 0..3 {
                assert!((rec[q] - i[q]).abs() < 1e-4, "{th}: {rec:?} {i:?}");
            }
            // Reading a and b always (two-phase sensing) picks the ringing
            // whenever a or b has the largest duty near full.
            let naive = reconstruct(read, select_by_sector(4));
            let e = (0..3).map(|q| (naive[q] - i[q]).abs()).fold(0.0, f32::max);
            worst_naive = worst_naive.max(e);
        }
        assert!(worst_naive >= 4.0, "{worst_naive}");
    }

    #[test]
    fn on_the_hexagon_edge_valid_except_near_the_two_high_vertices() {
        // The edge from vertex 100 (0°, |v| = 2/3 u_dc) to vertex 110 (60°):
        // the largest duty stays 1, the smallest 0, the middle one runs
        // from 0 to 1.
        let u_dc = 300.0;
        let v100 = AlphaBeta::new(2.0 / 3.0 * u_dc, 0.0);
        let v110 = AlphaBeta::new(u_dc / 3.0, u_dc / 1.732_050_8);
        let mut flags = Vec::new();
        for k in 0..=100 {
            let s = k as f32 / 100.0;
            let v = AlphaBeta::new(
                v100.alpha + s * (v110.alpha - v100.alpha),
                v100.beta + s * (v110.beta - v100.beta),
            );
            let (d, _) = duties(v, u_dc);
            let sel = select_phases(d, W);
            // Valid exactly while the middle duty leaves the minimum window.
            let mut sorted = d;
            sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
            assert_eq!(sel.valid, 1.0 - sorted[1] >= W, "{s}: {d:?}");
            // Phase a has the largest duty (tied with b at the 110 vertex).
            assert_eq!(d[sel.reconstructed], sorted[2], "{s}: {d:?}");
            assert_eq!(d[0], sorted[2], "{s}: {d:?}");
            flags.push(sel.valid);
        }
        // Valid from the 100 vertex up to about 95 % of the edge.
        assert!(flags[..94].iter().all(|&f| f));
        assert!(!flags[100]);
    }

    #[test]
    fn sectors_are_sixty_degrees_from_alpha() {
        for (deg, want) in [
            (10.0, 1),
            (70.0, 2),
            (130.0, 3),
            (190.0, 4),
            (250.0, 5),
            (310.0, 6),
        ] {
            let th = f32::to_radians(deg);
            assert_eq!(
                sector(AlphaBeta::new(libm::cosf(th), libm::sinf(th))),
                want,
                "{deg}"
            );
        }
    }
}
