//! Parameter errors of the plant models.

use core::fmt;

/// Path of a parameter inside the plant's parameter tree, e.g.
/// `machine.l_m` or `current_sensor.adc.bits`: at most
/// [`PlantParamPath::DEPTH`] segments, outermost first (the counterpart of
/// erl-core's `ParamPath`; the two crates do not depend on each other).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct PlantParamPath {
    segments: [&'static str; PlantParamPath::DEPTH],
    len: u8,
}

impl PlantParamPath {
    /// Maximum nesting depth kept; outer segments beyond it are dropped.
    pub const DEPTH: usize = 4;

    /// The path of a dotted name, `dc_link.u_source` → `dc_link`, `u_source`.
    pub fn from_dotted(name: &'static str) -> Self {
        let mut segments = [""; Self::DEPTH];
        let mut len = 0;
        for s in name.split('.').take(Self::DEPTH) {
            segments[len] = s;
            len += 1;
        }
        Self {
            segments,
            len: len as u8,
        }
    }

    /// The same path inside `outer`: `outer.path`.
    #[must_use]
    pub fn within(self, outer: &'static str) -> Self {
        let len = self.len as usize;
        if len >= Self::DEPTH {
            return self;
        }
        let mut segments = [""; Self::DEPTH];
        segments[0] = outer;
        segments[1..=len].copy_from_slice(&self.segments[..len]);
        Self {
            segments,
            len: (len + 1) as u8,
        }
    }

    /// The segments, outermost first.
    pub fn segments(&self) -> &[&'static str] {
        &self.segments[..self.len as usize]
    }

    /// The innermost segment: the parameter's own name.
    pub fn name(&self) -> &'static str {
        self.segments().last().copied().unwrap_or("")
    }
}

impl fmt::Display for PlantParamPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.segments().iter().enumerate() {
            if i > 0 {
                f.write_str(".")?;
            }
            f.write_str(s)?;
        }
        Ok(())
    }
}

impl fmt::Debug for PlantParamPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{self}\"")
    }
}

/// A path equals its dotted form.
impl PartialEq<&str> for PlantParamPath {
    fn eq(&self, other: &&str) -> bool {
        let mut rest = other.split('.');
        self.segments().iter().all(|s| rest.next() == Some(*s)) && rest.next().is_none()
    }
}

/// A plant parameter that was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantParamError {
    /// Where the parameter sits, e.g. `machine.l_m` or `inverter.dead_time`.
    pub path: PlantParamPath,
    /// The refused value.
    pub value: f64,
    /// What the value must satisfy.
    pub requirement: &'static str,
}

impl PlantParamError {
    /// The same error for a parameter inside `outer`.
    #[must_use]
    pub fn within(mut self, outer: &'static str) -> Self {
        self.path = self.path.within(outer);
        self
    }

    /// The parameter's own name (last path segment).
    pub fn name(&self) -> &'static str {
        self.path.name()
    }
}

impl fmt::Display for PlantParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "plant parameter `{}` = {} is invalid: it must be {}",
            self.path, self.value, self.requirement
        )
    }
}

impl core::error::Error for PlantParamError {}

pub(crate) fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<f64, PlantParamError> {
    if ok && value.is_finite() {
        Ok(value)
    } else {
        Err(PlantParamError {
            path: PlantParamPath::from_dotted(name),
            value,
            requirement,
        })
    }
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, PlantParamError> {
    check(name, value, value > 0.0, "finite and > 0")
}

pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, PlantParamError> {
    check(name, value, value >= 0.0, "finite and >= 0")
}

pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, PlantParamError> {
    check(name, value, true, "finite")
}
