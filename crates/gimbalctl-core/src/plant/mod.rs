//! The simulated plant: platform dynamics (eq. 10) with friction (eqs. 1-2), integrated with
//! the motor torque held over each control sample, in coarse or fine steps (`Stepping`).

pub mod attitude;
mod derivative;
mod rigid;

pub use derivative::Derivative;
use rigid::StageInputs;
pub use rigid::{BaseMotion, PlantInputs};

use crate::Error;
use crate::actuator::{ActuatorParams, ActuatorState};
use crate::friction::{FrictionModel, FrictionParams};
use crate::math::{Real, Vector3, all_finite, ensure_finite, ensure_step, lit, sign};
use crate::platform::{PlatformParams, Trig};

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

/// True when roll moving from `from` to `to` (rad) crosses ±90° (mod 180°), where cos θR changes
/// sign and G is singular: the sub-step jumped over gimbal lock.
fn crosses_gimbal_lock<T: Real>(from: T, to: T) -> bool {
    let lock_index = |roll: T| ((roll - T::frac_pi_2()) / T::pi()).floor();
    lock_index(from) != lock_index(to)
}

/// The outcome of one integrator sub-step.
struct SubStep<T, I> {
    /// State at the end.
    state: PlantState<T>,
    /// Friction at the start.
    friction: Vector3<T>,
    /// Inputs at the end (the start of the next sub-step).
    end_inputs: I,
    /// Per axis, the smallest `rate · sgn(start rate)` over the stages and the end: at least the
    /// smooth rate when the axis stayed on one slip branch throughout.
    branch_margin: Vector3<T>,
}

/// The outcome of a sample in fine sub-steps.
struct FineSample<T> {
    /// State at the end.
    state: PlantState<T>,
    /// Friction at the start.
    friction: Vector3<T>,
    /// Rates at the start of the last sub-step.
    last_rates: Vector3<T>,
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

    /// A sample in `steps` steps, if every axis stays on one smooth slip branch throughout
    /// (see [`Stepping::Adaptive`]): the end state and the friction at the start, or `None`.
    /// Anything else (a stage at gimbal lock, a value that overflows) is also `None`: the fine
    /// path then decides, and reports it if it is real.
    fn smooth_sample<I: StageInputs<T>, F: Fn(T) -> I>(
        &self,
        torque: &Vector3<T>,
        t: T,
        dt: T,
        steps: u32,
        start_inputs: &I,
        inputs: &F,
    ) -> Option<(PlantState<T>, Vector3<T>)> {
        let smooth = self.params.smooth_rate();
        let h = dt / lit(f64::from(steps));
        let mut state = self.state;
        let mut start = *start_inputs;
        let mut first_friction = None;
        for k in 0..steps {
            if state.rates.iter().any(|r| r.abs() < smooth) {
                return None;
            }
            let time = t + h * lit(f64::from(k));
            let step = self
                .integrate(&state, torque, time, h, &start, inputs)
                .ok()?;
            if step.branch_margin.iter().any(|m| *m < smooth)
                || !(all_finite(&step.state.angles) && all_finite(&step.state.rates))
                || crosses_gimbal_lock(state.angles.x, step.state.angles.x)
            {
                return None;
            }
            first_friction.get_or_insert(step.friction);
            start = step.end_inputs;
            state = step.state;
        }
        let friction = first_friction.unwrap_or_else(Vector3::zeros);
        all_finite(&friction).then_some((state, friction))
    }

    /// A sample in `substeps` steps with the stick events of [`FrictionModel::StickSlip`].
    fn fine_sample<I: StageInputs<T>, F: Fn(T) -> I>(
        &self,
        torque: &Vector3<T>,
        t: T,
        dt: T,
        mut start_inputs: I,
        inputs: &F,
    ) -> Result<FineSample<T>, Error> {
        let h = dt / nalgebra::convert::<f64, T>(f64::from(self.params.substeps));
        let mut state = self.state;
        let mut previous_rates = self.previous_rates;
        let mut first_friction = None;
        for k in 0..self.params.substeps {
            let time = t + h * nalgebra::convert::<f64, T>(f64::from(k));
            if self.params.friction.model == FrictionModel::StickSlip {
                self.stick(&mut state, &previous_rates, torque, &start_inputs)?;
            }
            previous_rates = state.rates;
            let SubStep {
                state: next,
                friction,
                end_inputs,
                ..
            } = self.integrate(&state, torque, time, h, &start_inputs, inputs)?;
            start_inputs = end_inputs;
            if !(all_finite(&next.angles) && all_finite(&next.rates)) {
                return Err(Error::NonFinite {
                    name: "plant state",
                });
            }
            if crosses_gimbal_lock(state.angles.x, next.angles.x) {
                return Err(Error::GimbalLock);
            }
            first_friction.get_or_insert(friction);
            state = next;
        }
        let friction = ensure_finite(first_friction.unwrap_or_else(Vector3::zeros), "friction")?;
        Ok(FineSample {
            state,
            friction,
            last_rates: previous_rates,
        })
    }

    /// Stick events of [`FrictionModel::StickSlip`]: an axis in the band, or whose rate changed
    /// sign over the last sub-step, that static friction can hold, is set exactly at rest.
    fn stick(
        &self,
        state: &mut PlantState<T>,
        previous_rates: &Vector3<T>,
        torque: &Vector3<T>,
        inputs: &impl StageInputs<T>,
    ) -> Result<(), Error> {
        let band = self.params.friction.stick_band;
        let candidates: [bool; 3] = core::array::from_fn(|i| {
            let (now, before) = (state.rates[i], previous_rates[i]);
            now.abs() < band || now * before < T::zero()
        });
        if candidates.iter().any(|c| *c) {
            let derivative = self.params.derivative_with(
                state,
                &Trig::new(&state.angles),
                torque,
                inputs,
                candidates,
            )?;
            for i in 0..3 {
                if derivative.held[i] {
                    state.rates[i] = T::zero();
                }
            }
        }
        Ok(())
    }

    /// One integrator step of `h` from `time`, where the inputs are `start_inputs`.
    fn integrate<I: StageInputs<T>, F: Fn(T) -> I>(
        &self,
        state: &PlantState<T>,
        torque: &Vector3<T>,
        time: T,
        h: T,
        start_inputs: &I,
        inputs: &F,
    ) -> Result<SubStep<T, I>, Error> {
        let p = &self.params;
        let advance = |s: &PlantState<T>, d: &Derivative<T>, f: T| PlantState {
            angles: s.angles + d.angles * f,
            rates: s.rates + d.rates * f,
        };
        let base = Trig::new(&state.angles);
        let k1 = p.derivative_at(state, &base, torque, start_inputs)?;
        let end_inputs = inputs(time + h).checked()?;
        // A stage `state + f·k`, with the trig of its angles shifted from the sub-step start.
        let stage = |k: &Derivative<T>, f: T| {
            let next = advance(state, k, f);
            (next, base.shifted(&state.angles, &(k.angles * f)))
        };
        let direction = state.rates.map(sign);
        let margin = |rates: &[&Vector3<T>]| {
            Vector3::from_fn(|i, _| {
                rates
                    .iter()
                    .map(|r| r[i] * direction[i])
                    .fold(T::max_value().unwrap_or_else(T::one), |a, b| a.min(b))
            })
        };
        match p.integrator {
            Integrator::Euler => {
                let next = advance(state, &k1, h);
                Ok(SubStep {
                    branch_margin: margin(&[&next.rates]),
                    state: next,
                    friction: k1.friction,
                    end_inputs,
                })
            }
            Integrator::Rk4 => {
                let two: T = nalgebra::convert(2.0);
                let half = h / two;
                let mid = inputs(time + half).checked()?;
                let (s2, t2) = stage(&k1, half);
                let k2 = p.derivative_at(&s2, &t2, torque, &mid)?;
                let (s3, t3) = stage(&k2, half);
                let k3 = p.derivative_at(&s3, &t3, torque, &mid)?;
                let (s4, t4) = stage(&k3, h);
                let k4 = p.derivative_at(&s4, &t4, torque, &end_inputs)?;
                let sixth = h / nalgebra::convert(6.0);
                let next = PlantState {
                    angles: state.angles
                        + (k1.angles + (k2.angles + k3.angles) * two + k4.angles) * sixth,
                    rates: state.rates
                        + (k1.rates + (k2.rates + k3.rates) * two + k4.rates) * sixth,
                };
                Ok(SubStep {
                    branch_margin: margin(&[&s2.rates, &s3.rates, &s4.rates, &next.rates]),
                    state: next,
                    friction: k1.friction,
                    end_inputs,
                })
            }
        }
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
}
