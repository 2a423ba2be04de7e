//! Reference and disturbance signals of section 5, and seeded measurement noise, so that whole
//! runs stay in Rust without allocation.

mod anchor;

pub use anchor::AnchoredSignal;

use crate::Error;
use crate::math::{Real, Vector3, lit};

/// Most sine terms a [`Waveform`] holds.
pub const MAX_TERMS: usize = 3;

/// One term `amplitude · sin(2π · frequency · t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineTerm<T> {
    /// Amplitude (unit of the signal).
    pub amplitude: T,
    /// Frequency, Hz (`sin(πt)` is 0.5 Hz).
    pub frequency: T,
    /// Phase, rad.
    pub phase: T,
}

impl<T: Real> SineTerm<T> {
    /// `amplitude · sin(2π frequency t)`.
    pub fn new(amplitude: T, frequency: T) -> Self {
        Self {
            amplitude,
            frequency,
            phase: T::zero(),
        }
    }

    fn zero() -> Self {
        Self::new(T::zero(), T::zero())
    }

    /// `ω = 2π f`, rad/s.
    fn angular_frequency(&self) -> T {
        T::two_pi() * self.frequency
    }

    /// `ω^order`, the factor of the `order`-th derivative.
    fn order_scale(&self, order: u32) -> T {
        let w = self.angular_frequency();
        match order {
            0 => T::one(),
            1 => w,
            2 => w * w,
            _ => w.powi(order as i32),
        }
    }

    /// The `order`-th time derivative at `t` (order 0 is the value).
    fn derivative(&self, t: T, order: u32) -> T {
        if self.amplitude == T::zero() {
            return T::zero();
        }
        let arg =
            self.angular_frequency() * t + self.phase + T::frac_pi_2() * lit(f64::from(order % 4));
        self.amplitude * self.order_scale(order) * arg.sin()
    }
}

/// An offset plus up to [`MAX_TERMS`] sine terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waveform<T> {
    /// Constant part.
    pub offset: T,
    /// Sine terms; unused ones have zero amplitude.
    pub terms: [SineTerm<T>; MAX_TERMS],
}

impl<T: Real> Waveform<T> {
    /// The zero signal.
    pub fn zero() -> Self {
        Self::constant(T::zero())
    }

    /// A constant.
    pub fn constant(offset: T) -> Self {
        Self {
            offset,
            terms: [SineTerm::zero(); MAX_TERMS],
        }
    }

    /// `amplitude · sin(2π frequency t)`.
    pub fn sine(amplitude: T, frequency: T) -> Self {
        Self::zero().with_term(0, SineTerm::new(amplitude, frequency))
    }

    /// This waveform with term `index` replaced (indices past [`MAX_TERMS`] are ignored).
    pub fn with_term(mut self, index: usize, term: SineTerm<T>) -> Self {
        if let Some(slot) = self.terms.get_mut(index) {
            *slot = term;
        }
        self
    }

    /// The `order`-th time derivative at `t` (order 0 is the value).
    pub fn derivative(&self, t: T, order: u32) -> T {
        let base = if order == 0 { self.offset } else { T::zero() };
        self.terms
            .iter()
            .fold(base, |acc, term| acc + term.derivative(t, order))
    }

    /// `|offset|` (order 0) plus `Σ |A| |ω|^order`: no time gives a larger `order`-th derivative.
    /// Terms of zero amplitude count nothing, as in [`Waveform::derivative`] (never `0 · ∞`).
    fn derivative_bound(&self, order: u32) -> T {
        let base = if order == 0 {
            self.offset.abs()
        } else {
            T::zero()
        };
        self.terms
            .iter()
            .filter(|term| term.amplitude != T::zero())
            .fold(base, |acc, term| {
                acc + (term.amplitude * term.order_scale(order)).abs()
            })
    }

    fn validate(&self, name: &'static str) -> Result<(), Error> {
        let finite = self.offset.is_finite()
            && self
                .terms
                .iter()
                .all(|s| s.amplitude.is_finite() && s.frequency.is_finite() && s.phase.is_finite());
        if finite {
            Ok(())
        } else {
            Err(Error::invalid(name, "finite"))
        }
    }
}

/// One axis of a signal: `inside` on the closed window `[start, end]`, `outside` elsewhere.
/// With `start > end` the window is empty and the signal is `outside` everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisSignal<T> {
    /// Signal outside the window.
    pub outside: Waveform<T>,
    /// Signal on the window.
    pub inside: Waveform<T>,
    /// Window start, s.
    pub start: T,
    /// Window end, s.
    pub end: T,
}

impl<T: Real> AxisSignal<T> {
    /// The same waveform at all times.
    pub fn always(waveform: Waveform<T>) -> Self {
        Self {
            outside: waveform,
            inside: waveform,
            start: T::one(),
            end: T::zero(),
        }
    }

    /// `inside` on `[start, end]`, `outside` elsewhere.
    pub fn windowed(outside: Waveform<T>, inside: Waveform<T>, start: T, end: T) -> Self {
        Self {
            outside,
            inside,
            start,
            end,
        }
    }

    /// True when a window edge, where the signal may jump, lies in `[from, to]`.
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        self.start <= self.end
            && [self.start, self.end]
                .iter()
                .any(|edge| from <= *edge && *edge <= to)
    }

    /// True when `t` lies in the closed window `[start, end]`.
    fn contains(&self, t: T) -> bool {
        t >= self.start && t <= self.end
    }

    /// The waveform on the window (`inside`) or off it.
    fn waveform(&self, inside: bool) -> &Waveform<T> {
        if inside { &self.inside } else { &self.outside }
    }

    /// The `order`-th time derivative at `t` (piecewise: the window edges are not smoothed).
    pub fn derivative(&self, t: T, order: u32) -> T {
        self.waveform(self.contains(t)).derivative(t, order)
    }
}

/// A signal on the three axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal3<T> {
    /// Roll, pitch and yaw components.
    pub axes: [AxisSignal<T>; 3],
}

impl<T: Real> Signal3<T> {
    /// The zero signal on every axis.
    pub fn zero() -> Self {
        Self::uniform(AxisSignal::always(Waveform::zero()))
    }

    /// The same axis signal on all three axes.
    pub fn uniform(axis: AxisSignal<T>) -> Self {
        Self { axes: [axis; 3] }
    }

    /// Value at `t`.
    pub fn value(&self, t: T) -> Vector3<T> {
        self.derivative(t, 0)
    }

    /// The `order`-th time derivative at `t`.
    pub fn derivative(&self, t: T, order: u32) -> Vector3<T> {
        Vector3::from_fn(|i, _| self.axes[i].derivative(t, order))
    }

    /// The highest frequency of a sine term with a non-zero amplitude on any axis, inside or
    /// outside the windows, Hz (0 for a constant signal).
    pub fn highest_frequency(&self) -> T {
        self.axes
            .iter()
            .flat_map(|axis| [&axis.outside, &axis.inside])
            .flat_map(|waveform| waveform.terms.iter())
            .filter(|term| term.amplitude != T::zero())
            .fold(T::zero(), |highest, term| highest.max(term.frequency.abs()))
    }

    /// True when a window edge of any axis lies in `[from, to]`: the signal is smooth over
    /// that interval otherwise.
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        self.axes.iter().any(|axis| axis.has_edge_in(from, to))
    }

    /// True when all three axes carry the same signal.
    pub fn is_uniform(&self) -> bool {
        let [roll, pitch, yaw] = &self.axes;
        roll == pitch && roll == yaw
    }

    /// An upper bound of the `order`-th derivative's magnitude at any time on any axis, inside
    /// or outside the windows: never NaN, infinite when it overflows.
    pub fn derivative_bound(&self, order: u32) -> T {
        self.axes
            .iter()
            .flat_map(|axis| [&axis.outside, &axis.inside])
            .fold(T::zero(), |bound, waveform| {
                bound.max(waveform.derivative_bound(order))
            })
    }

    /// Checks that every number is finite.
    pub fn validate(&self, name: &'static str) -> Result<(), Error> {
        for axis in &self.axes {
            axis.outside.validate(name)?;
            axis.inside.validate(name)?;
            if !(axis.start.is_finite() && axis.end.is_finite()) {
                return Err(Error::invalid(name, "finite window bounds"));
            }
        }
        Ok(())
    }
}

/// A signal prepared for evaluation in a loop: whether it is the same on every axis is decided
/// once, and such a signal is then evaluated on one axis only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedSignal<T> {
    signal: Signal3<T>,
    uniform: bool,
}

impl<T: Real> PreparedSignal<T> {
    /// Prepares `signal`.
    pub fn new(signal: Signal3<T>) -> Self {
        Self {
            uniform: signal.is_uniform(),
            signal,
        }
    }

    /// Value at `t`.
    pub fn value(&self, t: T) -> Vector3<T> {
        self.derivative(t, 0)
    }

    /// See [`Signal3::has_edge_in`].
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        self.signal.has_edge_in(from, to)
    }

    /// The `order`-th time derivative at `t`.
    pub fn derivative(&self, t: T, order: u32) -> Vector3<T> {
        self.per_axis(|axis| self.signal.axes[axis].derivative(t, order))
    }

    /// `f(axis index)` on each axis, or once, on roll, for a uniform signal.
    fn per_axis(&self, f: impl Fn(usize) -> T) -> Vector3<T> {
        if self.uniform {
            Vector3::repeat(f(0))
        } else {
            Vector3::from_fn(|i, _| f(i))
        }
    }
}

/// Distribution of the measurement noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoiseKind {
    /// Uniform on `[-amplitude, amplitude]` (the paper's "random signal with an amplitude").
    #[default]
    Uniform,
    /// Gaussian with standard deviation `amplitude` (Box-Muller).
    Gaussian,
}

/// Additive measurement noise on the angles and the rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseParams<T> {
    /// Amplitude on each measured angle, rad.
    pub angle_amplitude: T,
    /// Amplitude on each measured rate, rad/s.
    pub rate_amplitude: T,
    /// Distribution.
    pub kind: NoiseKind,
    /// Seed of the generator; the same seed gives the same sequence bit for bit.
    pub seed: u64,
}

impl<T: Real> Default for NoiseParams<T> {
    /// No noise.
    fn default() -> Self {
        Self {
            angle_amplitude: T::zero(),
            rate_amplitude: T::zero(),
            kind: NoiseKind::Uniform,
            seed: 0,
        }
    }
}

impl<T: Real> NoiseParams<T> {
    /// Checks that both amplitudes are finite and non-negative.
    pub fn validate(&self) -> Result<(), Error> {
        for (value, name) in [
            (self.angle_amplitude, "noise.angle_amplitude"),
            (self.rate_amplitude, "noise.rate_amplitude"),
        ] {
            if !(value.is_finite() && value >= T::zero()) {
                return Err(Error::invalid(name, "finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// Seeded noise generator (PCG, via `oorandom`), no allocation.
#[derive(Debug, Clone)]
pub struct NoiseSource {
    rng: oorandom::Rand64,
    kind: NoiseKind,
}

impl NoiseSource {
    /// A generator for `kind`, seeded with `seed`.
    pub fn new(kind: NoiseKind, seed: u64) -> Self {
        Self {
            rng: oorandom::Rand64::new(u128::from(seed)),
            kind,
        }
    }

    /// One sample of unit scale: uniform on [-1, 1) or standard normal.
    pub fn sample<T: Real>(&mut self) -> T {
        match self.kind {
            NoiseKind::Uniform => lit(2.0 * self.rng.rand_float() - 1.0),
            NoiseKind::Gaussian => {
                // Box-Muller; 1 - u lies in (0, 1], so the logarithm is finite.
                let u1: T = lit(1.0 - self.rng.rand_float());
                let u2: T = lit(self.rng.rand_float());
                let two: T = lit(2.0);
                (-two * u1.ln()).sqrt() * (T::two_pi() * u2).cos()
            }
        }
    }

    /// A 3-vector of samples scaled by `amplitude`.
    pub fn sample3<T: Real>(&mut self, amplitude: T) -> Vector3<T> {
        Vector3::from_fn(|_, _| self.sample::<T>() * amplitude)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    /// A signal is uniform only when all three axes agree; one odd axis out of three makes it
    /// per-axis, and the prepared signal then gives each axis its own closed form
    /// `ω^k sin(ωt + kπ/2)` (ω = π on the common axes, 4π on the odd one).
    #[test]
    fn one_odd_axis_makes_a_signal_per_axis() {
        let slow = AxisSignal::always(Waveform::sine(1.0_f64, 0.5));
        let fast = AxisSignal::always(Waveform::sine(1.0, 2.0));
        assert!(Signal3::uniform(slow).is_uniform());
        let t = 0.3;
        for odd in 0..3 {
            let mut axes = [slow; 3];
            axes[odd] = fast;
            let signal = Signal3 { axes };
            assert!(!signal.is_uniform(), "axis {odd} differs");
            let prepared = PreparedSignal::new(signal);
            for order in 0..3 {
                let expected = Vector3::from_fn(|i, _| {
                    let w = if i == odd { 4.0 * PI } else { PI };
                    w.powi(order as i32) * (w * t + FRAC_PI_2 * f64::from(order)).sin()
                });
                let got = prepared.derivative(t, order);
                assert!(
                    (got - expected).amax() < 1e-12,
                    "axis {odd}, order {order}: {got}"
                );
            }
        }
    }

    /// `derivative_bound` bounds every derivative at every time, and a single term reaches it:
    /// `A ω^k` at the crest of its k-th derivative, `|offset| + A` for the value at the crest.
    #[test]
    fn derivative_bound_holds_everywhere_and_is_reached() {
        let inside = Waveform::constant(-0.3)
            .with_term(0, SineTerm::new(0.7, 1.5))
            .with_term(
                2,
                SineTerm {
                    amplitude: -0.2,
                    frequency: -4.0,
                    phase: 1.0,
                },
            );
        let signal = Signal3 {
            axes: [
                AxisSignal::windowed(Waveform::sine(0.5, 0.5), inside, 0.2, 0.6),
                AxisSignal::always(Waveform::constant(0.1)),
                AxisSignal::always(Waveform::sine(1.0, 2.0)),
            ],
        };
        for order in 0..4 {
            let bound = signal.derivative_bound(order);
            // The larger of the window's waveform, 0.7 (3π)^k + 0.2 (8π)^k (+ 0.3 for the
            // value), and the yaw sine's (4π)^k.
            let k = order as i32;
            let window = 0.7 * (3.0 * PI).powi(k)
                + 0.2 * (8.0 * PI).powi(k)
                + if order == 0 { 0.3 } else { 0.0 };
            let expected = window.max((4.0 * PI).powi(k));
            assert!(
                (bound - expected).abs() <= 1e-12 * expected,
                "order {order}"
            );
            for k in 0..2000 {
                let t = 1e-3 * k as f64;
                assert!(
                    signal.derivative(t, order).amax() <= bound,
                    "order {order} at {t}"
                );
            }
        }
        let crest =
            AxisSignal::always(Waveform::constant(0.25).with_term(0, SineTerm::new(2.0, 0.5)));
        let single = Signal3::uniform(crest);
        assert_eq!(single.derivative_bound(0), single.value(0.5).x);
        assert_eq!(single.derivative_bound(1), single.derivative(0.0, 1).x);
    }

    /// The burst window of attitude locking, `[3.0, 3.2]`: the edges lie in the samples that
    /// end at 3.0 and start at 3.2, and in no other; a signal without a window has none.
    #[test]
    fn window_edges_are_found_in_the_samples_that_hold_them() {
        let burst = AxisSignal::windowed(
            Waveform::sine(0.5, 0.5),
            Waveform::sine(1.0, 2.5),
            3.0_f64,
            3.2,
        );
        let signal = Signal3 {
            axes: [burst, AxisSignal::always(Waveform::sine(0.5, 0.5)), burst],
        };
        assert!(signal.has_edge_in(2.999, 3.0));
        assert!(signal.has_edge_in(3.2, 3.201));
        assert!(!signal.has_edge_in(3.0005, 3.1995));
        assert!(!signal.has_edge_in(3.2005, 3.3));
        assert!(
            !Signal3::uniform(AxisSignal::always(Waveform::sine(1.0, 0.5))).has_edge_in(0.0, 1e9)
        );
        assert!(PreparedSignal::new(signal).has_edge_in(3.1995, 3.2005));
    }
}
