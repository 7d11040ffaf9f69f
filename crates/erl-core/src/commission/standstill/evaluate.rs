//! The standstill run's evaluation, outside the interrupt
//! ([`Output::Done`](super::Output::Done)): R_s and the inverter's error
//! from the levels' line, the magnetizing curve and the chords' R_R from the
//! transients, and L_σ from the two injections (the module documentation of
//! `standstill`).

use super::super::curve::Curve;
use super::super::fit::{LineFit, LockIn, divide};
use super::super::levels::level_voltage;
use super::super::{IdError, Reason, Stage};
use super::{LEVELS_MAX, Standstill, StandstillResult};
use crate::math;

impl Standstill {
    /// The results from the levels and the injection of a finished run
    /// (outside the interrupt: see [`Output::Done`]).
    pub fn result(&self) -> Result<StandstillResult, IdError> {
        let n = self.p.s.levels as usize;
        let t = f64::from(self.p.s.t_s);
        // R_s and the inverter's error: the line through the levels above
        // the first (whose current may sit in the inverter's transition).
        let mut line = LineFit::default();
        for l in &self.levels[1..n] {
            line.add(l.i, l.v);
        }
        let fit = line
            .line()
            .ok_or(IdError::new(Stage::DcLevels, Reason::Implausible, 0.0))?;
        let r_s = fit.b;
        // The injections' impedances: L_σ at −I_max/2 and at −I_max.
        let (first_i, first_u, first_bias) =
            self.hf_first
                .ok_or(IdError::new(Stage::Inductance, Reason::NoCurrent, 0.0))?;
        let (r_hf, l_raw) = self.injection(first_u, first_i)?;
        let (_, l_raw_top) = self.injection(self.hf_u, self.hf_i)?;
        let omega_h = f64::from(self.p.hf_omega_t) / t;
        // Each injection's L_σ with the rotor branch removed, the rotor
        // branch being jωL_inc ‖ R_R of the curve at its bias.
        let branch = |c: &Curve, bias: f32| {
            let l_inc = c.l_inc_at(f64::from(math::abs(bias)));
            let rr = c.r_r;
            (
                l_inc,
                l_inc * rr * rr / (rr * rr + omega_h * omega_h * l_inc * l_inc),
            )
        };
        // The curve depends on L_σ and the leakages, and their correction
        // on the curve: three passes settle all to far below the
        // measurement's accuracy.
        let mut l_sigma = l_raw;
        let mut leak = (0.5 * l_raw, 0.5 * l_raw);
        let mut curve = Curve::default();
        for _ in 0..3 {
            curve = self.curve(r_s, l_sigma, leak, t)?;
            let (l_inc, corr) = branch(&curve, first_bias);
            let (l_inc_top, corr_top) = branch(&curve, self.hf_bias);
            l_sigma = l_raw - corr;
            leak = super::super::curve::leakages(l_sigma, l_inc, l_raw_top - corr_top, l_inc_top);
        }
        // The stator leakage from the probe at the first level, below the
        // knee, when the split matters: there the T model's L_m‖L_lr is
        // within a few tenths of a per cent of the one at the rated point's
        // secant, whatever the split, so the rated L_σ
        // (`super::super::referred`) carries the split only through that
        // small difference. The −I_max/2 injection, deep in saturation on a
        // large machine, leaves L_m‖L_lr far below the rated one: referred
        // from there with a split a third off, L_σ was 6.5 % short on a
        // 1.6 MW machine. Where the two biases' L_m‖L_lr differ by under
        // 1 % of L_σ (a machine that saturates little at I_max/2), the
        // injection's longer, larger measurement is kept (the probe's is
        // within 0.5 % on the linear machines).
        let l_ls = {
            let (l_inc_p, corr_p) = branch(&curve, self.levels[0].i.abs() as f32);
            let l_sigma_probe = f64::from(self.l_probe) - corr_p;
            let par_p = super::super::curve::transient_inductance(0.0, leak.1, l_inc_p);
            let l_ls = l_sigma_probe - par_p;
            // The injection's L_m‖L_lr is L_σ − L_ls of its split. A probe
            // far from the injection's L_σ (noise, or no probe) is not used
            // either.
            let split_matters = (par_p - (l_sigma - leak.0)).abs() > 0.01 * l_sigma;
            if split_matters && l_ls > 0.0 && (l_sigma_probe - l_sigma).abs() < 0.3 * l_sigma {
                l_ls
            } else {
                leak.0
            }
        };
        let mut out = StandstillResult {
            r_s: r_s as f32,
            inverter_error: fit.a as f32,
            r_s_residual: fit.residual as f32,
            l_sigma: l_sigma as f32,
            r_hf: r_hf as f32,
            r_r: curve.r_r as f32,
            r_rotor: curve.r_rotor as f32,
            l_ls: l_ls as f32,
            l_lr: leak.1 as f32,
            r_r_spread: curve.spread as f32,
            curve_i: [0.0; LEVELS_MAX],
            curve_psi: [0.0; LEVELS_MAX],
            chord_r_r: [0.0; LEVELS_MAX],
            points: n,
            tau_1: self.tau_1 * self.p.s.t_s,
        };
        for k in 0..n {
            out.curve_i[k] = curve.i[k] as f32;
            out.curve_psi[k] = curve.psi[k] as f32;
            out.chord_r_r[k] = curve.chord_r_r[k] as f32;
        }
        Ok(out)
    }

    /// An injection's (R, L) from its voltage and current sums:
    /// Z·e^(−jωT/2) = R·cos(ωT/2) + j(2L/T)·sin(ωT/2).
    pub(super) fn injection(&self, u: LockIn, i: LockIn) -> Result<(f64, f64), IdError> {
        let z = divide(u.phasor(), i.phasor()).ok_or(IdError::new(
            Stage::Inductance,
            Reason::NoCurrent,
            0.0,
        ))?;
        let t = f64::from(self.p.s.t_s);
        let half = 0.5 * f64::from(self.p.hf_omega_t);
        let (sh, ch) = math::sin_cos(half as f32);
        let (sh, ch) = (f64::from(sh), f64::from(ch));
        let zr = (z.0 * ch + z.1 * sh, z.1 * ch - z.0 * sh);
        Ok((zr.0 / ch, zr.1 * t / (2.0 * sh)))
    }

    /// The magnetizing curve and the chords' R_R for given R_s and L_σ.
    fn curve(&self, r_s: f64, l_sigma: f64, leak: (f64, f64), t: f64) -> Result<Curve, IdError> {
        let n = self.p.s.levels as usize;
        let bad = |v: f64| IdError::new(Stage::DcLevels, Reason::Implausible, v as f32);
        let mut c = Curve::default();
        // The inverter's error depends on the current (the dead time's share
        // falls where the ripple crosses zero): between two levels it is
        // taken linear in the current, from the last level's steady residual
        // to this level's. From zero current that is not known (the error
        // rises steeply near zero, where the first level's current settles),
        // so the curve is not summed from zero: its anchor is the reversal
        // from +I_max to −I_max, whose flux change is −2·ψ_s(I_max) (the curve
        // is odd), and whose current crosses the transition within a few
        // periods.
        let mut d_psi = [0.0f64; LEVELS_MAX];
        let (mut i_prev, mut g_prev) = (0.0, 0.0);
        for (k, l) in self.levels[..=n].iter().enumerate() {
            let s = &l.sums;
            let g = l.v - r_s * l.i;
            let d_i = l.i - i_prev;
            if !(d_i.abs() > 0.0) {
                return Err(bad(d_i));
            }
            let slope = (g - g_prev) / d_i;
            let half_n2 = 0.5 * s.n * s.n;
            // ∫(v − R_s·i − g(i)) dt and ∫t·(…) dt over the level.
            let mut d_psi_s =
                t * ((s.sv - r_s * s.si) - s.n * g_prev - slope * (s.si - s.n * i_prev));
            if k == n {
                // The reversal (levels::ReversalSums): against the levels'
                // steady voltage at the same current, with the first
                // level's residual inside the band the crossing passes.
                let up = &self.levels[..n];
                let g1 = up[0].v - r_s * up[0].i;
                let delta = l.v + level_voltage(up, -l.i).ok_or(bad(l.i))?;
                d_psi_s = t * self.rev.flux(r_s, g1, delta);
            }
            let a_psi = t
                * t
                * ((s.skv - r_s * s.ski) - g_prev * half_n2 - slope * (s.ski - i_prev * half_n2));
            let a_i = t * (s.n * l.i - s.si);
            d_psi[k] = d_psi_s;
            if k < n {
                let d_psi_m = d_psi_s - l_sigma * d_i;
                if !(d_psi_m > 0.0) {
                    return Err(bad(d_psi_m));
                }
                c.tau[k] = (a_psi - l_sigma * a_i) / d_psi_m - a_i / d_i;
                c.i[k] = l.i;
            }
            i_prev = l.i;
            g_prev = g;
        }
        // The anchor: ψ_s at the top level from the reversal, the magnitude
        // of the reversed level moved onto the top level's current along the
        // top chord.
        let (top, rev) = (&self.levels[n - 1], &self.levels[n]);
        let l_top = (d_psi[n - 1] / (top.i - self.levels[n - 2].i)).max(0.0);
        let psi_top = -0.5 * (d_psi[n] + l_top * (-rev.i - top.i));
        if !(psi_top > 0.0) {
            return Err(bad(psi_top));
        }
        // Back down the levels.
        let mut psi_s = psi_top;
        for k in (0..n).rev() {
            c.psi[k] = psi_s - l_sigma * c.i[k];
            psi_s -= d_psi[k];
        }
        c.n = n;
        // R_R from the chords above the first, each against the T model's
        // lag on the curve (commission::curve).
        c.rotor_resistance(l_sigma - leak.0, leak.1)
            .ok_or(bad(0.0))?;
        Ok(c)
    }
}
