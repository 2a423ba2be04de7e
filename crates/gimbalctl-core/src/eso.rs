//! Linear extended state observer (ESO), per axis, for active disturbance rejection (Han;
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

use crate::Error;
use crate::math::{Real, Vector3, all_finite, ensure_bounded, ensure_control_step, lit};

/// Observer bandwidths per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EsoParams<T> {
    /// `ω_o`, rad/s: all three observer poles at `-ω_o` (module docs). Default 100 rad/s, five
    /// times the default control bandwidth (Gao's rule of thumb: three to ten).
    pub bandwidth: Vector3<T>,
}

impl<T: Real> Default for EsoParams<T> {
    fn default() -> Self {
        Self {
            bandwidth: Vector3::repeat(lit(100.0)),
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
        Ok(())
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
        s.rate += l2.component_mul(&innovation);
        s.disturbance += l3.component_mul(&innovation);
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
        };
        assert!(ExtendedStateObserver::new(bad).is_err());
    }
}
