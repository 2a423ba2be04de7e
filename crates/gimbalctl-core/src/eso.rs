//! Extended state observer (ESO), linear or in Han's `fal` form, per axis, for active disturbance
//! rejection (Han;
//! Gao's bandwidth parameterisation, "Scaling and bandwidth-parameterization based controller
//! tuning", ACC 2003).
//!
//! Each axis is seen as `θ̈ = a + f`: `a` the acceleration the controller's nominal model
//! predicts from the torque it applied (`a = Ĝ⁻¹ (T_M - Ĥ θ̇)`, eq. 10) and `f` the total
//! disturbance (friction, model error, external torque), rad/s². The observer's state is
//! `z = (z1, z2, z3) ≈ (θ, θ̇, f)` and its output the measured angle `y`.
//!
//! # Discretisation
//! Exact (zero-order hold) over the sample step `h` for an input held over the sample, as the
//! loop holds the torque: `Φ = [[1, h, h²/2], [0, 1, h], [0, 0, 1]]`, `Γ = [h²/2, h, 0]`, in the
//! current-estimator form (Miklosovic, Radke and Gao, "Discrete implementation and generalization
//! of the extended state observer", ACC 2006), which uses the sample's own measurement:
//!
//! - correct: `z ← z + Lc (y - z1)`, before the control law reads `z`;
//! - predict: `z ← Φ z + Γ a`, once the torque (and so `a`) is known.
//!
//! The gains place all three eigenvalues of the estimation error's dynamics
//! `Φ (I - Lc C)` at `β = e^(-ω_o h)`, the exact image of the continuous triple pole `-ω_o`, so
//! the bandwidth keeps its meaning at any sample rate (the forward-Euler gains
//! `(3ω_o h, 3ω_o² h, ω_o³ h)` place them elsewhere and go unstable as `ω_o h` grows). With
//! `q = 1 - β`: `Lc = (1 - β³, 3q²(1 + β)/(2h), q³/h²)`, which tends to the Euler gains as
//! `h → 0` (derived by matching `det(zI - Φ(I - Lc C)) = (z - β)³`; the tests check the
//! eigenvalues).
//!
//! # Han's nonlinear form
//! With [`EsoForm::Fal`] the rate and disturbance corrections take the innovation `ε = y - z1`
//! through Han's `fal(ε, α, δ)` (`ε δ^(α-1)` for `|ε| ≤ δ`, `|ε|^α sign ε` beyond; Han, "From
//! PID to active disturbance rejection control", IEEE TIE 2009), scaled by `δ^(1-α)`:
//! `z2 += Lc2 δ^(1-α2) fal(ε, α2, δ)`, `z3 += Lc3 δ^(1-α3) fal(ε, α3, δ)` (the angle's
//! correction stays linear, `α1 = 1`, as in Han's). The scaling is this crate's choice: inside
//! the band the observer is the linear one above, poles and all, so `ω_o` keeps its meaning for
//! the small innovations of steady tracking; beyond it the gain falls as `(δ/|ε|)^(1-α)`, which
//! tempers the peaking of a large initial error or a sudden burst. Han's exponents
//! `α2 = 1/2`, `α3 = 1/4` are the defaults.

use crate::Error;
use crate::math::{Real, Vector3, all_finite, ensure_bounded, ensure_control_step, lit};

/// How the innovation enters the rate and disturbance corrections (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum EsoForm<T> {
    /// Linear in the innovation (Gao's linear ESO). Default.
    #[default]
    Linear,
    /// Han's `fal` beyond a band `δ`, linear within it.
    Fal {
        /// `δ`, rad: the innovation up to which the observer is linear (a table without one:
        /// [`EsoForm::DEFAULT_BAND`]).
        band: T,
        /// `α2` of the rate's correction, in (0, 1]. Han's: 1/2.
        rate_exponent: T,
        /// `α3` of the disturbance's correction, in (0, 1]. Han's: 1/4.
        disturbance_exponent: T,
    },
}

impl<T: Real> EsoForm<T> {
    /// The band `δ` of a `fal` observer that is given none, rad (0.06°). Narrower bands can
    /// destabilise a loop: docs/observers.md has the measurements.
    pub const DEFAULT_BAND: f64 = 1e-3;

    /// The `fal` form with Han's exponents and a band of `band` rad.
    pub fn fal(band: T) -> Self {
        Self::Fal {
            band,
            rate_exponent: lit(0.5),
            disturbance_exponent: lit(0.25),
        }
    }

    /// The rate's and the disturbance's corrections' innovations for the innovation `e`:
    /// `(e, e)` in the linear form, `δ^(1-α) fal(e, α, δ)` for each in Han's (module docs).
    fn shaped(&self, e: T) -> (T, T) {
        match *self {
            Self::Fal {
                band,
                rate_exponent,
                disturbance_exponent,
            } if e.abs() > band => {
                // δ^(1-α) |e|^α sign e = e (δ/|e|)^(1-α): finite for any finite e.
                let ratio = band / e.abs();
                let shape = |alpha: T| e * ratio.powf(T::one() - alpha);
                (shape(rate_exponent), shape(disturbance_exponent))
            }
            _ => (e, e),
        }
    }

    fn validate(&self) -> Result<(), crate::Error> {
        if let Self::Fal {
            band,
            rate_exponent,
            disturbance_exponent,
        } = *self
        {
            if !(band.is_finite() && band > T::zero()) {
                return Err(crate::Error::invalid(
                    "observer_band",
                    "finite and > 0 (rad)",
                ));
            }
            let exponent = |a: T| a > T::zero() && a <= T::one();
            if !(exponent(rate_exponent) && exponent(disturbance_exponent)) {
                return Err(crate::Error::invalid(
                    "rate_exponent, disturbance_exponent",
                    "in (0, 1]",
                ));
            }
        }
        Ok(())
    }
}

/// Observer bandwidths per axis and the form of its corrections.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EsoParams<T> {
    /// `ω_o`, rad/s: all three observer poles at `-ω_o` (module docs). Default 100 rad/s, five
    /// times the default control bandwidth (Gao's rule of thumb: three to ten).
    pub bandwidth: Vector3<T>,
    /// Linear (default) or Han's `fal` corrections.
    pub form: EsoForm<T>,
}

impl<T: Real> Default for EsoParams<T> {
    fn default() -> Self {
        Self {
            bandwidth: Vector3::repeat(lit(100.0)),
            form: EsoForm::Linear,
        }
    }
}

impl<T: Real> EsoParams<T> {
    /// Checks `ω_o > 0` and finite on every axis, with `ω_o³` finite (the third gain `q³/h²` is
    /// of the order `ω_o³ h`).
    pub fn validate(&self) -> Result<(), Error> {
        for w in self.bandwidth.iter() {
            let cubed = *w * *w * *w;
            if !(w.is_finite() && *w > T::zero() && cubed.is_finite()) {
                return Err(Error::invalid(
                    "observer_bandwidth",
                    "finite and > 0 on every axis, with a finite cube (rad/s)",
                ));
            }
        }
        self.form.validate()
    }

    /// The current-estimator gains `Lc` for the sample step `h` (module docs), per axis:
    /// `(angle, rate, disturbance)`.
    pub fn gains(&self, h: T) -> [Vector3<T>; 3] {
        let mut out = [Vector3::zeros(); 3];
        for i in 0..3 {
            let wh = self.bandwidth[i] * h;
            // q = 1 - e^(-ω h), exact where ω h is small.
            let q = -(-wh).exp_m1();
            let beta = T::one() - q;
            let (two, three): (T, T) = (lit(2.0), lit(3.0));
            // 1 - β³ = q (1 + β + β²).
            out[0][i] = q * (T::one() + beta + beta * beta);
            out[1][i] = three * q * q * (T::one() + beta) / (two * h);
            out[2][i] = q * q * q / (h * h);
        }
        out
    }
}

/// The observer's state per axis: estimated angle, rate and total disturbance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EsoState<T> {
    /// `z1 ≈ θ`, rad.
    pub angle: Vector3<T>,
    /// `z2 ≈ θ̇`, rad/s.
    pub rate: Vector3<T>,
    /// `z3 ≈ f`, the total disturbance, rad/s².
    pub disturbance: Vector3<T>,
}

/// A linear extended state observer on three axes (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtendedStateObserver<T> {
    params: EsoParams<T>,
    state: EsoState<T>,
    started: bool,
}

impl<T: Real> ExtendedStateObserver<T> {
    /// An observer after validating `params`; it starts at the first measurement it corrects
    /// with (angle measured, rate and disturbance zero), or at [`Self::start`].
    pub fn new(params: EsoParams<T>) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            params,
            state: EsoState {
                angle: Vector3::zeros(),
                rate: Vector3::zeros(),
                disturbance: Vector3::zeros(),
            },
            started: false,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &EsoParams<T> {
        &self.params
    }

    /// The current estimate.
    pub fn state(&self) -> &EsoState<T> {
        &self.state
    }

    /// Whether the observer has started.
    pub fn started(&self) -> bool {
        self.started
    }

    /// Starts from a measured angle and rate, the disturbance zero.
    pub fn start(&mut self, angles: &Vector3<T>, rates: &Vector3<T>) -> Result<(), Error> {
        ensure_bounded(angles, "angles")?;
        ensure_bounded(rates, "rates")?;
        self.state = EsoState {
            angle: *angles,
            rate: *rates,
            disturbance: Vector3::zeros(),
        };
        self.started = true;
        Ok(())
    }

    /// The correction with the sample's measured angles, step `h`: returns the corrected
    /// estimate. On an error the observer is unchanged.
    pub fn correct(&mut self, angles: &Vector3<T>, h: T) -> Result<EsoState<T>, Error> {
        ensure_control_step(h, "dt")?;
        ensure_bounded(angles, "angles")?;
        let mut next = *self;
        if !next.started {
            next.start(angles, &Vector3::zeros())?;
        }
        let [l1, l2, l3] = self.params.gains(h);
        let s = &mut next.state;
        let innovation = angles - s.angle;
        s.angle += l1.component_mul(&innovation);
        for i in 0..3 {
            let (rate, disturbance) = self.params.form.shaped(innovation[i]);
            s.rate[i] += l2[i] * rate;
            s.disturbance[i] += l3[i] * disturbance;
        }
        next.checked()?;
        *self = next;
        Ok(self.state)
    }

    /// The prediction over the sample of step `h` under the known acceleration `a` (rad/s², the
    /// nominal model's for the torque applied). On an error the observer is unchanged.
    pub fn predict(&mut self, known_acceleration: &Vector3<T>, h: T) -> Result<(), Error> {
        ensure_control_step(h, "dt")?;
        ensure_bounded(known_acceleration, "known_acceleration")?;
        let mut next = *self;
        let s = &mut next.state;
        let half_h2 = h * h / lit(2.0);
        let acceleration = s.disturbance + known_acceleration;
        s.angle += s.rate * h + acceleration * half_h2;
        s.rate += acceleration * h;
        next.checked()?;
        *self = next;
        Ok(())
    }

    fn checked(&self) -> Result<(), Error> {
        let s = &self.state;
        for (v, name) in [
            (&s.angle, "observer angle"),
            (&s.rate, "observer rate"),
            (&s.disturbance, "observer disturbance"),
        ] {
            if !all_finite(v) {
                return Err(Error::NonFinite { name });
            }
        }
        Ok(())
    }

    /// Back to the state right after construction.
    pub fn reset(&mut self) {
        *self = Self {
            started: false,
            state: EsoState {
                angle: Vector3::zeros(),
                rate: Vector3::zeros(),
                disturbance: Vector3::zeros(),
            },
            params: self.params,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Matrix3;

    /// The error dynamics `Φ (I - Lc C)` of one axis for bandwidth `w` and step `h`.
    fn error_matrix(w: f64, h: f64) -> Matrix3<f64> {
        let params = EsoParams {
            bandwidth: Vector3::repeat(w),
            ..EsoParams::default()
        };
        let [l1, l2, l3] = params.gains(h);
        #[rustfmt::skip]
        let phi = Matrix3::new(
            1.0, h, h * h / 2.0,
            0.0, 1.0, h,
            0.0, 0.0, 1.0,
        );
        let mut correction = Matrix3::identity();
        correction[(0, 0)] -= l1.x;
        correction[(1, 0)] -= l2.x;
        correction[(2, 0)] -= l3.x;
        phi * correction
    }

    /// `det(zI - M) = (z - β)³`: trace 3β, sum of the principal 2×2 minors 3β², determinant β³.
    #[test]
    fn gains_place_the_three_poles_at_the_image_of_the_bandwidth() {
        for (w, h) in [(100.0, 1e-3), (1000.0, 1e-3), (5.0, 1e-4), (300.0, 1e-2)] {
            let m = error_matrix(w, h);
            let beta = f64::exp(-w * h);
            let minors = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)]
                - m[(0, 2)] * m[(2, 0)]
                + m[(1, 1)] * m[(2, 2)]
                - m[(1, 2)] * m[(2, 1)];
            let scale = 1e-12;
            assert!((m.trace() - 3.0 * beta).abs() < scale, "trace at {w}, {h}");
            assert!(
                (minors - 3.0 * beta * beta).abs() < scale,
                "minors at {w}, {h}"
            );
            assert!(
                (m.determinant() - beta.powi(3)).abs() < scale,
                "det at {w}, {h}"
            );
        }
    }

    /// The double integrator `θ̈ = a + f` sampled exactly: the observer's disturbance estimate
    /// converges to a constant `f` exactly, and lags a ramp `f = c t` by `3c/ω_o` (the
    /// continuous observer's steady-state error; the discrete one is within 2 % of it at
    /// `ω_o h = 0.05`). The known acceleration `a` is a sine the observer is told of.
    #[test]
    fn disturbance_estimate_converges_to_a_constant_and_lags_a_ramp() {
        let (w, h) = (50.0, 1e-3);
        for ramp in [0.0, 2.0] {
            let constant = 0.7;
            let mut observer = ExtendedStateObserver::new(EsoParams {
                bandwidth: Vector3::repeat(w),
                ..EsoParams::default()
            })
            .unwrap();
            let (mut angle, mut rate) = (0.1, 0.0);
            let mut last = 0.0;
            for k in 0..4000 {
                let t = k as f64 * h;
                let estimate = observer.correct(&Vector3::repeat(angle), h).unwrap();
                last = estimate.disturbance.x - (constant + ramp * t);
                let known = (3.0 * t).sin();
                observer.predict(&Vector3::repeat(known), h).unwrap();
                // Exact over the sample: a held, f = constant + ramp·t linear in time.
                let f0 = constant + ramp * t;
                angle += rate * h + (known + f0) * h * h / 2.0 + ramp * h * h * h / 6.0;
                rate += (known + f0) * h + ramp * h * h / 2.0;
            }
            if ramp == 0.0 {
                assert!(last.abs() < 1e-9, "constant: error {last:e}");
            } else {
                let lag = -3.0 * ramp / w;
                assert!(
                    (last - lag).abs() < 0.02 * lag.abs(),
                    "ramp: {last} vs {lag}"
                );
            }
        }
    }

    #[test]
    fn a_failed_update_changes_nothing() {
        let mut observer = ExtendedStateObserver::<f64>::new(EsoParams::default()).unwrap();
        observer.correct(&Vector3::repeat(0.2), 1e-3).unwrap();
        let before = observer;
        assert!(observer.correct(&Vector3::repeat(f64::NAN), 1e-3).is_err());
        assert!(
            observer
                .predict(&Vector3::repeat(f64::INFINITY), 1e-3)
                .is_err()
        );
        assert!(observer.correct(&Vector3::repeat(0.2), -1.0).is_err());
        assert_eq!(observer, before);
        let bad = EsoParams {
            bandwidth: Vector3::new(1.0, 0.0, 1.0),
            ..EsoParams::default()
        };
        assert!(ExtendedStateObserver::new(bad).is_err());
        for form in [
            EsoForm::fal(0.0),
            EsoForm::fal(f64::INFINITY),
            EsoForm::Fal {
                band: 1e-3,
                rate_exponent: 1.5,
                disturbance_exponent: 0.25,
            },
            EsoForm::Fal {
                band: 1e-3,
                rate_exponent: 0.5,
                disturbance_exponent: 0.0,
            },
        ] {
            let params = EsoParams {
                form,
                ..EsoParams::default()
            };
            assert!(ExtendedStateObserver::new(params).is_err(), "{form:?}");
        }
    }

    fn observer(form: EsoForm<f64>) -> ExtendedStateObserver<f64> {
        ExtendedStateObserver::new(EsoParams {
            bandwidth: Vector3::repeat(80.0),
            form,
        })
        .unwrap()
    }

    /// Han's `fal(e, α, δ)` written from its definition.
    fn fal(e: f64, alpha: f64, delta: f64) -> f64 {
        if e.abs() <= delta {
            e / delta.powf(1.0 - alpha)
        } else {
            e.abs().powf(alpha) * e.signum()
        }
    }

    /// Inside the band the `fal` observer is the linear one to the last bit; beyond it, one
    /// correction adds `Lc2 δ^(1-α2) fal(ε, α2, δ)` and `Lc3 δ^(1-α3) fal(ε, α3, δ)`.
    #[test]
    fn fal_corrections_are_linear_in_the_band_and_hans_beyond() {
        let (h, delta) = (1e-3, 1e-3);
        let [l1, l2, l3] = observer(EsoForm::Linear).params.gains(h);
        for innovation in [3e-4, -9.9e-4, 2e-3, -0.05, 0.7] {
            let mut linear = observer(EsoForm::Linear);
            let mut nonlinear = observer(EsoForm::fal(delta));
            for o in [&mut linear, &mut nonlinear] {
                o.start(&Vector3::zeros(), &Vector3::repeat(0.1)).unwrap();
            }
            let y = Vector3::new(innovation, -innovation, innovation / 2.0);
            let a = linear.correct(&y, h).unwrap();
            let b = nonlinear.correct(&y, h).unwrap();
            assert_eq!(a.angle, b.angle);
            if innovation.abs() <= delta {
                assert_eq!(a, b, "inside the band at {innovation}");
                continue;
            }
            for i in 0..3 {
                let e = y[i];
                let rate = 0.1 + l2[i] * delta.powf(0.5) * fal(e, 0.5, delta);
                let disturbance = l3[i] * delta.powf(0.75) * fal(e, 0.25, delta);
                assert!((b.rate[i] - rate).abs() < 1e-12 * rate.abs().max(1.0));
                assert!((b.disturbance[i] - disturbance).abs() < 1e-9 * disturbance.abs());
                assert!((b.angle[i] - l1[i] * e).abs() < 1e-15);
            }
        }
    }

    /// On the exactly sampled double integrator with a constant disturbance and a 0.2 rad error
    /// at the start, both forms converge to the disturbance exactly; the `fal` observer's
    /// estimate overshoots it less (Han's reason for the form).
    #[test]
    fn fal_observer_converges_with_less_peaking() {
        let (h, f) = (1e-3, 3.0);
        let mut peaks = [0.0f64; 2];
        for (k, form) in [EsoForm::Linear, EsoForm::fal(1e-3)]
            .into_iter()
            .enumerate()
        {
            let mut o = observer(form);
            o.start(&Vector3::repeat(0.2), &Vector3::zeros()).unwrap();
            let (mut angle, mut rate) = (0.0, 0.0);
            let mut last = 0.0;
            for _ in 0..6000 {
                let z = o.correct(&Vector3::repeat(angle), h).unwrap();
                peaks[k] = peaks[k].max((z.disturbance.x - f).abs());
                last = z.disturbance.x - f;
                o.predict(&Vector3::zeros(), h).unwrap();
                angle += rate * h + f * h * h / 2.0;
                rate += f * h;
            }
            assert!(last.abs() < 1e-6, "{form:?}: error {last:e}");
        }
        assert!(peaks[1] < 0.5 * peaks[0], "peaks {peaks:?}");
    }
}
