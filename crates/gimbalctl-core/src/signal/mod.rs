//! Reference and disturbance signals of section 5, and seeded measurement noise, so that whole
//! runs stay in Rust without allocation.

mod anchor;
mod profile;
mod series;

pub use anchor::AnchoredSignal;
pub use profile::{Chirp, MAX_RAMPS, MAX_STEPS, Profile, Ramp, Step, Sweep};
pub use series::{Interpolation, Recorded, Series};

use crate::Error;
use crate::math::{Real, Vector3, lit, magnitude_limit};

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
        if !finite {
            return Err(Error::invalid(name, "finite"));
        }
        // ω within the magnitude limit keeps ω·t finite for any time a run reaches, and ω² finite.
        let limit = magnitude_limit::<T>();
        if self
            .terms
            .iter()
            .any(|s| s.angular_frequency().abs() > limit)
        {
            return Err(Error::invalid(
                name,
                "frequencies with 2 pi |frequency| <= 6.7e153 (f32: 9.2e18)",
            ));
        }
        Ok(())
    }
}

/// One axis of a signal: `inside` on the closed window `[start, end]`, `outside` elsewhere,
/// plus a profile of steps, ramps and a chirp at all times. With `start > end` the window is
/// empty and the waveform is `outside` everywhere.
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
    /// Steps, ramps and a chirp added at all times (empty by default).
    pub profile: Profile<T>,
}

impl<T: Real> AxisSignal<T> {
    /// The same waveform at all times.
    pub fn always(waveform: Waveform<T>) -> Self {
        Self::windowed(waveform, waveform, T::one(), T::zero())
    }

    /// `inside` on `[start, end]`, `outside` elsewhere.
    pub fn windowed(outside: Waveform<T>, inside: Waveform<T>, start: T, end: T) -> Self {
        Self {
            outside,
            inside,
            start,
            end,
            profile: Profile::empty(),
        }
    }

    /// This signal with `profile` added.
    pub fn with_profile(mut self, profile: Profile<T>) -> Self {
        self.profile = profile;
        self
    }

    /// True when the window holds any time (`start ≤ end`).
    fn has_window(&self) -> bool {
        self.start <= self.end
    }

    /// True when a window edge, where the signal may jump, or a jump or corner of the profile
    /// lies in `[from, to]`.
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        self.has_window_edge_in(from, to) || self.profile.has_edge_in(from, to)
    }

    /// True when a window edge lies in `[from, to]`.
    fn has_window_edge_in(&self, from: T, to: T) -> bool {
        self.has_window()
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

    /// The `order`-th time derivative at `t` (piecewise: the window edges are not smoothed;
    /// the profile's as [`Profile::derivative`] says).
    pub fn derivative(&self, t: T, order: u32) -> T {
        let waveform = self.waveform(self.contains(t)).derivative(t, order);
        if self.profile.is_empty() {
            waveform
        } else {
            waveform + self.profile.derivative(t, order)
        }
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
    /// outside the windows, or of a chirp, Hz (0 for a constant signal).
    pub fn highest_frequency(&self) -> T {
        let terms = self
            .axes
            .iter()
            .flat_map(|axis| [&axis.outside, &axis.inside])
            .flat_map(|waveform| waveform.terms.iter())
            .filter(|term| term.amplitude != T::zero())
            .fold(T::zero(), |highest, term| highest.max(term.frequency.abs()));
        self.axes.iter().fold(terms, |highest, axis| {
            highest.max(axis.profile.highest_frequency())
        })
    }

    /// True when a window edge of any axis lies in `[from, to]`: the signal is smooth over
    /// that interval otherwise.
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        self.axes.iter().any(|axis| axis.has_edge_in(from, to))
    }

    /// True when the signal is zero at all times and every derivative with it: every offset and
    /// amplitude zero, inside and outside the windows, and every profile empty.
    pub fn is_zero(&self) -> bool {
        self.axes.iter().all(|axis| {
            axis.profile.is_empty()
                && [&axis.outside, &axis.inside].iter().all(|w| {
                    w.offset == T::zero() && w.terms.iter().all(|t| t.amplitude == T::zero())
                })
        })
    }

    /// True when all three axes carry the same signal.
    pub fn is_uniform(&self) -> bool {
        let [roll, pitch, yaw] = &self.axes;
        roll == pitch && roll == yaw
    }

    /// An upper bound of the `order`-th derivative's magnitude at any time on any axis, inside
    /// or outside the windows (an empty window's waveform counts nothing): never NaN, infinite
    /// when it overflows. It takes each term at its crest, so a term that never reaches it (0 Hz
    /// with phase 0) still counts its amplitude; a profile adds its own bound.
    pub fn derivative_bound(&self, order: u32) -> T {
        self.axes.iter().fold(T::zero(), |bound, axis| {
            let waveforms = [
                Some(&axis.outside),
                axis.has_window().then_some(&axis.inside),
            ];
            let waveform = waveforms
                .into_iter()
                .flatten()
                .fold(T::zero(), |b, w| b.max(w.derivative_bound(order)));
            bound.max(waveform + axis.profile.derivative_bound(order))
        })
    }

    /// Checks that every number is finite and every angular frequency within the magnitude
    /// limit.
    pub fn validate(&self, name: &'static str) -> Result<(), Error> {
        for axis in &self.axes {
            axis.outside.validate(name)?;
            axis.inside.validate(name)?;
            if !(axis.start.is_finite() && axis.end.is_finite()) {
                return Err(Error::invalid(name, "finite window bounds"));
            }
            axis.profile.validate(name)?;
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
    /// Some axis has a non-empty profile.
    profiled: bool,
}

impl<T: Real> PreparedSignal<T> {
    /// Prepares `signal`.
    pub fn new(signal: Signal3<T>) -> Self {
        Self {
            uniform: signal.is_uniform(),
            profiled: signal.axes.iter().any(|axis| !axis.profile.is_empty()),
            signal,
        }
    }

    /// Value at `t`.
    pub fn value(&self, t: T) -> Vector3<T> {
        self.derivative(t, 0)
    }

    /// See [`Signal3::has_edge_in`]; the profiles are looked at only when there are any.
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        if self.profiled {
            self.signal.has_edge_in(from, to)
        } else {
            let axes = &self.signal.axes;
            axes.iter().any(|axis| axis.has_window_edge_in(from, to))
        }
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
mod tests;
