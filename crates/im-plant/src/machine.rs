//! The induction machine in the stationary αβ frame.
//!
//! # Model
//! T-equivalent circuit, stator quantities, amplitude-invariant space vectors
//! (|x| is the phase peak; powers carry the factor 3/2). States are the stator
//! and rotor flux linkages ψ_s, ψ_r, so that a change of any parameter at any
//! time leaves the states continuous:
//!
//! dψ_s/dt = v_s − R_s i_s
//! dψ_r/dt = −R_r i_r + jω ψ_r,          ω = n_p Ω
//! [i_s; i_r] = [L_s L_m; L_m L_r]⁻¹ [ψ_s; ψ_r]
//! T_e = (3/2) n_p Im(ψ_s* i_s) = (3/2) n_p (L_m/L_r) Im(ψ_r* i_s)  (2)
//!
//! # Equivalent parameter sets
//! The T-model has one parameter more than the terminal behaviour fixes: a
//! rotor turns ratio a rescales ψ_r → aψ_r, i_r → i_r/a and gives magnetizing
//! a·L_m, stator leakage L_s − a·L_m, rotor leakage a²L_r − a·L_m and rotor
//! resistance a²R_r. The Γ model takes a = L_s/L_m (no stator leakage), the
//! inverse-Γ model a = L_m/L_r (no rotor leakage). The conversions below are
//! exact; going back to a T-model needs the turns ratio (or L_m) as input.

use crate::error::{PlantParamError, check, positive};
use crate::saturation::Saturation;

/// T-model parameters, referred to the stator.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MachineParams {
    /// Stator resistance R_s (Ω).
    pub r_s: f64,
    /// Rotor resistance R_r (Ω).
    pub r_r: f64,
    /// Stator self-inductance L_s (H).
    pub l_s: f64,
    /// Rotor self-inductance L_r (H).
    pub l_r: f64,
    /// Magnetizing inductance L_m (H), L_m² < L_s L_r.
    pub l_m: f64,
    /// Pole pairs n_p.
    pub n_p: u32,
    /// Saturation of the main flux path (`None`: the linear machine). With
    /// it, `l_m` is the unsaturated L_m0 and the leakages L_s − L_m0 and
    /// L_r − L_m0 stay constant ([`crate::saturation`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub saturation: Option<Saturation>,
}

/// Γ-model parameters (no stator leakage).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GammaParams {
    /// Stator resistance R_s (Ω).
    pub r_s: f64,
    /// Magnetizing inductance L_M = L_s (H).
    pub l_m: f64,
    /// Rotor-side leakage L_σ = L_s(L_s L_r/L_m² − 1) (H).
    pub l_sigma: f64,
    /// Rotor resistance R_R = (L_s/L_m)² R_r (Ω).
    pub r_r: f64,
    /// Pole pairs.
    pub n_p: u32,
}

/// Inverse-Γ-model parameters (no rotor leakage).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseGammaParams {
    /// Stator resistance R_s (Ω).
    pub r_s: f64,
    /// Stator-side leakage L_σ = σL_s = L_s − L_m²/L_r (H).
    pub l_sigma: f64,
    /// Magnetizing inductance L_M = L_m²/L_r (H).
    pub l_m: f64,
    /// Rotor resistance R_R = (L_m/L_r)² R_r (Ω).
    pub r_r: f64,
    /// Pole pairs.
    pub n_p: u32,
}

impl MachineParams {
    /// The paper's motor (docs/design.md §2).
    pub const PAPER: Self = Self {
        r_s: 1.84,
        r_r: 1.84,
        l_s: 0.17,
        l_r: 0.17,
        l_m: 0.16,
        n_p: 2,
        saturation: None,
    };

    /// Validates and derives the model constants.
    pub fn try_build(&self) -> Result<Machine, PlantParamError> {
        let r_s = positive("r_s", self.r_s)?;
        let r_r = positive("r_r", self.r_r)?;
        let l_s = positive("l_s", self.l_s)?;
        let l_r = positive("l_r", self.l_r)?;
        let l_m = positive("l_m", self.l_m)?;
        check(
            "l_m",
            l_m,
            l_m * l_m < l_s * l_r * (1.0 - 1e-9),
            "below sqrt(l_s * l_r)",
        )?;
        if self.n_p == 0 || self.n_p > 64 {
            return Err(PlantParamError {
                path: crate::error::PlantParamPath::from_dotted("n_p"),
                value: self.n_p as f64,
                requirement: "an integer in 1..=64",
            });
        }
        let det = l_s * l_r - l_m * l_m;
        let sat = match self.saturation {
            None => None,
            Some(curve) => Some(SatModel::new(curve, l_s, l_r, l_m)?),
        };
        Ok(Machine {
            params: *self,
            r_s,
            r_r,
            inv_det_l_r: l_r / det,
            inv_det_l_s: l_s / det,
            inv_det_l_m: l_m / det,
            n_p: self.n_p as f64,
            sat,
        })
    }

    /// The exact Γ-model equivalent.
    pub fn to_gamma(&self) -> GammaParams {
        let a = self.l_s / self.l_m;
        GammaParams {
            r_s: self.r_s,
            l_m: a * self.l_m,
            l_sigma: a * a * self.l_r - a * self.l_m,
            r_r: a * a * self.r_r,
            n_p: self.n_p,
        }
    }

    /// The exact inverse-Γ-model equivalent.
    pub fn to_inverse_gamma(&self) -> InverseGammaParams {
        let a = self.l_m / self.l_r;
        InverseGammaParams {
            r_s: self.r_s,
            l_sigma: self.l_s - a * self.l_m,
            l_m: a * self.l_m,
            r_r: a * a * self.r_r,
            n_p: self.n_p,
        }
    }

    /// A T-model with the terminal behaviour of the Γ model `g` and the
    /// rotor-side magnetizing inductance `l_m` (H), 0 < l_m ≤ L_M: the
    /// stator leakage is then L_M − l_m.
    pub fn from_gamma(g: &GammaParams, l_m: f64) -> Result<Self, PlantParamError> {
        let l_m = check("l_m", l_m, l_m > 0.0 && l_m <= g.l_m, "in (0, L_M]")?;
        // Γ is the T-model with a = L_s/L_m; undo it: a' = l_m/L_M.
        let b = l_m / g.l_m;
        Ok(Self {
            r_s: g.r_s,
            r_r: b * b * g.r_r,
            l_s: g.l_m,
            l_r: b * b * (g.l_m + g.l_sigma),
            l_m,
            n_p: g.n_p,
            saturation: None,
        })
    }

    /// A T-model with the terminal behaviour of the inverse-Γ model `ig` and
    /// the magnetizing inductance `l_m` (H), L_M ≤ l_m ≤ L_σ + L_M so that
    /// both leakages are non-negative.
    pub fn from_inverse_gamma(ig: &InverseGammaParams, l_m: f64) -> Result<Self, PlantParamError> {
        // Inverse-Γ is the T-model (L_s = L_σ + L_M, L_r' = L_M, L_m' = L_M).
        // A turns ratio b rescales the rotor to L_m = b·L_M, L_r = b²·L_M.
        let l_m = check(
            "l_m",
            l_m,
            l_m >= ig.l_m && l_m <= ig.l_sigma + ig.l_m,
            "in [L_M, L_sigma + L_M]",
        )?;
        let b = l_m / ig.l_m;
        Ok(Self {
            r_s: ig.r_s,
            r_r: b * b * ig.r_r,
            l_s: ig.l_sigma + ig.l_m,
            l_r: b * b * ig.l_m,
            l_m,
            n_p: ig.n_p,
            saturation: None,
        })
    }

    /// Total leakage factor σ = 1 − L_m²/(L_s L_r).
    pub fn sigma(&self) -> f64 {
        1.0 - self.l_m * self.l_m / (self.l_s * self.l_r)
    }

    /// Rotor time constant T_r = L_r/R_r (s).
    pub fn t_r(&self) -> f64 {
        self.l_r / self.r_r
    }
}

/// Validated machine parameters with the inverse inductance matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Machine {
    params: MachineParams,
    r_s: f64,
    r_r: f64,
    /// L_r/D, L_s/D, L_m/D with D = L_s L_r − L_m².
    inv_det_l_r: f64,
    inv_det_l_s: f64,
    inv_det_l_m: f64,
    n_p: f64,
    /// The saturated magnetizing branch, if any.
    sat: Option<SatModel>,
}

/// The constants of the saturated branch.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SatModel {
    curve: Saturation,
    /// L_m0 (H).
    l_m0: f64,
    /// Leakages L_ls, L_lr (H), each ≥ 0 (0: the Γ or inverse-Γ form).
    l_ls: f64,
    l_lr: f64,
    /// 1/L_ls + 1/L_lr + 1/L_m0 (both leakages positive).
    c_full: f64,
    /// 1/L_lr + 1/L_m0 (the open stator).
    c_open: f64,
}

impl SatModel {
    fn new(curve: Saturation, l_s: f64, l_r: f64, l_m: f64) -> Result<Self, PlantParamError> {
        curve.validate().map_err(|e| e.within("saturation"))?;
        // A leakage below 1e-9 of L_m is taken as none (the Γ or inverse-Γ
        // form); a negative one has no meaning once L_m saturates.
        let leak = |l: f64| if l - l_m < 1e-9 * l_m { 0.0 } else { l - l_m };
        check(
            "l_m",
            l_m,
            l_m <= l_s * (1.0 + 1e-9) && l_m <= l_r * (1.0 + 1e-9),
            "at most l_s and l_r when saturated (non-negative leakages)",
        )?;
        let l_ls = leak(l_s);
        let l_lr = leak(l_r);
        let inv = |l: f64| if l > 0.0 { 1.0 / l } else { 0.0 };
        Ok(Self {
            curve,
            l_m0: l_m,
            l_ls,
            l_lr,
            c_full: inv(l_ls) + inv(l_lr) + 1.0 / l_m,
            c_open: inv(l_lr) + 1.0 / l_m,
        })
    }

    /// i_m of the magnetizing flux ψ_m (vector).
    #[inline(always)]
    fn i_m(&self, psi_m: [f64; 2]) -> [f64; 2] {
        let x = libm::sqrt(psi_m[0] * psi_m[0] + psi_m[1] * psi_m[1]);
        let g = self.curve.current(self.l_m0, x);
        if x > 0.0 {
            [g * psi_m[0] / x, g * psi_m[1] / x]
        } else {
            [0.0, 0.0]
        }
    }

    /// The vector of magnitude `solve(c, |w|/scale)` along `w`, the solver
    /// started at `start` (see [`Saturation::solve_from`]); also the start
    /// for the next call.
    #[inline(always)]
    fn along_from(&self, w: [f64; 2], scale: f64, c: f64, start: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let n = libm::sqrt(w[0] * w[0] + w[1] * w[1]);
        if !(n > 0.0) {
            return ([0.0, 0.0], start);
        }
        let (x, next) = self.curve.solve_from(self.l_m0, c, n * scale, start);
        ([w[0] * x / n, w[1] * x / n], next)
    }

    /// [`SatMachine::along_from`] from the cold start.
    #[inline(always)]
    fn along(&self, w: [f64; 2], scale: f64, c: f64) -> [f64; 2] {
        self.along_from(w, scale, c, [f64::NAN; 2]).0
    }

    /// The magnetizing flux ψ_m of the state, the solver started at
    /// `start`; and the start for the next call.
    #[inline(always)]
    fn psi_m_from(&self, x: &Fluxes, start: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        if self.l_ls == 0.0 {
            (x.psi_s, start)
        } else if self.l_lr == 0.0 {
            (x.psi_r, start)
        } else {
            let (a, b) = (1.0 / self.l_ls, 1.0 / self.l_lr);
            let w = [
                a * x.psi_s[0] + b * x.psi_r[0],
                a * x.psi_s[1] + b * x.psi_r[1],
            ];
            self.along_from(w, 1.0, self.c_full, start)
        }
    }

    /// The magnetizing flux ψ_m of the state.
    #[inline(always)]
    fn psi_m(&self, x: &Fluxes) -> [f64; 2] {
        self.psi_m_from(x, [f64::NAN; 2]).0
    }

    /// The currents and ψ_m of the state (the solver started at `start`),
    /// and the start for the next call.
    #[inline(always)]
    fn currents(&self, x: &Fluxes, start: [f64; 2]) -> (Currents, [f64; 2], [f64; 2]) {
        let (m, next) = self.psi_m_from(x, start);
        // i_m only where a leakage is zero (the T model's currents follow
        // from the fluxes alone; the curve costs a power per call).
        let c = if self.l_ls == 0.0 {
            let i_m = self.i_m(m);
            let i_r = [
                (x.psi_r[0] - m[0]) / self.l_lr,
                (x.psi_r[1] - m[1]) / self.l_lr,
            ];
            Currents {
                i_s: [i_m[0] - i_r[0], i_m[1] - i_r[1]],
                i_r,
            }
        } else if self.l_lr == 0.0 {
            let i_m = self.i_m(m);
            let i_s = [
                (x.psi_s[0] - m[0]) / self.l_ls,
                (x.psi_s[1] - m[1]) / self.l_ls,
            ];
            Currents {
                i_s,
                i_r: [i_m[0] - i_s[0], i_m[1] - i_s[1]],
            }
        } else {
            Currents {
                i_s: [
                    (x.psi_s[0] - m[0]) / self.l_ls,
                    (x.psi_s[1] - m[1]) / self.l_ls,
                ],
                i_r: [
                    (x.psi_r[0] - m[0]) / self.l_lr,
                    (x.psi_r[1] - m[1]) / self.l_lr,
                ],
            }
        };
        (c, m, next)
    }

    /// ψ_m with the stator open (i_s = 0) for the rotor flux ψ_r.
    #[inline(always)]
    fn psi_m_open(&self, psi_r: [f64; 2]) -> [f64; 2] {
        if self.l_lr == 0.0 {
            psi_r
        } else {
            self.along(psi_r, 1.0 / self.l_lr, self.c_open)
        }
    }
}

/// The machine's electrical state: flux linkages (Wb, αβ).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fluxes {
    /// Stator flux ψ_s (α, β).
    pub psi_s: [f64; 2],
    /// Rotor flux ψ_r (α, β), T-model.
    pub psi_r: [f64; 2],
}

/// Currents from fluxes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Currents {
    /// Stator current i_s (α, β) (A).
    pub i_s: [f64; 2],
    /// Rotor current i_r (α, β) (A), T-model.
    pub i_r: [f64; 2],
}

impl Machine {
    /// The parameters.
    pub fn params(&self) -> &MachineParams {
        &self.params
    }

    /// Pole pairs as `f64`.
    pub fn n_p(&self) -> f64 {
        self.n_p
    }

    /// Stator and rotor currents of the fluxes `x`.
    #[inline(always)]
    pub fn currents(&self, x: &Fluxes) -> Currents {
        self.currents_from(x, [f64::NAN; 2]).0
    }

    /// [`Machine::currents`] with the saturation's solver started where a
    /// nearby state's call left it, e.g. the previous integration stage's
    /// (`[NaN; 2]`: the cold start; see [`Saturation::solve_from`]); also
    /// returns the start for the next call. The currents are the same to
    /// within 10⁻¹⁶ of their size.
    #[inline(always)]
    pub fn currents_from(&self, x: &Fluxes, start: [f64; 2]) -> (Currents, [f64; 2]) {
        if let Some(sat) = &self.sat {
            let (c, _, next) = sat.currents(x, start);
            return (c, next);
        }
        let c = Currents {
            i_s: [
                self.inv_det_l_r * x.psi_s[0] - self.inv_det_l_m * x.psi_r[0],
                self.inv_det_l_r * x.psi_s[1] - self.inv_det_l_m * x.psi_r[1],
            ],
            i_r: [
                self.inv_det_l_s * x.psi_r[0] - self.inv_det_l_m * x.psi_s[0],
                self.inv_det_l_s * x.psi_r[1] - self.inv_det_l_m * x.psi_s[1],
            ],
        };
        (c, start)
    }

    /// Electromagnetic torque (2) (N·m).
    #[inline(always)]
    pub fn torque(&self, x: &Fluxes, i: &Currents) -> f64 {
        1.5 * self.n_p * (x.psi_s[0] * i.i_s[1] - x.psi_s[1] * i.i_s[0])
    }

    /// dψ/dt for the stator voltage `v_s` (V, αβ) at the electrical rotor
    /// speed `omega_e` (rad/s).
    #[inline(always)]
    pub fn flux_derivative(&self, x: &Fluxes, i: &Currents, v_s: [f64; 2], omega_e: f64) -> Fluxes {
        Fluxes {
            psi_s: [v_s[0] - self.r_s * i.i_s[0], v_s[1] - self.r_s * i.i_s[1]],
            psi_r: [
                -self.r_r * i.i_r[0] - omega_e * x.psi_r[1],
                -self.r_r * i.i_r[1] + omega_e * x.psi_r[0],
            ],
        }
    }

    /// Copper losses (3/2)(R_s|i_s|² + R_r|i_r|²) (W).
    #[inline(always)]
    pub fn copper_loss(&self, i: &Currents) -> f64 {
        1.5 * (self.r_s * (i.i_s[0] * i.i_s[0] + i.i_s[1] * i.i_s[1])
            + self.r_r * (i.i_r[0] * i.i_r[0] + i.i_r[1] * i.i_r[1]))
    }

    /// Stored magnetic energy (3/4)(ψ_s·i_s + ψ_r·i_r) (J).
    pub fn magnetic_energy(&self, x: &Fluxes) -> f64 {
        if let Some(sat) = &self.sat {
            let (i, m, _) = sat.currents(x, [f64::NAN; 2]);
            let n2 = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
            return 0.75 * (sat.l_ls * n2(i.i_s) + sat.l_lr * n2(i.i_r))
                + 1.5 * sat.curve.energy(sat.l_m0, libm::sqrt(n2(m)));
        }
        let i = self.currents(x);
        0.75 * (x.psi_s[0] * i.i_s[0]
            + x.psi_s[1] * i.i_s[1]
            + x.psi_r[0] * i.i_r[0]
            + x.psi_r[1] * i.i_r[1])
    }

    /// The fluxes of the given stator and rotor currents.
    pub fn fluxes_of(&self, i_s: [f64; 2], i_r: [f64; 2]) -> Fluxes {
        if let Some(sat) = &self.sat {
            let i_m = [i_s[0] + i_r[0], i_s[1] + i_r[1]];
            let m = sat.along(i_m, 1.0, 1.0 / sat.l_m0);
            return Fluxes {
                psi_s: [sat.l_ls * i_s[0] + m[0], sat.l_ls * i_s[1] + m[1]],
                psi_r: [sat.l_lr * i_r[0] + m[0], sat.l_lr * i_r[1] + m[1]],
            };
        }
        let p = &self.params;
        Fluxes {
            psi_s: [
                p.l_s * i_s[0] + p.l_m * i_r[0],
                p.l_s * i_s[1] + p.l_m * i_r[1],
            ],
            psi_r: [
                p.l_r * i_r[0] + p.l_m * i_s[0],
                p.l_r * i_r[1] + p.l_m * i_s[1],
            ],
        }
    }

    /// The magnetized steady state at standstill: rotor flux `psi_r` (Wb) on
    /// the α axis, stator current ψ_r/L_m on α, rotor current zero.
    pub fn magnetized(&self, psi_r: f64) -> Fluxes {
        if let Some(sat) = &self.sat {
            let i = sat.curve.current(sat.l_m0, psi_r);
            return self.fluxes_of([i, 0.0], [0.0, 0.0]);
        }
        self.fluxes_of([psi_r / self.params.l_m, 0.0], [0.0, 0.0])
    }

    /// The saturation curve, if the main flux saturates.
    pub fn saturation(&self) -> Option<Saturation> {
        self.sat.map(|s| s.curve)
    }

    /// The magnetizing flux ψ_m (Wb, αβ) of the state `x`: L_m(i_s + i_r).
    pub fn magnetizing_flux(&self, x: &Fluxes) -> [f64; 2] {
        match &self.sat {
            Some(sat) => sat.psi_m(x),
            None => {
                let i = self.currents(x);
                let l_m = self.params.l_m;
                [l_m * (i.i_s[0] + i.i_r[0]), l_m * (i.i_s[1] + i.i_r[1])]
            }
        }
    }

    /// The secant magnetizing inductance |ψ_m|/|i_m| (H) at the flux
    /// magnitude `psi_m` (Wb): L_m for the linear machine.
    pub fn secant_l_m(&self, psi_m: f64) -> f64 {
        match &self.sat {
            Some(sat) => sat.curve.secant(sat.l_m0, psi_m),
            None => self.params.l_m,
        }
    }

    /// The incremental magnetizing inductance d|ψ_m|/d|i_m| (H) at `psi_m`.
    pub fn incremental_l_m(&self, psi_m: f64) -> f64 {
        match &self.sat {
            Some(sat) => sat.curve.incremental(sat.l_m0, psi_m),
            None => self.params.l_m,
        }
    }

    /// With the stator open (i_s = 0): the stator flux and the rotor
    /// current of the rotor flux `psi_r` (Wb, αβ).
    #[inline(always)]
    pub fn open_stator_state(&self, psi_r: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        match &self.sat {
            Some(sat) => {
                let m = sat.psi_m_open(psi_r);
                (m, sat.i_m(m))
            }
            None => {
                let p = &self.params;
                let k = p.l_m / p.l_r;
                (
                    [k * psi_r[0], k * psi_r[1]],
                    [psi_r[0] / p.l_r, psi_r[1] / p.l_r],
                )
            }
        }
    }

    /// The ratio k with i_s·u = 0 ⇔ ψ_s·u = k ψ_r·u at the state `x`:
    /// L_m/L_r, with saturation the secant L_m of the present ψ_m.
    #[inline(always)]
    pub fn stator_rotor_ratio(&self, x: &Fluxes) -> f64 {
        match &self.sat {
            Some(sat) => {
                let m = sat.psi_m(x);
                let l = sat
                    .curve
                    .secant(sat.l_m0, libm::sqrt(m[0] * m[0] + m[1] * m[1]));
                l / (sat.l_lr + l)
            }
            None => self.params.l_m / self.params.l_r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn gamma_and_inverse_gamma_of_the_paper_motor() {
        let p = MachineParams::PAPER;
        let ig = p.to_inverse_gamma();
        assert!(close(ig.l_sigma, 0.17 - 0.16 * 0.16 / 0.17));
        assert!(close(ig.l_m, 0.16 * 0.16 / 0.17));
        assert!(close(ig.r_r, 1.84 * (0.16f64 / 0.17).powi(2)));
        let g = p.to_gamma();
        assert!(close(g.l_m, 0.17));
        assert!(close(g.r_r, 1.84 * (0.17f64 / 0.16).powi(2)));
    }

    #[test]
    fn conversions_round_trip() {
        let p = MachineParams::PAPER;
        let back = MachineParams::from_gamma(&p.to_gamma(), p.l_m).unwrap();
        for (a, b) in [
            (back.r_s, p.r_s),
            (back.r_r, p.r_r),
            (back.l_s, p.l_s),
            (back.l_r, p.l_r),
            (back.l_m, p.l_m),
        ] {
            assert!(close(a, b), "{a} vs {b}");
        }
        let back = MachineParams::from_inverse_gamma(&p.to_inverse_gamma(), p.l_m).unwrap();
        for (a, b) in [
            (back.r_r, p.r_r),
            (back.l_s, p.l_s),
            (back.l_r, p.l_r),
            (back.l_m, p.l_m),
        ] {
            assert!(close(a, b), "{a} vs {b}");
        }
    }

    #[test]
    fn parameters_are_validated_by_name() {
        let mut p = MachineParams::PAPER;
        p.l_m = 0.2;
        assert_eq!(p.try_build().unwrap_err().path, "l_m");
        let mut p = MachineParams::PAPER;
        p.r_r = f64::NAN;
        assert_eq!(p.try_build().unwrap_err().path, "r_r");
        let mut p = MachineParams::PAPER;
        p.n_p = 0;
        assert_eq!(p.try_build().unwrap_err().path, "n_p");
    }

    #[test]
    fn torque_of_the_rated_flux_and_7_a() {
        // ψ_r = 0.99 Wb on α, i_s = (6.1875, 7): T = (3/2) n_p (L_m/L_r) ψ_r i_sq.
        let m = MachineParams::PAPER.try_build().unwrap();
        let i_s = [6.1875, 7.0];
        // Steady orientation: i_r = (ψ_r − L_m i_s)/L_r with ψ_r = (0.99, 0).
        let i_r = [(0.99 - 0.16 * i_s[0]) / 0.17, (0.0 - 0.16 * i_s[1]) / 0.17];
        let x = m.fluxes_of(i_s, i_r);
        let i = m.currents(&x);
        assert!((i.i_s[0] - i_s[0]).abs() < 1e-12 && (i.i_s[1] - i_s[1]).abs() < 1e-12);
        let t = m.torque(&x, &i);
        assert!(
            (t - 1.5 * 2.0 * (0.16 / 0.17) * 0.99 * 7.0).abs() < 1e-9,
            "{t}"
        );
    }
}
