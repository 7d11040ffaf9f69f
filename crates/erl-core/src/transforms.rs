//! Clarke and Park transforms and their inverses.
//!
//! Amplitude-invariant Clarke transform (docs/design.md §3):
//! x_αβ = (2/3)(x_a + a·x_b + a²·x_c), a = e^(j2π/3), so |x_αβ| is the phase
//! peak. Phase sequence a-b-c gives positive rotation. Park rotates αβ into
//! the frame at angle θ: x_dq = e^(−jθ)·x_αβ.

use crate::math::{FRAC_1_SQRT_3, SQRT_3, sin_cos};

/// Three phase quantities (A or V).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Abc {
    /// Phase a.
    pub a: f32,
    /// Phase b.
    pub b: f32,
    /// Phase c.
    pub c: f32,
}

impl Abc {
    /// From an array `[a, b, c]`.
    pub const fn from_array(x: [f32; 3]) -> Self {
        Self {
            a: x[0],
            b: x[1],
            c: x[2],
        }
    }

    /// As an array `[a, b, c]`.
    pub const fn to_array(self) -> [f32; 3] {
        [self.a, self.b, self.c]
    }

    /// Zero-sequence component (a + b + c)/3.
    pub fn zero_sequence(self) -> f32 {
        (self.a + self.b + self.c) * (1.0 / 3.0)
    }

    /// Largest phase value.
    pub fn max(self) -> f32 {
        crate::math::max(crate::math::max(self.a, self.b), self.c)
    }

    /// Smallest phase value.
    pub fn min(self) -> f32 {
        crate::math::min(crate::math::min(self.a, self.b), self.c)
    }
}

/// A space vector in the stationary αβ frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AlphaBeta {
    /// α component.
    pub alpha: f32,
    /// β component.
    pub beta: f32,
}

impl AlphaBeta {
    /// A vector from its components.
    pub const fn new(alpha: f32, beta: f32) -> Self {
        Self { alpha, beta }
    }

    /// |x|², cheaper than the magnitude.
    pub fn norm_sq(self) -> f32 {
        self.alpha * self.alpha + self.beta * self.beta
    }
}

/// A space vector in a rotating dq frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dq {
    /// d component (on the rotor flux in IRFOC).
    pub d: f32,
    /// q component.
    pub q: f32,
}

impl Dq {
    /// A vector from its components.
    pub const fn new(d: f32, q: f32) -> Self {
        Self { d, q }
    }
}

/// cos θ and sin θ of a frame angle, computed once and used for Park and
/// inverse Park.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation {
    /// cos θ.
    pub cos: f32,
    /// sin θ.
    pub sin: f32,
}

impl Rotation {
    /// The rotation by θ (rad).
    #[inline(always)]
    pub fn from_angle(theta: f32) -> Self {
        let (sin, cos) = sin_cos(theta);
        Self { cos, sin }
    }

    /// This rotation advanced by a small angle δ (|δ| ≤ 0.5 rad; beyond it
    /// the full [`Rotation::from_angle`] of `theta + δ` is used).
    #[inline(always)]
    pub fn advanced(self, theta: f32, delta: f32) -> Self {
        if !(crate::math::abs(delta) <= 0.5) {
            return Self::from_angle(theta + delta);
        }
        let (s, c) = crate::math::sin_cos_small(delta);
        Self {
            cos: self.cos * c - self.sin * s,
            sin: self.sin * c + self.cos * s,
        }
    }

    /// The identity rotation.
    pub const IDENTITY: Self = Self { cos: 1.0, sin: 0.0 };
}

/// Amplitude-invariant Clarke transform; the zero sequence is dropped.
#[inline]
pub fn clarke(x: Abc) -> AlphaBeta {
    AlphaBeta {
        alpha: (2.0 * x.a - x.b - x.c) * (1.0 / 3.0),
        beta: (x.b - x.c) * FRAC_1_SQRT_3,
    }
}

/// Clarke transform from two phases, assuming a + b + c = 0.
#[inline]
pub fn clarke_two_phase(a: f32, b: f32) -> AlphaBeta {
    AlphaBeta {
        alpha: a,
        beta: (a + 2.0 * b) * FRAC_1_SQRT_3,
    }
}

/// Inverse Clarke transform, with zero zero-sequence.
#[inline]
pub fn inverse_clarke(x: AlphaBeta) -> Abc {
    let h = 0.5 * SQRT_3 * x.beta;
    Abc {
        a: x.alpha,
        b: -0.5 * x.alpha + h,
        c: -0.5 * x.alpha - h,
    }
}

/// Park transform: αβ → dq in the frame `r`.
#[inline]
pub fn park(x: AlphaBeta, r: Rotation) -> Dq {
    Dq {
        d: x.alpha * r.cos + x.beta * r.sin,
        q: -x.alpha * r.sin + x.beta * r.cos,
    }
}

/// Inverse Park transform: dq in the frame `r` → αβ.
#[inline]
pub fn inverse_park(x: Dq, r: Rotation) -> AlphaBeta {
    AlphaBeta {
        alpha: x.d * r.cos - x.q * r.sin,
        beta: x.d * r.sin + x.q * r.cos,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_set_has_phase_peak_magnitude() {
        // a = 10 cos(φ), b = 10 cos(φ − 2π/3), c = 10 cos(φ + 2π/3).
        let phi = 0.7f32;
        let tau3 = 2.0 * core::f32::consts::PI / 3.0;
        let x = Abc {
            a: 10.0 * libm::cosf(phi),
            b: 10.0 * libm::cosf(phi - tau3),
            c: 10.0 * libm::cosf(phi + tau3),
        };
        let ab = clarke(x);
        assert!((libm::sqrtf(ab.norm_sq()) - 10.0).abs() < 1e-5);
        assert!((libm::atan2f(ab.beta, ab.alpha) - phi).abs() < 1e-6);
        let two = clarke_two_phase(x.a, x.b);
        assert!((two.alpha - ab.alpha).abs() < 1e-5 && (two.beta - ab.beta).abs() < 1e-5);
    }

    #[test]
    fn park_of_a_vector_on_the_frame_angle_is_pure_d() {
        let r = Rotation::from_angle(1.2);
        let x = AlphaBeta::new(3.0 * libm::cosf(1.2), 3.0 * libm::sinf(1.2));
        let dq = park(x, r);
        assert!((dq.d - 3.0).abs() < 1e-6 && dq.q.abs() < 1e-6);
    }
}
