//! Recorded signals: a time series on the three axes, borrowed from its owner (no allocation),
//! read between its samples by straight lines or by holding the last sample.
//!
//! Before the first sample the series is its first value, after the last its last value. Its
//! derivatives are those of the interpolant: with [`Interpolation::Linear`] the first derivative
//! is the slope of the segment (the later segment at a sample) and the second is zero; with
//! [`Interpolation::Hold`] both are zero. A controller that needs a recorded reference's rate and
//! acceleration is better served by deriving them itself (its tracking differentiator, the
//! default `ReferenceDerivatives::Controller`) than by these.

use crate::Error;
use crate::math::{Real, Vector3, magnitude_limit};

/// How a series is read between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Straight lines between samples. Default.
    #[default]
    Linear,
    /// Each sample held until the next (a zero-order hold).
    Hold,
}

/// `values[k]` (roll, pitch, yaw) at `times[k]`, borrowed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Series<'a, T> {
    times: &'a [T],
    values: &'a [[T; 3]],
    interpolation: Interpolation,
}

impl<'a, T: Real> Series<'a, T> {
    /// A series after checking that it has at least two samples, one value per time, times
    /// finite and strictly increasing, values finite and within
    /// [`magnitude_limit`] (the error names `name`).
    pub fn new(
        times: &'a [T],
        values: &'a [[T; 3]],
        interpolation: Interpolation,
        name: &'static str,
    ) -> Result<Self, Error> {
        if times.len() < 2 || times.len() != values.len() {
            return Err(Error::invalid(
                name,
                "a series of at least 2 samples, as many values as times",
            ));
        }
        if !times.iter().all(|t| t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::invalid(
                name,
                "a series whose times are finite and strictly increasing",
            ));
        }
        let limit = magnitude_limit::<T>();
        if !values
            .iter()
            .flatten()
            .all(|v| v.is_finite() && v.abs() <= limit)
        {
            return Err(Error::invalid(
                name,
                "a series of finite values, each at most 6.7e153 (f32: 9.2e18) in magnitude",
            ));
        }
        Ok(Self {
            times,
            values,
            interpolation,
        })
    }

    /// The index `k` of the segment `[times[k], times[k+1])` holding `t`, or `None` outside the
    /// series.
    fn segment(&self, t: T) -> Option<usize> {
        let last = self.times.len() - 1;
        if !(t >= self.times[0] && t < self.times[last]) {
            return None;
        }
        // The first sample after t, minus one; t < times[last] keeps it below `last`.
        Some(self.times.partition_point(|&time| time <= t) - 1)
    }

    fn vector(&self, k: usize) -> Vector3<T> {
        Vector3::from(self.values[k])
    }

    /// The value at `t`.
    pub fn value(&self, t: T) -> Vector3<T> {
        let last = self.times.len() - 1;
        let Some(k) = self.segment(t) else {
            return if t < self.times[0] {
                self.vector(0)
            } else {
                self.vector(last)
            };
        };
        match self.interpolation {
            Interpolation::Hold => self.vector(k),
            Interpolation::Linear => {
                let (t0, t1) = (self.times[k], self.times[k + 1]);
                let fraction = (t - t0) / (t1 - t0);
                let (v0, v1) = (self.vector(k), self.vector(k + 1));
                v0 + (v1 - v0) * fraction
            }
        }
    }

    /// The `order`-th derivative at `t` (module docs: of the interpolant).
    pub fn derivative(&self, t: T, order: u32) -> Vector3<T> {
        match (order, self.interpolation, self.segment(t)) {
            (0, _, _) => self.value(t),
            (1, Interpolation::Linear, Some(k)) => {
                (self.vector(k + 1) - self.vector(k)) / (self.times[k + 1] - self.times[k])
            }
            _ => Vector3::zeros(),
        }
    }

    /// True when a sample, where the interpolant has a corner or a jump, lies in `[from, to]`.
    pub fn has_sample_in(&self, from: T, to: T) -> bool {
        let first = self.times.partition_point(|&time| time < from);
        first < self.times.len() && self.times[first] <= to
    }
}

/// The recorded signals a loop adds to its parametric ones, sample by sample
/// ([`crate::ClosedLoop::step_recorded`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Recorded<'a, T> {
    /// Added to the reference, rad.
    pub reference: Option<Series<'a, T>>,
    /// Added to the disturbance.
    pub disturbance: Option<Series<'a, T>>,
    /// Added to the base's attitude, rad (a `rigid_body` plant only).
    pub base_motion: Option<Series<'a, T>>,
}

impl<T> Recorded<'_, T> {
    /// No recorded signal.
    pub fn none() -> Self {
        Self {
            reference: None,
            disturbance: None,
            base_motion: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIMES: [f64; 4] = [0.0, 0.5, 1.5, 2.0];
    const VALUES: [[f64; 3]; 4] = [
        [0.0, 1.0, -1.0],
        [1.0, 1.0, 0.0],
        [-1.0, 2.0, 0.5],
        [0.0, 0.0, 0.0],
    ];

    #[test]
    fn linear_and_hold_read_between_samples() {
        let linear = Series::new(&TIMES, &VALUES, Interpolation::Linear, "series").unwrap();
        let hold = Series::new(&TIMES, &VALUES, Interpolation::Hold, "series").unwrap();
        assert_eq!(linear.value(0.25), Vector3::new(0.5, 1.0, -0.5));
        assert_eq!(linear.value(1.0), Vector3::new(0.0, 1.5, 0.25));
        assert_eq!(hold.value(1.0), Vector3::new(1.0, 1.0, 0.0));
        assert_eq!(linear.derivative(1.0, 1), Vector3::new(-2.0, 1.0, 0.5));
        assert_eq!(linear.derivative(1.0, 2), Vector3::zeros());
        assert_eq!(hold.derivative(1.0, 1), Vector3::zeros());
        // At a sample, the later segment; outside, the end values and no slope.
        assert_eq!(linear.derivative(0.5, 1), Vector3::new(-2.0, 1.0, 0.5));
        assert_eq!(linear.value(-1.0), Vector3::from(VALUES[0]));
        assert_eq!(linear.value(9.0), Vector3::from(VALUES[3]));
        assert_eq!(linear.value(2.0), Vector3::from(VALUES[3]));
        assert_eq!(linear.derivative(9.0, 1), Vector3::zeros());
        for (k, t) in TIMES.iter().enumerate() {
            assert_eq!(linear.value(*t), Vector3::from(VALUES[k]), "sample {k}");
        }
    }

    #[test]
    fn samples_are_found_in_intervals() {
        let s = Series::new(&TIMES, &VALUES, Interpolation::Linear, "series").unwrap();
        assert!(
            s.has_sample_in(0.4, 0.5) && s.has_sample_in(1.5, 1.6) && s.has_sample_in(2.0, 3.0)
        );
        assert!(!s.has_sample_in(0.6, 1.4) && !s.has_sample_in(2.1, 3.0));
    }

    #[test]
    fn bad_series_are_refused() {
        let bad = |times: &[f64], values: &[[f64; 3]]| {
            Series::new(times, values, Interpolation::Linear, "series").is_err()
        };
        assert!(bad(&[0.0], &[[0.0; 3]]));
        assert!(bad(&[0.0, 1.0], &[[0.0; 3]]));
        assert!(bad(&[0.0, 0.0], &[[0.0; 3]; 2]));
        assert!(bad(&[1.0, 0.0], &[[0.0; 3]; 2]));
        assert!(bad(&[0.0, f64::NAN], &[[0.0; 3]; 2]));
        assert!(bad(&[0.0, 1.0], &[[0.0; 3], [f64::INFINITY, 0.0, 0.0]]));
    }
}
