//! The state derivative of eq. (10) with the friction of eqs. (1)-(2), and the stick solve that
//! finds which axes static friction holds.

use super::{PlantParams, PlantState};
use crate::Error;
use crate::actuator::with_ripple;
use crate::friction::{FrictionModel, FrictionParams};
use crate::math::{Axis, Matrix3, Real, Vector3, all_finite, ensure_finite, sign};
use crate::platform::{Frame, Trig};

/// Time derivative of the state and the friction that produced it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derivative<T> {
    /// `ẋ1 = x2`, rad/s.
    pub angles: Vector3<T>,
    /// `ẋ2`, rad/s².
    pub rates: Vector3<T>,
    /// Friction torque δ on each axis, N·m.
    pub friction: Vector3<T>,
    /// Axes held by static friction (eq. 1), whose acceleration is exactly zero.
    pub held: [bool; 3],
}

/// Friction on every axis and which axes static friction holds, given the dynamics.
///
/// `candidates` are the axes to which eq. (1) may apply. For each of them the "driving force" of
/// eq. (1) is the friction torque that keeps that axis's acceleration at zero given every other
/// torque (motor, disturbance, velocity coupling and the other axes' friction): for an uncoupled
/// axis that is exactly its net non-friction torque. An axis whose holding torque exceeds `Fm`
/// slips with `Fm` against it, and the others are solved again (at most three passes).
fn friction_torque<T: Real>(
    friction: &FrictionParams<T>,
    frame: &Frame<T>,
    rates: &Vector3<T>,
    applied: &Vector3<T>,
    candidates: [bool; 3],
) -> (Vector3<T>, [bool; 3]) {
    // Candidate axes get their friction from the stick branch below; only the others slip.
    let mut delta = Vector3::from(Axis::ALL.map(|axis| {
        let i = axis.index();
        match friction.model {
            FrictionModel::Smooth => friction.smooth(axis, rates[i]),
            _ if candidates[i] => T::zero(),
            _ => friction.slip(axis, rates[i]),
        }
    }));
    let mut held = candidates;
    if friction.model == FrictionModel::Smooth {
        return (delta, [false; 3]);
    }
    if !held.iter().any(|h| *h) {
        return (delta, held);
    }
    // Net non-friction generalised torque; ẋ2 = B (f - δ).
    let f = applied - frame.h * rates;
    let b = frame.inverse();
    let bf = b * f;
    for _ in 0..3 {
        if !held.iter().any(|h| *h) {
            break;
        }
        // Unknowns: δ_j on held axes, ẋ2_i on the others; held axes have ẋ2_i = 0.
        let mut m = Matrix3::identity();
        let mut rhs = bf;
        for j in 0..3 {
            if held[j] {
                m.set_column(j, &b.column(j));
            } else {
                rhs -= b.column(j) * delta[j];
            }
        }
        let Some(z) = m.lu().solve(&rhs).filter(all_finite) else {
            // Singular principal minor of B (θP at ±90°): fall back to the axis's own torque.
            for i in 0..3 {
                if held[i] {
                    let limit = friction.max_static[i];
                    delta[i] = f[i].clamp(-limit, limit);
                    held[i] = f[i].abs() <= limit;
                }
            }
            return (delta, held);
        };
        let mut released = false;
        for i in 0..3 {
            if held[i] && z[i].abs() > friction.max_static[i] {
                held[i] = false;
                delta[i] = friction.max_static[i] * sign(z[i]);
                released = true;
            }
        }
        if !released {
            for i in 0..3 {
                if held[i] {
                    delta[i] = z[i];
                }
            }
            break;
        }
    }
    (delta, held)
}

impl<T: Real> PlantParams<T> {
    /// State derivative of eq. (10) with the friction of eqs. (1)-(2).
    ///
    /// `torque` is the motor torque T_M (N·m), to which the actuator's ripple at the state's
    /// angles is added ([`crate::ActuatorParams::ripple`]), `disturbance` the external `d_t` (read as
    /// [`crate::DisturbanceInput`] says). Errors for gimbal lock or non-finite inputs, and
    /// [`Error::NonFinite`] (`"acceleration"`, `"friction"`) when finite but huge inputs
    /// overflow the result.
    pub fn derivative(
        &self,
        state: &PlantState<T>,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
    ) -> Result<Derivative<T>, Error> {
        ensure_finite(state.angles, "angles")?;
        ensure_finite(*torque, "torque")?;
        ensure_finite(*disturbance, "disturbance")?;
        let derivative =
            self.derivative_at(state, &Trig::new(&state.angles), torque, disturbance)?;
        ensure_finite(derivative.friction, "friction")?;
        ensure_finite(derivative.rates, "acceleration")?;
        Ok(derivative)
    }

    /// [`PlantParams::derivative`] with the trig of the angles already known.
    pub(super) fn derivative_at(
        &self,
        state: &PlantState<T>,
        trig: &Trig<T>,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
    ) -> Result<Derivative<T>, Error> {
        let candidates = state.rates.map(|r| self.friction.in_stick_band(r));
        let candidates = [candidates.x, candidates.y, candidates.z];
        self.derivative_with(state, trig, torque, disturbance, candidates)
    }

    pub(super) fn derivative_with(
        &self,
        state: &PlantState<T>,
        trig: &Trig<T>,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
        candidates: [bool; 3],
    ) -> Result<Derivative<T>, Error> {
        // Torque and disturbance are checked by the callers (`derivative`, `Plant::step`).
        let frame = self.platform.frame_from(trig, &state.rates)?;
        let input = self.platform.disturbance_input;
        let motor = with_ripple(&self.actuator, torque, &state.angles);
        let applied = frame.applied_torque(&motor, disturbance, input);
        let (friction, held) =
            friction_torque(&self.friction, &frame, &state.rates, &applied, candidates);
        let mut rates = frame.net_acceleration(&state.rates, &applied, &friction);
        for i in 0..3 {
            if held[i] {
                rates[i] = T::zero();
            }
        }
        Ok(Derivative {
            angles: state.rates,
            rates,
            friction,
            held,
        })
    }
}
