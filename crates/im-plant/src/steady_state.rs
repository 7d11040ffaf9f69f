//! The steady-state equivalent circuit, for validating the dynamic model.
//!
//! Per phase, with peak phasors (amplitude-invariant space vectors) at the
//! stator angular frequency ω_s and slip s:
//!
//! Z = R_s + jω_s(L_s − L_m) + jω_s L_m ∥ (R_r/s + jω_s(L_r − L_m)),
//! I_s = V/Z, I_r = I_s·jω_s L_m/(jω_s L_r + R_r/s),
//! T = (3/2)·n_p·|I_r|²·R_r/(s·ω_s).
//!
//! With main-flux saturation the magnetizing flux has a constant magnitude
//! in the sinusoidal steady state, so the machine is exactly the linear
//! circuit with L_m the secant inductance at that flux (the leakages
//! unchanged). The flux magnitude x is the fixed point of
//! x = |ψ_m| of the circuit with L_m = L_sec(x); the right side decreases
//! in x, so bisection on [0, the unsaturated circuit's |ψ_m|] finds it.

use nalgebra::Complex;

use crate::machine::MachineParams;

/// |z| with libm (num-complex's `norm` needs std).
trait SqrtLibm {
    fn sqrt_libm(self) -> f64;
}

impl SqrtLibm for f64 {
    fn sqrt_libm(self) -> f64 {
        libm::sqrt(self)
    }
}

/// The steady state at one slip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// Slip s.
    pub slip: f64,
    /// Stator current, phase peak (A).
    pub i_s: f64,
    /// Rotor current, phase peak (A), T-model.
    pub i_r: f64,
    /// Electromagnetic torque (N·m).
    pub torque: f64,
    /// Mechanical speed (rad/s).
    pub omega_m: f64,
    /// Power factor cos φ.
    pub power_factor: f64,
    /// Rotor flux, peak (Wb), T-model.
    pub psi_r: f64,
    /// Magnetizing flux, peak (Wb).
    pub psi_m: f64,
    /// The magnetizing inductance of this point (H): L_m, or with
    /// saturation the secant L_m at `psi_m`.
    pub l_m: f64,
}

/// The equivalent circuit of a machine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquivalentCircuit {
    /// The machine.
    pub machine: MachineParams,
}

impl EquivalentCircuit {
    /// The circuit of `machine`.
    pub fn new(machine: MachineParams) -> Self {
        Self { machine }
    }

    /// The steady state at slip `slip` (≠ 0) for the phase peak voltage
    /// `v` (V) at `omega_s` (rad/s).
    pub fn at_slip(&self, v: f64, omega_s: f64, slip: f64) -> OperatingPoint {
        let Some(curve) = self.machine.saturation else {
            return self.linear_at_slip(&self.machine, v, omega_s, slip);
        };
        let m = &self.machine;
        let (l_ls, l_lr, l_m0) = (m.l_s - m.l_m, m.l_r - m.l_m, m.l_m);
        let with = |l_m: f64| MachineParams {
            l_s: l_ls + l_m,
            l_r: l_lr + l_m,
            l_m,
            saturation: None,
            ..*m
        };
        let circuit = |x: f64| {
            self.linear_at_slip(&with(curve.secant(l_m0, x)), v, omega_s, slip)
                .psi_m
        };
        let (mut lo, mut hi) = (0.0, circuit(0.0));
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if circuit(mid) > mid {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        let x = 0.5 * (lo + hi);
        self.linear_at_slip(&with(curve.secant(l_m0, x)), v, omega_s, slip)
    }

    fn linear_at_slip(&self, p: &MachineParams, v: f64, omega_s: f64, slip: f64) -> OperatingPoint {
        let j = Complex::new(0.0, 1.0);
        let z_m = j * (omega_s * p.l_m);
        let z_r = Complex::new(p.r_r / slip, omega_s * (p.l_r - p.l_m));
        let z = Complex::new(p.r_s, omega_s * (p.l_s - p.l_m)) + z_m * z_r / (z_m + z_r);
        let i_s = Complex::new(v, 0.0) / z;
        let i_r = i_s * z_m / (z_m + z_r);
        let ir2 = i_r.norm_sqr();
        let torque = 1.5 * p.n_p as f64 * ir2 * p.r_r / (slip * omega_s);
        // ψ_r = L_r i_r' + L_m i_s with the rotor current flowing into the
        // rotor: i_r' = −i_r.
        let psi_r = i_s * p.l_m - i_r * p.l_r;
        OperatingPoint {
            slip,
            i_s: i_s.norm_sqr().sqrt_libm(),
            i_r: i_r.norm_sqr().sqrt_libm(),
            torque,
            omega_m: (1.0 - slip) * omega_s / p.n_p as f64,
            power_factor: i_s.re / i_s.norm_sqr().sqrt_libm(),
            psi_r: psi_r.norm_sqr().sqrt_libm(),
            psi_m: ((i_s - i_r) * p.l_m).norm_sqr().sqrt_libm(),
            l_m: p.l_m,
        }
    }

    /// The breakdown (pull-out) point for motoring, by golden-section search
    /// on s ∈ (0, 1].
    pub fn breakdown(&self, v: f64, omega_s: f64) -> OperatingPoint {
        let f = |s: f64| self.at_slip(v, omega_s, s).torque;
        let (mut a, mut b) = (1e-6, 1.0);
        let g = 0.618_033_988_749_894_9;
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        for _ in 0..200 {
            if f(c) > f(d) {
                b = d;
            } else {
                a = c;
            }
            c = b - g * (b - a);
            d = a + g * (b - a);
            if b - a < 1e-14 {
                break;
            }
        }
        self.at_slip(v, omega_s, 0.5 * (a + b))
    }

    /// The motoring steady state where the torque equals `load(Ω)` (N·m), on
    /// the stable branch between no load and breakdown; `None` if the load
    /// exceeds the breakdown torque.
    pub fn operating_point(
        &self,
        v: f64,
        omega_s: f64,
        load: impl Fn(f64) -> f64,
    ) -> Option<OperatingPoint> {
        let bd = self.breakdown(v, omega_s);
        let excess = |s: f64| {
            let op = self.at_slip(v, omega_s, s);
            op.torque - load(op.omega_m)
        };
        let (mut lo, mut hi) = (1e-12, bd.slip);
        if excess(hi) < 0.0 {
            return None;
        }
        if excess(lo) > 0.0 {
            return Some(self.at_slip(v, omega_s, lo));
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if excess(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo < 1e-15 {
                break;
            }
        }
        Some(self.at_slip(v, omega_s, 0.5 * (lo + hi)))
    }
}
