//! Scalar bound, small vector aliases and the signed-power helpers every law shares.

use nalgebra::{RealField, SMatrix, SVector};

/// The scalar bound of the whole crate, implemented for `f32` and `f64` only (each takes its
/// sines from its own routine, so it is not implemented for every `RealField`).
pub trait Real: RealField + Copy {
    /// `(sin x, cos x)`, computed in this type's own precision. For `f64` that is the usual
    /// `sin_cos`. For `f32` it is [`sin_cos_f32`]: the `libm` crate that a `no_std` build uses
    /// evaluates `sincosf` in double precision, which a single-precision FPU such as the
    /// Cortex-M4F's emulates in software, at about 2000 instructions a call.
    fn sin_cos_native(self) -> (Self, Self);
}

impl Real for f64 {
    #[inline]
    fn sin_cos_native(self) -> (f64, f64) {
        nalgebra::ComplexField::sin_cos(self)
    }
}

impl Real for f32 {
    #[inline]
    fn sin_cos_native(self) -> (f32, f32) {
        sin_cos_f32(self)
    }
}

/// Largest |x| for which [`sin_cos_f32`] reduces the argument itself: up to 64 quarter turns,
/// where the four-part reduction below is exact but for its last product.
const F32_REDUCTION_LIMIT: f32 = 100.0;

/// `(sin x, cos x)` in `f32` arithmetic only, within 2 ulps of the correctly rounded values for
/// every `f32` with `|x| ≤ 100` (1.92 at worst, checked over all of them), and by `libm` beyond.
/// `x` is reduced by the nearest multiple `k` of π/2 with π/2 split in four parts (Cody-Waite):
/// P1, P2 and P3 have 8, 11 and 16 significant bits, so for `|k| ≤ 64` their products with `k`
/// are exact, each subtraction is exact where the reduced argument is small, and only `k·P4`
/// rounds, by under 2·10⁻¹⁸. [`small_sin_cos`]'s Taylor polynomials, whose truncation on
/// `|r| ≤ π/4` is below 2.5·10⁻⁹ relative (far under an `f32` ulp), give the quadrant's sine and
/// cosine.
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    if x.is_nan() || x.abs() > F32_REDUCTION_LIMIT {
        return nalgebra::ComplexField::sin_cos(x);
    }
    const P1: f32 = 201.0 / 128.0;
    const P2: f32 = 2029.0 / 4_194_304.0; // 2029 / 2²²
    const P3: f32 = 41_505.0 / 549_755_813_888.0; // 41505 / 2³⁹
    const P4: f32 = 7.443_548e-13; // π/2 − P1 − P2 − P3, rounded
    // Rounding to the nearest integer by adding and removing 1.5·2²³ (exact for |k| < 2²²).
    const ROUND: f32 = 12_582_912.0;
    let k = (x * core::f32::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = (((x - k * P1) - k * P2) - k * P3) - k * P4;
    let (sin, cos) = small_sin_cos(r);
    // |k| ≤ 64 here, so the conversion is exact.
    match (k as i32) & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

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

/// One of the three axes, for per-axis laws that must not be called with an index past 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Roll, index 0.
    Roll,
    /// Pitch, index 1.
    Pitch,
    /// Yaw, index 2.
    Yaw,
}

impl Axis {
    /// The three axes in index order.
    pub const ALL: [Self; 3] = [Self::Roll, Self::Pitch, Self::Yaw];

    /// The index of the axis in a 3-vector (0 roll, 1 pitch, 2 yaw).
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Signed power `sig^a(x) = |x|^a · sign(x)`.
///
/// This is what the paper's `x^(q/p)` with odd `p`, `q` means: it stays real for negative `x`,
/// where `powf` of a negative base would return NaN (docs/readings.md, notation restored).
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

/// True when every entry is finite. Branch-free: `v · 0` is `±0` for a finite `v` and NaN for
/// an infinite or NaN one, so the sum of those products is zero exactly when every entry is
/// finite (it cannot overflow, whatever the entries).
#[inline]
pub fn all_finite<T: Real, const R: usize, const C: usize>(m: &SMatrix<T, R, C>) -> bool {
    m.iter().fold(T::zero(), |sum, v| sum + *v * T::zero()) == T::zero()
}

/// Largest |δ| (rad) for which [`small_sin_cos`] is exact to rounding: there its first omitted
/// Taylor terms, δ¹¹/11! and δ¹²/12!, are below 2.6·10⁻¹⁹, far below an `f64` ulp of `sin δ`
/// and `cos δ`.
pub const SMALL_ANGLE: f64 = 0.1;

/// `(sin δ, cos δ)` by their Taylor polynomials (through δ⁹ and δ¹⁰) for `|δ| ≤` [`SMALL_ANGLE`],
/// where they agree with `sin_cos` to rounding; callers check the range. Used to shift known
/// sines and cosines by the angle-addition formulas instead of calling `sin_cos` again.
#[inline]
pub fn small_sin_cos<T: Real>(d: T) -> (T, T) {
    let d2 = d * d;
    // Horner in δ²; the coefficient of each step is the ratio of consecutive Taylor terms.
    let step = |ratio: f64, inner: T| T::one() - d2 * lit::<T>(ratio) * inner;
    let sin = d * step(
        1.0 / 6.0,
        step(1.0 / 20.0, step(1.0 / 42.0, step(1.0 / 72.0, T::one()))),
    );
    let cos = step(
        1.0 / 2.0,
        step(
            1.0 / 12.0,
            step(1.0 / 30.0, step(1.0 / 56.0, step(1.0 / 90.0, T::one()))),
        ),
    );
    (sin, cos)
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

/// `Ok(())` when the step of a controller or differentiator is in `(0, MAX_STEP]`
/// ([`crate::controller::MAX_STEP`]), otherwise [`crate::Error::InvalidStep`] naming `name`.
#[inline]
pub fn ensure_control_step<T: Real>(dt: T, name: &'static str) -> Result<(), crate::Error> {
    if dt.is_finite() && dt > T::zero() && dt <= lit(crate::controller::MAX_STEP) {
        Ok(())
    } else {
        Err(crate::Error::InvalidStep { name })
    }
}

/// Largest magnitude a controller or differentiator accepts in an input, and at which it
/// saturates its accumulated state (PID integral, network weights): half the square root of the
/// largest finite value, 6.7e153 for `f64` and 9.2e18 for `f32`.
///
/// Far beyond any angle (rad), rate (rad/s), acceleration (rad/s²) or torque (N·m) of a gimbal,
/// and chosen so that the product of two such numbers is at most a quarter of the largest float:
/// a state within it cannot make a later normal update overflow (the PID divides its last input
/// by the next step, the model term squares the rates, the leakage multiplies the weights).
#[inline]
pub fn magnitude_limit<T: Real>() -> T {
    // `max_value` is `Some` for every float; the fallback is f32's value, the smaller one.
    T::max_value().map_or_else(|| lit(9.223_372e18), |max| max.sqrt() / lit(2.0))
}

/// `Ok(())` when every entry is finite ([`crate::Error::NonFinite`] otherwise) and at most
/// [`magnitude_limit`] in magnitude ([`crate::Error::OutOfRange`] otherwise), naming `name`.
#[inline]
pub fn ensure_bounded<T: Real, const R: usize, const C: usize>(
    m: &SMatrix<T, R, C>,
    name: &'static str,
) -> Result<(), crate::Error> {
    if !all_finite(m) {
        return Err(crate::Error::NonFinite { name });
    }
    let limit = magnitude_limit::<T>();
    if m.iter().all(|v| v.abs() <= limit) {
        Ok(())
    } else {
        Err(crate::Error::OutOfRange { name })
    }
}

/// Each entry clamped to `±`[`magnitude_limit`]: the saturation of accumulated state.
#[inline]
pub fn saturate<T: Real, const R: usize, const C: usize>(m: SMatrix<T, R, C>) -> SMatrix<T, R, C> {
    let limit = magnitude_limit::<T>();
    m.map(|v| v.clamp(-limit, limit))
}

/// True when `value` is finite and `> 0` and so is `1 / value`: validation of a parameter that is
/// divided by (a width, a speed, a determinant bound), so that neither it nor its reciprocal
/// overflows.
#[inline]
pub fn has_finite_reciprocal<T: Real>(value: T) -> bool {
    value.is_finite() && value > T::zero() && (T::one() / value).is_finite()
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

    #[test]
    fn small_sin_cos_agrees_with_libm_over_its_range() {
        // Against the platform's sin and cos at 2001 points across [-0.1, 0.1]: within one ulp
        // of the result (the polynomial's truncation, below 3e-19, is not visible).
        for k in -1000..=1000 {
            let d = SMALL_ANGLE * f64::from(k) / 1000.0;
            let (s, c) = small_sin_cos(d);
            assert!(
                (s - d.sin()).abs() <= f64::EPSILON * d.abs().max(1e-300),
                "sin {d}"
            );
            assert!((c - d.cos()).abs() <= f64::EPSILON, "cos {d}");
            let (s32, c32) = small_sin_cos(d as f32);
            assert!((f64::from(s32) - d.sin()).abs() <= 2.0 * f64::from(f32::EPSILON) * d.abs());
            assert!((f64::from(c32) - d.cos()).abs() <= 2.0 * f64::from(f32::EPSILON));
        }
    }

    /// One ulp of `f32` at `value` (the spacing above |value|).
    fn f32_ulp(value: f64) -> f64 {
        let magnitude = value.abs() as f32;
        f64::from(f32::from_bits(magnitude.to_bits() + 1)) - f64::from(magnitude)
    }

    #[test]
    fn f32_sin_cos_is_within_two_ulps_of_the_double_precision_values() {
        // Against f64's sin and cos of the same f32 argument, in ulps of the f32 result: every
        // 1e-3 rad across the reduced range and past it (libm there), and every f32 within 2000
        // ulps of each multiple of π/2 up to 64, where the result is near zero and the
        // reduction must be exact (a three-part split of π/2 was 14 ulps off there). The whole
        // range was checked once, every f32 with |x| <= 100: 1.92 ulps at worst.
        let grid = (-110_000..=110_000).map(|k| k as f32 * 1e-3);
        let near_quarters = (-64_i32..=64).flat_map(|k| {
            let centre = (f64::from(k) * core::f64::consts::FRAC_PI_2) as f32;
            (-2000_i32..=2000).map(move |step| {
                let bits =
                    centre.to_bits() as i64 + i64::from(step) * i64::from(centre.signum() as i32);
                f32::from_bits(bits.max(0) as u32)
            })
        });
        let mut worst = 0.0_f64;
        for x in grid.chain(near_quarters) {
            let (s, c) = sin_cos_f32(x);
            let (es, ec) = f64::from(x).sin_cos();
            for (got, want) in [(s, es), (c, ec)] {
                let error = (f64::from(got) - want).abs() / f32_ulp(want);
                assert!(error <= 2.0, "{x:e}: {got:e} vs {want:e}, {error} ulps");
                worst = worst.max(error);
            }
        }
        assert!(worst > 0.5, "the comparison is not vacuous: {worst}");
        // Past the reduction's range libm takes over: still within 2 ulps far out, where the
        // four-part reduction itself would no longer be exact (|k| ≥ 2¹⁶ at 1e5).
        for x in [150.0_f32, -2.5e3, 7.0e4, 1.0e5, -3.3e6, 1.0e7] {
            let (s, c) = sin_cos_f32(x);
            let (es, ec) = f64::from(x).sin_cos();
            for (got, want) in [(s, es), (c, ec)] {
                let error = (f64::from(got) - want).abs() / f32_ulp(want);
                assert!(error <= 2.0, "{x:e}: {got:e} vs {want:e}, {error} ulps");
            }
        }
        let (s, c) = sin_cos_f32(f32::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos_f32(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
    }

    #[test]
    fn all_finite_is_false_for_any_non_finite_entry_and_never_overflows() {
        let big = Vector3::new(f64::MAX, f64::MAX, -f64::MAX);
        assert!(all_finite(&big));
        assert!(all_finite(&Vector3::new(-0.0, 0.0, f64::MIN_POSITIVE)));
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            for i in 0..3 {
                let mut v = big;
                v[i] = bad;
                assert!(!all_finite(&v), "{v:?}");
            }
        }
    }

    #[test]
    fn magnitude_limit_squared_stays_finite() {
        // 2^511 = 6.7e153 and 2^63 = 9.2e18 up to rounding: a square is a quarter of the largest
        // float, so three of them still add up to a finite number.
        let (l64, l32) = (magnitude_limit::<f64>(), magnitude_limit::<f32>());
        assert!((l64 / 2f64.powi(511) - 1.0).abs() < 1e-15, "{l64:e}");
        assert!((l32 / 2f32.powi(63) - 1.0).abs() < 1e-6, "{l32:e}");
        assert!((3.0 * l64 * l64).is_finite() && (3.0 * l32 * l32).is_finite());
        assert_eq!(Axis::ALL.map(Axis::index), [0, 1, 2]);
    }
}
