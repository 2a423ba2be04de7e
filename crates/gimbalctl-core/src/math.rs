//! Scalar bound, small vector aliases and the signed-power helpers every law shares.

use nalgebra::{RealField, SMatrix, SVector};

/// The scalar bound of the whole crate: `f32` and `f64` both satisfy it.
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// A 3-vector (one entry per axis: roll, pitch, yaw).
pub type Vector3<T> = SVector<T, 3>;
/// A 3×3 matrix.
pub type Matrix3<T> = SMatrix<T, 3, 3>;

/// Converts an `f64` literal into the scalar type.
#[inline(always)]
pub fn lit<T: Real>(value: f64) -> T {
    nalgebra::convert(value)
}

/// Sign with `sign(0) = 0` (the float `signum` returns ±1 at ±0, which is wrong for
/// sliding-mode switching terms).
#[inline]
pub fn sign<T: Real>(x: T) -> T {
    if x > T::zero() {
        T::one()
    } else if x < T::zero() {
        -T::one()
    } else {
        T::zero()
    }
}

/// Signed power `sig^a(x) = |x|^a · sign(x)`.
///
/// This is what the paper's `x^(q/p)` with odd `p`, `q` means: it stays real for negative `x`,
/// where `powf` of a negative base would return NaN (../NOTES on the extraction).
#[inline]
pub fn sig<T: Real>(x: T, exponent: T) -> T {
    if x == T::zero() {
        T::zero()
    } else {
        x.abs().powf(exponent) * sign(x)
    }
}

/// Saturation `sat(x) = clamp(x, -1, 1)`.
#[inline]
pub fn sat<T: Real>(x: T) -> T {
    x.clamp(-T::one(), T::one())
}

/// Clamps each entry to `[-limit_i, limit_i]`.
#[inline]
pub fn clamp_symmetric<T: Real>(value: Vector3<T>, limit: &Vector3<T>) -> Vector3<T> {
    value.zip_map(limit, |v, l| v.clamp(-l, l))
}

/// True when every entry is finite.
#[inline]
pub fn all_finite<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// `Ok(value)` when every entry is finite, otherwise [`crate::Error::NonFinite`] naming `name`.
#[inline]
pub fn ensure_finite<T: Real, const R: usize, const C: usize>(
    m: SMatrix<T, R, C>,
    name: &'static str,
) -> Result<SMatrix<T, R, C>, crate::Error> {
    if all_finite(&m) {
        Ok(m)
    } else {
        Err(crate::Error::NonFinite { name })
    }
}

/// `Ok(())` when the step is finite and strictly positive.
#[inline]
pub fn ensure_step<T: Real>(dt: T, name: &'static str) -> Result<(), crate::Error> {
    if dt.is_finite() && dt > T::zero() {
        Ok(())
    } else {
        Err(crate::Error::InvalidStep { name })
    }
}

/// Validation helper: every entry finite and strictly positive.
pub fn ensure_positive<T: Real, const R: usize, const C: usize>(
    m: &SMatrix<T, R, C>,
    name: &'static str,
) -> Result<(), crate::Error> {
    if m.iter().all(|v| v.is_finite() && *v > T::zero()) {
        Ok(())
    } else {
        Err(crate::Error::invalid(name, "finite and > 0"))
    }
}

/// Validation helper: every entry finite and non-negative.
pub fn ensure_non_negative<T: Real, const R: usize, const C: usize>(
    m: &SMatrix<T, R, C>,
    name: &'static str,
) -> Result<(), crate::Error> {
    if m.iter().all(|v| v.is_finite() && *v >= T::zero()) {
        Ok(())
    } else {
        Err(crate::Error::invalid(name, "finite and >= 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_power_is_odd_and_real() {
        // sig^(5/9)(-8) = -(8^(5/9)) = -3.174802...
        let v: f64 = sig(-8.0, 5.0 / 9.0);
        assert!((v + 8f64.powf(5.0 / 9.0)).abs() < 1e-12);
        assert_eq!(sig(0.0f32, 0.5), 0.0);
        assert_eq!(sign(0.0f64), 0.0);
        assert_eq!(sign(-0.0f64), 0.0);
    }
}
