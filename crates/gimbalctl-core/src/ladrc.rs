//! Linear active disturbance rejection control (LADRC; Gao 2003, with the platform's nominal
//! model as the known part of the plant).
//!
//! An [`ExtendedStateObserver`] estimates per axis the angle `z1`, the rate `z2` and the total
//! disturbance `z3` (rad/s²) of `θ̈ = Ĝ⁻¹ (T_M - Ĥ θ̇) + f` (eq. 10 on the controller's nominal
//! model). The law cancels `z3` and places the compensated double integrator's poles at
//! `-ω_c` (twice), `k_p = ω_c²`, `k_d = 2 ω_c`:
//!
//! `v = ẍd + k_p (xd - z1) + k_d (ẋd - z2) - z3`,  `T_M = Ĝ v + Ĥ θ̇`
//!
//! with `θ`, `θ̇` the measured angles and rates in `Ĝ`, `Ĥ`. The observer is corrected with the
//! sample's angles before the law reads it and predicted with the acceleration the nominal model
//! gives for the torque applied (after the torque limit), so a saturated sample does not wind the
//! disturbance estimate up.

use crate::Error;
use crate::controller::{
    ControlOutput, Controller, Measurement, Reference, TorqueLimit, check_inputs,
};
use crate::eso::{EsoParams, ExtendedStateObserver};
use crate::math::{Real, Vector3, lit};
use crate::platform::PlatformParams;
use crate::td::{TwoStageDifferentiator, TwoStageParams};

/// Parameters of an LADRC law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LadrcParams<T> {
    /// Control bandwidth `ω_c` per axis, rad/s. Default 20, the default PID's.
    pub bandwidth: Vector3<T>,
    /// The observer.
    pub observer: EsoParams<T>,
    /// The controller's own nominal platform model.
    pub nominal: PlatformParams<T>,
    /// Differentiator that supplies `ẋd`, `ẍd` when the reference does not.
    pub differentiator: TwoStageParams<T>,
    /// Symmetric torque limit. Default none.
    pub torque_limit: TorqueLimit<T>,
}

impl<T: Real> Default for LadrcParams<T> {
    fn default() -> Self {
        Self {
            bandwidth: Vector3::repeat(lit(20.0)),
            observer: EsoParams::default(),
            nominal: PlatformParams::default(),
            differentiator: TwoStageParams::default(),
            torque_limit: TorqueLimit::none(),
        }
    }
}

impl<T: Real> LadrcParams<T> {
    /// Checks `ω_c > 0` and finite with `ω_c²` finite on every axis, and the parts.
    pub fn validate(&self) -> Result<(), Error> {
        for w in self.bandwidth.iter() {
            if !(w.is_finite() && *w > T::zero() && (*w * *w).is_finite()) {
                return Err(Error::invalid(
                    "bandwidth",
                    "finite and > 0 on every axis, with a finite square (rad/s)",
                ));
            }
        }
        self.observer.validate()?;
        self.nominal.validate()?;
        self.differentiator.validate()?;
        self.torque_limit.validate()
    }
}

/// An LADRC controller: its observer and its differentiator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ladrc<T: Real> {
    params: LadrcParams<T>,
    observer: ExtendedStateObserver<T>,
    differentiator: TwoStageDifferentiator<T>,
}

impl<T: Real> Ladrc<T> {
    /// A controller after validating `params`.
    pub fn new(params: LadrcParams<T>) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            params,
            observer: ExtendedStateObserver::new(params.observer)?,
            differentiator: TwoStageDifferentiator::new(params.differentiator)?,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &LadrcParams<T> {
        &self.params
    }

    /// The observer (its estimate of the total disturbance is the state a run may watch).
    pub fn observer(&self) -> &ExtendedStateObserver<T> {
        &self.observer
    }
}

impl<T: Real> Controller<T> for Ladrc<T> {
    /// One sample (module docs). The observer starts at the first sample from the measured
    /// angles and rates. Observer and differentiator are stepped on copies, kept only when the
    /// whole update succeeds. Kept out of line: inlined into [`crate::AnyController`]'s
    /// dispatch it cost the paper's laws 2.6 % more instructions per sample (benches/README.md).
    #[inline(never)]
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &Reference<T>,
        dt: T,
    ) -> Result<ControlOutput<T>, Error> {
        check_inputs(measurement, reference, dt)?;
        let p = &self.params;
        let frame = p.nominal.frame(&measurement.angles, &measurement.rates)?;
        let mut differentiator = self.differentiator;
        let used = differentiator.complete(reference, dt)?;
        let (rate_d, accel_d) = (used.rate, used.acceleration);
        let mut observer = self.observer;
        if !observer.started() {
            observer.start(&measurement.angles, &measurement.rates)?;
        }
        let z = observer.correct(&measurement.angles, dt)?;
        let two: T = lit(2.0);
        let w = &p.bandwidth;
        let proportional_accel = w
            .component_mul(w)
            .component_mul(&(reference.angles - z.angle));
        let derivative_accel = (w * two).component_mul(&(rate_d - z.rate));
        let h_rates = frame.h * measurement.rates;
        let proportional = frame.g * proportional_accel;
        let derivative = frame.g * derivative_accel;
        let equivalent = frame.g * accel_d + h_rates;
        let compensation = -(frame.g * z.disturbance);
        let (torque, saturated) = p
            .torque_limit
            .apply(equivalent + proportional + derivative + compensation);
        let output = ControlOutput {
            torque,
            surface: reference.angles - measurement.angles,
            equivalent,
            compensation,
            proportional,
            derivative,
            reference_rate: rate_d,
            reference_acceleration: accel_d,
            saturated,
            ..ControlOutput::zero()
        };
        output.check()?;
        observer.predict(&frame.solve(&(torque - h_rates)), dt)?;
        self.observer = observer;
        self.differentiator = differentiator;
        Ok(output)
    }

    fn reset(&mut self) {
        self.observer.reset();
        self.differentiator.reset();
    }
}
