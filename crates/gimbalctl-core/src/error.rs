//! The one error type of the crate.

use core::fmt;

/// Everything that can go wrong in the core, each variant naming what was wrong.
///
/// The type is `Copy` and carries only `&'static str` names, so it costs nothing on a
/// microcontroller and can be returned from the hot path without allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// A parameter is outside its allowed range; `name` is the parameter, `allowed` the range.
    InvalidParameter {
        /// Name of the offending parameter, as spelled in the parameter struct.
        name: &'static str,
        /// Human-readable allowed range, e.g. `"> 0"`.
        allowed: &'static str,
    },
    /// A measurement or input was NaN or infinite, or a result computed from it would be (the
    /// update overflowed and was not committed); `name` says which.
    NonFinite {
        /// Name of the offending input or result.
        name: &'static str,
    },
    /// A finite input is larger in magnitude than [`crate::math::magnitude_limit`] (6.7e153 for
    /// `f64`, 9.2e18 for `f32`), beyond which a controller's state could overflow later.
    OutOfRange {
        /// Name of the offending input.
        name: &'static str,
    },
    /// The sample step was not strictly positive and finite, or, for a controller or a
    /// differentiator, longer than [`crate::controller::MAX_STEP`].
    InvalidStep {
        /// Name of the offending step.
        name: &'static str,
    },
    /// The inertia matrix G(θ) is (close to) singular: the roll angle is at gimbal lock,
    /// |cos θR| below the model's `gimbal_lock_margin`.
    GimbalLock,
}

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub const fn invalid(name: &'static str, allowed: &'static str) -> Self {
        Self::InvalidParameter { name, allowed }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter { name, allowed } => {
                write!(f, "invalid parameter `{name}`: must be {allowed}")
            }
            Self::NonFinite { name } => write!(f, "non-finite value in `{name}`"),
            Self::OutOfRange { name } => write!(
                f,
                "value in `{name}` exceeds the largest accepted magnitude (half the square root \
                 of the largest finite float)"
            ),
            Self::InvalidStep { name } => write!(
                f,
                "invalid step `{name}`: must be finite and > 0 (and at most {} s for a controller)",
                crate::controller::MAX_STEP
            ),
            Self::GimbalLock => write!(
                f,
                "gimbal lock: |cos(roll)| is below `gimbal_lock_margin`, G(theta) is singular"
            ),
        }
    }
}

impl core::error::Error for Error {}
