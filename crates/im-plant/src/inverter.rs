//! The two-level voltage-source inverter: averaged and switching-level.
//!
//! # Timing
//! One PWM period starts at the carrier peak t₀ (where the drive samples the
//! currents) and ends at the next peak t₀ + T_s. Center-aligned PWM compares
//! a triangle carrier with each leg's duty d; the upper switch is on for
//! d·T_s centred on the carrier valley t₀ + T_s/2:
//!
//! on at t₀ + (1 − d)·T_s/2,   off at t₀ + (1 + d)·T_s/2.
//!
//! The switching-level model computes these instants analytically and
//! integrates the machine exactly over the constant-voltage segments between
//! them (no small fixed step), with RK4 steps no longer than `h_max`.
//!
//! # Dead time and device drops
//! With a dead time t_d both switches of a leg are off after each command
//! edge for t_d; the current then flows through a diode, so the pole follows
//! the current's sign: for i > 0 (out of the leg) the pole turns high t_d
//! late and low on time, for i < 0 high on time and low t_d late. The sign is
//! taken at the command edge. A conducting device drops `v_device` against
//! the current. The averaged model uses the period means of both effects:
//! −sign(i)·(t_d/T_s·u_dc + v_device) on each pole.
//!
//! # Off
//! With all switches off (the safe state) the stator current is taken to
//! decay at once through the diodes and the stator is open
//! ([`Excitation::Open`]); uncontrolled rectification when the back-EMF
//! exceeds the bus is not modelled.

use crate::error::{PlantParamError, check, non_negative};
use crate::plant::{Excitation, Plant};

/// Which inverter model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum InverterModel {
    /// Period-averaged pole voltages d·u_dc.
    Averaged,
    /// Switch states with analytic switching instants.
    Switching,
}

/// Inverter settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct InverterParams {
    /// Model.
    pub model: InverterModel,
    /// Dead time t_d (s).
    pub dead_time: f64,
    /// Forward drop of a conducting switch or diode (V).
    pub v_device: f64,
    /// Longest RK4 step inside a segment (s).
    pub h_max: f64,
}

impl InverterParams {
    /// An ideal switching inverter, one RK4 step per segment up to 200 µs.
    pub const IDEAL_SWITCHING: Self = Self {
        model: InverterModel::Switching,
        dead_time: 0.0,
        v_device: 0.0,
        h_max: 2e-4,
    };

    /// An ideal averaged inverter, RK4 steps of at most 50 µs.
    pub const IDEAL_AVERAGED: Self = Self {
        model: InverterModel::Averaged,
        dead_time: 0.0,
        v_device: 0.0,
        h_max: 5e-5,
    };

    /// Validates the settings.
    pub fn try_build(&self) -> Result<Inverter, PlantParamError> {
        non_negative("inverter.dead_time", self.dead_time)?;
        check(
            "inverter.dead_time",
            self.dead_time,
            self.dead_time < 1e-4,
            "below 100 us",
        )?;
        non_negative("inverter.v_device", self.v_device)?;
        check(
            "inverter.h_max",
            self.h_max,
            self.h_max > 0.0,
            "finite and > 0",
        )?;
        Ok(Inverter { p: *self })
    }
}

/// A validated inverter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inverter {
    p: InverterParams,
}

/// Upper-switch on and off instants of a leg within a period, relative to
/// the period start (s): `(on, off)`, equal when the leg stays low.
#[inline]
pub fn switching_instants(duty: f64, t_s: f64) -> (f64, f64) {
    let d = duty.clamp(0.0, 1.0);
    (0.5 * (1.0 - d) * t_s, 0.5 * (1.0 + d) * t_s)
}

/// One pole transition inside a period.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Edge {
    t: f64,
    leg: usize,
    high: bool,
    /// A command edge whose effect may be delayed by the dead time.
    command: bool,
}

impl Inverter {
    /// The settings.
    pub fn params(&self) -> &InverterParams {
        &self.p
    }

    /// Runs one PWM period of length `t_s` (s) with the upper-switch `duties`
    /// (each clamped to [0, 1]); `None` is the safe state (all switches off).
    pub fn run_period(&self, plant: &mut Plant, duties: Option<[f64; 3]>, t_s: f64) {
        let Some(d) = duties else {
            plant.open_stator();
            plant.integrate(&Excitation::Open, t_s, self.p.h_max);
            return;
        };
        match self.p.model {
            InverterModel::Averaged => self.run_averaged(plant, d, t_s),
            InverterModel::Switching => self.run_switching(plant, d, t_s),
        }
    }

    fn run_averaged(&self, plant: &mut Plant, d: [f64; 3], t_s: f64) {
        let i = plant.phase_currents();
        let u_dc = plant.u_dc();
        let frac = [
            d[0].clamp(0.0, 1.0),
            d[1].clamp(0.0, 1.0),
            d[2].clamp(0.0, 1.0),
        ];
        // The dead time takes t_d from the high time when the current
        // leaves the leg and adds it when it enters, within the period: a
        // pulse narrower than t_d is swallowed, as in the switching model.
        let lost = self.p.dead_time / t_s;
        let mut offset = [0.0; 3];
        for k in 0..3 {
            let dead = if i[k] > 0.0 {
                -lost.min(frac[k])
            } else if i[k] < 0.0 {
                lost.min(1.0 - frac[k])
            } else {
                0.0
            };
            offset[k] = dead * u_dc - sign(i[k]) * self.p.v_device;
        }
        plant.integrate(&Excitation::Legs { frac, offset }, t_s, self.p.h_max);
    }

    fn run_switching(&self, plant: &mut Plant, d: [f64; 3], t_s: f64) {
        // Command edges, at most six, sorted by time.
        let mut edges = [Edge {
            t: 0.0,
            leg: 0,
            high: false,
            command: false,
        }; 12];
        let mut n = 0;
        let mut state = [false; 3];
        for k in 0..3 {
            let (on, off) = switching_instants(d[k], t_s);
            if off <= on {
                continue; // always low
            }
            if on <= 0.0 {
                state[k] = true; // always high over the period
                continue;
            }
            edges[n] = Edge {
                t: on,
                leg: k,
                high: true,
                command: true,
            };
            edges[n + 1] = Edge {
                t: off,
                leg: k,
                high: false,
                command: true,
            };
            n += 2;
        }
        sort_edges(&mut edges[..n]);
        let t_d = self.p.dead_time;
        // The gate command of each leg: a delayed edge takes effect only if
        // the command still asks for it when the dead time has run out. A
        // pulse narrower than the dead time is swallowed, as a timer's
        // dead-time generator does (the switch it delays is never turned
        // on); applied regardless, the late edge set the pole for the rest
        // of the period.
        let mut command = state;
        let mut t = 0.0;
        let mut next = 0;
        while next < n {
            let e = edges[next];
            next += 1;
            self.segment(plant, state, e.t - t);
            t = e.t;
            if !e.command {
                if command[e.leg] == e.high {
                    state[e.leg] = e.high;
                }
                continue;
            }
            command[e.leg] = e.high;
            let i = plant.phase_currents();
            let delayed = t_d > 0.0 && ((e.high && i[e.leg] >= 0.0) || (!e.high && i[e.leg] < 0.0));
            if delayed {
                // The diode holds the pole for the dead time.
                let at = (e.t + t_d).min(t_s);
                let late = Edge {
                    t: at,
                    leg: e.leg,
                    high: e.high,
                    command: false,
                };
                insert_sorted(&mut edges, &mut n, next, late);
            } else {
                state[e.leg] = e.high;
            }
        }
        self.segment(plant, state, t_s - t);
    }

    /// Integrates one segment with constant switch states.
    #[inline]
    fn segment(&self, plant: &mut Plant, state: [bool; 3], dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let frac = [
            state[0] as u8 as f64,
            state[1] as u8 as f64,
            state[2] as u8 as f64,
        ];
        let offset = if self.p.v_device > 0.0 {
            let i = plant.phase_currents();
            [
                -sign(i[0]) * self.p.v_device,
                -sign(i[1]) * self.p.v_device,
                -sign(i[2]) * self.p.v_device,
            ]
        } else {
            [0.0; 3]
        };
        plant.integrate(&Excitation::Legs { frac, offset }, dt, self.p.h_max);
    }
}

#[inline]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Insertion sort of at most 12 edges by time (ties: falling edges first, so
/// that a leg never shows two edges at one instant in the wrong order).
fn sort_edges(e: &mut [Edge]) {
    for i in 1..e.len() {
        let mut j = i;
        while j > 0 && before(&e[j], &e[j - 1]) {
            e.swap(j, j - 1);
            j -= 1;
        }
    }
}

fn before(a: &Edge, b: &Edge) -> bool {
    a.t < b.t || (a.t == b.t && !a.high && b.high)
}

/// Inserts `e` into the sorted tail `edges[from..n]`.
fn insert_sorted(edges: &mut [Edge; 12], n: &mut usize, from: usize, e: Edge) {
    if *n >= edges.len() {
        return;
    }
    let mut j = *n;
    while j > from && before(&e, &edges[j - 1]) {
        edges[j] = edges[j - 1];
        j -= 1;
    }
    edges[j] = e;
    *n += 1;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instants_give_the_duty_exactly() {
        let t_s = 2e-4;
        for k in 0..=1000 {
            let d = k as f64 / 1000.0;
            let (on, off) = switching_instants(d, t_s);
            assert!(((off - on) - d * t_s).abs() <= 1e-18, "d={d}");
            assert!((0.5 * (on + off) - 0.5 * t_s).abs() <= 1e-18, "centred");
        }
    }
}
