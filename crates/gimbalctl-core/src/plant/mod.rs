//! The simulated plant: platform dynamics (eq. 10) with friction (eqs. 1-2), integrated with
//! the motor torque held over each control sample, in coarse or fine steps (`Stepping`).

pub mod attitude;
mod derivative;
mod integrate;
mod rigid;

pub use derivative::Derivative;
use rigid::StageInputs;
pub use rigid::{BaseMotion, PlantInputs};

use crate::Error;
use crate::actuator::{ActuatorParams, ActuatorState};
use crate::friction::{FrictionModel, FrictionParams};
use crate::math::{Real, Vector3, ensure_finite, ensure_step, lit};
use crate::platform::PlatformParams;

/// Which dynamics the plant integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantModel {
    /// Eqs. (3)-(10) of the paper, G(θ) and H(θ, θ̇), on a still base. Default.
    #[default]
    Paper,
    /// The three frames as a chain of rigid bodies with their full inertias, on a base that
    /// may turn (module `rigid`, docs/model.md): each motor carries the frames inboard of it.
    RigidBody,
}

/// Fixed-step integration method of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Classical fourth-order Runge-Kutta (default).
    #[default]
    Rk4,
    /// Explicit (forward) Euler.
    Euler,
}

/// How many plant steps a control sample takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stepping {
    /// Coarse where the friction is smooth, fine where it is not (default). With the RK4
    /// integrator, a sample is first integrated in `ceil(dt / max_step)` steps (when that is
    /// fewer than `substeps`); that is kept when, on every axis, every integrator stage and the
    /// end stay on one smooth branch of the friction law: the rate keeps its sign and stays
    /// outside the stick band, or for [`FrictionModel::Smooth`] outside 3 × `smoothing`, where
    /// the slope of the tanh has fallen to 1 % of its value at zero (sech² 3 ≈ 0.0099).
    /// Otherwise the sample is taken again from its start with `substeps` steps and the stick
    /// events of eq. (1), as [`Stepping::Fixed`] takes every sample. The check is made at the
    /// stages, so a rate that touches the band between two of them and leaves it again goes
    /// unseen; over a millisecond the held torque leaves no room for that. Away from stick and
    /// reversal the held torque and the slip law are smooth, so one RK4 step of 1 ms is as
    /// accurate as ten; near them the fine steps resolve the friction. The disturbance must be
    /// smooth over the coarse step too: [`crate::ClosedLoop`] takes the fine steps on a sample
    /// that holds a window edge, or every sample if the disturbance has a sine term faster than
    /// [`COARSE_PERIODS`] coarse steps per period. Euler, first order, always takes the fine
    /// steps.
    #[default]
    Adaptive,
    /// Always `substeps` steps per sample.
    Fixed,
}

/// A disturbance term must span at least this many coarse steps per period for a coarse step
/// across it to be as accurate as the fine ones (50: RK4's local error on a sine is then below
/// 3·10⁻⁷ of its amplitude per step).
pub const COARSE_PERIODS: f64 = 50.0;

/// Everything that defines the simulated plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams<T> {
    /// Which dynamics: the paper's (default) or the rigid chain's.
    pub model: PlantModel,
    /// The true platform (inertias and model readings).
    pub platform: PlatformParams<T>,
    /// The true friction.
    pub friction: FrictionParams<T>,
    /// Integration method.
    pub integrator: Integrator,
    /// Plant sub-steps per control sample (≥ 1) where the friction needs them (every sample
    /// with [`Stepping::Fixed`]); the torque is held over the sample (zero-order hold) while the
    /// plant takes `substeps` steps of `dt / substeps`. Default 10.
    pub substeps: u32,
    /// Coarse where the friction allows, or always `substeps`. Default [`Stepping::Adaptive`].
    pub stepping: Stepping,
    /// Longest plant step of [`Stepping::Adaptive`] away from friction events, s (> 0). Default
    /// 1 ms: one step per sample at the paper's 1 kHz.
    pub max_step: T,
    /// The motor driver between the command and the joint (slew limit, current-loop lag,
    /// ripple). Default: none, the command is the motor torque T_M of eq. (10).
    pub actuator: ActuatorParams<T>,
}

impl<T: Real> Default for PlantParams<T> {
    fn default() -> Self {
        Self {
            model: PlantModel::Paper,
            platform: PlatformParams::default(),
            friction: FrictionParams::default(),
            integrator: Integrator::Rk4,
            substeps: 10,
            stepping: Stepping::Adaptive,
            max_step: nalgebra::convert(1e-3),
            actuator: ActuatorParams::default(),
        }
    }
}

impl<T: Real> PlantParams<T> {
    /// Validates the platform, the friction, the actuator, `substeps ≥ 1` and `max_step > 0`.
    pub fn validate(&self) -> Result<(), Error> {
        self.platform.validate()?;
        self.friction.validate()?;
        self.actuator.validate()?;
        if self.substeps == 0 {
            return Err(Error::invalid("substeps", ">= 1"));
        }
        if !(self.max_step.is_finite() && self.max_step > T::zero()) {
            return Err(Error::invalid("max_step", "finite and > 0 (s)"));
        }
        Ok(())
    }

    /// Steps a sample of `dt` takes away from friction events with [`Stepping::Adaptive`]:
    /// `ceil(dt / max_step)`, or `None` where that is not fewer than `substeps` (the fixed path
    /// is then no dearer).
    fn coarse_steps(&self, dt: T) -> Option<u32> {
        let steps = (dt / self.max_step).ceil();
        (self.stepping == Stepping::Adaptive
            && self.integrator == Integrator::Rk4
            && steps < lit(f64::from(self.substeps)))
        .then(|| (1..self.substeps).find(|&n| lit::<T>(f64::from(n)) >= steps))
        .flatten()
    }

    /// Whether a disturbance whose fastest sine term is `highest_frequency` (Hz) is slow enough
    /// for coarse steps: at least [`COARSE_PERIODS`] steps of `max_step` per period.
    pub fn coarse_steps_resolve(&self, highest_frequency: T) -> bool {
        highest_frequency * self.max_step * lit(COARSE_PERIODS) <= T::one()
    }

    /// The smallest |rate| at which the friction law is smooth on its slip branch.
    fn smooth_rate(&self) -> T {
        match self.friction.model {
            FrictionModel::Smooth => self.friction.smoothing * lit(3.0),
            FrictionModel::StickSlip | FrictionModel::Karnopp => self.friction.stick_band,
        }
    }
}

/// Angles (rad) and rates (rad/s) of the platform: `x1` and `x2` of eq. (10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState<T> {
    /// `x1 = [θR, θP, θY]`, rad.
    pub angles: Vector3<T>,
    /// `x2 = [ωR, ωP, ωY]`, rad/s.
    pub rates: Vector3<T>,
}

impl<T: Real> PlantState<T> {
    /// The platform at rest at the given angles.
    pub fn at_rest(angles: Vector3<T>) -> Self {
        Self {
            angles,
            rates: Vector3::zeros(),
        }
    }
}

impl<T: Real> Default for PlantState<T> {
    fn default() -> Self {
        Self::at_rest(Vector3::zeros())
    }
}

/// One plant: its parameters and its current state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant<T> {
    params: PlantParams<T>,
    state: PlantState<T>,
    initial: PlantState<T>,
    /// Rates at the start of the last sub-step, for the sign-change stick condition: kept across
    /// samples, so that a rate crossing zero in a sample's last sub-step is caught at the next.
    previous_rates: Vector3<T>,
    /// The motor driver's state after the last sample.
    actuator: ActuatorState<T>,
    /// The torque held over the last sample (before the ripple), N·m.
    motor_torque: Vector3<T>,
}

impl<T: Real> Plant<T> {
    /// A plant after validating `params` and the initial state.
    pub fn new(params: PlantParams<T>, initial: PlantState<T>) -> Result<Self, Error> {
        params.validate()?;
        ensure_finite(initial.angles, "initial.angles")?;
        ensure_finite(initial.rates, "initial.rates")?;
        params.platform.dynamics(&initial.angles, &initial.rates)?;
        Ok(Self {
            params,
            state: initial,
            initial,
            previous_rates: initial.rates,
            actuator: ActuatorState::default(),
            motor_torque: Vector3::zeros(),
        })
    }

    /// The plant's parameters.
    pub fn params(&self) -> &PlantParams<T> {
        &self.params
    }

    /// The current state.
    pub fn state(&self) -> &PlantState<T> {
        &self.state
    }

    /// The torque the motor driver held over the last sample, before the ripple (N·m): the
    /// command itself without an actuator ([`PlantParams::actuator`]), zero before any sample.
    pub fn motor_torque(&self) -> &Vector3<T> {
        &self.motor_torque
    }

    /// Returns to the initial state (the motor driver at rest).
    pub fn reset(&mut self) {
        self.state = self.initial;
        self.previous_rates = self.initial.rates;
        self.actuator = ActuatorState::default();
        self.motor_torque = Vector3::zeros();
    }

    /// Advances one control sample of length `dt` from time `t` with the motor torque held,
    /// taking integrator steps as [`PlantParams::stepping`] says; the torque held is `torque`
    /// itself, or what the motor driver makes of it ([`PlantParams::actuator`]); the
    /// disturbance is evaluated as `disturbance(time)` at every stage. Returns the friction at
    /// the start of the sample.
    ///
    /// On error (non-finite input, `dt ≤ 0`, gimbal lock: roll within `gimbal_lock_margin` of
    /// ±90° at any stage, or stepping across it, a state or friction that overflows) the state is
    /// left unchanged; on success the state and the friction are finite.
    ///
    /// With [`Stepping::Adaptive`] the disturbance is taken to be smooth within the sample; one
    /// that may jump inside it (a window edge) goes through [`Plant::step_with`].
    pub fn step<F: Fn(T) -> Vector3<T>>(
        &mut self,
        torque: &Vector3<T>,
        t: T,
        dt: T,
        disturbance: F,
    ) -> Result<Vector3<T>, Error> {
        self.step_with(torque, t, dt, disturbance, true)
    }

    /// [`Plant::step`], saying whether the disturbance is smooth over `[t, t + dt]` on the scale
    /// of a coarse step (no jump, no term faster than [`COARSE_PERIODS`] steps per period): a
    /// coarse RK4 step across a jump would spread it over the whole step, so with
    /// `smooth_disturbance` false the sample always takes the fine sub-steps.
    pub fn step_with<F: Fn(T) -> Vector3<T>>(
        &mut self,
        torque: &Vector3<T>,
        t: T,
        dt: T,
        disturbance: F,
        smooth_disturbance: bool,
    ) -> Result<Vector3<T>, Error> {
        self.step_inputs(torque, t, dt, disturbance, smooth_disturbance)
    }

    /// [`Plant::step_with`] with the base's motion as well as the disturbance, both evaluated
    /// as `inputs(time)` at every stage (only [`PlantModel::RigidBody`] feels the base); with
    /// `smooth_inputs` false (a jump within the sample, or a term too fast for a coarse step)
    /// the sample takes the fine sub-steps.
    pub fn step_driven<F: Fn(T) -> PlantInputs<T>>(
        &mut self,
        torque: &Vector3<T>,
        t: T,
        dt: T,
        inputs: F,
        smooth_inputs: bool,
    ) -> Result<Vector3<T>, Error> {
        self.step_inputs(torque, t, dt, inputs, smooth_inputs)
    }

    fn step_inputs<I: StageInputs<T>, F: Fn(T) -> I>(
        &mut self,
        torque: &Vector3<T>,
        t: T,
        dt: T,
        inputs: F,
        smooth_inputs: bool,
    ) -> Result<Vector3<T>, Error> {
        ensure_step(dt, "dt")?;
        ensure_finite(*torque, "torque")?;
        let (held, actuator) = if self.params.actuator.shapes_command() {
            self.params.actuator.advance(&self.actuator, torque, dt)
        } else {
            (*torque, self.actuator)
        };
        let torque = &ensure_finite(held, "motor torque")?;
        // The inputs at the end of a sub-step are those at the start of the next.
        let start_inputs = inputs(t).checked()?;
        if smooth_inputs
            && let Some(steps) = self.params.coarse_steps(dt)
            && let Some((state, friction)) =
                self.smooth_sample(torque, t, dt, steps, &start_inputs, &inputs)
        {
            // One smooth branch throughout: no rate crossed zero, and none will seem to.
            self.state = state;
            self.previous_rates = state.rates;
            self.commit_motor(held, actuator);
            return Ok(friction);
        }
        let fine = self.fine_sample(torque, t, dt, start_inputs, &inputs)?;
        self.state = fine.state;
        self.previous_rates = fine.last_rates;
        self.commit_motor(held, actuator);
        Ok(fine.friction)
    }

    fn commit_motor(&mut self, held: Vector3<T>, actuator: ActuatorState<T>) {
        self.motor_torque = held;
        self.actuator = actuator;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_disturbance_is_an_error_and_leaves_the_state() {
        let mut plant = Plant::<f64>::new(PlantParams::default(), PlantState::default()).unwrap();
        let before = *plant.state();
        let result = plant.step(&Vector3::new(0.5, 0.0, 0.0), 0.0, 1e-3, |_| {
            Vector3::new(f64::NAN, 0.0, 0.0)
        });
        assert_eq!(
            result,
            Err(Error::NonFinite {
                name: "disturbance"
            })
        );
        assert_eq!(*plant.state(), before);
    }

    /// The rates a coarse sample ends at are the "previous" rates the next fine sample's first
    /// stick check compares against. Roll is driven through zero in a fine sample (from -0.6
    /// to +0.045 rad/s: its last sub-step starts below zero), pitch and yaw sliding, and all
    /// three slide on through a coarse sample; roll then meets a torque static friction could hold in a fine one (a disturbance said to
    /// jump). It is not in the stick band and has not reversed, so it must keep sliding; with
    /// the coarse sample's rates forgotten, the first check would see a sign change from the
    /// fine sample's last sub-step and stop it dead.
    #[test]
    fn a_coarse_sample_updates_the_rates_the_next_stick_check_compares() {
        let start = PlantState {
            angles: Vector3::zeros(),
            rates: Vector3::new(-0.60, 0.5, 0.5),
        };
        let mut plant = Plant::<f64>::new(PlantParams::default(), start).unwrap();
        let none = |_| Vector3::zeros();
        let dt = 1e-3;
        plant
            .step(&Vector3::new(10.0, 0.5, 0.5), 0.0, dt, none)
            .unwrap();
        assert!(plant.previous_rates.x < 0.0 && plant.state().rates.x > 0.02);
        plant
            .step(&Vector3::new(0.5, 0.5, 0.5), dt, dt, none)
            .unwrap();
        // The coarse sample: one smooth branch, its end rates remembered.
        assert_eq!(plant.previous_rates, plant.state().rates);
        let sliding = plant.state().rates.x;
        plant
            .step_with(&Vector3::new(0.01, 0.5, 0.5), 2.0 * dt, dt, none, false)
            .unwrap();
        let after = plant.state().rates.x;
        assert!(
            after > 0.9 * sliding && after < sliding,
            "{sliding} -> {after}"
        );
    }
}
