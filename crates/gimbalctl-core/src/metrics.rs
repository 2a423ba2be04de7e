//! Streaming run metrics, per axis, without storing the run: what a batch of thousands of
//! simulations (or a firmware self-test) needs.
//!
//! The same definitions as the Python package's `gimbalctl.metrics` (which works on stored
//! arrays and is the reference for these in the tests): the paper's tables are plain sums over
//! the samples (`iae_sum = Σ|e_k|`, `ise_sum = Σe_k²`); the time integrals use the rectangle rule.

use crate::math::{Real, Vector3, lit};

/// Accumulates the metrics of one run sample by sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsAccumulator<T> {
    settling_time: T,
    samples: u64,
    abs_sum: Vector3<T>,
    square_sum: Vector3<T>,
    time_abs_sum: Vector3<T>,
    max_settled: Vector3<T>,
    torque_abs_sum: Vector3<T>,
    peak_torque: Vector3<T>,
    chattering: Vector3<T>,
    saturated_samples: [u64; 3],
    last_torque: Option<Vector3<T>>,
}

/// Final metrics of a run, per axis (see [`MetricsAccumulator`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunMetrics<T> {
    /// `Σ|e_k|`, rad (the paper's IAE of Tables 2 and 4).
    pub iae_sum: Vector3<T>,
    /// `Σe_k²`, rad² (the paper's ISE of Tables 3 and 5).
    pub ise_sum: Vector3<T>,
    /// `∫|e|dt`, rad·s.
    pub iae: Vector3<T>,
    /// `∫e²dt`, rad²·s.
    pub ise: Vector3<T>,
    /// `∫t|e|dt`, rad·s².
    pub itae: Vector3<T>,
    /// Root mean square of `e`, rad.
    pub rms: Vector3<T>,
    /// `max |e|` over samples at or after the settling time, rad (0 if none).
    pub max_error_settled: Vector3<T>,
    /// `∫|u|dt`, N·m·s.
    pub effort: Vector3<T>,
    /// `max |u|`, N·m.
    pub peak_torque: Vector3<T>,
    /// `Σ|u_k - u_(k-1)|`, N·m: the torque's total variation, the chattering measure.
    pub chattering: Vector3<T>,
    /// Share of the samples at which the torque limit clipped the axis, in `[0, 1]`.
    pub saturated_share: Vector3<T>,
    /// Samples accumulated.
    pub samples: u64,
}

impl<T: Real> RunMetrics<T> {
    /// Names of the per-axis metrics, in the order of [`RunMetrics::named`].
    pub const NAMES: [&'static str; 11] = [
        "iae_sum",
        "ise_sum",
        "iae",
        "ise",
        "itae",
        "rms",
        "max_error_settled",
        "effort",
        "peak_torque",
        "chattering",
        "saturated_share",
    ];

    /// Every per-axis metric with its name, in the order of [`RunMetrics::NAMES`].
    pub fn named(&self) -> [(&'static str, Vector3<T>); 11] {
        let values = [
            self.iae_sum,
            self.ise_sum,
            self.iae,
            self.ise,
            self.itae,
            self.rms,
            self.max_error_settled,
            self.effort,
            self.peak_torque,
            self.chattering,
            self.saturated_share,
        ];
        core::array::from_fn(|j| (Self::NAMES[j], values[j]))
    }
}

impl<T: Real> MetricsAccumulator<T> {
    /// An empty accumulator; `max_error_settled` counts samples with `t ≥ settling_time`.
    pub fn new(settling_time: T) -> Self {
        let z = Vector3::zeros();
        Self {
            settling_time,
            samples: 0,
            abs_sum: z,
            square_sum: z,
            time_abs_sum: z,
            max_settled: z,
            torque_abs_sum: z,
            peak_torque: z,
            chattering: z,
            saturated_samples: [0; 3],
            last_torque: None,
        }
    }

    /// Adds the sample at time `t` with error `error`, torque `torque` and the axes the torque
    /// limit clipped, `saturated`.
    pub fn add(&mut self, t: T, error: &Vector3<T>, torque: &Vector3<T>, saturated: &[bool; 3]) {
        let abs_error = error.abs();
        let abs_torque = torque.abs();
        self.samples += 1;
        self.abs_sum += abs_error;
        self.square_sum += error.component_mul(error);
        self.time_abs_sum += abs_error * t;
        if t >= self.settling_time {
            self.max_settled = self.max_settled.sup(&abs_error);
        }
        self.torque_abs_sum += abs_torque;
        self.peak_torque = self.peak_torque.sup(&abs_torque);
        if let Some(last) = self.last_torque {
            self.chattering += (torque - last).abs();
        }
        self.last_torque = Some(*torque);
        for (count, clipped) in self.saturated_samples.iter_mut().zip(saturated) {
            *count += u64::from(*clipped);
        }
    }

    /// `Σ|u_k - u_(k-1)|` so far, N·m per axis: lets a caller stop a run once its torque has
    /// varied more than a budget allows.
    pub fn variation(&self) -> Vector3<T> {
        self.chattering
    }

    /// The metrics for sample step `dt`.
    pub fn finish(&self, dt: T) -> RunMetrics<T> {
        let n: T = lit(self.samples.max(1) as f64);
        RunMetrics {
            iae_sum: self.abs_sum,
            ise_sum: self.square_sum,
            iae: self.abs_sum * dt,
            ise: self.square_sum * dt,
            itae: self.time_abs_sum * dt,
            rms: (self.square_sum / n).map(|v| v.sqrt()),
            max_error_settled: self.max_settled,
            effort: self.torque_abs_sum * dt,
            peak_torque: self.peak_torque,
            chattering: self.chattering,
            saturated_share: Vector3::from_fn(|i, _| {
                lit::<T>(self.saturated_samples[i] as f64) / n
            }),
            samples: self.samples,
        }
    }
}
