//! Parameter errors.
//!
//! Every settings struct is validated when it is built (`try_build`), never in
//! the control step. A [`ParamError`] names the parameter by its path in the
//! settings tree, for example `speed.reaching.delta0`, gives the value that was
//! refused and the requirement it broke.

use core::fmt;

/// Dotted path of a parameter inside the settings tree, at most
/// [`ParamPath::DEPTH`] segments, innermost last.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct ParamPath {
    segments: [&'static str; ParamPath::DEPTH],
    len: u8,
}

impl ParamPath {
    /// Maximum nesting depth kept; outer segments beyond it are dropped.
    pub const DEPTH: usize = 4;

    /// A path of one segment.
    pub const fn leaf(name: &'static str) -> Self {
        let mut segments = [""; Self::DEPTH];
        segments[0] = name;
        Self { segments, len: 1 }
    }

    /// The same path inside `outer`: `outer.path`.
    #[must_use]
    // An index loop, not `copy_from_slice`: its length check is the image's.
    #[allow(clippy::manual_memcpy)]
    pub fn within(self, outer: &'static str) -> Self {
        let len = self.len as usize;
        if len >= Self::DEPTH {
            return self;
        }
        let mut segments = [""; Self::DEPTH];
        segments[0] = outer;
        // Index by index: the compiler sees each within the arrays (no
        // length check in the image).
        for k in 0..len.min(Self::DEPTH - 1) {
            segments[k + 1] = self.segments[k];
        }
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

impl fmt::Display for ParamPath {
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

impl fmt::Debug for ParamPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{self}\"")
    }
}

/// A parameter that was refused when settings were built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// Where the parameter sits, e.g. `speed.reaching.delta0`.
    pub path: ParamPath,
    /// The refused value (integers are converted to `f32`).
    pub value: f32,
    /// What the value must satisfy, e.g. `"in (0, 1)"`.
    pub requirement: &'static str,
}

impl ParamError {
    /// A refused value of the parameter `name`.
    pub const fn new(name: &'static str, value: f32, requirement: &'static str) -> Self {
        Self {
            path: ParamPath::leaf(name),
            value,
            requirement,
        }
    }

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

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "parameter `{}` = {} is invalid: it must be {}",
            self.path, self.value, self.requirement
        )
    }
}

impl core::error::Error for ParamError {}

/// Adds an outer path segment to the error of a nested `try_build`.
pub(crate) trait Within<T> {
    fn within(self, outer: &'static str) -> Result<T, ParamError>;
}

impl<T> Within<T> for Result<T, ParamError> {
    #[inline]
    fn within(self, outer: &'static str) -> Result<T, ParamError> {
        self.map_err(|e| e.within(outer))
    }
}

/// `value` if finite and > 0.
pub(crate) fn positive(name: &'static str, value: f32) -> Result<f32, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(name, value, "finite and > 0"))
    }
}

/// `value` if finite and ≥ 0.
pub(crate) fn non_negative(name: &'static str, value: f32) -> Result<f32, ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(name, value, "finite and >= 0"))
    }
}

/// `value` if finite and < 0.
pub(crate) fn negative(name: &'static str, value: f32) -> Result<f32, ParamError> {
    if value.is_finite() && value < 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(name, value, "finite and < 0"))
    }
}

/// `value` if `ok(value)` holds (NaN never passes a comparison).
pub(crate) fn require(
    name: &'static str,
    value: f32,
    ok: bool,
    requirement: &'static str,
) -> Result<f32, ParamError> {
    if ok && value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::new(name, value, requirement))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn path_is_built_outermost_first() {
        let e = ParamError::new("delta0", 1.5, "in (0, 1)")
            .within("reaching")
            .within("speed");
        assert_eq!(e.path.to_string(), "speed.reaching.delta0");
        assert_eq!(e.name(), "delta0");
        assert_eq!(
            e.to_string(),
            "parameter `speed.reaching.delta0` = 1.5 is invalid: it must be in (0, 1)"
        );
    }

    #[test]
    fn deep_paths_keep_the_innermost_segments() {
        let mut e = ParamError::new("x", 0.0, "> 0");
        for s in ["a", "b", "c", "d", "e"] {
            e = e.within(s);
        }
        assert_eq!(e.path.segments().len(), ParamPath::DEPTH);
        assert_eq!(e.name(), "x");
    }

    #[test]
    fn validators_refuse_nan_and_infinity() {
        for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert!(positive("x", v).is_err());
            assert!(negative("x", v).is_err());
            assert!(non_negative("x", v).is_err());
            assert!(require("x", v, true, "anything").is_err());
        }
        assert!(positive("x", 0.0).is_err());
        assert!(negative("x", 0.0).is_err());
        assert!(non_negative("x", 0.0).is_ok());
    }
}
