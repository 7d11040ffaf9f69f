//! Position sliding-mode controller, (37)–(42).
//!
//! # The law, with one sign convention
//! Position error (37): e_θ = θ − θ*. Surface (38): S_θ = λe_θ + de_θ/dt.
//! Mechanics (39): d²θ/dt² = −a·dθ/dt + b·i_sq − f₁. Differentiating (38)
//! with (37):
//!
//! dS_θ/dt = (λ − a)·dθ/dt − λ·dθ*/dt − d²θ*/dt² + b·i_sq − f₁.
//!
//! The paper's (40) is the negative of this: it was derived for
//! e_θ = θ* − θ. The equivalent control (41) is the same under both
//! conventions (it solves dS_θ/dt = 0):
//!
//! i_sq,eq = [λ·dθ*/dt + d²θ*/dt² + (a − λ)·dθ/dt + f₁]/b,
//!
//! but with (37) the switching term must *oppose* S_θ:
//!
//! i_sq,n = −k_θ·sw(S_θ)/N(S_θ)   (the paper's (42) has +k_θ, right only for
//! its (40)),
//!
//! so that dS_θ/dt = −b·k_θ·sw/N + d and S_θ·dS_θ/dt < 0 for b·k_θ > |d|.
//! On the surface, de_θ/dt = −λe_θ: no overshoot, time constant 1/λ.
//!
//! # A braking branch far from the target (a departure from (38))
//! On the linear surface the deceleration it asks for, λ²·e_θ, grows with
//! the error: a λ whose braking from the largest move fits the torque limit
//! is small, and the last degrees of every move decay at that small λ (a
//! heavy rotor's 480° move under load was 0.9° short after 3 s). With a
//! braking acceleration a_b > 0 the surface is
//!
//! S_θ = de_θ/dt + g(e_θ),  g(e) = λe for |e| ≤ e_l = a_b/λ²,
//! g(e) = sign(e)·√(2a_b(|e| − e_l/2)) beyond,
//!
//! continuous with its slope g′ at e_l (both branches give λe_l and λ). On
//! the outer branch the state brakes along a parabola at exactly a_b, on
//! the inner one at λ²|e| ≤ a_b; λ is then free to follow the inner loop.
//! The equivalent control is (41) with λ replaced by the slope g′(e_θ)
//! (λ inside, a_b/|g| outside). a_b = 0 is the paper's surface.

use crate::control::Controller;
use crate::error::{ParamError, Within, non_negative, positive};
use crate::math;
use crate::motor::MotorModel;
use crate::reaching::{ReachingLaw, ReachingLawSettings};

/// Position-controller settings in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PositionSmcSettings {
    /// λ > 0 (1/s): slope of the surface (38).
    pub lambda: f32,
    /// a_b ≥ 0 (rad/s²): the braking branch's deceleration beyond
    /// e_l = a_b/λ² (module docs); 0 keeps the paper's linear surface.
    pub braking: f32,
    /// The reaching law; its gain is k_θ (A).
    pub reaching: ReachingLawSettings,
    /// Limit of |i_sq*| (A).
    pub i_sq_max: f32,
}

impl PositionSmcSettings {
    /// The paper's section 4.2: k_θ = 20, λ = 13.85, ERL as in 4.1, 7 A.
    pub const PAPER: Self = Self {
        lambda: 13.85,
        braking: 0.0,
        reaching: ReachingLawSettings::erl(20.0, 0.01, 3.0, 2),
        i_sq_max: 7.0,
    };

    /// Validates and builds the controller for `motor`.
    pub fn try_build(&self, motor: &MotorModel) -> Result<PositionSmc, ParamError> {
        let lambda = positive("lambda", self.lambda)?;
        let braking = non_negative("braking", self.braking)?;
        let reaching = self.reaching.try_build().within("reaching")?;
        let i_sq_max = positive("i_sq_max", self.i_sq_max)?;
        let e_linear = if braking > 0.0 {
            braking / (lambda * lambda)
        } else {
            f32::INFINITY
        };
        Ok(PositionSmc {
            lambda,
            reaching,
            i_sq_max,
            a: motor.a,
            e_linear,
            braking,
            inv_b_psi: motor.params.j / motor.torque_factor,
        })
    }
}

/// A validated position controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionSmc {
    lambda: f32,
    reaching: ReachingLaw,
    i_sq_max: f32,
    /// a = f_v/J (1/s).
    a: f32,
    /// e_l = a_b/λ² (rad): where the braking branch begins (∞ without it).
    e_linear: f32,
    /// a_b (rad/s²).
    braking: f32,
    /// J/(n_p(3/2)L_m/L_r): 1/b = inv_b_psi/ψ_rd, b following the flux as
    /// in the speed controller.
    inv_b_psi: f32,
}

/// Inputs of one position-controller step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionInput {
    /// Measured position θ (rad, mechanical).
    pub theta: f32,
    /// Measured or estimated speed dθ/dt (rad/s).
    pub omega: f32,
    /// Reference θ* (rad).
    pub theta_ref: f32,
    /// dθ*/dt (rad/s).
    pub theta_ref_dot: f32,
    /// d²θ*/dt² (rad/s²).
    pub theta_ref_ddot: f32,
    /// f₁ = T_L/J (rad/s²).
    pub f1: f32,
    /// 1/ψ_r* (1/Wb): the flux the torque constant uses (the drive passes its
    /// flux reference L_m·i_sd*, the weakened one above base speed).
    pub inv_psi: f32,
}

/// Output of one position-controller step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionOutput {
    /// The limited reference i_sq* (A).
    pub i_sq_ref: f32,
    /// The sliding variable S_θ (rad/s).
    pub s: f32,
    /// True when the limit was active.
    pub limited: bool,
}

impl PositionSmc {
    /// λ (1/s).
    pub fn lambda(&self) -> f32 {
        self.lambda
    }

    /// The reaching law.
    pub fn reaching(&self) -> &ReachingLaw {
        &self.reaching
    }

    /// a_b (rad/s²): the braking branch's deceleration, 0 without it.
    pub fn braking(&self) -> f32 {
        self.braking
    }

    /// The surface's position term g(e) (rad/s) and its slope g′(e) (1/s):
    /// λe inside e_l, the braking parabola beyond (module docs).
    #[inline(always)]
    pub fn surface(&self, e: f32) -> (f32, f32) {
        if math::abs(e) <= self.e_linear {
            (self.lambda * e, self.lambda)
        } else {
            self.braking_branch(e)
        }
    }

    /// g(e) and g′(e) beyond e_l: √(2a_b(|e| − e_l/2)) and a_b/|g|.
    #[cfg_attr(not(feature = "size"), inline)]
    #[cfg_attr(feature = "size", inline(never))]
    fn braking_branch(&self, e: f32) -> (f32, f32) {
        let g = math::sqrt(self.braking * (2.0 * math::abs(e) - self.e_linear));
        (math::copysign(g, e), self.braking / g)
    }

    /// The unlimited reference i_sq,eq + i_sq,n and S_θ.
    #[inline(always)]
    pub fn law(&self, x: &PositionInput) -> (f32, f32) {
        let e = x.theta - x.theta_ref; // (37)
        let e_dot = x.omega - x.theta_ref_dot;
        let (g, slope) = self.surface(e);
        let s = g + e_dot; // (38), with the braking branch
        let i_eq = (slope * x.theta_ref_dot + x.theta_ref_ddot + (self.a - slope) * x.omega + x.f1)
            * (self.inv_b_psi * x.inv_psi); // (41), λ → g′(e)
        let i_n = -self.reaching.term(s); // (42), sign for (37)
        (i_eq + i_n, s)
    }
}

impl Controller for PositionSmc {
    /// Stateless: (38) needs only the measured position and speed.
    type State = ();
    type Input = PositionInput;
    type Output = PositionOutput;
    type Realized = PositionOutput;

    /// The limited i_sq* (A) and S_θ.
    #[inline(always)]
    fn output(&self, _: &(), x: &PositionInput) -> PositionOutput {
        let (raw, s) = self.law(x);
        let i_sq_ref = math::clamp_sym(raw, self.i_sq_max);
        PositionOutput {
            i_sq_ref,
            s,
            limited: i_sq_ref != raw,
        }
    }

    /// Nothing to advance.
    #[inline(always)]
    fn update(&self, _: &mut (), _: &PositionInput, _: &PositionOutput) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorParams;

    #[test]
    fn behind_the_target_pushes_forward() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let c = PositionSmcSettings::PAPER.try_build(&m).unwrap();
        let out = c.output(
            &(),
            &PositionInput {
                theta: 0.0,
                theta_ref: 240f32.to_radians(),
                inv_psi: 1.0 / 0.99,
                ..Default::default()
            },
        );
        assert_eq!(out.i_sq_ref, 7.0);
        assert!(out.s < 0.0 && out.limited);
        assert_eq!(c.lambda(), 13.85);
    }

    #[test]
    fn the_braking_branch_meets_the_line_and_brakes_at_a_b() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let c = PositionSmcSettings {
            lambda: 10.0,
            braking: 100.0,
            ..PositionSmcSettings::PAPER
        }
        .try_build(&m)
        .unwrap();
        // e_l = a_b/λ² = 1 rad: the same value and slope on both sides.
        // (Within what a step of 1e-4 rad moves them.)
        for (g, slope) in [c.surface(1.0 - 1e-4), c.surface(1.0 + 1e-4)] {
            assert!(
                (g - 10.0).abs() < 1.1e-3 && (slope - 10.0).abs() < 1.1e-3,
                "{g} {slope}"
            );
        }
        // Beyond it, √(2a_b(|e| − e_l/2)), odd in e.
        let (g, slope) = c.surface(-3.0);
        assert!((g + 500f32.sqrt()).abs() < 1e-4 && (slope - 100.0 / 500f32.sqrt()).abs() < 1e-5);
        // On S = 0 (ė = −g) the deceleration g′·g is a_b on the parabola and
        // λ²|e| ≤ a_b on the line.
        for e in [1.5f32, 3.0, 30.0] {
            let (g, slope) = c.surface(e);
            assert!((slope * g - 100.0).abs() < 1e-3, "e {e}: {}", slope * g);
        }
        let (g, slope) = c.surface(0.5);
        assert!((slope * g - 50.0).abs() < 1e-4);
        // Without a braking branch the surface is the paper's line.
        let p = PositionSmcSettings::PAPER.try_build(&m).unwrap();
        assert_eq!(p.surface(100.0), (1385.0, 13.85));
        // A negative deceleration is refused by name.
        let bad = PositionSmcSettings {
            braking: -1.0,
            ..PositionSmcSettings::PAPER
        };
        assert_eq!(bad.try_build(&m).unwrap_err().name(), "braking");
    }

    #[test]
    fn holding_against_a_load_needs_the_load_current() {
        let m = MotorParams::PAPER.try_build().unwrap();
        let c = PositionSmcSettings::PAPER.try_build(&m).unwrap();
        let f1 = 10.0 / 0.0154;
        let out = c.output(
            &(),
            &PositionInput {
                f1,
                inv_psi: 1.0 / 0.99,
                ..Default::default()
            },
        );
        assert!((out.i_sq_ref - 10.0 / m.k_t).abs() < 1e-4);
    }
}
