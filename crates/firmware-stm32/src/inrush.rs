//! The inrush-current limiter (the NTC bypass relay on the MC connector) and
//! the bus check that gates a start.
//!
//! As ST's MCSDK does (`MCLib/Any/Src/inrush_current_limiter.c`): the
//! limiter is *active* (limiting) from reset; once the bus is present it is
//! made *inactive* (bypassed) and, after the relay's settling time, the
//! drive may start; if the bus falls to undervoltage it is activated again.
//! This project adds that "present" means charged and checked: inside the
//! board's allowed range and no longer rising (the bus capacitor charged
//! through the NTC), for [`STABLE_TICKS`] supervisor ticks in a row.
//!
//! Boards without a limiter in use get the same bus check, without a pin.

use crate::profile::BoardProfile;

/// Consecutive ticks in range and settled before the bypass.
pub const STABLE_TICKS: u32 = 5;
/// Largest change between two ticks of a settled bus, relative.
pub const SETTLED: f32 = 0.01;

/// Where the limiter is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InrushState {
    /// Limiting (relay open); counting ticks of a settled bus.
    Limiting {
        /// Ticks in range and settled so far.
        stable: u32,
    },
    /// Bypass commanded; the relay settles for this many more ms.
    Settling {
        /// ms left.
        left_ms: u32,
    },
    /// Bypassed and settled: the drive may start.
    Ready,
}

/// The limiter's controller, stepped by the supervisor.
#[derive(Clone, Copy, Debug)]
pub struct Inrush {
    state: InrushState,
    last_u: f32,
    u_lo: f32,
    u_hi: f32,
    u_trip_lo: f32,
    settle_ms: u32,
    active_low: Option<bool>,
}

impl Inrush {
    /// The controller for `profile`, limiting.
    pub fn new(profile: &BoardProfile) -> Self {
        Self {
            state: InrushState::Limiting { stable: 0 },
            last_u: 0.0,
            // Charged: at least the rated minimum, at most the trip.
            u_lo: profile.u_dc_rated[0],
            u_hi: profile.u_dc_max,
            u_trip_lo: profile.u_dc_min,
            settle_ms: profile.inrush.map_or(0, |i| i.settle_ms),
            active_low: profile.inrush.map(|i| i.active_low),
        }
    }

    /// The state.
    pub fn state(&self) -> InrushState {
        self.state
    }

    /// The drive may run.
    pub fn ready(&self) -> bool {
        self.state == InrushState::Ready
    }

    /// The limiter pin's level (true: high), `None` without a limiter.
    /// Limiting is the active level; bypass (settling or ready) the other.
    pub fn pin_high(&self) -> Option<bool> {
        let active_low = self.active_low?;
        let limiting = matches!(self.state, InrushState::Limiting { .. });
        Some(limiting != active_low)
    }

    /// One supervisor tick of `dt_ms` with the latest bus reading (V), or
    /// `None` if there is none.
    pub fn step(&mut self, u_dc: Option<f32>, dt_ms: u32) {
        let Some(u) = u_dc.filter(|u| u.is_finite()) else {
            self.state = InrushState::Limiting { stable: 0 };
            return;
        };
        let settled = (u - self.last_u).abs() <= SETTLED * u.abs();
        let in_range = u >= self.u_lo && u <= self.u_hi;
        self.last_u = u;
        self.state = match self.state {
            InrushState::Limiting { stable } => {
                let stable = if in_range && settled { stable + 1 } else { 0 };
                if stable >= STABLE_TICKS {
                    InrushState::Settling {
                        left_ms: self.settle_ms,
                    }
                } else {
                    InrushState::Limiting { stable }
                }
            }
            // Undervoltage or overvoltage: limit again (a later recharge
            // goes through the limiter).
            _ if u < self.u_trip_lo || u > self.u_hi => InrushState::Limiting { stable: 0 },
            InrushState::Settling { left_ms } if left_ms > dt_ms => InrushState::Settling {
                left_ms: left_ms - dt_ms,
            },
            InrushState::Settling { .. } | InrushState::Ready => InrushState::Ready,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::{STEVAL_IHM023V3, STEVAL_IPM15B};

    #[test]
    fn bypass_only_after_the_bus_is_charged_and_checked() {
        let p = STEVAL_IHM023V3;
        let mut c = Inrush::new(&p);
        // ST's polarity: active (limiting) low.
        assert_eq!(c.pin_high(), Some(false));
        // Charging through the NTC: rising 20 % a tick, never settled.
        let mut u = 20.0;
        for _ in 0..20 {
            c.step(Some(u), 10);
            assert_eq!(c.pin_high(), Some(false), "{u}");
            u *= 1.2;
        }
        // Settled but below the rated 125 V: still limiting.
        for _ in 0..10 {
            c.step(Some(100.0), 10);
        }
        assert_eq!(c.pin_high(), Some(false));
        // Settled at 320 V (the jump from 100 V is not): bypass after
        // STABLE_TICKS, ready 100 ms later.
        c.step(Some(320.0), 10);
        assert_eq!(c.pin_high(), Some(false));
        for k in 1..=STABLE_TICKS {
            c.step(Some(320.0), 10);
            assert_eq!(c.pin_high() == Some(true), k == STABLE_TICKS, "{k}");
        }
        assert!(!c.ready());
        for _ in 0..9 {
            c.step(Some(320.0), 10);
            assert!(!c.ready());
        }
        c.step(Some(320.0), 10);
        assert!(c.ready());
        assert_eq!(c.pin_high(), Some(true));
        // Undervoltage: limiting again.
        c.step(Some(100.0), 10);
        assert_eq!(c.state(), InrushState::Limiting { stable: 0 });
        assert_eq!(c.pin_high(), Some(false));
        // No reading: limiting.
        let mut c = Inrush::new(&p);
        c.step(None, 10);
        assert!(!c.ready());
    }

    #[test]
    fn an_overvoltage_bus_is_never_bypassed() {
        let mut c = Inrush::new(&STEVAL_IHM023V3);
        for _ in 0..50 {
            c.step(Some(380.0), 10);
        }
        assert_eq!(c.pin_high(), Some(false));
        assert!(!c.ready());
    }

    #[test]
    fn a_board_without_a_limiter_still_checks_the_bus() {
        let mut c = Inrush::new(&STEVAL_IPM15B);
        assert_eq!(c.pin_high(), None);
        // The first reading is a jump from nothing: not settled.
        for _ in 0..=STABLE_TICKS {
            c.step(Some(390.0), 10);
        }
        assert!(!c.ready());
        // No relay to settle: ready at the next tick.
        c.step(Some(390.0), 10);
        assert!(c.ready());
    }
}
