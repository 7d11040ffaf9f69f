//! The magnetizing curve while the standstill results are computed, and the
//! effective inductance of a chord of it.
//!
//! # Why a chord needs more than its slope
//! On the chord from (i₀, ψ₀) to (i₁, ψ₁) the main flux follows
//! dψ_M/dt = R_R·(i₁ − i_M(ψ_M)) once the current has stepped to i₁. Its
//! mean rise time (the first moment the stage measures) is
//!
//! τ = (1/Δψ)∫(ψ₁ − ψ(t)) dt = (1/(R_R·Δψ))∫_{ψ₀}^{ψ₁} (ψ₁ − ψ)/(i₁ − i_M(ψ)) dψ,
//!
//! so R_R = L_eff/τ with the effective inductance
//! L_eff = (1/Δψ)∫(ψ₁ − ψ)/(i₁ − i_M(ψ)) dψ. On a straight chord L_eff is
//! the slope Δψ/Δi; where the machine saturates, i_M(ψ) is convex, lies
//! below the chord, and L_eff is smaller than the slope: the slope alone
//! over-reads R_R by 7–20 % on the saturated chords of a typical curve.
//! i_M(ψ) between the measured points is a monotone cubic (Fritsch–Carlson
//! tangents, which keep it monotone and free of overshoot): no model of the
//! curve's shape is assumed.

use super::standstill::LEVELS_MAX;

/// A chord whose main-flux change is under this fraction of the largest
/// chord's carries no usable lag (deep in saturation a flux change of a few
/// per cent of the curve's, whose first moment a millivolt of residual
/// error over the level's seconds outweighs): it is left out.
pub const MIN_CHORD_FLUX: f64 = 0.2;

/// A chord's T-model R_r scales with 1 + L_lr/L_inc, L_inc the
/// incremental inductance at its upper point, and L_lr (the leakage
/// split) is poorly observable from the stator: where that term exceeds
/// this, a 30 % error of the split would move the chord's R_r by more
/// than 3 %, and the chord is used only if no firmer one is valid.
pub const MAX_SPLIT_SENSITIVITY: f64 = 0.1;

/// Knots of the curve: the origin and one point per level.
const KNOTS: usize = LEVELS_MAX + 1;

/// The magnetizing curve in f64, while the results are computed.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Curve {
    pub i: [f64; LEVELS_MAX],
    pub psi: [f64; LEVELS_MAX],
    pub chord_r_r: [f64; LEVELS_MAX],
    /// Each chord's measured mean lag τ (s) and its slope's inductance
    /// (H), ending at the level of the same index.
    pub tau: [f64; LEVELS_MAX],
    pub n: usize,
    /// The chords' dynamic R_R, their median (Ω).
    pub r_r: f64,
    /// The T model's R_r (Ω) under the equal-leakage split: see
    /// [`Curve::rotor_resistance`].
    pub r_rotor: f64,
    pub spread: f64,
}

/// The T model's leakages (L_ls, L_lr) (H) from its transient inductance
/// at two biases: `l_sigma` where the curve's inverse-Γ incremental
/// inductance is `l_mm`, and `l_sigma_top` where it is `l_mm_top`
/// (deeper in saturation). L_σ = L_ls + L_m‖L_lr at both, with L_m the T
/// model's incremental inductance there ([`rotor_ratio`]): their
/// difference depends on L_lr alone and grows with it, solved by
/// bisection, and L_ls follows. Where the two incremental inductances are
/// within a factor 2 (a machine that barely saturates at the test
/// current), the difference carries no information and the leakages are
/// taken equal (IEEE 112's split for design A/B machines).
pub(super) fn leakages(l_sigma: f64, l_mm: f64, l_sigma_top: f64, l_mm_top: f64) -> (f64, f64) {
    let par = |l_mm: f64, l: f64| {
        let l_m = l_mm / rotor_ratio(l_mm, l);
        l_m * l / (l_m + l)
    };
    let equal = || {
        let (mut lo, mut hi) = (0.0, l_sigma);
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if m + par(l_mm, m) < l_sigma {
                lo = m
            } else {
                hi = m
            }
        }
        let l = 0.5 * (lo + hi);
        (l, l)
    };
    if !(l_mm_top > 0.0 && l_mm_top < 0.5 * l_mm) {
        return equal();
    }
    let target = l_sigma - l_sigma_top;
    // At the top bias the T model's incremental inductance is the curve's
    // plus the part c = L_m‖L_lr of the first bias that the curve's points
    // lost (ψ_m = ψ_M + c·i), not the linear model's conversion of it.
    let par_top = |l: f64| {
        let l_m = l_mm_top + par(l_mm, l);
        l_m * l / (l_m + l)
    };
    let diff = |l: f64| par(l_mm, l) - par_top(l);
    // L_ls = L_σ − L_m‖L_lr ≥ 0 bounds L_lr.
    let (mut lo, mut hi) = (0.0, l_sigma);
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if par(l_mm, m) < l_sigma {
            lo = m
        } else {
            hi = m
        }
    }
    let l_max = lo;
    if !(target > 0.0) {
        return equal();
    }
    if diff(l_max) <= target {
        return (l_sigma - par(l_mm, l_max), l_max);
    }
    let (mut lo, mut hi) = (0.0, l_max);
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if diff(m) < target { lo = m } else { hi = m }
    }
    let l_lr = 0.5 * (lo + hi);
    (l_sigma - par(l_mm, l_lr), l_lr)
}

/// L_σ = L_ls + L_m‖L_lr (H) of the T model with the leakages `l_ls`,
/// `l_lr` (H) where its inverse-Γ secant inductance is `l_mm`.
pub(super) fn transient_inductance(l_ls: f64, l_lr: f64, l_mm: f64) -> f64 {
    let l_m = l_mm / rotor_ratio(l_mm, l_lr);
    l_ls + l_m * l_lr / (l_m + l_lr)
}

/// k = L_m/L_r of the T model whose inverse-Γ inductance is `l_mm` (H),
/// with the rotor leakage `l_lr` (H): L_M = L_m²/(L_m + L_lr) solved for L_m.
pub(super) fn rotor_ratio(l_mm: f64, l_lr: f64) -> f64 {
    let l_m = 0.5 * (l_mm + crate::math::sqrt_f64(l_mm * l_mm + 4.0 * l_mm * l_lr));
    if l_m > 0.0 { l_mm / l_m } else { 1.0 }
}

impl Curve {
    /// The incremental inductance dψ_M/di (H) at `i` (A): the slope of the
    /// monotone cubic ψ_M(i) through the origin and the points (at the top
    /// point, its three-point end slope, below the last chord's on a
    /// saturating curve); the last chord's slope if the points do not
    /// increase.
    pub fn l_inc_at(&self, i: f64) -> f64 {
        let n = self.n;
        let mut x = [0.0; KNOTS];
        let mut y = [0.0; KNOTS];
        x[1..=n].copy_from_slice(&self.i[..n]);
        y[1..=n].copy_from_slice(&self.psi[..n]);
        match Monotone::new(&x, &y, n + 1) {
            Some(m) => m.slope_at(i),
            None if n >= 2 => (y[n] - y[n - 1]) / (x[n] - x[n - 1]),
            None => 0.0,
        }
    }

    /// R_R from the chords 1..n (the first, from zero current, sits in the
    /// inverter's transition).
    ///
    /// The inverse-Γ R_R of a chord is L_eff/τ (the raw `chord_r_r`,
    /// `r_r`). Where the machine saturates that first-order lag is not the
    /// machine's: the rotor of the T model, with its current held, obeys
    /// dψ_m/dt = R_r·k(ψ_m)·(i₁ − i_m(ψ_m)), with k = L_inc/(L_inc + L_lr)
    /// of the *local* incremental inductance, which falls along a
    /// saturating chord. So each chord is read against that model: on the
    /// T model's magnetizing curve ψ_m = ψ_M + c·i (`c` = L_σ − L_ls, the
    /// part of L_σ the curve's points lost), its mean lag is τ = G/R_r,
    ///
    /// G = (1/Δψ_M)∫_{ψ₀⁺}^{ψ₁} (ψ₁ − ψ)·(1 + L_lr·i_m′(ψ))/(i₁ − i_m(ψ)) dψ
    ///
    /// from ψ₀⁺ (the flux just after the current's step, which leaves
    /// ψ_r = L_lr·i_r + ψ_m unchanged) to ψ₁, and the chord's T-model R_r
    /// is G/τ. i_m(ψ) between the points is ψ·g(ψ) with the secant
    /// g = i/ψ a cubic Hermite interpolant ([`SecantCurve`]): g is even in
    /// ψ, nearly flat below the knee and smooth through it, where i itself
    /// bends too sharply for a cubic between six points (the monotone
    /// cubic of i(ψ) over-reads the knee's chord by 7–8 % on an S = 7
    /// curve, against under 1 % for the secant). With the rotor leakage
    /// `l_lr` from [`leakages`] (the equal split where it cannot be seen)
    /// the estimate `r_rotor` is the median of the chords with a positive
    /// lag and at least [`MIN_CHORD_FLUX`] of the largest flux change.
    /// `None` when the curve is not increasing or no chord is valid.
    pub fn rotor_resistance(&mut self, c: f64, l_lr: f64) -> Option<()> {
        let n = self.n;
        let mut x = [0.0; KNOTS];
        let mut y = [0.0; KNOTS];
        x[1..=n].copy_from_slice(&self.psi[..n]);
        y[1..=n].copy_from_slice(&self.i[..n]);
        let h = Monotone::new(&x, &y, n + 1)?;
        let c = c.max(0.0);
        let l_lr = l_lr.max(0.0);
        let mut psi_m = [0.0; LEVELS_MAX];
        for ((p, psi), i) in psi_m.iter_mut().zip(&self.psi).zip(&self.i).take(n) {
            *p = psi + c * i;
        }
        let sec = SecantCurve::new(&psi_m, &self.i, n)?;
        let d_psi = |k: usize| self.psi[k] - self.psi[k - 1];
        let largest = (1..n).map(d_psi).fold(0.0, f64::max);
        // The median of the valid chords: robust to one chord whose short
        // lag noise has made its R_R several times the others'.
        let (mut raw, mut referred, mut m) = ([0.0; LEVELS_MAX], [0.0; LEVELS_MAX], 0);
        // The chords whose lag hardly depends on the leakage split: there
        // the T model's R_r is as good as the curve.
        let (mut firm, mut f) = ([0.0; LEVELS_MAX], 0);
        for k in 1..n {
            let l_eff = h.effective_inductance(k, k + 1);
            let tau = self.tau[k];
            let g = sec.lag_integral(k, l_lr) / d_psi(k);
            let valid = tau > 0.0 && d_psi(k) >= MIN_CHORD_FLUX * largest && g > 0.0;
            self.chord_r_r[k] = if valid { l_eff / tau } else { 0.0 };
            if valid {
                raw[m] = l_eff / tau;
                referred[m] = g / tau;
                m += 1;
                let (_, di) = sec.at(k, sec.x[k + 1]);
                if l_lr * di <= MAX_SPLIT_SENSITIVITY {
                    firm[f] = g / tau;
                    f += 1;
                }
            }
        }
        if m == 0 {
            return None;
        }
        self.r_r = median(&mut raw[..m]);
        self.r_rotor = if f > 0 {
            median(&mut firm[..f])
        } else {
            median(&mut referred[..m])
        };
        if !(self.r_r > 0.0 && self.r_rotor > 0.0) {
            return None;
        }
        let r = self.r_r;
        self.spread = self.chord_r_r[1..n]
            .iter()
            .filter(|c| **c > 0.0)
            .map(|c| ((c - r) / r).abs())
            .fold(0.0, f64::max);
        Some(())
    }
}

/// The T model's magnetizing curve i_m(ψ_m) = ψ·g(ψ) through the origin
/// and the points, with the secant g = i/ψ a cubic Hermite interpolant:
/// zero slope at ψ = 0 (the curve is odd, g even), g(0) from the even
/// parabola a + b·ψ² through the first two points, three-point (Bessel)
/// tangents inside, limited to three times the smaller neighbouring
/// secant and zero at a local extremum (no overshoot).
struct SecantCurve {
    x: [f64; KNOTS],
    g: [f64; KNOTS],
    m: [f64; KNOTS],
    /// The points' currents (A), knot k + 1 for level k.
    i: [f64; LEVELS_MAX],
}

/// The magnetizing current (A) at the main flux `psi` (Wb) on the secant
/// interpolant through the curve's `n` points (`psi_pts`, `i_pts`):
/// i_m = ψ·g(ψ) ([`SecantCurve`]), the reading the chords' lags use, where
/// a straight line between two points of the knee over-reads the current
/// (by 10 % on an S = 9 curve between the first two levels). `None` beyond
/// the last point, at ψ ≤ 0, or on a curve that does not rise.
pub(super) fn current_at(
    psi_pts: &[f64; LEVELS_MAX],
    i_pts: &[f64; LEVELS_MAX],
    n: usize,
    psi: f64,
) -> Option<f64> {
    let c = SecantCurve::new(psi_pts, i_pts, n)?;
    if !(psi > 0.0 && psi <= c.x[n]) {
        return None;
    }
    let mut k = 0;
    while k + 1 < n && psi > c.x[k + 1] {
        k += 1;
    }
    Some(c.at(k, psi).0)
}

impl SecantCurve {
    /// `None` unless ψ increases strictly and every g is positive.
    fn new(psi: &[f64; LEVELS_MAX], i: &[f64; LEVELS_MAX], n: usize) -> Option<Self> {
        if !(3..=LEVELS_MAX).contains(&n) {
            return None;
        }
        let mut x = [0.0; KNOTS];
        let mut g = [0.0; KNOTS];
        for k in 0..n {
            if !(psi[k] > x[k] && i[k] > 0.0) {
                return None;
            }
            x[k + 1] = psi[k];
            g[k + 1] = i[k] / psi[k];
        }
        let b = (g[2] - g[1]) / (x[2] * x[2] - x[1] * x[1]);
        let g0 = g[1] - b * x[1] * x[1];
        g[0] = if g0 > 0.0 { g0 } else { g[1] };
        let mut d = [0.0; KNOTS];
        for k in 0..n {
            d[k] = (g[k + 1] - g[k]) / (x[k + 1] - x[k]);
        }
        let mut m = [0.0; KNOTS];
        for k in 1..n {
            let (h0, h1) = (x[k] - x[k - 1], x[k + 1] - x[k]);
            let (d0, d1) = (d[k - 1], d[k]);
            m[k] = if d0 * d1 > 0.0 {
                let q = (h1 * d0 + h0 * d1) / (h0 + h1);
                q.signum() * q.abs().min(3.0 * d0.abs().min(d1.abs()))
            } else {
                0.0
            };
        }
        let (hn, hf) = (x[n] - x[n - 1], x[n - 1] - x[n - 2]);
        let q = d[n - 1] + hn * (d[n - 1] - d[n - 2]) / (hn + hf);
        m[n] = if q * d[n - 1] > 0.0 {
            q.signum() * q.abs().min(3.0 * d[n - 1].abs())
        } else {
            0.0
        };
        let mut cur = [0.0; LEVELS_MAX];
        cur[..n].copy_from_slice(&i[..n]);
        Some(Self { x, g, m, i: cur })
    }

    /// (i_m, di_m/dψ) at `psi` on segment `k` (knot k to k + 1).
    fn at(&self, k: usize, psi: f64) -> (f64, f64) {
        let h = self.x[k + 1] - self.x[k];
        let t = (psi - self.x[k]) / h;
        let (t2, t3) = (t * t, t * t * t);
        let (g0, g1, m0, m1) = (self.g[k], self.g[k + 1], self.m[k], self.m[k + 1]);
        let g = (2.0 * t3 - 3.0 * t2 + 1.0) * g0
            + (t3 - 2.0 * t2 + t) * h * m0
            + (-2.0 * t3 + 3.0 * t2) * g1
            + (t3 - t2) * h * m1;
        let dg = ((6.0 * t2 - 6.0 * t) * g0
            + (3.0 * t2 - 4.0 * t + 1.0) * h * m0
            + (-6.0 * t2 + 6.0 * t) * g1
            + (3.0 * t2 - 2.0 * t) * h * m1)
            / h;
        (psi * g, g + psi * dg)
    }

    /// ∫_{ψ₀⁺}^{ψ₁}(ψ₁ − ψ)(1 + L_lr·i_m′)/(i₁ − i_m) dψ on the chord ending
    /// at level `k` (Wb·s/… : H·Wb), the midpoint rule on 128 pieces; 0 if
    /// the interpolant does not rise on it.
    fn lag_integral(&self, k: usize, l_lr: f64) -> f64 {
        // Level k − 1 is knot k, level k is knot k + 1.
        let (x0, x1, i1) = (self.x[k], self.x[k + 1], self.i[k]);
        // ψ₀⁺: L_lr·(i_m(ψ) − i₁) + ψ = ψ₀, by bisection.
        let (mut lo, mut hi) = (x0, x1);
        for _ in 0..60 {
            let p = 0.5 * (lo + hi);
            if l_lr * (self.at(k, p).0 - i1) + p < x0 {
                lo = p
            } else {
                hi = p
            }
        }
        let p0 = 0.5 * (lo + hi);
        const PIECES: usize = 128;
        let dx = (x1 - p0) / PIECES as f64;
        let mut sum = 0.0;
        for j in 0..PIECES {
            let p = p0 + (j as f64 + 0.5) * dx;
            let (i, di) = self.at(k, p);
            if !(i1 - i > 0.0 && di > 0.0) {
                return 0.0;
            }
            sum += (x1 - p) * (1.0 + l_lr * di) / (i1 - i);
        }
        sum * dx
    }
}

/// The median of `x` (sorted in place; not empty).
fn median(x: &mut [f64]) -> f64 {
    // Insertion sort: at most nine values.
    for i in 1..x.len() {
        let mut j = i;
        while j > 0 && x[j - 1] > x[j] {
            x.swap(j - 1, j);
            j -= 1;
        }
    }
    // The middle one, or the mean of the middle two (0 for none).
    let n = x.len();
    let hi = x.get(n / 2).copied().unwrap_or(0.0);
    if n % 2 == 1 {
        hi
    } else {
        0.5 * (x.get(n.wrapping_sub(1) / 2).copied().unwrap_or(0.0) + hi)
    }
}

/// A monotone cubic Hermite interpolant y(x) through increasing knots.
struct Monotone {
    x: [f64; KNOTS],
    y: [f64; KNOTS],
    m: [f64; KNOTS],
    n: usize,
}

impl Monotone {
    /// `None` unless x and y both increase strictly.
    fn new(x: &[f64; KNOTS], y: &[f64; KNOTS], n: usize) -> Option<Self> {
        if n < 2 {
            return None;
        }
        let mut d = [0.0; KNOTS];
        for k in 0..n - 1 {
            let (dx, dy) = (x[k + 1] - x[k], y[k + 1] - y[k]);
            if !(dx > 0.0 && dy > 0.0) {
                return None;
            }
            d[k] = dy / dx;
        }
        let mut m = [0.0; KNOTS];
        // The ends: the three-point (quadratic) slope, kept between 0 and
        // three times the end secant (shape-preserving).
        let end = |d_near: f64, d_far: f64, h_near: f64, h_far: f64| {
            let q = d_near + h_near * (d_near - d_far) / (h_near + h_far);
            q.max(0.0).min(3.0 * d_near)
        };
        if n >= 3 {
            m[0] = end(d[0], d[1], x[1] - x[0], x[2] - x[1]);
            m[n - 1] = end(d[n - 2], d[n - 3], x[n - 1] - x[n - 2], x[n - 2] - x[n - 3]);
        } else {
            m[0] = d[0];
            m[n - 1] = d[0];
        }
        for k in 1..n - 1 {
            // Fritsch–Carlson: the weighted harmonic mean of the secants.
            let (h0, h1) = (x[k] - x[k - 1], x[k + 1] - x[k]);
            let (w0, w1) = (2.0 * h1 + h0, h1 + 2.0 * h0);
            m[k] = (w0 + w1) / (w0 / d[k - 1] + w1 / d[k]);
        }
        Some(Self { x: *x, y: *y, m, n })
    }

    /// y at `x` on the segment `k` (from knot k to k + 1).
    fn on_segment(&self, k: usize, x: f64) -> f64 {
        let h = self.x[k + 1] - self.x[k];
        let t = (x - self.x[k]) / h;
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * self.y[k]
            + (t3 - 2.0 * t2 + t) * h * self.m[k]
            + (-2.0 * t3 + 3.0 * t2) * self.y[k + 1]
            + (t3 - t2) * h * self.m[k + 1]
    }

    /// dy/dx at `x`, clamped to the knots' range.
    fn slope_at(&self, x: f64) -> f64 {
        let n = self.n;
        let mut k = 0;
        while k + 2 < n && x > self.x[k + 1] {
            k += 1;
        }
        let h = self.x[k + 1] - self.x[k];
        let t = ((x - self.x[k]) / h).clamp(0.0, 1.0);
        let t2 = t * t;
        ((6.0 * t2 - 6.0 * t) * self.y[k]
            + (3.0 * t2 - 4.0 * t + 1.0) * h * self.m[k]
            + (-6.0 * t2 + 6.0 * t) * self.y[k + 1]
            + (3.0 * t2 - 2.0 * t) * h * self.m[k + 1])
            / h
    }

    /// L_eff of the chord from knot `a` to knot `b` (one segment, b = a + 1):
    /// (1/Δx)∫(x_b − x)/(y_b − y(x)) dx by the midpoint rule on 64 pieces
    /// (the integrand is finite at x_b: 1/y'(x_b)).
    fn effective_inductance(&self, a: usize, b: usize) -> f64 {
        let (x0, x1, y1) = (self.x[a], self.x[b], self.y[b]);
        const PIECES: usize = 64;
        let dx = (x1 - x0) / PIECES as f64;
        let mut sum = 0.0;
        for j in 0..PIECES {
            let x = x0 + (j as f64 + 0.5) * dx;
            let dy = y1 - self.on_segment(a, x);
            sum += if dy > 0.0 { (x1 - x) / dy } else { 0.0 };
        }
        sum * dx / (x1 - x0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a straight curve L_eff is the slope; on a convex i(ψ) it is less.
    #[test]
    fn effective_inductance_of_straight_and_saturating_chords() {
        let mut x = [0.0; KNOTS];
        let mut y = [0.0; KNOTS];
        for k in 0..5 {
            x[k] = 0.2 * k as f64;
            y[k] = x[k] / 0.25;
        }
        let h = Monotone::new(&x, &y, 5).unwrap();
        assert!((h.effective_inductance(2, 3) - 0.25).abs() < 1e-9);
        // i = ψ/L0·(1 + (ψ/0.6)^7), sampled at equal currents as the
        // stage's levels are, up to well into saturation: the exact lag of
        // dψ/dt = i₁ − i(ψ) (R = 1) on every chord against L_eff.
        let curve = |p: f64| p / 0.3 * (1.0 + (p / 0.6f64).powi(7));
        let psi_at = |i: f64| {
            let (mut lo, mut hi) = (0.0, 2.0);
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if curve(m) < i { lo = m } else { hi = m }
            }
            0.5 * (lo + hi)
        };
        x = [0.0; KNOTS];
        y = [0.0; KNOTS];
        for k in 1..7 {
            y[k] = 0.6 * k as f64;
            x[k] = psi_at(y[k]);
        }
        let h = Monotone::new(&x, &y, 7).unwrap();
        let mut worst_slope = 0.0f64;
        let mut ratios = [(0.0, 0.0); 6];
        for a in 1..6 {
            let b = a + 1;
            let slope = (x[b] - x[a]) / (y[b] - y[a]);
            let l_eff = h.effective_inductance(a, b);
            let (mut p, mut area, dt) = (x[a], 0.0, 1e-6);
            while x[b] - p > 1e-9 * x[b] {
                p += dt * (y[b] - curve(p));
                area += (x[b] - p) * dt;
            }
            let tau = area / (x[b] - x[a]);
            assert!(l_eff < slope, "chord {a}: {l_eff} vs {slope}");
            ratios[a] = (l_eff / tau, slope / tau);
            worst_slope = worst_slope.max((slope / tau - 1.0).abs());
        }
        assert!(
            ratios[1..].iter().all(|r| (r.0 - 1.0).abs() < 0.03),
            "R from L_eff, from the slope: {ratios:?}"
        );
        assert!(
            worst_slope > 0.05,
            "the slope alone is off by {worst_slope}"
        );
    }

    /// The exact saturated T model at standstill (Krause's 50 hp machine
    /// with an S = 7 curve): each chord's mean lag after an ideal current
    /// step, integrated in time, against the curve's points. The T-model
    /// reading recovers R_r on every valid chord within 2 % (−1.3 and
    /// +0.3 %); the inverse-Γ
    /// chord with the chord-slope referral (the former method) is off by
    /// more than 5 % on the knee's chord.
    #[test]
    fn chords_read_against_the_t_model_recover_r_r() {
        let (r_r, l_m0, l_ls, l_lr, beta, s) = (0.228, 0.048019, 0.000801, 0.000801, 0.8957, 7.0);
        let i_m = |p: f64| p / l_m0 * (1.0 + libm::pow(beta * p, s));
        let l_inc = |p: f64| l_m0 / (1.0 + (s + 1.0) * libm::pow(beta * p, s));
        let solve = |f: &dyn Fn(f64) -> f64, v: f64| {
            let (mut lo, mut hi) = (0.0, 5.0);
            for _ in 0..80 {
                let m = 0.5 * (lo + hi);
                if f(m) < v { lo = m } else { hi = m }
            }
            0.5 * (lo + hi)
        };
        let n = 6;
        let i_top = 79.34;
        let mut c = Curve {
            n,
            ..Curve::default()
        };
        for k in 0..n {
            c.i[k] = i_top * (k + 1) as f64 / n as f64;
        }
        // L_σ at the first injection's bias, I_max/2.
        let p_b = solve(&i_m, c.i[n / 2 - 1]);
        let l_par = l_inc(p_b) * l_lr / (l_inc(p_b) + l_lr);
        let l_sigma = l_ls + l_par;
        for k in 0..n {
            c.psi[k] = solve(&i_m, c.i[k]) - l_par * c.i[k];
        }
        let mut slope_error = 0.0f64;
        for k in 1..n {
            let (i1, p_end) = (c.i[k], solve(&i_m, c.i[k]));
            let (mut p_r, mut area) = (solve(&i_m, c.i[k - 1]), 0.0);
            let dt = (l_lr + l_inc(p_r)) / r_r / 4000.0;
            loop {
                let p = solve(&|m: f64| l_lr * (i_m(m) - i1) + m, p_r);
                area += (p_end - p) * dt;
                if p_end - p < 1e-10 {
                    break;
                }
                p_r -= r_r * (i_m(p) - i1) * dt;
            }
            let d_psi = c.psi[k] - c.psi[k - 1];
            c.tau[k] = area / d_psi;
            if k == 1 {
                let mut x = [0.0; KNOTS];
                let mut y = [0.0; KNOTS];
                x[1..=n].copy_from_slice(&c.psi[..n]);
                y[1..=n].copy_from_slice(&c.i[..n]);
                let h = Monotone::new(&x, &y, n + 1).unwrap();
                let k_inc = rotor_ratio(d_psi / (c.i[1] - c.i[0]), l_lr);
                let old = h.effective_inductance(1, 2) / c.tau[1] / (k_inc * k_inc);
                slope_error = (old / r_r - 1.0).abs();
            }
        }
        let mut per_chord = [0.0; LEVELS_MAX];
        let d_psi = |k: usize| c.psi[k] - c.psi[k - 1];
        let largest = (1..n).map(d_psi).fold(0.0, f64::max);
        for k in (1..n).filter(|&k| d_psi(k) >= MIN_CHORD_FLUX * largest) {
            // Each chord alone: the others' lags made invalid.
            let mut one = c;
            for j in 1..n {
                if j != k {
                    one.tau[j] = -1.0;
                }
            }
            one.rotor_resistance(l_sigma - l_ls, l_lr).unwrap();
            per_chord[k] = one.r_rotor / r_r - 1.0;
        }
        assert!(
            per_chord[1..n].iter().all(|e| e.abs() < 0.02),
            "per chord R_r errors {per_chord:?}"
        );
        assert!(
            slope_error > 0.05,
            "former method's knee chord: {slope_error}"
        );
    }
}
