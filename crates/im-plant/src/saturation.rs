//! Saturation of the main flux path.
//!
//! # Form
//! The magnetizing branch of the T-model carries the magnetizing flux ψ_m
//! and the magnetizing current i_m = i_s + i_r, collinear (the saturation is
//! isotropic: no saliency, no cross-saturation). Its curve is the power form
//! measured on a 2.2 kW machine by Qu, Ranta, Hinkkanen and Luomi,
//! "Loss-minimizing flux level control of induction motor drives", IEEE
//! Trans. Ind. Appl. 48(3), 2012, §II (the secant inductance
//! L(ψ) = L_u/(1 + (β|ψ|)^S)), written as current of flux:
//!
//! i_m(ψ_m) = ψ_m/L_m0 · (1 + (β|ψ_m|)^S)
//!
//! with L_m0 the unsaturated magnetizing inductance (the machine's `l_m`),
//! β (1/Wb) the inverse of the flux where the inductance has halved, and
//! the exponent S. The secant and incremental inductances are
//!
//! L_sec(ψ) = |ψ|/|i_m| = L_m0/(1 + (βψ)^S)
//! L_inc(ψ) = dψ/di_m   = L_m0/(1 + (S + 1)(βψ)^S)
//!
//! With both leakages positive the fluxes give
//! ψ_s/L_ls + ψ_r/L_lr = ψ_m (1/L_ls + 1/L_lr) + i_m(ψ_m), so ψ_m lies along
//! w = ψ_s/L_ls + ψ_r/L_lr and its magnitude x solves the scalar equation
//! c·x + (β x)^S x/L_m0 = |w|, c = 1/L_ls + 1/L_lr + 1/L_m0. The left side is
//! convex and increasing in x ≥ 0, so Newton's method started above the
//! root (at the smaller of the linear solution |w|/c and the fully
//! saturated one) decreases monotonically to it. With no stator leakage
//! (the Γ form, as in the cited paper) ψ_m = ψ_s; with no rotor leakage
//! (the inverse-Γ form) ψ_m = ψ_r.

use crate::error::{PlantParamError, check, positive};

/// The main-flux saturation curve i_m(ψ_m) = ψ_m/L_m0·(1 + (β|ψ_m|)^S).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Saturation {
    /// β (1/Wb): at |ψ_m| = 1/β the secant inductance is L_m0/2.
    pub beta: f64,
    /// The exponent S (dimensionless), 1 ≤ S ≤ 30.
    pub s: f64,
}

impl Saturation {
    /// Validates the curve (paths relative to the saturation table).
    pub fn validate(&self) -> Result<(), PlantParamError> {
        positive("beta", self.beta)?;
        check("s", self.s, self.s >= 1.0 && self.s <= 30.0, "in [1, 30]")?;
        Ok(())
    }

    /// The secant inductance ψ/i_m (H) at the flux magnitude `psi` (Wb) for
    /// the unsaturated inductance `l_m0` (H).
    pub fn secant(&self, l_m0: f64, psi: f64) -> f64 {
        l_m0 / (1.0 + self.excess(psi))
    }

    /// The incremental inductance dψ/di_m (H) at `psi` (Wb).
    pub fn incremental(&self, l_m0: f64, psi: f64) -> f64 {
        l_m0 / (1.0 + (self.s + 1.0) * self.excess(psi))
    }

    /// The magnetizing current magnitude (A) at the flux magnitude `psi`.
    pub fn current(&self, l_m0: f64, psi: f64) -> f64 {
        psi * (1.0 + self.excess(psi)) / l_m0
    }

    /// (β|ψ|)^S, as exp(S·ln(β|ψ|)): within a few ulp of `pow` and well
    /// under half its cost (the plant evaluates it some hundred times per
    /// PWM period on a saturated machine).
    #[inline(always)]
    fn excess(&self, psi: f64) -> f64 {
        let y = self.beta * libm::fabs(psi);
        if !(y > 0.0) {
            return 0.0;
        }
        libm::exp(self.s * libm::log(y))
    }

    /// The energy ∫₀^ψ i_m dψ (J per unit of the 3/2 factor: multiply by
    /// 3/2 for the machine) stored in the branch at the flux `psi` (Wb).
    pub fn energy(&self, l_m0: f64, psi: f64) -> f64 {
        let x = libm::fabs(psi);
        (0.5 * x * x + x * x * self.excess(x) / (self.s + 2.0)) / l_m0
    }

    /// The flux magnitude x ≥ 0 with c·x + (βx)^S·x/L_m0 = r, for r ≥ 0 and
    /// c ≥ 1/L_m0, by Newton's method. The left side f is convex and
    /// increasing, so from any start every iterate after the first lies at
    /// or above the root and they decrease to it; the start is the linear
    /// solution, or the fully saturated one where that is lower. The
    /// iteration stops once a step is under 10⁻⁹ of x: the error after it is
    /// at most (S/2)·(step/x)²·x (f''/2f' ≤ S/2x), under 2·10⁻¹⁷ of x.
    pub fn solve(&self, l_m0: f64, c: f64, r: f64) -> f64 {
        self.solve_from(l_m0, c, r, [f64::NAN; 2]).0
    }

    /// [`Saturation::solve`] started at a point `(x₀, (βx₀)^S)` that an
    /// earlier call returned (for a nearby `r`, e.g. the previous
    /// integration stage's); NaN: the cold start. Returns the root and the
    /// last point the curve was evaluated at, the start for the next call.
    /// Near the root one step, and one evaluation of the curve, or none,
    /// suffice, where the cold start takes four or five.
    pub fn solve_from(&self, l_m0: f64, c: f64, r: f64, start: [f64; 2]) -> (f64, [f64; 2]) {
        if !(r > 0.0) {
            return (0.0, [f64::NAN; 2]);
        }
        let inv_l = 1.0 / l_m0;
        // A start above the linear solution r/c (itself above the root) is
        // stale: from far above Newton closes only by S/(S + 1) per step.
        let warm = start[0] > 0.0 && start[0] <= r / c && start[1] >= 0.0;
        let (mut x, mut e) = if warm {
            (start[0], start[1])
        } else {
            let x = r / c;
            (x, self.excess(x))
        };
        if !warm && e > 1.0 {
            // Deep in saturation: the saturated solution (βx)^S·x/L_m0 = r
            // is the closer upper bound.
            let x_sat =
                libm::exp((libm::log(r * l_m0) - self.s * libm::log(self.beta)) / (self.s + 1.0));
            if x_sat < x {
                x = x_sat;
                e = self.excess(x);
            }
        }
        let mut last = [x, e];
        for _ in 0..60 {
            let f = c * x + e * x * inv_l - r;
            let df = c + (self.s + 1.0) * e * inv_l;
            let step = f / df;
            x -= step;
            if !(libm::fabs(step) > 1e-9 * x) {
                break;
            }
            e = self.excess(x);
            last = [x, e];
        }
        (x, last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAT: Saturation = Saturation { beta: 0.84, s: 7.0 };

    #[test]
    fn the_solver_inverts_the_curve() {
        // c = 1/L_m0 is the bare branch: x solves i_m(x) = r.
        for psi in [0.0, 1e-6, 0.3, 0.9, 1.19, 1.5, 3.0] {
            let r = SAT.current(0.34, psi);
            let x = SAT.solve(0.34, 1.0 / 0.34, r);
            assert!((x - psi).abs() <= 1e-13 * psi.max(1e-3), "{psi}: {x}");
        }
    }

    #[test]
    fn the_solver_finds_the_root_from_any_start() {
        // Warm starts near the root, far below it, stale above it, and the
        // point an earlier call returned: the same root.
        let (l0, c) = (0.34, 1.0 / 0.01 + 1.0 / 0.012 + 1.0 / 0.34);
        for psi in [1e-4, 0.3, 0.9, 1.19, 1.5, 3.0] {
            let r = c * psi + SAT.current(l0, psi) - psi / l0;
            let cold = SAT.solve(l0, c, r);
            for x0 in [psi * 0.999, psi * 1.001, 1e-3 * psi, 1e3 * psi, 1e-300] {
                let e0 = (SAT.beta * x0).powf(SAT.s);
                let (x, next) = SAT.solve_from(l0, c, r, [x0, e0]);
                assert!(
                    (x - cold).abs() <= 1e-14 * cold,
                    "{psi} from {x0}: {x} vs {cold}"
                );
                let (again, _) = SAT.solve_from(l0, c, r, next);
                assert!((again - cold).abs() <= 1e-14 * cold, "{psi}: {again}");
            }
        }
    }

    #[test]
    fn secant_and_incremental_inductances() {
        let l0 = 0.34;
        // At ψ = 1/β the secant inductance has halved.
        assert!((SAT.secant(l0, 1.0 / 0.84) - 0.17).abs() < 1e-15);
        // The incremental inductance is the slope of the curve.
        for psi in [0.2, 0.8, 1.1, 1.4] {
            let d = 1e-6;
            let slope = 2.0 * d / (SAT.current(l0, psi + d) - SAT.current(l0, psi - d));
            let inc = SAT.incremental(l0, psi);
            assert!((slope - inc).abs() < 1e-8 * inc, "{psi}: {slope} vs {inc}");
            assert!(inc < SAT.secant(l0, psi));
        }
        // The energy is the integral of the current.
        let (a, b) = (0.5, 1.2);
        let n = 2000;
        let h = (b - a) / n as f64;
        let mut simpson = SAT.current(l0, a) + SAT.current(l0, b);
        for k in 1..n {
            let w = if k % 2 == 1 { 4.0 } else { 2.0 };
            simpson += w * SAT.current(l0, a + k as f64 * h);
        }
        simpson *= h / 3.0;
        let de = SAT.energy(l0, b) - SAT.energy(l0, a);
        assert!((de - simpson).abs() < 1e-10 * de, "{de} vs {simpson}");
    }

    #[test]
    fn the_curve_is_validated_by_name() {
        let bad = Saturation { beta: -1.0, s: 7.0 };
        assert_eq!(bad.validate().unwrap_err().path, "beta");
        let bad = Saturation { beta: 1.0, s: 0.5 };
        assert_eq!(bad.validate().unwrap_err().path, "s");
        let bad = Saturation {
            beta: 1.0,
            s: f64::NAN,
        };
        assert_eq!(bad.validate().unwrap_err().path, "s");
    }
}
