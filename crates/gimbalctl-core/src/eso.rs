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
mod tests;
