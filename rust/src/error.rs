//! The core's one error type. Every fallible public function returns it; the binding layer turns it
//! into a Python `ValueError` subclass in one place.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum WmrError {
    /// An argument is out of its domain: `name` is the argument, `detail` says what was wrong.
    #[error("{name}: {detail}")]
    Invalid { name: &'static str, detail: String },
    /// A reference that stops somewhere and has no explicit heading there.
    #[error(
        "reference stops at t={t} (speed {speed:.3e} m/s) and gives no heading there: pass theta"
    )]
    StopWithoutHeading { t: f64, speed: f64 },
    /// A request that would need more memory than is allowed.
    #[error("{name}: needs about {bytes} bytes, more than the limit of {limit} bytes")]
    TooLarge {
        name: &'static str,
        bytes: u128,
        limit: u128,
    },
}

pub type Result<T> = std::result::Result<T, WmrError>;

/// Shorthand for an `Invalid` error.
pub(crate) fn invalid(name: &'static str, detail: impl Into<String>) -> WmrError {
    WmrError::Invalid {
        name,
        detail: detail.into(),
    }
}

/// `Ok(x)` if `x` is finite, else an error naming the argument and the value.
pub(crate) fn finite(name: &'static str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(name, format!("must be finite, got {x}")))
    }
}

/// `Ok(x)` if `x` is finite and > 0.
pub(crate) fn positive(name: &'static str, x: f64) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(name, format!("must be finite and > 0, got {x}")))
    }
}

/// Checks that every entry of a slice is finite; the message names the first bad index.
pub(crate) fn all_finite(name: &'static str, xs: &[f64]) -> Result<()> {
    match xs.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(invalid(
            name,
            format!("must be finite, got {} at flat index {i}", xs[i]),
        )),
    }
}
