//! The state derivative of eq. (10) with the friction of eqs. (1)-(2), and the stick solve that
//! finds which axes static friction holds.

use super::rigid::{Chain, PlantInputs, StageInputs};
use super::{PlantModel, PlantParams, PlantState};
use crate::Error;
use crate::actuator::with_ripple;
use crate::friction::{FrictionModel, FrictionParams};
use crate::math::{Axis, Matrix3, Real, Vector3, all_finite, ensure_finite, sign};
use crate::platform::{DisturbanceInput, Frame, Trig};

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

/// The dynamics at one state, as the friction solve and the acceleration need them: the
/// paper's [`Frame`] (G and H of eq. 10) or the rigid chain's [`RigidFrame`]. Each model's
/// derivative is compiled on its own, so the paper's is what it was before the rigid body.
trait Dynamics<T: Real> {
    /// `T_M (+ d_t)` in torque space.
    fn applied(
        &self,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
        input: DisturbanceInput,
    ) -> Vector3<T>;
    /// The net torque that is not friction: `applied - H x2`, or `applied - c`.
    fn free_torque(&self, applied: &Vector3<T>, rates: &Vector3<T>) -> Vector3<T>;
    /// `G⁻¹` or `M⁻¹`.
    fn inverse(&self) -> Matrix3<T>;
    /// The joint accelerations under `applied` and `friction`.
    fn acceleration(
        &self,
        rates: &Vector3<T>,
        applied: &Vector3<T>,
        friction: &Vector3<T>,
    ) -> Vector3<T>;
}

impl<T: Real> Dynamics<T> for Frame<T> {
    fn applied(
        &self,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
        input: DisturbanceInput,
    ) -> Vector3<T> {
        self.applied_torque(torque, disturbance, input)
    }

    fn free_torque(&self, applied: &Vector3<T>, rates: &Vector3<T>) -> Vector3<T> {
        applied - self.h * rates
    }

    fn inverse(&self) -> Matrix3<T> {
        Frame::inverse(self)
    }

    fn acceleration(
        &self,
        rates: &Vector3<T>,
        applied: &Vector3<T>,
        friction: &Vector3<T>,
    ) -> Vector3<T> {
        self.net_acceleration(rates, applied, friction)
    }
}

/// The rigid chain at one state: `M q̈ + c = T_M (+ d_t) - δ`.
struct RigidFrame<T> {
    mass: Matrix3<T>,
    inverse: Matrix3<T>,
    bias: Vector3<T>,
}

impl<T: Real> Dynamics<T> for RigidFrame<T> {
    fn applied(
        &self,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
        input: DisturbanceInput,
    ) -> Vector3<T> {
        match input {
            DisturbanceInput::Acceleration => torque + self.mass * disturbance,
            DisturbanceInput::Torque => torque + disturbance,
        }
    }

    fn free_torque(&self, applied: &Vector3<T>, _rates: &Vector3<T>) -> Vector3<T> {
        applied - self.bias
    }

    fn inverse(&self) -> Matrix3<T> {
        self.inverse
    }

    fn acceleration(
        &self,
        _rates: &Vector3<T>,
        applied: &Vector3<T>,
        friction: &Vector3<T>,
    ) -> Vector3<T> {
        self.inverse * (applied - friction - self.bias)
    }
}

/// Friction on every axis and which axes static friction holds, given the dynamics.
///
/// `candidates` are the axes to which eq. (1) may apply. For each of them the "driving force" of
/// eq. (1) is the friction torque that keeps that axis's acceleration at zero given every other
/// torque (motor, disturbance, velocity coupling and the other axes' friction): for an uncoupled
/// axis that is exactly its net non-friction torque. An axis whose holding torque exceeds `Fm`
/// slips with `Fm` against it, and the others are solved again (at most three passes).
#[inline(always)]
fn friction_torque<T: Real>(
    friction: &FrictionParams<T>,
    inertia: &impl Dynamics<T>,
    rates: &Vector3<T>,
    applied: &Vector3<T>,
    candidates: [bool; 3],
) -> (Vector3<T>, [bool; 3]) {
    // Candidate axes get their friction from the stick branch below; only the others slip.
    let mut delta = Vector3::zeros();
    for axis in Axis::ALL {
        let i = axis.index();
        delta[i] = match friction.model {
            FrictionModel::Smooth => friction.smooth(axis, rates[i]),
            _ if candidates[i] => T::zero(),
            _ => friction.slip(axis, rates[i]),
        };
    }
    let mut held = candidates;
    if friction.model == FrictionModel::Smooth {
        return (delta, [false; 3]);
    }
    if !held.iter().any(|h| *h) {
        return (delta, held);
    }
    // Net non-friction generalised torque; ẋ2 = B (f - δ).
    let f = inertia.free_torque(applied, rates);
    let b = inertia.inverse();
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
        self.derivative_driven(state, torque, &PlantInputs::still(*disturbance))
    }

    /// [`PlantParams::derivative`] with the base's motion as well (felt by
    /// [`PlantModel::RigidBody`] only).
    pub fn derivative_driven(
        &self,
        state: &PlantState<T>,
        torque: &Vector3<T>,
        inputs: &PlantInputs<T>,
    ) -> Result<Derivative<T>, Error> {
        ensure_finite(state.angles, "angles")?;
        ensure_finite(*torque, "torque")?;
        let inputs = &inputs.checked()?;
        let derivative = self.derivative_at(state, &Trig::new(&state.angles), torque, inputs)?;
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
        inputs: &impl StageInputs<T>,
    ) -> Result<Derivative<T>, Error> {
        let candidates = state.rates.map(|r| self.friction.in_stick_band(r));
        let candidates = [candidates.x, candidates.y, candidates.z];
        self.derivative_with(state, trig, torque, inputs, candidates)
    }

    /// The rigid chain's dynamics at one state.
    fn rigid_frame(
        &self,
        state: &PlantState<T>,
        trig: &Trig<T>,
        inputs: &impl StageInputs<T>,
    ) -> Result<RigidFrame<T>, Error> {
        ensure_finite(state.rates, "rates")?;
        if !trig.is_finite() {
            return Err(Error::NonFinite { name: "angles" });
        }
        // The same limit as the paper's model: the controllers' G is singular there, and the
        // attitude the loop measures is taken in the same angles.
        if trig.c_r.abs() < self.platform.gimbal_lock_margin {
            return Err(Error::GimbalLock);
        }
        let chain = Chain::new(&self.platform, trig, state.angles.z);
        let mass = chain.mass_matrix();
        let inverse = mass
            .cholesky()
            .map(|c| c.inverse())
            .filter(all_finite)
            .ok_or(Error::NonFinite {
                name: "mass matrix",
            })?;
        Ok(RigidFrame {
            mass,
            inverse,
            bias: chain.bias(&state.rates, &inputs.base()),
        })
    }

    pub(super) fn derivative_with(
        &self,
        state: &PlantState<T>,
        trig: &Trig<T>,
        torque: &Vector3<T>,
        inputs: &impl StageInputs<T>,
        candidates: [bool; 3],
    ) -> Result<Derivative<T>, Error> {
        // Torque and inputs are checked by the callers (`derivative`, `Plant::step`).
        if self.model == PlantModel::RigidBody {
            return self.derivative_rigid(state, trig, torque, inputs, candidates);
        }
        let frame = self.platform.frame_from(trig, &state.rates)?;
        Ok(self.derivative_in(&frame, state, torque, inputs.disturbance(), candidates))
    }

    /// [`PlantParams::derivative_with`] of the rigid chain, out of line: the paper's model, the
    /// default, keeps the code it had before the chain existed.
    #[inline(never)]
    fn derivative_rigid(
        &self,
        state: &PlantState<T>,
        trig: &Trig<T>,
        torque: &Vector3<T>,
        inputs: &impl StageInputs<T>,
        candidates: [bool; 3],
    ) -> Result<Derivative<T>, Error> {
        let frame = self.rigid_frame(state, trig, inputs)?;
        Ok(self.derivative_in(&frame, state, torque, inputs.disturbance(), candidates))
    }

    #[inline(always)]
    fn derivative_in(
        &self,
        inertia: &impl Dynamics<T>,
        state: &PlantState<T>,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
        candidates: [bool; 3],
    ) -> Derivative<T> {
        let input = self.platform.disturbance_input;
        let motor = with_ripple(&self.actuator, torque, &state.angles);
        let applied = inertia.applied(&motor, disturbance, input);
        let (friction, held) =
            friction_torque(&self.friction, inertia, &state.rates, &applied, candidates);
        let mut rates = inertia.acceleration(&state.rates, &applied, &friction);
        for i in 0..3 {
            if held[i] {
                rates[i] = T::zero();
            }
        }
        Derivative {
            angles: state.rates,
            rates,
            friction,
            held,
        }
    }
}
