//! The open-phase detector.
//!
//! Over one electrical revolution of the frame every connected phase reaches
//! the current vector's magnitude; one that stays near zero while the others
//! carry current is disconnected. The phase-sum check cannot see it: the open
//! phase reads zero, and the other two carry opposite currents.

use crate::fault::{FaultKind, PHASE_OPEN_RATIO, Phase, Trip};
use crate::math;

/// The detector's accumulators over one electrical revolution of the current
/// vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct PhaseOpenState {
    /// Peak |i| of each phase (A).
    pub(super) peak: [f32; 3],
    /// Electrical angle the flux frame has turned (rad).
    pub(super) angle: f32,
    /// Periods accumulated.
    pub(super) periods: u32,
}

impl PhaseOpenState {
    /// Accumulates one powered period: the phase magnitudes `abs_i` (A) and
    /// the angle `d_angle` (rad) the frame turned. After a full revolution it
    /// gives the verdict ([`verdict`] with `i_min`, A) and starts over; after
    /// `periods_max` periods without one it starts over without a verdict.
    #[inline(always)]
    pub(super) fn accumulate(
        &mut self,
        abs_i: [f32; 3],
        d_angle: f32,
        periods_max: u32,
        i_min: f32,
    ) -> Result<(), Trip> {
        self.peak = [
            math::max(self.peak[0], abs_i[0]),
            math::max(self.peak[1], abs_i[1]),
            math::max(self.peak[2], abs_i[2]),
        ];
        self.angle += d_angle;
        self.periods += 1;
        if self.angle >= core::f32::consts::TAU {
            if let Some(trip) = verdict(self.peak, i_min) {
                return Err(trip);
            }
            *self = Self::default();
        } else if self.periods > periods_max {
            *self = Self::default();
        }
        Ok(())
    }
}

/// The open phase of one revolution's peaks, if any: the weakest phase below
/// [`PHASE_OPEN_RATIO`] of the strongest, which reached `i_min` (A).
#[cold]
pub(super) fn verdict(peak: [f32; 3], i_min: f32) -> Option<Trip> {
    let top = math::max(math::max(peak[0], peak[1]), peak[2]);
    if !(top >= i_min) {
        return None;
    }
    let (mut k, mut low) = (0, peak[0]);
    for (j, &p) in peak.iter().enumerate().skip(1) {
        if p < low {
            (k, low) = (j, p);
        }
    }
    let limit = PHASE_OPEN_RATIO * top;
    (low < limit).then_some(Trip::new(
        FaultKind::PhaseOpen(Phase::from_index(k)),
        low,
        limit,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0.125 rad per period is exact in binary: the angle after n periods
    /// is n/8, so the revolution completes at period 51 (6.375 ≥ 2π > 6.25).
    const STEP: f32 = 0.125;

    fn feed(po: &mut PhaseOpenState, abs_i: [f32; 3], n: u32) -> Result<u32, (u32, Trip)> {
        for k in 1..=n {
            po.accumulate(abs_i, STEP, 1000, 1.0).map_err(|t| (k, t))?;
        }
        Ok(n)
    }

    #[test]
    fn an_open_phase_trips_once_the_frame_has_turned_a_revolution() {
        let mut po = PhaseOpenState::default();
        // Phase c carries 0.1 A against 5 A peaks in a and b.
        assert_eq!(feed(&mut po, [5.0, 5.0, 0.1], 50), Ok(50));
        assert_eq!(po.periods, 50);
        assert_eq!(po.angle, 6.25);
        assert_eq!(po.peak, [5.0, 5.0, 0.1]);
        let (k, trip) = feed(&mut po, [5.0, 5.0, 0.1], 10).unwrap_err();
        assert_eq!(k, 1, "the 51st period completes the revolution");
        assert_eq!(trip.kind, FaultKind::PhaseOpen(Phase::C));
        assert_eq!(trip.value, 0.1);
        assert_eq!(trip.limit, PHASE_OPEN_RATIO * 5.0);
    }

    #[test]
    fn balanced_phases_pass_and_the_revolution_starts_over() {
        let mut po = PhaseOpenState::default();
        assert_eq!(feed(&mut po, [5.0, 4.0, 4.5], 51), Ok(51));
        assert_eq!(po, PhaseOpenState::default(), "reset after the verdict");
        // The peaks are per revolution: a later open phase is still seen.
        let (k, trip) = feed(&mut po, [3.0, 0.0, 3.0], 60).unwrap_err();
        assert_eq!((k, trip.kind), (51, FaultKind::PhaseOpen(Phase::B)));
        assert_eq!((trip.value, trip.limit), (0.0, PHASE_OPEN_RATIO * 3.0));
    }

    #[test]
    fn no_verdict_below_the_minimum_current_or_when_turning_too_slowly() {
        let mut po = PhaseOpenState::default();
        // 0.9 A < i_min = 1 A: no verdict, even with phase a open.
        assert_eq!(feed(&mut po, [0.0, 0.9, 0.9], 51), Ok(51));
        assert_eq!(po, PhaseOpenState::default());
        // Too slow: 1001 periods of 1 mrad give up without a verdict.
        for _ in 0..1000 {
            po.accumulate([5.0, 5.0, 0.0], 1e-3, 1000, 1.0).unwrap();
        }
        assert_eq!(po.periods, 1000);
        po.accumulate([5.0, 5.0, 0.0], 1e-3, 1000, 1.0).unwrap();
        assert_eq!(po, PhaseOpenState::default());
    }

    #[test]
    fn the_verdict_names_the_weakest_phase_against_the_strongest() {
        let r = PHASE_OPEN_RATIO;
        let t = verdict([4.0, 0.3, 3.0], 1.0).unwrap();
        assert_eq!(
            (t.kind, t.value, t.limit),
            (FaultKind::PhaseOpen(Phase::B), 0.3, r * 4.0)
        );
        let t = verdict([0.2, 6.0, 6.0], 1.0).unwrap();
        assert_eq!(
            (t.kind, t.value, t.limit),
            (FaultKind::PhaseOpen(Phase::A), 0.2, r * 6.0)
        );
        // Exactly at the ratio is not open; just below is.
        assert_eq!(verdict([4.0, 4.0, r * 4.0], 1.0), None);
        assert!(verdict([4.0, 4.0, r * 4.0 * 0.999], 1.0).is_some());
        // Exactly at i_min gives a verdict.
        assert!(verdict([1.0, 1.0, 0.0], 1.0).is_some());
        assert_eq!(verdict([0.999, 0.999, 0.0], 1.0), None);
    }
}
