//! A control sample's integration: coarse where the friction is smooth, fine with the stick
//! events of eq. (1) where it is not, each step a classical RK4 (or Euler) step.

use super::rigid::StageInputs;
use super::{Derivative, Integrator, Plant, PlantState};
use crate::Error;
use crate::friction::FrictionModel;
use crate::math::{Real, Vector3, all_finite, ensure_finite, lit, sign};
use crate::platform::Trig;

/// True when roll moving from `from` to `to` (rad) crosses ±90° (mod 180°), where cos θR changes
/// sign and G is singular: the sub-step jumped over gimbal lock.
pub(super) fn crosses_gimbal_lock<T: Real>(from: T, to: T) -> bool {
    let lock_index = |roll: T| ((roll - T::frac_pi_2()) / T::pi()).floor();
    lock_index(from) != lock_index(to)
}

/// The outcome of one integrator sub-step.
pub(super) struct SubStep<T, I> {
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
pub(super) struct FineSample<T> {
    /// State at the end.
    pub(super) state: PlantState<T>,
    /// Friction at the start.
    pub(super) friction: Vector3<T>,
    /// Rates at the start of the last sub-step.
    pub(super) last_rates: Vector3<T>,
}

impl<T: Real> Plant<T> {
    /// A sample in `steps` steps, if every axis stays on one smooth slip branch throughout
    /// (see [`Stepping::Adaptive`]): the end state and the friction at the start, or `None`.
    /// Anything else (a stage at gimbal lock, a value that overflows) is also `None`: the fine
    /// path then decides, and reports it if it is real.
    pub(super) fn smooth_sample<I: StageInputs<T>, F: Fn(T) -> I>(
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
    pub(super) fn fine_sample<I: StageInputs<T>, F: Fn(T) -> I>(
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
