//! The interface every controller shares: measurement and reference in, torque and its named
//! terms out.

use crate::Error;
use crate::ladrc::Ladrc;
use crate::math::{
    Real, Vector3, all_finite, clamp_symmetric, ensure_bounded, ensure_control_step,
    ensure_positive,
};
use crate::pid::Pid;
use crate::plant::PlantState;
use crate::rbf::RbfNetwork;
use crate::sliding::SlidingMode;

/// Longest sample step a controller (and its differentiator) accepts, s.
///
/// 1 s is 20 times the period of the PID's 20 rad/s design bandwidth and 1000 times the paper's
/// 1 kHz sample: no sampled-data loop of this gimbal is slower, and beyond it the discrete laws
/// (the derivative filter, the Euler-integrated integral and weights, the differentiator's
/// time-optimal grid) approximate nothing. Bounding it also bounds what one update can add to
/// the accumulated state (`dt` times a finite rate), so a step cannot overflow it.
pub const MAX_STEP: f64 = 1.0;

/// What the controller is told about the platform: measured angles (rad) and rates (rad/s).
pub type Measurement<T> = PlantState<T>;

/// The desired attitude, with its derivatives when the caller knows them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference<T> {
    /// Desired angles `xd`, rad.
    pub angles: Vector3<T>,
    /// `ẋd`, rad/s; `None` lets the controller derive it (with its tracking differentiator).
    pub rates: Option<Vector3<T>>,
    /// `ẍd`, rad/s²; `None` lets the controller derive it.
    pub accelerations: Option<Vector3<T>>,
}

impl<T: Real> Reference<T> {
    /// Angles only: the controller derives the derivatives.
    pub fn angles(angles: Vector3<T>) -> Self {
        Self {
            angles,
            rates: None,
            accelerations: None,
        }
    }

    /// Angles with known first and second derivatives.
    pub fn with_derivatives(
        angles: Vector3<T>,
        rates: Vector3<T>,
        accelerations: Vector3<T>,
    ) -> Self {
        Self {
            angles,
            rates: Some(rates),
            accelerations: Some(accelerations),
        }
    }
}

/// The torque and the terms it is made of, for logging and plotting. Terms a controller does not
/// have are zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput<T> {
    /// Motor torque `T_M` after the torque limit, N·m.
    pub torque: Vector3<T>,
    /// Sliding variable `s` (sliding-mode controllers), rad/s; the error `xd - x1` for PID.
    pub surface: Vector3<T>,
    /// Equivalent (model) term `B̂⁻¹(ẍd - Â x2 - α ė - β d/dt sig(e))`, N·m.
    pub equivalent: Vector3<T>,
    /// Reaching term `B̂⁻¹(-Ψ s - Φ sig^(n/m)(s) - K sat(s/φ))`, N·m.
    pub reaching: Vector3<T>,
    /// Neural-network friction compensation `Ŵᵀ h(x)`, N·m.
    pub compensation: Vector3<T>,
    /// PID proportional term, N·m.
    pub proportional: Vector3<T>,
    /// PID integral term, N·m.
    pub integral: Vector3<T>,
    /// PID derivative term, N·m.
    pub derivative: Vector3<T>,
    /// Reference rate the controller used (given or differentiated), rad/s.
    pub reference_rate: Vector3<T>,
    /// Reference acceleration the controller used, rad/s².
    pub reference_acceleration: Vector3<T>,
    /// Axes whose torque hit the limit this sample.
    pub saturated: [bool; 3],
}

impl<T: Real> ControlOutput<T> {
    /// `Ok(())` when every term is finite, otherwise [`Error::NonFinite`] naming the first
    /// non-finite term (the torque last: a term overflows before the sum does).
    pub(crate) fn check(&self) -> Result<(), Error> {
        let terms = [
            &self.surface,
            &self.equivalent,
            &self.reaching,
            &self.compensation,
            &self.proportional,
            &self.integral,
            &self.derivative,
            &self.reference_rate,
            &self.reference_acceleration,
            &self.torque,
        ];
        // One branch-free pass for the common case; the names only when something is wrong.
        if all_finite(
            &terms
                .iter()
                .fold(Vector3::zeros(), |sum, t| sum + *t * T::zero()),
        ) {
            return Ok(());
        }
        for (term, name) in [
            (&self.surface, "surface"),
            (&self.equivalent, "equivalent"),
            (&self.reaching, "reaching"),
            (&self.compensation, "compensation"),
            (&self.proportional, "proportional"),
            (&self.integral, "integral"),
            (&self.derivative, "derivative"),
            (&self.reference_rate, "reference_rate"),
            (&self.reference_acceleration, "reference_acceleration"),
            (&self.torque, "torque"),
        ] {
            if !all_finite(term) {
                return Err(Error::NonFinite { name });
            }
        }
        Ok(())
    }

    /// All terms zero.
    pub fn zero() -> Self {
        let z = Vector3::zeros();
        Self {
            torque: z,
            surface: z,
            equivalent: z,
            reaching: z,
            compensation: z,
            proportional: z,
            integral: z,
            derivative: z,
            reference_rate: z,
            reference_acceleration: z,
            saturated: [false; 3],
        }
    }
}

/// A symmetric per-axis torque limit `|T_i| ≤ limit_i` (N·m); `None` means unlimited.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TorqueLimit<T>(pub Option<Vector3<T>>);

impl<T: Real> TorqueLimit<T> {
    /// No limit (the paper's runs).
    pub fn none() -> Self {
        Self(None)
    }

    /// `|T_i| ≤ limit` on every axis.
    pub fn uniform(limit: T) -> Self {
        Self(Some(Vector3::repeat(limit)))
    }

    /// Checks that every limit is finite and positive.
    pub fn validate(&self) -> Result<(), Error> {
        match &self.0 {
            Some(limit) => ensure_positive(limit, "torque_limit"),
            None => Ok(()),
        }
    }

    /// The limited torque and which axes were limited.
    pub fn apply(&self, torque: Vector3<T>) -> (Vector3<T>, [bool; 3]) {
        match &self.0 {
            Some(limit) => {
                let limited = clamp_symmetric(torque, limit);
                (limited, core::array::from_fn(|i| limited[i] != torque[i]))
            }
            None => (torque, [false; 3]),
        }
    }
}

/// A discrete-time attitude controller.
///
/// `update` is called once per sample with the measurement, the reference and the sample step.
/// It either returns an output whose every term is finite, or returns an error and leaves the
/// controller's state exactly unchanged (the caller decides what to apply: typically the last
/// torque). Errors: a non-finite measurement or reference ([`Error::NonFinite`]), one beyond
/// [`crate::math::magnitude_limit`] ([`Error::OutOfRange`]), `dt` outside `(0, MAX_STEP]`
/// ([`Error::InvalidStep`], [`MAX_STEP`]), or an update whose result would overflow
/// ([`Error::NonFinite`] naming the term). A rejected update never leaves a state from which
/// later valid samples fail.
///
/// Controllers are `Clone` (this crate's are small and `Copy`) so that a loop can restore a
/// controller from a copy when the rest of the sample fails ([`crate::ClosedLoop::step`]).
pub trait Controller<T: Real>: Clone {
    /// One sample.
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &Reference<T>,
        dt: T,
    ) -> Result<ControlOutput<T>, Error>;

    /// Back to the state right after construction.
    fn reset(&mut self);
}

/// Checks the inputs of [`Controller::update`] (the one place all controllers share it).
pub(crate) fn check_inputs<T: Real>(
    measurement: &Measurement<T>,
    reference: &Reference<T>,
    dt: T,
) -> Result<(), Error> {
    ensure_control_step(dt, "dt")?;
    ensure_bounded(&measurement.angles, "measurement.angles")?;
    ensure_bounded(&measurement.rates, "measurement.rates")?;
    ensure_bounded(&reference.angles, "reference.angles")?;
    if let Some(r) = &reference.rates {
        ensure_bounded(r, "reference.rates")?;
    }
    if let Some(a) = &reference.accelerations {
        ensure_bounded(a, "reference.accelerations")?;
    }
    Ok(())
}

/// Any controller of this crate behind one type, so runs can pick one at run time without a heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyController<T: Real, const N: usize = 7> {
    /// PID.
    Pid(Pid<T>),
    /// SMC, FTSMC, GFTSMC or NNFTSMC.
    SlidingMode(SlidingMode<T, N>),
    /// Linear active disturbance rejection control.
    Ladrc(Ladrc<T>),
}

impl<T: Real, const N: usize> AnyController<T, N> {
    /// The RBF network of an NNFTSMC law (eqs. 30-34), if this controller has one: its weights
    /// Ŵ are the state a long run should watch for drift.
    pub fn network(&self) -> Option<&RbfNetwork<T, N>> {
        match self {
            Self::Pid(_) | Self::Ladrc(_) => None,
            Self::SlidingMode(c) => c.network(),
        }
    }
}

impl<T: Real, const N: usize> Controller<T> for AnyController<T, N> {
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &Reference<T>,
        dt: T,
    ) -> Result<ControlOutput<T>, Error> {
        match self {
            Self::Pid(c) => c.update(measurement, reference, dt),
            Self::SlidingMode(c) => c.update(measurement, reference, dt),
            Self::Ladrc(c) => c.update(measurement, reference, dt),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Pid(c) => c.reset(),
            Self::SlidingMode(c) => c.reset(),
            Self::Ladrc(c) => c.reset(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_passes_finite_outputs_and_names_the_first_bad_term() {
        let mut output = ControlOutput::<f64>::zero();
        output.torque = Vector3::new(f64::MAX, -f64::MAX, 1.0);
        output.reaching = Vector3::repeat(f64::MAX);
        assert_eq!(output.check(), Ok(()));
        let mut bad = output;
        bad.torque.y = f64::NAN;
        assert_eq!(bad.check(), Err(Error::NonFinite { name: "torque" }));
        bad.reaching.z = f64::NEG_INFINITY;
        assert_eq!(bad.check(), Err(Error::NonFinite { name: "reaching" }));
        bad.surface.x = f64::INFINITY;
        assert_eq!(bad.check(), Err(Error::NonFinite { name: "surface" }));
    }
}
