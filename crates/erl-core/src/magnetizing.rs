//! The magnetizing curve: the main flux against the magnetizing current,
//! for the flux model (5) and the field weakener where the machine
//! saturates (docs/field-weakening.md).
//!
//! # The form
//! In the inverse-Γ form the drive uses (L_m = L_r = L_M), the rotor flux
//! obeys dψ/dt = R_R·(i_sd − i_M(ψ)) and, at DC, ψ = ψ_M(i_M): the curve
//! commissioning measures at its DC levels. A linear machine has
//! i_M(ψ) = ψ/L_M and (5) as the paper writes it. A saturating one needs
//! less current per weber at low flux: a generated motor's flux at 0.3 of
//! its rated magnetizing current is 1.45 × what the rated secant gives, and
//! a weakened field on the linear model sits that far above its estimate.
//!
//! The curve is kept as its inverse secant Γ(ψ) = i_M/ψ at each point,
//! interpolated linearly in ψ between points and held flat outside them,
//! and i_M(ψ) = ψ·Γ(ψ): exact at the points, no division in the step. The
//! motor's rated point ends it: the measured points below ψ_r*, then
//! (ψ_r*, ψ_r*/L_M), so the drive's rated point lies on the curve, and
//! above ψ_r* the model is the linear one on L_M. The drive runs below
//! rated flux (weakened, or demagnetized) where the curve matters; deep in
//! saturation the rotor's own R_R falls with L_M (R_R = R_r·(L_M/L_r)² of
//! the T model), which a curve alone does not carry. For the same reason
//! the flux model leaves the curve aside while magnetizing
//! ([`FluxModel::advance`](crate::irfoc::FluxModel::advance)).
//!
//! # Cross-saturation
//! Commissioning measures the curve at DC, with no torque current. Under
//! load the T model's main flux also carries a q part: with ψ_rq = 0 the
//! rotor current is i_rq ≈ −k·i_sq (k = L_m/L_r), so the magnetizing
//! current has i_mq = i_sq + i_rq ≈ (1 − k)·i_sq and the main flux the
//! q component L_q·i_sq (in the curve's inverse-Γ scale), L_q = k²·L_lr.
//! The main path saturates on the magnitude |ψ_m| ≈ ψ + (L_q i_sq)²/(2ψ),
//! so the d current that holds the rotor flux ψ is
//!
//! i_sd = ψ·Γ(|ψ_m|) ≈ i_M(ψ) + χ(ψ)·i_sq², χ = ½·L_q²·dΓ/dψ,
//!
//! first order in (L_q i_sq/ψ)², a few hundredths at full current on a
//! typical machine. χ comes from each segment's slope, and at ψ_r* from the
//! slope of the parabola through the points either side of it, each at
//! least 5 % of ψ_r* away (a measured point above rated flux is used only
//! there). The split of the
//! leakage is poorly observable at standstill, so L_q is taken from L_σ:
//! L_σ = L_ls + k·L_lr, and with equal leakages (IEEE Std 112's split for
//! design A and B machines) L_q = k·L_σ/2, k = L_M/(L_M + L_σ/2). A split of
//! 40/60 or 60/40 moves χ by −36 or +44 %, and the flux error it leaves by as much of a
//! small quantity. The flux model relaxes towards i_M + χ·i_sq², and the
//! drive's i_sd* adds χ(ψ̂)·i_sq*² (the present estimate's χ, which is small
//! on a weakened field's less saturated part of the curve). Measured on
//! generated machines at full current (i_sq up to 4.5·i_M), the drive's
//! worst rotor-flux error through the speed steps: a 1.6 MW, 690 V machine
//! −1.20 % without the term, −0.79 % with it; an 880 kW, 4.16 kV one −2.03
//! and −1.90 %.

use crate::error::ParamError;
use crate::math;

/// Most points of a curve: the drive uses those below rated flux, the
/// lowest six of commissioning's DC levels (six by default).
pub const CURVE_POINTS: usize = 6;

/// A measured magnetizing curve: `points` pairs (i_M (A), ψ_M (Wb)), both
/// strictly increasing and positive; `points = 0` is the linear machine
/// (the paper's model). The pairs past `points` are ignored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MagnetizingCurve {
    /// Number of points used, at most [`CURVE_POINTS`].
    pub points: u8,
    /// Magnetizing current of each point (A, peak).
    pub i: [f32; CURVE_POINTS],
    /// Main flux of each point (Wb).
    pub psi: [f32; CURVE_POINTS],
}

impl MagnetizingCurve {
    /// The linear machine.
    pub const LINEAR: Self = Self {
        points: 0,
        i: [0.0; CURVE_POINTS],
        psi: [0.0; CURVE_POINTS],
    };

    /// The curve through the pairs of `i` and `psi` (the first
    /// [`CURVE_POINTS`] of the shorter).
    #[inline(never)]
    pub fn from_points(i: &[f32], psi: &[f32]) -> Self {
        let mut c = Self::LINEAR;
        let n = i.len().min(psi.len()).min(CURVE_POINTS);
        c.i[..n].copy_from_slice(&i[..n]);
        c.psi[..n].copy_from_slice(&psi[..n]);
        c.points = n as u8;
        c
    }

    /// The points in use: (i, ψ).
    pub fn pairs(&self) -> impl Iterator<Item = (f32, f32)> + '_ {
        let n = usize::from(self.points).min(CURVE_POINTS);
        self.i[..n]
            .iter()
            .copied()
            .zip(self.psi[..n].iter().copied())
    }

    /// Validates the curve and builds it for the motor: its points below
    /// `psi_ref` (Wb), then the rated point (ψ_r*, ψ_r*/`l_m`), with the
    /// leakage `l_sigma` (H) for the weakener's stator-flux inverse. `None`
    /// for the linear machine. Refused (`curve`) unless the points are
    /// finite, positive and increasing, at most [`CURVE_POINTS`], and each
    /// secant below ψ_r* within [L_M/2, 4·L_M] (a curve in other units, or
    /// of another motor, is not this one's).
    #[inline(never)]
    pub fn try_build(
        &self,
        l_m: f32,
        psi_ref: f32,
        l_sigma: f32,
    ) -> Result<Option<Curve>, ParamError> {
        let n = usize::from(self.points);
        if n == 0 {
            return Ok(None);
        }
        let mut c = Curve {
            n: 0,
            psi: [0.0; KNOTS],
            gamma: [0.0; KNOTS],
            h: 0.0,
            s_rated: 0.0,
            l_sigma,
        };
        let mut ok = n <= CURVE_POINTS;
        let mut last = (0.0f32, 0.0f32);
        // The points below ψ_r* are a prefix (ψ increases, or the curve is
        // refused): they keep their index.
        let mut below = 0;
        // The slope at ψ_r* from points at least `RATED_SPAN` from it on
        // each side (ψ, Γ): the last below, the first above. A point next
        // to ψ_r* (a rated point that falls on a DC level) would make the
        // slope of a vanishing chord.
        let mut near_below = None;
        let mut above = None;
        for k in 0..n.min(CURVE_POINTS) {
            let (i, psi) = (self.i[k], self.psi[k]);
            let gamma = i / psi;
            // NaN fails every comparison.
            ok &= i > last.0 && psi > last.1 && i < f32::INFINITY && gamma < f32::INFINITY;
            last = (i, psi);
            if psi < psi_ref {
                // Below rated flux the secant is L_M's or larger (a
                // saturating machine's, at most a few times L_M).
                ok &= gamma * l_m > 0.25 && gamma * l_m < 2.0;
                c.psi[k] = psi;
                c.gamma[k] = gamma;
                below = k + 1;
            }
            if psi <= (1.0 - RATED_SPAN) * psi_ref {
                near_below = Some((psi, gamma));
            } else if psi >= (1.0 + RATED_SPAN) * psi_ref && above.is_none() {
                above = Some((psi, gamma));
            }
        }
        if !ok {
            return Err(ParamError::new(
                "curve",
                f32::from(self.points),
                "at most 6 points (A, Wb), finite, positive and increasing; below psi_r_ref secants within [l_m/2, 4 l_m]",
            ));
        }
        let j = below.min(CURVE_POINTS);
        c.psi[j] = psi_ref;
        c.gamma[j] = 1.0 / l_m;
        c.n = (j + 1) as u8;
        // Cross-saturation: χ = ½·L_q²·dΓ/dψ, L_q = k·L_σ/2 with
        // k = L_M/(L_M + L_σ/2) (the module's documentation). dΓ/dψ at
        // ψ_r*: the slope of the parabola through the point below it, the
        // rated point and the point above it (each at least `RATED_SPAN`
        // away); one-sided without one of them.
        let l_q = 0.5 * l_sigma * l_m / (l_m + 0.5 * l_sigma);
        c.h = 0.5 * l_q * l_q;
        let (mut s0, mut w0, mut s1, mut w1) = (0.0, 0.0, 0.0, 0.0);
        if let Some((p0, g0)) = near_below {
            w0 = psi_ref - p0;
            s0 = (c.gamma[j] - g0) / w0;
        }
        if let Some((p1, g1)) = above {
            w1 = p1 - psi_ref;
            s1 = (g1 - c.gamma[j]) / w1;
        }
        if w0 == 0.0 {
            s0 = s1;
        }
        if w1 == 0.0 {
            s1 = s0;
        }
        let s_rated = if w0 + w1 > 0.0 {
            (s0 * w1 + s1 * w0) / (w0 + w1)
        } else {
            0.0
        };
        // Clamped at ≥ 0 where it is used (`current_and_chi`).
        c.s_rated = s_rated;
        Ok(Some(c))
    }
}

/// A validated magnetizing curve, ended by the motor's rated point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Curve {
    n: u8,
    /// Main flux of each point (Wb), the last ψ_r*.
    psi: [f32; KNOTS],
    /// Inverse secant i_M/ψ at each point (1/H).
    gamma: [f32; KNOTS],
    /// ½·L_q² (H²): the cross-saturation coefficient is χ = h·dΓ/dψ.
    h: f32,
    /// dΓ/dψ at ψ_r* (1/(H·Wb)), used on the segment that ends there and
    /// above it.
    s_rated: f32,
    /// L_σ (H).
    l_sigma: f32,
}

/// The slope of Γ at ψ_r* is read on points at least this fraction of ψ_r*
/// from it.
const RATED_SPAN: f32 = 0.05;

/// Points of a built curve: the measured ones below ψ_r*, and ψ_r*.
const KNOTS: usize = CURVE_POINTS + 1;

impl Curve {
    /// The inverse secant Γ = 1/L(ψ) at `psi` ≥ 0 (Wb, 1/H): linear in ψ
    /// between points, flat outside them; and dΓ/dψ there for the
    /// cross-saturation (1/(H·Wb)): the segment's slope, ψ_r*'s on the last
    /// segment and above it, 0 below the first point.
    #[inline(always)]
    fn inverse_secant(&self, psi: f32) -> (f32, f32) {
        // 1..=KNOTS by construction; clamped so that no index can fail.
        let n = usize::from(self.n).clamp(1, KNOTS);
        if psi <= self.psi[0] {
            return (self.gamma[0], 0.0);
        }
        for k in 1..n {
            if psi <= self.psi[k] {
                let s = (self.gamma[k] - self.gamma[k - 1]) / (self.psi[k] - self.psi[k - 1]);
                let g = self.gamma[k - 1] + (psi - self.psi[k - 1]) * s;
                return (g, if k + 1 < n { s } else { self.s_rated });
            }
        }
        (self.gamma[n - 1], self.s_rated)
    }

    /// The magnetizing current of the flux `psi` (Wb): i_M(ψ) = ψ/L(|ψ|),
    /// odd in ψ (A).
    #[inline(always)]
    pub fn current(&self, psi: f32) -> f32 {
        self.current_and_chi(psi).0
    }

    /// i_M(ψ) (A) and the cross-saturation coefficient χ(ψ) (1/A) at the
    /// flux `psi` (Wb): the d current that holds ψ ≥ 0 while the stator
    /// carries the torque current i_sq is i_M(ψ) + χ(ψ)·i_sq² (see the
    /// module's documentation); χ = 0 at ψ ≤ 0.
    #[inline(never)]
    pub fn current_and_chi(&self, psi: f32) -> (f32, f32) {
        let (gamma, slope) = self.inverse_secant(math::abs(psi));
        let chi = if psi > 0.0 {
            self.h * math::max(slope, 0.0)
        } else {
            0.0
        };
        (psi * gamma, chi)
    }

    /// The d current (A) whose steady state puts the stator flux
    /// L_σ·i_sd + ψ(i_sd) at `lambda` ≥ 0 (Wb): ψ from `lambda` linearly
    /// between the points' stator fluxes ψ_k(1 + L_σ/L_k), flat-secant
    /// outside them, then i_M(ψ). Exact at the points and for a linear
    /// curve (λ/L_s).
    #[inline(never)]
    pub fn current_for_stator_flux(&self, lambda: f32) -> f32 {
        // 1..=KNOTS by construction; clamped so that no index can fail.
        let n = usize::from(self.n).clamp(1, KNOTS);
        // Indices within the arrays, which the compiler sees (no bounds
        // check in the image).
        let psi_at = |k: usize| self.psi[k.min(KNOTS - 1)];
        let gamma_at = |k: usize| self.gamma[k.min(KNOTS - 1)];
        let g = |k: usize| psi_at(k) * (1.0 + self.l_sigma * gamma_at(k));
        let mut k = 0;
        while k < n && g(k) < lambda {
            k += 1;
        }
        let psi = if k == 0 || k == n {
            let j = if k == 0 { 0 } else { n - 1 };
            lambda / (1.0 + self.l_sigma * gamma_at(j))
        } else {
            let (g0, g1) = (g(k - 1), g(k));
            psi_at(k - 1) + (lambda - g0) / (g1 - g0) * (psi_at(k) - psi_at(k - 1))
        };
        self.current(psi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A saturating curve: ψ = 0.36·i up to 1 A, bending to 0.6 Wb at 4 A.
    fn curve() -> MagnetizingCurve {
        MagnetizingCurve::from_points(
            &[0.5, 0.76, 1.15, 1.74, 2.63, 3.99],
            &[0.179, 0.271, 0.393, 0.494, 0.556, 0.594],
        )
    }

    #[test]
    fn the_curve_passes_through_the_rated_point_and_its_own_points() {
        // Anchored where the curve's own secant is (no scaling).
        let c0 = curve();
        let l_at = 0.494 / 1.74;
        let c = c0.try_build(l_at, 0.494, 0.02).unwrap().unwrap();
        for (i, psi) in c0.pairs().filter(|p| p.1 <= 0.494) {
            assert!((c.current(psi) - i).abs() < 1e-5 * i, "{i} {psi}");
            assert!((c.current(-psi) + i).abs() < 1e-5 * i);
        }
        // Above the rated point the model is linear on L_M.
        assert!((c.current(0.6) - 0.6 / l_at).abs() < 1e-5);
        // Anchored at another L_M: the rated point is on the curve.
        let c = c0.try_build(0.26, 0.52, 0.02).unwrap().unwrap();
        assert!((c.current(0.52) - 0.52 / 0.26).abs() < 1e-5);
        // Below the first point the secant is flat: linear through 0.
        assert!((c.current(0.05) / c.current(0.1) - 0.5).abs() < 1e-6);
    }

    /// A T model with the power-law main flux i_m(ψ_m) = ψ_m/L_m0·(1 +
    /// (β|ψ_m|)^S) (a generated 880 kW machine's, equal leakages).
    struct TModel {
        l_m0: f64,
        l_l: f64,
        beta: f64,
        s: f64,
    }

    impl TModel {
        fn main_flux(&self, i_m: f64) -> f64 {
            let (mut lo, mut hi) = (0.0, 100.0);
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                let i = m * (1.0 + (self.beta * m).powf(self.s)) / self.l_m0;
                if i < i_m { lo = m } else { hi = m }
            }
            lo
        }

        /// The steady rotor flux ψ_rd (Wb) with the stator currents
        /// (i_sd, i_sq) in its frame: i_rd = 0, and i_rq such that ψ_rq = 0.
        fn rotor_flux(&self, i_sd: f64, i_sq: f64) -> f64 {
            let (mut lo, mut hi) = (-i_sq, 0.0);
            let mut psi_d = 0.0;
            for _ in 0..200 {
                let i_rq = 0.5 * (lo + hi);
                let i_mq = i_sq + i_rq;
                let i_m = i_sd.hypot(i_mq);
                let psi = self.main_flux(i_m);
                psi_d = psi * i_sd / i_m;
                if psi * i_mq / i_m + self.l_l * i_rq > 0.0 {
                    hi = i_rq
                } else {
                    lo = i_rq
                }
            }
            psi_d
        }
    }

    #[test]
    fn a_torque_current_takes_what_cross_saturation_costs_from_the_flux() {
        let m = TModel {
            l_m0: 0.2907,
            l_l: 0.0065,
            beta: 0.0977,
            s: 5.5,
        };
        // The DC curve (inverse-Γ: ψ_R = k·ψ_m, k = L_sec/(L_sec + L_lr)).
        let psi_r = |i: f64| {
            let psi = m.main_flux(i);
            psi * (psi / i) / (psi / i + m.l_l)
        };
        let i: [f32; 6] = core::array::from_fn(|k| (24.8 * 1.5f64.powi(k as i32)) as f32);
        let psi: [f32; 6] = core::array::from_fn(|k| psi_r(f64::from(i[k])) as f32);
        let i_rated = 42.9;
        let psi_ref = psi_r(i_rated);
        let l_sec = m.main_flux(i_rated) / i_rated;
        let l_sigma = m.l_l + l_sec * m.l_l / (l_sec + m.l_l);
        let c = MagnetizingCurve::from_points(&i, &psi)
            .try_build((psi_ref / i_rated) as f32, psi_ref as f32, l_sigma as f32)
            .unwrap()
            .unwrap();
        let held = m.rotor_flux(i_rated, 0.0);
        for i_sq in [100.0f64, 194.0] {
            // The d current that holds the no-load rotor flux under i_sq.
            let (mut lo, mut hi) = (i_rated, 2.0 * i_rated);
            for _ in 0..60 {
                let x = 0.5 * (lo + hi);
                if m.rotor_flux(x, i_sq) < held {
                    lo = x
                } else {
                    hi = x
                }
            }
            let exact = lo - i_rated;
            let model = c.current_and_chi(psi_ref as f32).1 * (i_sq * i_sq) as f32;
            // At full torque current what the flux loses without it is
            // worth holding (> 1.5 % of the magnetizing current), and at
            // both the model carries most of it.
            assert!(i_sq < 150.0 || exact > 0.015 * i_rated, "{i_sq}: {exact}");
            let e = (f64::from(model) - exact).abs() / exact;
            assert!(e < 0.25, "{i_sq}: {model} A vs {exact} A");
        }
        // ψ ≤ 0: none (the flux model at the start of magnetizing).
        assert_eq!(c.current_and_chi(-0.1).1, 0.0);
    }

    #[test]
    fn the_stator_flux_inverse_undoes_the_forward_map() {
        let l_sigma = 0.03;
        let c = curve().try_build(0.28, 0.5, l_sigma).unwrap().unwrap();
        for psi in [0.05f32, 0.179, 0.3, 0.45, 0.5, 0.58, 0.7] {
            let i = c.current(psi);
            let lambda = l_sigma * i + psi;
            let back = c.current_for_stator_flux(lambda);
            // Exact at the points, within the interpolation's bend between.
            assert!((back - i).abs() <= 0.01 * i, "{psi}: {back} vs {i}");
        }
        // A one-point curve is linear: λ/L_s.
        let lin = MagnetizingCurve::from_points(&[2.0], &[0.5])
            .try_build(0.25, 0.5, l_sigma)
            .unwrap()
            .unwrap();
        let l_s = 0.25 + l_sigma;
        assert!((lin.current_for_stator_flux(0.4) - 0.4 / l_s).abs() < 1e-6);
        assert!((lin.current(0.3) - 0.3 / 0.25).abs() < 1e-6);
    }

    #[test]
    fn bad_curves_are_refused_by_name() {
        let refused = |c: MagnetizingCurve| c.try_build(0.28, 0.5, 0.02).unwrap_err().name();
        let mut c = curve();
        c.i[2] = c.i[1];
        assert_eq!(refused(c), "curve");
        let mut c = curve();
        c.psi[3] = f32::NAN;
        assert_eq!(refused(c), "curve");
        let mut c = curve();
        c.i[0] = -0.5;
        assert_eq!(refused(c), "curve");
        // Far from the motor's L_M (a curve in mA, say).
        assert_eq!(
            curve().try_build(2.8, 0.5, 0.02).unwrap_err().name(),
            "curve"
        );
        // Deep saturation above rated flux is the curve's own business.
        assert!(curve().try_build(0.36, 0.2, 0.02).is_ok());
        let mut c = curve();
        c.points = CURVE_POINTS as u8 + 1;
        assert_eq!(refused(c), "curve");
        assert_eq!(
            MagnetizingCurve::LINEAR.try_build(0.28, 0.5, 0.02),
            Ok(None)
        );
    }
}

/// `{ i = [...], psi = [...] }`: the points in use, both lists the same
/// length (at most [`CURVE_POINTS`]); empty lists are the linear machine.
#[cfg(feature = "serde")]
mod serde_impl {
    use super::{CURVE_POINTS, MagnetizingCurve};
    use serde::de::{self, MapAccess, SeqAccess, Visitor};
    use serde::ser::SerializeStruct;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    impl Serialize for MagnetizingCurve {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let n = usize::from(self.points).min(CURVE_POINTS);
            let mut st = s.serialize_struct("MagnetizingCurve", 2)?;
            st.serialize_field("i", &self.i[..n])?;
            st.serialize_field("psi", &self.psi[..n])?;
            st.end()
        }
    }

    /// Up to [`CURVE_POINTS`] numbers.
    struct Points([f32; CURVE_POINTS], usize);

    impl<'de> Deserialize<'de> for Points {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl<'de> Visitor<'de> for V {
                type Value = Points;
                fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                    write!(f, "a list of at most {CURVE_POINTS} numbers")
                }
                fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Points, A::Error> {
                    let mut p = Points([0.0; CURVE_POINTS], 0);
                    while let Some(x) = seq.next_element::<f32>()? {
                        if p.1 == CURVE_POINTS {
                            return Err(de::Error::invalid_length(p.1 + 1, &self));
                        }
                        p.0[p.1] = x;
                        p.1 += 1;
                    }
                    Ok(p)
                }
            }
            d.deserialize_seq(V)
        }
    }

    /// The curve of the two lists, which must be as long as each other.
    fn curve_of<E: de::Error>(i: Points, psi: Points) -> Result<MagnetizingCurve, E> {
        if i.1 != psi.1 {
            return Err(E::custom("i and psi must list the same number of points"));
        }
        Ok(MagnetizingCurve::from_points(&i.0[..i.1], &psi.0[..psi.1]))
    }

    /// A key of the table.
    enum Field {
        I,
        Psi,
    }

    impl<'de> Deserialize<'de> for Field {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl Visitor<'_> for V {
                type Value = Field;
                fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                    f.write_str("`i` or `psi`")
                }
                fn visit_str<E: de::Error>(self, v: &str) -> Result<Field, E> {
                    match v {
                        "i" => Ok(Field::I),
                        "psi" => Ok(Field::Psi),
                        other => Err(de::Error::unknown_field(other, &["i", "psi"])),
                    }
                }
            }
            d.deserialize_identifier(V)
        }
    }

    impl<'de> Deserialize<'de> for MagnetizingCurve {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl<'de> Visitor<'de> for V {
                type Value = MagnetizingCurve;
                fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                    f.write_str("a table { i = [...], psi = [...] }")
                }
                // Non-self-describing formats (postcard) write the fields
                // in order.
                fn visit_seq<A: SeqAccess<'de>>(
                    self,
                    mut seq: A,
                ) -> Result<MagnetizingCurve, A::Error> {
                    let i: Points = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                    let psi: Points = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                    curve_of(i, psi)
                }
                fn visit_map<A: MapAccess<'de>>(
                    self,
                    mut map: A,
                ) -> Result<MagnetizingCurve, A::Error> {
                    let (mut i, mut psi) = (None, None);
                    while let Some(k) = map.next_key::<Field>()? {
                        match k {
                            Field::I => i = Some(map.next_value::<Points>()?),
                            Field::Psi => psi = Some(map.next_value::<Points>()?),
                        }
                    }
                    let i = i.ok_or_else(|| de::Error::missing_field("i"))?;
                    let psi = psi.ok_or_else(|| de::Error::missing_field("psi"))?;
                    curve_of(i, psi)
                }
            }
            d.deserialize_struct("MagnetizingCurve", &["i", "psi"], V)
        }
    }
}
