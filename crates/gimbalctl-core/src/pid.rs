//! PID baseline: parallel form, first-order derivative filter, anti-windup, torque limit.
//!
//! `u = Kp e + Ki ∫e dt + Kd ė_f` with `e = xd - x1`. The paper gives no PID gains; the default is
//! [`PidParams::pole_placement`] on Table 1's axis inertias.

use crate::Error;
use crate::controller::{
    ControlOutput, Controller, Measurement, Reference, TorqueLimit, check_inputs,
};
use crate::math::{Real, Vector3, ensure_non_negative, lit, saturate};

/// What the derivative term differentiates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DerivativeOn {
    /// `-x1` (default): no derivative kick when the reference jumps.
    #[default]
    Measurement,
    /// The error `xd - x1`.
    Error,
}

/// PID gains and options (per axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidParams<T> {
    /// Proportional gain, N·m/rad.
    pub kp: Vector3<T>,
    /// Integral gain, N·m/(rad·s).
    pub ki: Vector3<T>,
    /// Derivative gain, N·m/(rad/s).
    pub kd: Vector3<T>,
    /// Time constant of the first-order derivative filter, s (0: unfiltered difference).
    pub derivative_filter: T,
    /// What the derivative term acts on.
    pub derivative_on: DerivativeOn,
    /// Symmetric torque limit. Default none.
    pub torque_limit: TorqueLimit<T>,
}

impl<T: Real> PidParams<T> {
    /// Bandwidth ω of [`PidParams::default`], rad/s.
    pub const DEFAULT_BANDWIDTH: f64 = 20.0;

    /// Tuning rule: place the three closed-loop poles of each axis, modelled as the inertia
    /// `J_i θ̈ = u`, at `-ω` (`J s³ + Kd s² + Kp s + Ki = J (s + ω)³`):
    /// `Kp = 3 J ω²`, `Ki = J ω³`, `Kd = 3 J ω`, derivative filter `1 / (10 ω)`.
    /// Friction only adds damping to this design.
    pub fn pole_placement(inertia: Vector3<T>, bandwidth: T) -> Self {
        let w = bandwidth;
        let three: T = lit(3.0);
        Self {
            kp: inertia * (three * w * w),
            ki: inertia * (w * w * w),
            kd: inertia * (three * w),
            derivative_filter: T::one() / (lit::<T>(10.0) * w),
            derivative_on: DerivativeOn::Measurement,
            torque_limit: TorqueLimit::none(),
        }
    }

    /// Checks non-negative gains and filter constant and a valid torque limit.
    pub fn validate(&self) -> Result<(), Error> {
        ensure_non_negative(&self.kp, "kp")?;
        ensure_non_negative(&self.ki, "ki")?;
        ensure_non_negative(&self.kd, "kd")?;
        if !(self.derivative_filter.is_finite() && self.derivative_filter >= T::zero()) {
            return Err(Error::invalid("derivative_filter", "finite and >= 0"));
        }
        self.torque_limit.validate()
    }
}

impl<T: Real> Default for PidParams<T> {
    /// [`PidParams::pole_placement`] at ω = 20 rad/s on Table 1's `[JRxx, JPyy, JYzz]`.
    fn default() -> Self {
        let inertia = crate::PlatformParams::<T>::default().axis_inertia();
        Self::pole_placement(inertia, lit(Self::DEFAULT_BANDWIDTH))
    }
}

/// PID state: the integral term, the filtered derivative term and the last differentiated signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid<T> {
    params: PidParams<T>,
    integral: Vector3<T>,
    derivative: Vector3<T>,
    previous: Option<Vector3<T>>,
}

impl<T: Real> Pid<T> {
    /// A controller after validating `params`.
    pub fn new(params: PidParams<T>) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            params,
            integral: Vector3::zeros(),
            derivative: Vector3::zeros(),
            previous: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &PidParams<T> {
        &self.params
    }
}

impl<T: Real> Controller<T> for Pid<T> {
    /// One sample. Anti-windup by conditional integration: on a saturated axis the integral is not
    /// advanced when the error would push the torque further past the limit, and the integral
    /// term itself is kept within the limit, so it never winds up. Without a limit the integral
    /// saturates at `±`[`crate::math::magnitude_limit`] (reached only after absurd inputs), so it
    /// cannot overflow. The new state is committed only when every term is finite.
    fn update(
        &mut self,
        measurement: &Measurement<T>,
        reference: &Reference<T>,
        dt: T,
    ) -> Result<ControlOutput<T>, Error> {
        check_inputs(measurement, reference, dt)?;
        let p = &self.params;
        let error = reference.angles - measurement.angles;
        let signal = match p.derivative_on {
            DerivativeOn::Measurement => -measurement.angles,
            DerivativeOn::Error => error,
        };
        let raw_rate = self
            .previous
            .map_or_else(Vector3::zeros, |prev| (signal - prev) / dt);
        let tf = p.derivative_filter;
        let derivative = (self.derivative * tf + p.kd.component_mul(&raw_rate) * dt) / (tf + dt);
        let proportional = p.kp.component_mul(&error);
        let candidate = saturate(self.integral + p.ki.component_mul(&error) * dt);
        let unlimited = proportional + candidate + derivative;
        let (limited, _) = p.torque_limit.apply(unlimited);
        let mut integral = candidate;
        for i in 0..3 {
            // Past the limit, and the error would integrate further in that direction.
            if (unlimited[i] - limited[i]) * error[i] > T::zero() {
                integral[i] = self.integral[i];
            }
        }
        if let Some(limit) = &p.torque_limit.0 {
            integral = crate::math::clamp_symmetric(integral, limit);
        }
        let (torque, saturated) = p.torque_limit.apply(proportional + integral + derivative);
        let output = ControlOutput {
            torque,
            surface: error,
            proportional,
            integral,
            derivative,
            saturated,
            ..ControlOutput::zero()
        };
        output.check()?;
        // `signal` is an input or the difference of two, within twice the magnitude limit.
        self.integral = integral;
        self.derivative = derivative;
        self.previous = Some(signal);
        Ok(output)
    }

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
        self.derivative = Vector3::zeros();
        self.previous = None;
    }
}
