//! Han's nonlinear tracking differentiator, eqs. (26)-(29), one stage and the two-stage cascade
//! of section 5.1.
//!
//! One stage tracks a sampled signal `v` with `x1` and returns its rate in `x2`:
//! `x1 ← x1 + h·x2`, `x2 ← x2 + h·fhan(x1 - v, x2, r, h0)`. The first argument is state minus
//! reference: the text prints reference minus state for stage I, which is positive feedback and
//! diverges (docs/readings.md). `h` is the sample step of the update, `h0 ≥ h` the filter factor inside
//! `fhan` (the paper's `fst` uses the sample step for both: `h0 = h`).

use crate::Error;
use crate::controller::{MAX_STEP, Reference};
use crate::math::{
    Real, Vector3, all_finite, ensure_bounded, ensure_control_step, has_finite_reciprocal, lit,
    sign,
};

/// Han's time-optimal synthesis function `fhan(x1, x2, r, h0)` (eqs. 28-29 with the minus signs
/// restored): the acceleration, bounded by `r` in magnitude, that brings the double integrator
/// (`x1` error, `x2` rate) to rest at the origin in minimum time on the grid of step `h0`.
///
/// `|fhan| ≤ r` (up to rounding) for all finite `x1`, `x2`, `r > 0` and `h0 ≥ 0` with `r·h0`
/// finite, which [`TdParams::validate`] guarantees at the longest step. With `h0 = 0`, or `r·h0`
/// below the smallest float, the linear zone `|a| ≤ r·h0` has no width and the law is the
/// continuous-time bang-bang `-r·sign(a)`, 0 at `a = 0` (at rest at the origin).
pub fn fhan<T: Real>(x1: T, x2: T, r: T, h0: T) -> T {
    let d = r * h0; // eq. (28): the threshold r·Δt on a
    let d0 = h0 * d; // eq. (29): the threshold r·Δt² on y
    let y = x1 + h0 * x2;
    let a = if y.abs() > d0 {
        let a0 = (d * d + lit::<T>(8.0) * r * y.abs()).sqrt();
        x2 + (a0 - d) / lit(2.0) * sign(y)
    } else if h0 > T::zero() {
        x2 + y / h0
    } else {
        // h0 = 0, so y = x1 = 0 here: only the rate is left.
        x2
    };
    if a.abs() > d {
        -r * sign(a)
    } else if d > T::zero() {
        let f = -r * a / d;
        // `r·a` can overflow when r² h0 is huge although |a| ≤ d: the same ratio taken first.
        if f.is_finite() { f } else { -r * (a / d) }
    } else {
        // d = 0, and so a = 0: at rest at the origin.
        T::zero()
    }
}

/// Parameters of one differentiator stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TdParams<T> {
    /// Tracking speed `r` (bound on the tracked acceleration, unit of the signal per s²).
    pub speed: T,
    /// Filter factor as a multiple of the sample step: `h0 = filter_factor · h`, at least 1.
    /// Default 1 (`h0 = h`, the paper's `fst`); a few steps filter noise more strongly.
    pub filter_factor: T,
}

impl<T: Real> TdParams<T> {
    /// A stage with tracking speed `speed` and `h0 = h`.
    pub fn new(speed: T) -> Self {
        Self {
            speed,
            filter_factor: T::one(),
        }
    }

    /// Checks `speed > 0` with a finite reciprocal (the tracking time scale; a subnormal `f32`
    /// speed has none), `filter_factor ≥ 1`, and `speed · filter_factor · MAX_STEP` finite (the
    /// largest threshold `d = r·h0` of [`fhan`], which must not overflow).
    pub fn validate(&self) -> Result<(), Error> {
        if !has_finite_reciprocal(self.speed) {
            return Err(Error::invalid(
                "speed",
                "finite and > 0 with a finite reciprocal",
            ));
        }
        if !(self.filter_factor.is_finite() && self.filter_factor >= T::one()) {
            return Err(Error::invalid("filter_factor", "finite and >= 1 (h0 >= h)"));
        }
        if !(self.speed * self.filter_factor * lit(MAX_STEP)).is_finite() {
            return Err(Error::invalid(
                "speed, filter_factor",
                "speed * filter_factor * MAX_STEP finite",
            ));
        }
        Ok(())
    }
}

/// One tracking-differentiator stage on three channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingDifferentiator<T> {
    params: TdParams<T>,
    /// Tracked value.
    value: Vector3<T>,
    /// Its rate.
    rate: Vector3<T>,
    started: bool,
}

impl<T: Real> TrackingDifferentiator<T> {
    /// A stage after validating `params`. Its first update starts it at the input with zero rate.
    pub fn new(params: TdParams<T>) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            params,
            value: Vector3::zeros(),
            rate: Vector3::zeros(),
            started: false,
        })
    }

    /// Forgets the history; the next update restarts at its input.
    pub fn reset(&mut self) {
        self.value = Vector3::zeros();
        self.rate = Vector3::zeros();
        self.started = false;
    }

    /// Starts the stage at `value` with rate `rate` instead of at its first input.
    pub fn start_at(&mut self, value: Vector3<T>, rate: Vector3<T>) {
        self.value = value;
        self.rate = rate;
        self.started = true;
    }

    /// One update with input `input` and sample step `h` (eq. 26); returns `(value, rate)` after it.
    ///
    /// Errors, with the stage unchanged: `h` outside `(0, MAX_STEP]`, an input that is not finite
    /// or beyond [`crate::math::magnitude_limit`], or a result that overflows.
    pub fn update(&mut self, input: &Vector3<T>, h: T) -> Result<(Vector3<T>, Vector3<T>), Error> {
        ensure_control_step(h, "h")?;
        ensure_bounded(input, "input")?;
        let mut stage = *self;
        if !stage.started {
            stage.start_at(*input, Vector3::zeros());
        }
        let h0 = stage.params.filter_factor * h;
        let r = stage.params.speed;
        let value = stage.value + stage.rate * h;
        let rate = Vector3::from_fn(|i, _| {
            stage.rate[i] + h * fhan(stage.value[i] - input[i], stage.rate[i], r, h0)
        });
        if !(all_finite(&value) && all_finite(&rate)) {
            return Err(Error::NonFinite {
                name: "differentiator",
            });
        }
        self.value = value;
        self.rate = rate;
        self.started = true;
        Ok((value, rate))
    }
}

/// Parameters of the two-stage cascade of section 5.1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoStageParams<T> {
    /// Stage I (signal → its rate). Default `r = 40` (section 5.1).
    pub first: TdParams<T>,
    /// Stage II (stage I's rate → the second derivative). Default `r = 100` (section 5.1).
    pub second: TdParams<T>,
}

impl<T: Real> Default for TwoStageParams<T> {
    fn default() -> Self {
        Self {
            first: TdParams::new(lit(40.0)),
            second: TdParams::new(lit(100.0)),
        }
    }
}

impl<T: Real> TwoStageParams<T> {
    /// Validates both stages.
    pub fn validate(&self) -> Result<(), Error> {
        self.first.validate()?;
        self.second.validate()
    }
}

/// Estimates of a signal and its first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derivatives<T> {
    /// Tracked signal `xd1`.
    pub value: Vector3<T>,
    /// First derivative `xd2`.
    pub rate: Vector3<T>,
    /// Second derivative `xd4`.
    pub acceleration: Vector3<T>,
}

/// The reference derivatives a controller uses ([`TwoStageDifferentiator::complete`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct UsedDerivatives<T> {
    /// `ẋd`, given or derived.
    pub rate: Vector3<T>,
    /// `ẍd`, given or derived.
    pub acceleration: Vector3<T>,
    /// The differentiator's output, when it was stepped.
    pub derived: Option<Derivatives<T>>,
}

/// Two cascaded stages, eqs. (26)-(27): stage II tracks stage I's new rate `xd2(t + Δt)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoStageDifferentiator<T> {
    first: TrackingDifferentiator<T>,
    second: TrackingDifferentiator<T>,
}

impl<T: Real> TwoStageDifferentiator<T> {
    /// The reference's rate and acceleration as a controller uses them: what the reference
    /// gives, the rest from this differentiator, stepped on the reference angles only when one
    /// is missing; and the differentiator's output when it was stepped. Inlined: called out of
    /// line it cost the sliding-mode update 116 instructions a sample (benches/README.md counts).
    #[inline(always)]
    pub(crate) fn complete(
        &mut self,
        reference: &Reference<T>,
        dt: T,
    ) -> Result<UsedDerivatives<T>, Error> {
        let derived = match (reference.rates, reference.accelerations) {
            (Some(_), Some(_)) => None,
            _ => Some(self.update(&reference.angles, dt)?),
        };
        let rate = reference
            .rates
            .or(derived.map(|d| d.rate))
            .unwrap_or_else(Vector3::zeros);
        let acceleration = reference
            .accelerations
            .or(derived.map(|d| d.acceleration))
            .unwrap_or_else(Vector3::zeros);
        Ok(UsedDerivatives {
            rate,
            acceleration,
            derived,
        })
    }

    /// A cascade after validating `params`.
    pub fn new(params: TwoStageParams<T>) -> Result<Self, Error> {
        Ok(Self {
            first: TrackingDifferentiator::new(params.first)?,
            second: TrackingDifferentiator::new(params.second)?,
        })
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.first.reset();
        self.second.reset();
    }

    /// One update with input `input` and sample step `h`; on error (see
    /// [`TrackingDifferentiator::update`]) both stages are unchanged.
    pub fn update(&mut self, input: &Vector3<T>, h: T) -> Result<Derivatives<T>, Error> {
        let mut first = self.first;
        let (value, rate) = first.update(input, h)?;
        let (_, acceleration) = self.second.update(&rate, h)?;
        self.first = first;
        Ok(Derivatives {
            value,
            rate,
            acceleration,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fhan_hand_values() {
        // Linear zone: x1 = 0, x2 = 0.01, r = 40, h0 = 0.002: d = 0.08, d0 = 1.6e-4,
        // y = 2e-5 (inside d0), a = 0.01 + 0.01 = 0.02, fhan = -40·0.02/0.08 = -10.
        assert!((fhan(0.0f64, 0.01, 40.0, 0.002) + 10.0).abs() < 1e-12);
        // Far zone: x1 = 1, x2 = 0: y = 1, a0 = sqrt(0.0064 + 320), a = (a0 - 0.08)/2 > d: -r.
        assert_eq!(fhan(1.0f64, 0.0, 40.0, 0.002), -40.0);
    }
}
