//! The sensors' low-pass filters discretized for the sample time (first-order hold), by closed
//! forms or, where those cancel, by Taylor series.

use super::{ChannelParams, FilterOrder};
use crate::Error;
use crate::math::{Real, lit};
use nalgebra::{ComplexField as F, Matrix2, Vector2};

/// A low-pass discretized for one sample time with a first-order-hold input:
/// `s_k = Φ s_{k-1} + γ0 x_{k-1} + γ1 (x_k - x_{k-1})` for the state `s = (y, ẏ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Discretized<T> {
    pub(super) phi: Matrix2<T>,
    pub(super) gamma0: Vector2<T>,
    pub(super) gamma1: Vector2<T>,
}

impl<T: Real> Discretized<T> {
    /// The low-pass of `channel` at sample time `h`, or `None` without one. The coefficients
    /// are computed in `f64` whatever `T` is (an `f32` loop keeps their accuracy); an error
    /// naming `bandwidth` when they are not finite (a bandwidth near the largest float).
    pub(super) fn low_pass(
        channel: &ChannelParams<T>,
        h: T,
        bandwidth: &'static str,
    ) -> Result<Option<Self>, Error> {
        if channel.bandwidth == T::zero() {
            return Ok(None);
        }
        let to_f64 = |x: T| x.to_subset().unwrap_or(f64::NAN);
        let (h, w) = (
            to_f64(h),
            core::f64::consts::TAU * to_f64(channel.bandwidth),
        );
        let zeta = to_f64(channel.damping);
        // The closed forms cancel where `‖A h‖` is small (a low bandwidth): the series there.
        let small = match channel.filter_order {
            FilterOrder::First => w * h <= 0.5,
            FilterOrder::Second => (w * w + 2.0 * zeta * w + 1.0) * h <= 0.5,
        };
        let exact = match (channel.filter_order, small) {
            (FilterOrder::First, false) => Some(first_order(w, h)),
            (FilterOrder::Second, false) => second_order(w, zeta, h),
            (FilterOrder::First, true) => Some(by_series(
                Matrix2::new(-w, 0.0, 0.0, 0.0),
                Vector2::new(w, 0.0),
                h,
            )),
            (FilterOrder::Second, true) => Some(by_series(
                Matrix2::new(0.0, 1.0, -w * w, -2.0 * zeta * w),
                Vector2::new(0.0, w * w),
                h,
            )),
        };
        let finite = |(phi, gamma0, gamma1): &(Matrix2<f64>, Vector2<f64>, Vector2<f64>)| {
            phi.iter()
                .chain(gamma0.iter())
                .chain(gamma1.iter())
                .all(|c| c.is_finite())
        };
        let Some((phi, gamma0, gamma1)) = exact.filter(finite) else {
            return Err(Error::invalid(
                bandwidth,
                "small enough for finite filter coefficients at the sample time",
            ));
        };
        Ok(Some(Self {
            phi: phi.map(lit),
            gamma0: gamma0.map(lit),
            gamma1: gamma1.map(lit),
        }))
    }
}

/// `Φ = e^{Ah}`, `γ0 = Ψ b` and `γ1 = A⁻¹(Ψ - hI) b / h` of [`second_order`] by their Taylor
/// series, `Φ = Σ X^k/k!`, `Ψ = h Σ X^k/(k+1)!`, `γ1 = h Σ X^k/(k+2)! b` with `X = A h`, for
/// `‖X‖∞ ≤ 1/2`, where each term is at most half the last (exact to rounding within 60 terms).
pub(super) fn by_series(
    a: Matrix2<f64>,
    b: Vector2<f64>,
    h: f64,
) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
    let x = a * h;
    let mut term = Matrix2::identity();
    let (mut phi, mut psi, mut integral) = (term, term, term * 0.5);
    for k in 1..60 {
        let k = f64::from(k);
        term = term * x / k;
        phi += term;
        psi += term / (k + 1.0);
        integral += term / ((k + 1.0) * (k + 2.0));
        if term.amax() <= f64::EPSILON * 1e-3 {
            break;
        }
    }
    (phi, psi * b * h, integral * b * h)
}

/// `ẏ = w(x - y)` over `h` with a first-order-hold input: `Φ = e^{-wh}`, `γ0 = 1 - Φ`,
/// `γ1 = 1 - (1 - Φ)/(wh)` (the derivative state unused).
pub(super) fn first_order(w: f64, h: f64) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
    let wh = w * h;
    let rise = -F::exp_m1(-wh);
    (
        Matrix2::new(1.0 - rise, 0.0, 0.0, 0.0),
        Vector2::new(rise, 0.0),
        Vector2::new(1.0 - rise / wh, 0.0),
    )
}

/// `ÿ = w²(x - y) - 2ζw ẏ` over `h`, state `(y, ẏ)`, `A = [[0, 1], [-w², -2ζw]]`,
/// `b = [0, w²]`: `Φ = e^{Ah}`, `Ψ = ∫₀ʰ e^{As} ds = A⁻¹(Φ - I)`, `γ0 = Ψ b`,
/// `γ1 = A⁻¹(Ψ - hI) b / h` (the integral of `e^{A(h-s)} b s/h`). `e^{Ah}` by Sylvester's
/// formula, `e^{μh}[C I + S (A - μI)]` with `μ = -ζw` and `q² = μ² - w²`: `C = cos qh`,
/// `S = sin(qh)/q` for `ζ < 1`, `C = 1`, `S = h` for `ζ = 1`, and for `ζ > 1` from the two real
/// exponentials `e^{(μ±q)h}`, both at most 1, so nothing overflows at any bandwidth.
pub(super) fn second_order(
    w: f64,
    zeta: f64,
    h: f64,
) -> Option<(Matrix2<f64>, Vector2<f64>, Vector2<f64>)> {
    let a = Matrix2::new(0.0, 1.0, -w * w, -2.0 * zeta * w);
    let b = Vector2::new(0.0, w * w);
    let mu = -zeta * w;
    let q2 = mu * mu - w * w;
    let (c, s) = if q2 < 0.0 {
        let q = F::sqrt(-q2);
        let (sin, cos) = F::sin_cos(q * h);
        let decay = F::exp(mu * h);
        (decay * cos, decay * sin / q)
    } else if q2 == 0.0 {
        let decay = F::exp(mu * h);
        (decay, decay * h)
    } else {
        let q = F::sqrt(q2);
        let (slow, fast) = (F::exp((mu + q) * h), F::exp((mu - q) * h));
        // sinh by the difference where the exponentials differ much, by exp_m1 where they do not.
        let sinh = if 2.0 * q * h > 1.0 {
            (slow - fast) / 2.0
        } else {
            fast * F::exp_m1(2.0 * q * h) / 2.0
        };
        ((slow + fast) / 2.0, sinh / q)
    };
    let identity = Matrix2::identity();
    let phi = identity * c + (a - identity * mu) * s;
    // det A = w² > 0 (the series takes the bandwidths where it would underflow).
    let a_inv = a.try_inverse()?;
    let psi = a_inv * (phi - identity);
    Some((phi, psi * b, a_inv * (psi - identity * h) * b / h))
}
