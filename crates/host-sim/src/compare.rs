//! The same scenario under several controllers: conventional SMC (sign,
//! boundary layer), ERL (sign, boundary layer) and the PI cascade.
//!
//! # Gains of the conventional SMC
//! The paper's claim (section 3.1) is that for the same reaching time the ERL
//! needs a smaller gain, hence chatters less. With `conventional_gain =
//! "same-reaching-time"` (the default), each surface's constant-rate gain is
//! set so that (10) equals the ERL's (15) from |S₀| (the `s0_*` keys):
//! k_conv = k·|S₀| / (δ₀|S₀| + (1 − δ₀)∫₀^|S₀| e^(−α s^p) ds). With
//! `same-k` the conventional SMC keeps the ERL's k (and reaches later).

use std::fmt;

use erl_core::{CurrentLaw, SpeedLaw};

use crate::scenario::{
    ActiveLaws, ConventionalGain, ReachingKind, ReachingSection, ReferenceKind, Scenario,
    ScenarioError, SwitchingKind,
};

/// A controller of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Conventional SMC (9), sign switching.
    SmcSign,
    /// Conventional SMC (9), boundary layer (36).
    SmcSat,
    /// The ERL (11)–(13), sign switching.
    ErlSign,
    /// The ERL, boundary layer.
    ErlSat,
    /// The reference PI cascade.
    Pi,
}

/// The standard variants, in order.
pub const VARIANTS: [Variant; 5] = [
    Variant::SmcSign,
    Variant::SmcSat,
    Variant::ErlSign,
    Variant::ErlSat,
    Variant::Pi,
];

impl Variant {
    /// The name in files, on the command line and as the output folder.
    pub const fn name(self) -> &'static str {
        match self {
            Self::SmcSign => "smc-sign",
            Self::SmcSat => "smc-sat",
            Self::ErlSign => "erl-sign",
            Self::ErlSat => "erl-sat",
            Self::Pi => "pi",
        }
    }

    /// The law and switching of an SMC variant; `None` for the PI.
    const fn shape(self) -> Option<(ReachingKind, SwitchingKind)> {
        match self {
            Self::SmcSign => Some((ReachingKind::Constant, SwitchingKind::Sign)),
            Self::SmcSat => Some((ReachingKind::Constant, SwitchingKind::Sat)),
            Self::ErlSign => Some((ReachingKind::Erl, SwitchingKind::Sign)),
            Self::ErlSat => Some((ReachingKind::Erl, SwitchingKind::Sat)),
            Self::Pi => None,
        }
    }

    /// Whether the variant uses the boundary layer.
    pub const fn is_saturated(self) -> bool {
        matches!(self, Self::SmcSat | Self::ErlSat)
    }

    /// `sc` under this controller: a typed edit of its drive settings.
    pub fn apply(self, sc: &Scenario) -> Result<Scenario, ScenarioError> {
        let mut out = sc.clone();
        out.source = format!("{} (variant {})", sc.source, self.name());
        let Some((law, switching)) = self.shape() else {
            let (speed, current) = sc.meta.pi;
            out.edit_drive(self.name(), |d| {
                d.speed_law = SpeedLaw::Pi(speed);
                d.current_law = CurrentLaw::Pi(current);
            })?;
            return Ok(out);
        };
        let cmp = &sc.meta.compare;
        let ActiveLaws { outer, d, q } = sc.meta.laws;
        let s0_outer = match sc.meta.reference {
            ReferenceKind::Speed => cmp.s0_speed,
            ReferenceKind::Position => cmp.s0_position,
        };
        let edit = |r: ReachingSection, s0: f64| ReachingSection {
            law,
            switching,
            k: if law == ReachingKind::Constant {
                conventional_gain(&r, s0, cmp.conventional_gain) as f32
            } else {
                r.k
            },
            ..r
        };
        let laws = ActiveLaws {
            outer: edit(outer, s0_outer),
            d: edit(d, cmp.s0_d),
            q: edit(q, cmp.s0_q),
        };
        out.meta.laws = laws;
        let reference = sc.meta.reference;
        out.edit_drive(self.name(), |dr| {
            dr.speed_law = SpeedLaw::SlidingMode;
            dr.current_law = CurrentLaw::SlidingMode;
            let cur = match reference {
                ReferenceKind::Speed => {
                    dr.speed.reaching = laws.outer.settings();
                    &mut dr.current_speed
                }
                ReferenceKind::Position => {
                    dr.position.reaching = laws.outer.settings();
                    &mut dr.current_position
                }
            };
            cur.reaching_d = laws.d.settings();
            cur.reaching_q = laws.q.settings();
        })?;
        Ok(out)
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The constant-rate gain that matches the ERL `r`'s reaching time from
/// `s0` (or its k).
pub fn conventional_gain(r: &ReachingSection, s0: f64, rule: ConventionalGain) -> f64 {
    if rule == ConventionalGain::SameK || r.law == ReachingKind::Constant {
        return r.k as f64;
    }
    let (d, a, p) = (r.delta0 as f64, r.alpha as f64, r.p);
    let t15 = erl_core::reaching::reaching_time_erl(s0, r.k as f64, d, a, p);
    s0.abs() / t15
}
