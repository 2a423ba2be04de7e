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
    settled_samples: u64,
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
    /// `max |e|` over samples at or after the settling time, rad; NaN if there was none (the run
    /// was shorter than the settling time or stopped before it): undefined, not a small error.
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
            settled_samples: 0,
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
            self.settled_samples += 1;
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
            max_error_settled: if self.settled_samples == 0 {
                Vector3::repeat(lit(f64::NAN))
            } else {
                self.max_settled
            },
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand values of `tests/test_metrics.py`: four samples at dt = 0.5 s, roll carries
    /// e = [1, -2, 0, 3] and u = [0, 2, -1, 1], and the torque limit clips roll at t = 0.5.
    #[test]
    fn hand_values() {
        let mut acc = MetricsAccumulator::new(1.0);
        for (k, (e, u)) in [(1.0, 0.0), (-2.0, 2.0), (0.0, -1.0), (3.0, 1.0)]
            .into_iter()
            .enumerate()
        {
            let t = 0.5 * k as f64;
            acc.add(
                t,
                &Vector3::new(e, 0.0, 0.5),
                &Vector3::new(u, 0.0, 1.0),
                &[k == 1, false, false],
            );
        }
        let m = acc.finish(0.5);
        assert_eq!(m.iae_sum.x, 6.0);
        assert_eq!(m.ise_sum.x, 14.0);
        assert_eq!(m.iae.x, 3.0);
        assert_eq!(m.ise.x, 7.0);
        // rms = √(Σe²/n): roll √(14/4), pitch 0, yaw 0.5 at every sample.
        assert_eq!(m.rms, Vector3::new(3.5f64.sqrt(), 0.0, 0.5));
        assert_eq!(m.itae.x, 0.5 * (0.5 * 2.0 + 1.5 * 3.0));
        assert_eq!(m.max_error_settled, Vector3::new(3.0, 0.0, 0.5));
        assert_eq!(m.effort.x, 2.0);
        assert_eq!(m.peak_torque.x, 2.0);
        assert_eq!(m.chattering, Vector3::new(7.0, 0.0, 0.0));
        assert_eq!(m.saturated_share, Vector3::new(0.25, 0.0, 0.0));
        assert_eq!(m.samples, 4);
    }

    /// The settled maximum counts the sample at the settling time itself (`t ≥ t_s`), and the
    /// running variation is the chattering measure so far.
    #[test]
    fn settled_window_starts_at_the_settling_time() {
        let mut acc = MetricsAccumulator::new(1.0);
        let samples = [(0.5, 9.0, 1.0), (1.0, 2.0, -1.0), (1.5, 1.0, 0.5)];
        for (t, e, u) in samples {
            acc.add(t, &Vector3::repeat(e), &Vector3::repeat(u), &[false; 3]);
            if t == 1.0 {
                assert_eq!(acc.variation(), Vector3::repeat(2.0));
            }
        }
        let m = acc.finish(0.5);
        assert_eq!(m.max_error_settled, Vector3::repeat(2.0));
        assert_eq!(acc.variation(), Vector3::repeat(3.5));
        assert_eq!(m.chattering, acc.variation());
    }

    /// `named` pairs each name with its own metric, in the order of `NAMES`.
    #[test]
    fn named_pairs_each_name_with_its_metric() {
        let mut acc = MetricsAccumulator::new(0.0);
        acc.add(
            0.0,
            &Vector3::new(1.0, -2.0, 3.0),
            &Vector3::new(2.0, 0.0, -4.0),
            &[true, false, false],
        );
        acc.add(
            1.0,
            &Vector3::new(-1.0, 0.0, 1.0),
            &Vector3::new(-2.0, 1.0, 0.0),
            &[false; 3],
        );
        let m = acc.finish(0.25);
        let expected = [
            m.iae_sum,
            m.ise_sum,
            m.iae,
            m.ise,
            m.itae,
            m.rms,
            m.max_error_settled,
            m.effort,
            m.peak_torque,
            m.chattering,
            m.saturated_share,
        ];
        let named = m.named();
        for (j, (name, value)) in named.iter().enumerate() {
            assert_eq!(*name, RunMetrics::<f64>::NAMES[j]);
            assert_eq!(*value, expected[j], "{name}");
        }
        // Distinct metrics here, so a swapped pair would show.
        assert_eq!(m.peak_torque, Vector3::new(2.0, 1.0, 4.0));
        assert_eq!(m.saturated_share, Vector3::new(0.5, 0.0, 0.0));
    }

    /// No sample at or after the settling time: the settled maximum is undefined, not 0.
    #[test]
    fn settled_error_is_nan_when_no_sample_is_late_enough() {
        let mut acc = MetricsAccumulator::new(5.0);
        acc.add(0.0, &Vector3::repeat(1.0), &Vector3::zeros(), &[false; 3]);
        let m = acc.finish(1e-3);
        assert!(m.max_error_settled.iter().all(|v: &f64| v.is_nan()));
        assert_eq!(m.iae_sum, Vector3::repeat(1.0));
        assert!(
            MetricsAccumulator::<f32>::new(0.0)
                .finish(1e-3)
                .max_error_settled
                .x
                .is_nan()
        );
    }
}
