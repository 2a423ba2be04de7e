//! Steps, ramps and a chirp, each with its own times: the test inputs of an engineer (a step
//! train, a slew, a frequency sweep) beside a waveform's sine terms. An axis signal adds its
//! profile to its waveform at every time; the empty profile adds nothing (it is not evaluated),
//! so signals without one are what they were, bit for bit.
//!
//! Derivatives are those of the pieces between their edges: a step's jump and a ramp's corner
//! have no impulse in the derivative (a controller given exact derivatives sees the slope of a
//! ramp and zero for a step), and derivatives above the second are not defined for a chirp
//! ([`Profile::derivative`] gives zero for them, and the core asks for at most the second).

use crate::Error;
use crate::math::{Real, magnitude_limit};

/// Most steps a profile holds.
pub const MAX_STEPS: usize = 8;
/// Most ramps a profile holds.
pub const MAX_RAMPS: usize = 4;

/// `height` from `time` on (`0` before).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<T> {
    /// When the step happens, s.
    pub time: T,
    /// Its height (unit of the signal); 0 for an unused slot.
    pub height: T,
}

/// `slope · (t - start)` on `[start, end]`, `0` before and `slope · (end - start)` after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp<T> {
    /// Start, s.
    pub start: T,
    /// End (≥ start), s.
    pub end: T,
    /// Slope (unit of the signal per second); 0 for an unused slot.
    pub slope: T,
}

/// How a chirp's frequency moves from its start to its end frequency.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sweep {
    /// `f(τ) = f0 + (f1 - f0) τ/D`. Default.
    #[default]
    Linear,
    /// `f(τ) = f0 (f1/f0)^{τ/D}`: the same time per octave (both frequencies > 0).
    Logarithmic,
}

/// `amplitude · sin φ(τ)` on `τ = t - start ∈ [0, duration]`, zero elsewhere, with
/// `φ(τ) = 2π ∫₀^τ f` (phase 0 at the start, so the chirp starts at zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chirp<T> {
    /// Amplitude (unit of the signal); 0: no chirp.
    pub amplitude: T,
    /// Frequency at the start, Hz.
    pub start_frequency: T,
    /// Frequency at the end, Hz.
    pub end_frequency: T,
    /// Start, s.
    pub start: T,
    /// Duration, s (> 0 for a chirp of non-zero amplitude).
    pub duration: T,
    /// Linear or logarithmic.
    pub sweep: Sweep,
}

impl<T: Real> Chirp<T> {
    /// No chirp.
    pub fn none() -> Self {
        Self {
            amplitude: T::zero(),
            start_frequency: T::zero(),
            end_frequency: T::zero(),
            start: T::zero(),
            duration: T::one(),
            sweep: Sweep::Linear,
        }
    }

    fn end(&self) -> T {
        self.start + self.duration
    }

    /// `(φ, f, ḟ)` at `τ` into the chirp.
    fn phase(&self, tau: T) -> (T, T, T) {
        let (f0, f1, d) = (self.start_frequency, self.end_frequency, self.duration);
        match self.sweep {
            Sweep::Linear => {
                let rate = (f1 - f0) / d;
                let phase = T::two_pi() * (f0 * tau + rate * tau * tau / (T::one() + T::one()));
                (phase, f0 + rate * tau, rate)
            }
            Sweep::Logarithmic => {
                let growth = (f1 / f0).ln() / d;
                let f = f0 * (growth * tau).exp();
                // 2π f0 (e^{gτ} - 1)/g, by exp_m1 so that f1 = f0 (g = 0) is the plain sine.
                let phase = if growth == T::zero() {
                    T::two_pi() * f0 * tau
                } else {
                    T::two_pi() * f0 * (growth * tau).exp_m1() / growth
                };
                (phase, f, f * growth)
            }
        }
    }

    fn derivative(&self, t: T, order: u32) -> T {
        if self.amplitude == T::zero() || t < self.start || t > self.end() || order > 2 {
            return T::zero();
        }
        let (phase, f, rate) = self.phase(t - self.start);
        let (sin, cos) = phase.sin_cos_native();
        let w = T::two_pi() * f;
        self.amplitude
            * match order {
                0 => sin,
                1 => w * cos,
                _ => T::two_pi() * rate * cos - w * w * sin,
            }
    }

    fn highest_frequency(&self) -> T {
        if self.amplitude == T::zero() {
            T::zero()
        } else {
            self.start_frequency.abs().max(self.end_frequency.abs())
        }
    }

    /// `A`, `A·2π f_max`, `A (2π |ḟ|_max + (2π f_max)²)`.
    fn bound(&self, order: u32) -> T {
        if self.amplitude == T::zero() {
            return T::zero();
        }
        let w = T::two_pi() * self.highest_frequency();
        let a = self.amplitude.abs();
        match order {
            0 => a,
            1 => a * w,
            2 => {
                let (f0, f1, d) = (self.start_frequency, self.end_frequency, self.duration);
                let rate = match self.sweep {
                    Sweep::Linear => ((f1 - f0) / d).abs(),
                    Sweep::Logarithmic => self.highest_frequency() * ((f1 / f0).ln() / d).abs(),
                };
                a * (T::two_pi() * rate + w * w)
            }
            _ => T::zero(),
        }
    }

    fn validate(&self, name: &'static str) -> Result<(), Error> {
        let numbers = [
            self.amplitude,
            self.start_frequency,
            self.end_frequency,
            self.start,
            self.duration,
        ];
        if !numbers.iter().all(|x| x.is_finite()) {
            return Err(Error::invalid(name, "a chirp of finite numbers"));
        }
        if self.amplitude == T::zero() {
            return Ok(());
        }
        if !(self.duration > T::zero() && self.start_frequency >= T::zero()) {
            return Err(Error::invalid(
                name,
                "a chirp with duration > 0 and frequencies >= 0",
            ));
        }
        if self.sweep == Sweep::Logarithmic
            && !(self.start_frequency > T::zero() && self.end_frequency > T::zero())
        {
            return Err(Error::invalid(
                name,
                "a logarithmic chirp with both frequencies > 0",
            ));
        }
        if self.end_frequency < T::zero()
            || T::two_pi() * self.highest_frequency() > magnitude_limit::<T>()
        {
            return Err(Error::invalid(
                name,
                "a chirp with frequencies >= 0 and 2 pi |frequency| <= 6.7e153 (f32: 9.2e18)",
            ));
        }
        // The sweep's rate (a very short duration makes it overflow) and so the second
        // derivative must be finite, or the chirp would evaluate to NaN.
        let curvature = self.bound(2);
        if !curvature.is_finite() || curvature > magnitude_limit::<T>() {
            return Err(Error::invalid(
                name,
                "a chirp whose sweep rate and second derivative stay finite (a longer duration)",
            ));
        }
        Ok(())
    }
}

/// Steps, ramps and a chirp (module docs). The default is empty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile<T> {
    /// Steps; unused ones have zero height.
    pub steps: [Step<T>; MAX_STEPS],
    /// Ramps; unused ones have zero slope.
    pub ramps: [Ramp<T>; MAX_RAMPS],
    /// A frequency sweep; none with zero amplitude.
    pub chirp: Chirp<T>,
}

impl<T: Real> Default for Profile<T> {
    fn default() -> Self {
        Self::empty()
    }
}

impl<T: Real> Profile<T> {
    /// No step, ramp or chirp.
    pub fn empty() -> Self {
        Self {
            steps: [Step {
                time: T::zero(),
                height: T::zero(),
            }; MAX_STEPS],
            ramps: [Ramp {
                start: T::zero(),
                end: T::zero(),
                slope: T::zero(),
            }; MAX_RAMPS],
            chirp: Chirp::none(),
        }
    }

    /// True when nothing is in it.
    pub fn is_empty(&self) -> bool {
        self.steps.iter().all(|s| s.height == T::zero())
            && self.ramps.iter().all(|r| r.slope == T::zero())
            && self.chirp.amplitude == T::zero()
    }

    /// The `order`-th time derivative at `t` (module docs for edges and orders above 2).
    pub fn derivative(&self, t: T, order: u32) -> T {
        let steps = if order == 0 {
            self.steps
                .iter()
                .filter(|s| s.height != T::zero() && t >= s.time)
                .fold(T::zero(), |sum, s| sum + s.height)
        } else {
            T::zero()
        };
        let ramps = self
            .ramps
            .iter()
            .filter(|r| r.slope != T::zero() && t >= r.start)
            .fold(T::zero(), |sum, r| match order {
                0 => sum + r.slope * (t.min(r.end) - r.start),
                1 if t < r.end => sum + r.slope,
                _ => sum,
            });
        steps + ramps + self.chirp.derivative(t, order)
    }

    /// The times where the profile jumps or has a corner.
    fn edges(&self) -> impl Iterator<Item = T> + '_ {
        let steps = self
            .steps
            .iter()
            .filter(|s| s.height != T::zero())
            .map(|s| s.time);
        let ramps = self
            .ramps
            .iter()
            .filter(|r| r.slope != T::zero())
            .flat_map(|r| [r.start, r.end]);
        let chirp = (self.chirp.amplitude != T::zero())
            .then(|| [self.chirp.start, self.chirp.end()])
            .into_iter()
            .flatten();
        steps.chain(ramps).chain(chirp)
    }

    /// True when a jump or a corner lies in `[from, to]`.
    pub fn has_edge_in(&self, from: T, to: T) -> bool {
        self.edges().any(|edge| from <= edge && edge <= to)
    }

    /// The chirp's highest frequency, Hz (0 without one).
    pub fn highest_frequency(&self) -> T {
        self.chirp.highest_frequency()
    }

    /// An upper bound of `|order-th derivative|` at any time.
    pub fn derivative_bound(&self, order: u32) -> T {
        let (steps, ramps) = match order {
            0 => (
                self.steps.iter().fold(T::zero(), |s, x| s + x.height.abs()),
                self.ramps
                    .iter()
                    .filter(|r| r.slope != T::zero())
                    .fold(T::zero(), |s, r| s + (r.slope * (r.end - r.start)).abs()),
            ),
            1 => (
                T::zero(),
                self.ramps.iter().fold(T::zero(), |s, r| s + r.slope.abs()),
            ),
            _ => (T::zero(), T::zero()),
        };
        steps + ramps + self.chirp.bound(order)
    }

    /// Every number finite, every ramp's end at or after its start, a chirp as
    /// [`Chirp`] requires.
    pub fn validate(&self, name: &'static str) -> Result<(), Error> {
        let steps_finite = self
            .steps
            .iter()
            .all(|s| s.time.is_finite() && s.height.is_finite());
        let ramps_finite = self
            .ramps
            .iter()
            .all(|r| r.start.is_finite() && r.end.is_finite() && r.slope.is_finite());
        if !(steps_finite && ramps_finite) {
            return Err(Error::invalid(name, "steps and ramps of finite numbers"));
        }
        if self.ramps.iter().any(|r| r.end < r.start) {
            return Err(Error::invalid(name, "ramps with end >= start"));
        }
        self.chirp.validate(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::TAU;

    fn chirp(sweep: Sweep) -> Chirp<f64> {
        Chirp {
            amplitude: 0.5,
            start_frequency: 1.0,
            end_frequency: 20.0,
            start: 2.0,
            duration: 4.0,
            sweep,
        }
    }

    #[test]
    fn steps_and_ramps_are_their_closed_forms() {
        let mut p = Profile::<f64>::empty();
        p.steps[0] = Step {
            time: 1.0,
            height: 0.1,
        };
        p.steps[3] = Step {
            time: 2.0,
            height: -0.3,
        };
        p.ramps[1] = Ramp {
            start: 0.5,
            end: 1.5,
            slope: 2.0,
        };
        let cases = [
            (0.0, 0.0, 0.0),
            (0.75, 0.5, 2.0),
            (1.0, 1.1, 2.0),
            (1.7, 2.1, 0.0),
            (3.0, 1.8, 0.0),
        ];
        for (t, value, rate) in cases {
            assert!((p.derivative(t, 0) - value).abs() < 1e-15, "{t}");
            assert_eq!(p.derivative(t, 1), rate, "{t}");
            assert_eq!(p.derivative(t, 2), 0.0);
        }
        assert!(p.has_edge_in(0.9, 1.0) && p.has_edge_in(1.5, 1.6) && !p.has_edge_in(1.6, 1.9));
        assert!((p.derivative_bound(0) - 2.4).abs() < 1e-15);
    }

    #[test]
    fn chirp_frequency_is_the_derivative_of_its_phase() {
        // The instantaneous frequency sweeps from f0 to f1, and the derivatives agree with
        // central differences of the value. With h = 1e-5 s near 20 Hz (w = 125 rad/s,
        // A = 0.5): truncation A w³ h²/6 = 2e-5 and A w⁴ h²/12 = 1e-3, rounding of a 250 rad
        // phase (3e-14) over 2h and h², 2e-9 and 3e-4.
        for sweep in [Sweep::Linear, Sweep::Logarithmic] {
            let c = chirp(sweep);
            let (_, f_start, _) = c.phase(0.0);
            let (_, f_end, _) = c.phase(4.0);
            assert!(
                (f_start - 1.0).abs() < 1e-12 && (f_end - 20.0).abs() < 1e-12,
                "{sweep:?}"
            );
            if sweep == Sweep::Logarithmic {
                // Equal time per octave: 1 → 2 Hz takes D ln 2 / ln 20.
                let (_, f, _) = c.phase(4.0 * 2f64.ln() / 20f64.ln());
                assert!((f - 2.0).abs() < 1e-12);
            }
            let h = 1e-5;
            for t in [2.3, 3.1, 4.7, 5.9] {
                let v = |t| c.derivative(t, 0);
                let d1 = (v(t + h) - v(t - h)) / (2.0 * h);
                let d2 = (v(t + h) - 2.0 * v(t) + v(t - h)) / (h * h);
                assert!((c.derivative(t, 1) - d1).abs() < 1e-4, "{sweep:?} {t}");
                assert!((c.derivative(t, 2) - d2).abs() < 1e-2, "{sweep:?} {t}");
                for order in 0..=2 {
                    assert!(c.derivative(t, order).abs() <= c.bound(order));
                }
            }
            assert_eq!(c.derivative(1.9, 0), 0.0);
            assert_eq!(c.derivative(6.1, 0), 0.0);
            assert!(c.derivative(2.0, 0).abs() < 1e-15, "starts at zero");
        }
    }

    #[test]
    fn linear_chirp_phase_is_the_closed_form() {
        let c = chirp(Sweep::Linear);
        let tau: f64 = 1.3;
        let expected = TAU * (tau + 19.0 / 8.0 * tau * tau);
        assert!((c.phase(tau).0 - expected).abs() < 1e-12);
        assert!((c.derivative(2.0 + tau, 0) - 0.5 * expected.sin()).abs() < 1e-12);
    }

    #[test]
    fn invalid_profiles_are_refused() {
        let mut p = Profile::<f64>::empty();
        p.ramps[0] = Ramp {
            start: 1.0,
            end: 0.5,
            slope: 1.0,
        };
        assert!(p.validate("reference").is_err());
        let mut p = Profile::<f64>::empty();
        p.chirp = Chirp {
            start_frequency: 0.0,
            ..chirp(Sweep::Logarithmic)
        };
        assert!(p.validate("reference").is_err());
        p.chirp = Chirp {
            duration: 0.0,
            ..chirp(Sweep::Linear)
        };
        assert!(p.validate("reference").is_err());
        p.chirp = chirp(Sweep::Linear);
        assert_eq!(p.validate("reference"), Ok(()));
    }

    #[test]
    fn anchored_profiles_match_direct_evaluation() {
        // The loop evaluates through anchors: a profiled axis beside a plain one (not uniform)
        // and a uniform profiled signal, at anchors and stage times, equal the direct sums.
        use crate::signal::{AxisSignal, PreparedSignal, Signal3, Waveform};
        let mut p = Profile::<f64>::empty();
        p.steps[0] = Step {
            time: 0.0105,
            height: 0.2,
        };
        p.ramps[0] = Ramp {
            start: 0.002,
            end: 0.03,
            slope: -1.0,
        };
        p.chirp = Chirp {
            start: 0.0,
            duration: 0.04,
            ..chirp(Sweep::Logarithmic)
        };
        let profiled = AxisSignal::always(Waveform::sine(0.3, 2.0)).with_profile(p);
        let plain = AxisSignal::always(Waveform::sine(0.3, 2.0));
        for signal in [
            Signal3 {
                axes: [plain, profiled, plain],
            },
            Signal3::uniform(profiled),
        ] {
            let prepared = PreparedSignal::new(signal);
            for k in 0..50 {
                let t = 1e-3 * f64::from(k);
                let anchor = prepared.anchored(t);
                for order in 0..=2 {
                    let (got, want) = (anchor.derivative(order), signal.derivative(t, order));
                    assert!(
                        (got - want).amax() <= 1e-12 * want.amax().max(1.0),
                        "{t} {order}"
                    );
                }
                for j in 1..=10 {
                    let time = t + 1e-4 * f64::from(j);
                    assert!((anchor.value_at(time) - signal.value(time)).amax() <= 1e-15);
                }
            }
            assert!(signal.has_edge_in(0.01, 0.011) && signal.highest_frequency() == 20.0);
        }
    }
}
