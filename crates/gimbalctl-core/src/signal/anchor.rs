//! A prepared signal anchored at one time: the sines and cosines of its terms there, from which
//! its value and derivatives at that time and its values close to it follow without further
//! calls to `sin`. The closed loop anchors the reference and the disturbance once per sample;
//! the plant's integrator stages then read the disturbance a fraction of a sample later.
//!
//! Each sample is anchored exactly (`sin_cos` of the term's argument), not by rotating the last
//! sample's phases: then, at `f64`, a loop's reference is bit for bit the `sin` a caller stepping
//! the controller by hand computes, and an open-loop plant run anchored the same way sees the
//! same disturbance as the closed loop. Rotation would save one `sin_cos` per term and sample,
//! about 1 % of a closed-loop step.

use super::{AxisSignal, MAX_TERMS, PreparedSignal};
use crate::math::{Real, SMALL_ANGLE, Vector3, lit, small_sin_cos};

/// One axis at the anchor time: whether its window holds it, and the sine and cosine of each
/// term's argument `2π f t + φ` of the waveform in force there.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxisAnchor<T> {
    inside: bool,
    phases: [(T, T); MAX_TERMS],
}

/// A [`PreparedSignal`] anchored at time `t` ([`PreparedSignal::anchored`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchoredSignal<'a, T> {
    signal: &'a PreparedSignal<T>,
    time: T,
    /// Roll, pitch and yaw; only the first is filled in for a uniform signal.
    axes: [AxisAnchor<T>; 3],
}

impl<T: Real> AxisAnchor<T> {
    fn new(axis: &AxisSignal<T>, t: T) -> Self {
        let inside = axis.contains(t);
        let phases = axis.waveform(inside).terms.map(|term| {
            if term.amplitude == T::zero() {
                (T::zero(), T::one())
            } else {
                (term.angular_frequency() * t + term.phase).sin_cos_native()
            }
        });
        Self { inside, phases }
    }

    /// The `order`-th derivative at the anchor time: `A ω^n sin(arg + nπ/2)`, where the shift
    /// by a quarter period cycles through `sin`, `cos`, `-sin`, `-cos`.
    fn derivative(&self, axis: &AxisSignal<T>, order: u32) -> T {
        let waveform = axis.waveform(self.inside);
        let base = if order == 0 {
            waveform.offset
        } else {
            T::zero()
        };
        // Terms of zero amplitude count nothing, as in the direct evaluation.
        waveform
            .terms
            .iter()
            .zip(&self.phases)
            .filter(|(term, _)| term.amplitude != T::zero())
            .fold(base, |sum, (term, &(sin, cos))| {
                let shifted = match order % 4 {
                    0 => sin,
                    1 => cos,
                    2 => -sin,
                    _ => -cos,
                };
                sum + term.amplitude * term.order_scale(order) * shifted
            })
    }

    /// The value at `anchor + offset`, `time` (the caller checks that the window state is the
    /// anchor's): each term's argument advanced by `ω·offset` with the angle-addition formulas,
    /// exactly by `sin` where the advance exceeds [`SMALL_ANGLE`].
    fn value_after(&self, axis: &AxisSignal<T>, offset: T, time: T) -> T {
        let limit: T = lit(SMALL_ANGLE);
        let waveform = axis.waveform(self.inside);
        let mut sum = waveform.offset;
        for (term, &(sin, cos)) in waveform.terms.iter().zip(&self.phases) {
            if term.amplitude == T::zero() {
                continue;
            }
            let w = term.angular_frequency();
            let advance = w * offset;
            let value = if advance.abs() <= limit {
                let (sin_a, cos_a) = small_sin_cos(advance);
                sin * cos_a + cos * sin_a
            } else {
                (w * time + term.phase).sin_cos_native().0
            };
            sum += term.amplitude * value;
        }
        sum
    }
}

impl<T: Real> PreparedSignal<T> {
    /// The signal anchored at `t`: one `sin_cos` per sine term (per axis, or once for a uniform
    /// signal).
    pub fn anchored(&self, t: T) -> AnchoredSignal<'_, T> {
        let axes = &self.signal.axes;
        let first = AxisAnchor::new(&axes[0], t);
        let (pitch, yaw) = if self.uniform {
            (first, first)
        } else {
            (AxisAnchor::new(&axes[1], t), AxisAnchor::new(&axes[2], t))
        };
        AnchoredSignal {
            signal: self,
            time: t,
            axes: [first, pitch, yaw],
        }
    }
}

impl<T: Real> AnchoredSignal<'_, T> {
    /// The anchor time, s.
    pub fn time(&self) -> T {
        self.time
    }

    /// Per axis (once for a uniform signal), `f(axis signal, its anchor)`.
    fn per_axis(&self, f: impl Fn(&AxisSignal<T>, &AxisAnchor<T>) -> T) -> Vector3<T> {
        self.signal
            .per_axis(|i| f(&self.signal.signal.axes[i], &self.axes[i]))
    }

    /// The `order`-th time derivative at the anchor time (order 0 is the value); the same as
    /// [`PreparedSignal::derivative`] there, to rounding.
    pub fn derivative(&self, order: u32) -> Vector3<T> {
        let waves = self.per_axis(|axis, anchor| anchor.derivative(axis, order));
        self.with_profiles(waves, self.time, order)
    }

    /// `values` plus each axis's profile at `time` (nothing is added without profiles).
    fn with_profiles(&self, values: Vector3<T>, time: T, order: u32) -> Vector3<T> {
        if !self.signal.profiled {
            return values;
        }
        values
            + self
                .signal
                .per_axis(|i| self.signal.signal.axes[i].profile.derivative(time, order))
    }

    /// The value at the anchor time.
    pub fn value(&self) -> Vector3<T> {
        self.derivative(0)
    }

    /// The value at `time`, for times near the anchor (a plant step's stages): the same as
    /// [`PreparedSignal::value`] to rounding, at any time. Terms whose phase has advanced by at
    /// most [`SMALL_ANGLE`] since the anchor are shifted from it without `sin`; the others, and
    /// an axis whose window state differs from the anchor's, are evaluated directly.
    pub fn value_at(&self, time: T) -> Vector3<T> {
        // Exact when `time` and the anchor are within a factor of two (Sterbenz), as the stage
        // times of a sample are (and at an anchor at 0).
        let offset = time - self.time;
        if offset == T::zero() {
            return self.value();
        }
        let waves = self.per_axis(|axis, anchor| {
            if axis.contains(time) == anchor.inside {
                anchor.value_after(axis, offset, time)
            } else {
                axis.waveform(axis.contains(time)).derivative(time, 0)
            }
        });
        self.with_profiles(waves, time, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::{Signal3, SineTerm, Waveform};

    /// A term of zero amplitude counts nothing at any order, as in the direct evaluation, even
    /// where its `ω^order` overflows (1e120 Hz at order 3: ω³ = 2.5e362): not `0 · ∞`.
    #[test]
    fn zero_amplitude_terms_count_nothing_at_any_order() {
        let waveform = Waveform::sine(2.0, 0.5).with_term(2, SineTerm::new(0.0, 1e120));
        let signal = PreparedSignal::new(Signal3::uniform(AxisSignal::always(waveform)));
        let t = 0.25;
        for order in 0..4 {
            let direct = signal.derivative(t, order);
            assert!(direct.iter().all(|v: &f64| v.is_finite()));
            let anchored = signal.anchored(t).derivative(order);
            // Equal to rounding: the two evaluations round differently.
            assert!(
                (anchored - direct).amax() <= 1e-14 * direct.amax(),
                "order {order}: {anchored} vs {direct}"
            );
        }
    }

    /// Three axes with different waveforms (an offset, phases, a 50 Hz term, a window) so every
    /// branch is taken: uniform or not, shifted or direct, inside or outside the window.
    fn signals() -> [PreparedSignal<f64>; 2] {
        let slow = Waveform::sine(1.0, 0.5).with_term(
            1,
            SineTerm {
                amplitude: 0.1,
                frequency: 10.0,
                phase: 0.3,
            },
        );
        let fast = Waveform {
            offset: -0.25,
            ..Waveform::sine(0.7, 50.0).with_term(2, SineTerm::new(0.2, 3.0))
        };
        let windowed = AxisSignal::windowed(slow, fast, 0.4, 0.6);
        [
            PreparedSignal::new(Signal3::uniform(AxisSignal::always(slow))),
            PreparedSignal::new(Signal3 {
                axes: [windowed, AxisSignal::always(fast), AxisSignal::always(slow)],
            }),
        ]
    }

    #[test]
    fn f32_anchors_match_the_f64_signal_to_f32_rounding() {
        // The slow signal at f32 (the core's own f32 sines), anchored on a 1 ms grid over 5 s,
        // its stages a tenth of a sample apart, against the f64 evaluation at the same f32
        // times. The f32 arguments round twice (product and phase) by half an ulp: of 314 rad
        // (1.5e-5) for the 10 Hz term of amplitude 0.1, of 15.7 rad (4.8e-7) for the other, so
        // 0.1·3.1e-5 + 9.5e-7 = 4e-6 (measured 2.2e-6).
        let slow = Waveform::sine(1.0_f32, 0.5).with_term(
            1,
            SineTerm {
                amplitude: 0.1,
                frequency: 10.0,
                phase: 0.3,
            },
        );
        let signal = PreparedSignal::new(Signal3::uniform(AxisSignal::always(slow)));
        let exact = |t: f64| {
            (core::f64::consts::PI * t).sin()
                + 0.1 * (2.0 * core::f64::consts::PI * 10.0 * t + 0.3).sin()
        };
        let mut worst = 0.0_f64;
        for k in (0..5000).step_by(11) {
            let t = k as f32 * 1e-3;
            let anchor = signal.anchored(t);
            for j in 0..=10 {
                let time = t + j as f32 * 1e-4;
                let got = anchor.value_at(time).x;
                let error = (f64::from(got) - exact(f64::from(time))).abs();
                assert!(error <= 4e-6, "{time}: {got} ({error:e})");
                worst = worst.max(error);
            }
        }
        assert!(worst > 1e-7, "f32 rounding is visible: {worst:e}");
    }

    #[test]
    fn shifted_and_direct_terms_are_each_exact_where_they_are_used() {
        // Early anchors (t ≤ 10 ms, arguments below 4 rad: the direct evaluation is exact to
        // an ulp or two there) and offsets across a sample and past it. A 50 Hz term with a
        // phase advances past SMALL_ANGLE after 0.32 ms, a 10 Hz one never within 1.1 ms.
        // Within the limit the shift is exact to rounding (1e-15 for amplitudes summing to
        // 1.7); past it the term is evaluated directly, so a signal of fast terms alone is
        // bit for bit the direct value (a polynomial there, at 0.35 rad, would be 2e-13 off).
        let terms = |fast_only: bool| {
            let fast = SineTerm {
                amplitude: 0.7,
                frequency: 50.0,
                phase: 0.7,
            };
            let waveform = Waveform::zero().with_term(0, fast);
            if fast_only {
                waveform
            } else {
                waveform.with_term(
                    1,
                    SineTerm {
                        amplitude: 1.0,
                        frequency: 10.0,
                        phase: 0.3,
                    },
                )
            }
        };
        for fast_only in [false, true] {
            let signal =
                PreparedSignal::new(Signal3::uniform(AxisSignal::always(terms(fast_only))));
            for k in 0..=10 {
                let t = f64::from(k) * 1e-3;
                let anchor = signal.anchored(t);
                for j in 0..=22 {
                    let time = t + f64::from(j) * 0.5e-4;
                    let (got, want) = (anchor.value_at(time).x, signal.value(time).x);
                    let past = 2.0 * core::f64::consts::PI * 50.0 * (time - t) > SMALL_ANGLE;
                    if fast_only && past {
                        assert_eq!(got, want, "{time} from {t}");
                    } else {
                        assert!(
                            (got - want).abs() <= 1e-15,
                            "{time} from {t}: {got} vs {want}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn anchored_values_match_direct_evaluation() {
        // Anchors on a 1 ms grid over 5 s and offsets across a sample (the RK4 stage times of
        // 1 and 10 steps) and past it; against the direct evaluation of each term's sin. The
        // tolerance is rounding of arguments up to 2π·50·5 ≈ 1.6e3 rad (2.3e-13 for an ulp of
        // the argument) on amplitudes up to 1.
        for signal in signals() {
            for k in (0..5000).step_by(7) {
                let t = f64::from(k) * 1e-3;
                let anchor = signal.anchored(t);
                for order in 0..4 {
                    let (got, want) = (anchor.derivative(order), signal.derivative(t, order));
                    let scale = (2.0 * core::f64::consts::PI * 50.0).powi(order as i32);
                    assert!((got - want).amax() <= 1e-12 * scale, "order {order} at {t}");
                }
                for j in 0..=22 {
                    let time = t + f64::from(j) * 0.5e-4;
                    let (got, want) = (anchor.value_at(time), signal.value(time));
                    assert!(
                        (got - want).amax() <= 1e-12,
                        "{time} from {t}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
