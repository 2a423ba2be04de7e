//! The three frames as a chain of rigid bodies on a moving base (`PlantModel::RigidBody`),
//! derived here because the paper's eqs. (3)-(10) leave out the inertia each motor carries
//! (docs/model.md has the derivation and the term-by-term comparison).
//!
//! The chain is yaw outer, roll middle, pitch inner: the yaw frame turns about the base's z axis
//! by θY, the roll frame about the yaw frame's x axis by θR, the pitch frame (the platform) about
//! the roll frame's y axis by θP. Each frame has its Table 1 inertia, diagonal in its own axes,
//! about the common point where the joint axes meet (a balanced gimbal: no mass offset, so
//! neither gravity nor the base's translation exerts a torque). The base turns at `ω_B` (base
//! axes) with derivative `ω̇_B`.
//!
//! Angular velocity and acceleration, each in its own frame's axes (`C` the frame's rotation
//! from its parent, `a` its joint axis, `q` its joint angle):
//! `ω = Cᵀ ω_parent + a q̇`, `α = Cᵀ α_parent + ω × a q̇ + a q̈` (because `d/dt Cᵀ = -[a q̇]× Cᵀ`).
//! Euler's equations from the platform inwards, each frame carrying the torque its child's
//! joint passes on: `n = I α + ω × I ω + C_child n_child`, and the joint torque is the part of
//! `n` about the joint axis, `τ = aᵀ n` (the rest the bearings take). That is the inverse
//! dynamics `τ = M(q) q̈ + c(q, q̇, ω_B, ω̇_B)`: the mass matrix column by column with unit
//! accelerations at rest on a still base, and the bias with zero acceleration.

use crate::Error;
use crate::math::{Matrix3, Real, Vector3, ensure_finite};
use crate::platform::{PlatformParams, Trig};

/// The base's (the vehicle's) angular motion, in base axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseMotion<T> {
    /// Angular rate `ω_B`, rad/s.
    pub rate: Vector3<T>,
    /// Its time derivative `ω̇_B`, rad/s².
    pub acceleration: Vector3<T>,
}

impl<T: Real> BaseMotion<T> {
    /// A base at rest.
    pub fn still() -> Self {
        Self {
            rate: Vector3::zeros(),
            acceleration: Vector3::zeros(),
        }
    }
}

/// What drives the plant besides the motor: the disturbance and the base's motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantInputs<T> {
    /// `d_t` (read as the platform's `disturbance_input` says).
    pub disturbance: Vector3<T>,
    /// The base's motion (only [`crate::PlantModel::RigidBody`] feels it).
    pub base: BaseMotion<T>,
}

impl<T: Real> PlantInputs<T> {
    /// `disturbance` on a still base.
    pub fn still(disturbance: Vector3<T>) -> Self {
        Self {
            disturbance,
            base: BaseMotion::still(),
        }
    }

    fn is_finite(&self) -> bool {
        [self.disturbance, self.base.rate, self.base.acceleration]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// What the plant's integrator stages read besides the state: a disturbance alone (a still
/// base: the integrator is then compiled as it was before base motion existed) or
/// [`PlantInputs`].
pub(crate) trait StageInputs<T: Real>: Copy {
    /// `d_t`.
    fn disturbance(&self) -> &Vector3<T>;
    /// The base's motion.
    fn base(&self) -> BaseMotion<T>;
    /// `self` when every value is finite; an error naming the disturbance or the base motion.
    fn checked(self) -> Result<Self, Error>;
}

impl<T: Real> StageInputs<T> for Vector3<T> {
    fn disturbance(&self) -> &Vector3<T> {
        self
    }

    fn base(&self) -> BaseMotion<T> {
        BaseMotion::still()
    }

    fn checked(self) -> Result<Self, Error> {
        ensure_finite(self, "disturbance")
    }
}

impl<T: Real> StageInputs<T> for PlantInputs<T> {
    fn disturbance(&self) -> &Vector3<T> {
        &self.disturbance
    }

    fn base(&self) -> BaseMotion<T> {
        self.base
    }

    fn checked(self) -> Result<Self, Error> {
        ensure_finite(self.disturbance, "disturbance")?;
        if self.is_finite() {
            Ok(self)
        } else {
            Err(Error::NonFinite {
                name: "base motion",
            })
        }
    }
}

/// `Rxᵀ v`, `Rx v`, `Ryᵀ v`, `Ry v` and `Rzᵀ v` for a rotation with cosine `c` and sine `s`.
fn rx_t<T: Real>(c: T, s: T, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(v.x, c * v.y + s * v.z, c * v.z - s * v.y)
}
fn rx<T: Real>(c: T, s: T, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z)
}
fn ry_t<T: Real>(c: T, s: T, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z)
}
fn ry<T: Real>(c: T, s: T, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(c * v.x + s * v.z, v.y, c * v.z - s * v.x)
}
fn rz_t<T: Real>(c: T, s: T, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(c * v.x + s * v.y, c * v.y - s * v.x, v.z)
}

/// The angular velocities of the yaw, roll and pitch frames, each in its own axes.
#[derive(Debug, Clone, Copy)]
struct Velocities<T> {
    yaw: Vector3<T>,
    roll: Vector3<T>,
    pitch: Vector3<T>,
}

/// The chain at one pose: the sines and cosines of the three joint angles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain<'a, T> {
    platform: &'a PlatformParams<T>,
    trig: &'a Trig<T>,
    /// `(cos θY, sin θY)`; only the base's rate is turned by it.
    yaw: (T, T),
}

impl<'a, T: Real> Chain<'a, T> {
    /// The chain at the pose of `trig` with yaw angle `yaw` (rad).
    pub(crate) fn new(platform: &'a PlatformParams<T>, trig: &'a Trig<T>, yaw: T) -> Self {
        let (s, c) = yaw.sin_cos_native();
        Self {
            platform,
            trig,
            yaw: (c, s),
        }
    }

    fn velocities(&self, rates: &Vector3<T>, base_rate: &Vector3<T>) -> Velocities<T> {
        let t = self.trig;
        let (c_y, s_y) = self.yaw;
        let yaw = rz_t(c_y, s_y, base_rate) + Vector3::z() * rates.z;
        let roll = rx_t(t.c_r, t.s_r, &yaw) + Vector3::x() * rates.x;
        let pitch = ry_t(t.c_p, t.s_p, &roll) + Vector3::y() * rates.y;
        Velocities { yaw, roll, pitch }
    }

    /// The platform's (pitch frame's) inertial angular velocity, in its own axes: what a gyro
    /// on it measures.
    pub(crate) fn platform_rate(&self, rates: &Vector3<T>, base_rate: &Vector3<T>) -> Vector3<T> {
        self.velocities(rates, base_rate).pitch
    }

    /// Joint torques `[τR, τP, τY]` that give the joint accelerations `accelerations` at the
    /// joint rates `rates` on `base` (module docs).
    pub(crate) fn inverse_dynamics(
        &self,
        rates: &Vector3<T>,
        accelerations: &Vector3<T>,
        base: &BaseMotion<T>,
    ) -> Vector3<T> {
        let t = self.trig;
        let (c_y, s_y) = self.yaw;
        let p = self.platform;
        let w = self.velocities(rates, &base.rate);
        let yaw_joint = Vector3::z() * rates.z;
        let roll_joint = Vector3::x() * rates.x;
        let pitch_joint = Vector3::y() * rates.y;
        let a_yaw = rz_t(c_y, s_y, &base.acceleration)
            + w.yaw.cross(&yaw_joint)
            + Vector3::z() * accelerations.z;
        let a_roll =
            rx_t(t.c_r, t.s_r, &a_yaw) + w.roll.cross(&roll_joint) + Vector3::x() * accelerations.x;
        let a_pitch = ry_t(t.c_p, t.s_p, &a_roll)
            + w.pitch.cross(&pitch_joint)
            + Vector3::y() * accelerations.y;
        let euler = |inertia: &Vector3<T>, alpha: &Vector3<T>, omega: &Vector3<T>| {
            inertia.component_mul(alpha) + omega.cross(&inertia.component_mul(omega))
        };
        let n_pitch = euler(&p.pitch_inertia, &a_pitch, &w.pitch);
        let n_roll = euler(&p.roll_inertia, &a_roll, &w.roll) + ry(t.c_p, t.s_p, &n_pitch);
        let n_yaw = euler(&p.yaw_inertia, &a_yaw, &w.yaw) + rx(t.c_r, t.s_r, &n_roll);
        Vector3::new(n_roll.x, n_pitch.y, n_yaw.z)
    }

    /// The mass matrix `M(q)`, symmetric and positive definite: column `k` is the torque of a
    /// unit acceleration of joint `k` at rest on a still base.
    pub(crate) fn mass_matrix(&self) -> Matrix3<T> {
        let rest = Vector3::zeros();
        let still = BaseMotion::still();
        Matrix3::from_columns(&[
            self.inverse_dynamics(&rest, &Vector3::x(), &still),
            self.inverse_dynamics(&rest, &Vector3::y(), &still),
            self.inverse_dynamics(&rest, &Vector3::z(), &still),
        ])
    }

    /// The bias torque `c(q, q̇, ω_B, ω̇_B)`: gyroscopic, centrifugal and base-driven terms.
    pub(crate) fn bias(&self, rates: &Vector3<T>, base: &BaseMotion<T>) -> Vector3<T> {
        self.inverse_dynamics(rates, &Vector3::zeros(), base)
    }

    /// Kinetic energy `½ Σ ωᵀ I ω` of the three frames, J.
    pub(crate) fn kinetic_energy(&self, rates: &Vector3<T>, base_rate: &Vector3<T>) -> T {
        let p = self.platform;
        let w = self.velocities(rates, base_rate);
        let half: T = nalgebra::convert(0.5);
        half * (w.yaw.dot(&p.yaw_inertia.component_mul(&w.yaw))
            + w.roll.dot(&p.roll_inertia.component_mul(&w.roll))
            + w.pitch.dot(&p.pitch_inertia.component_mul(&w.pitch)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain_at<R>(angles: Vector3<f64>, f: impl FnOnce(&Chain<'_, f64>) -> R) -> R {
        let platform = PlatformParams::<f64>::default();
        let trig = Trig::new(&angles);
        f(&Chain::new(&platform, &trig, angles.z))
    }

    #[test]
    fn mass_matrix_at_zero_is_each_motor_carrying_its_outer_frames() {
        // diag(JRxx + JPxx, JPyy, JYzz + JRzz + JPzz): the roll motor turns roll and pitch
        // frames, the yaw motor all three.
        let p = PlatformParams::<f64>::default();
        let m = chain_at(Vector3::zeros(), |c| c.mass_matrix());
        let expected = Matrix3::from_diagonal(&Vector3::new(
            p.roll_inertia.x + p.pitch_inertia.x,
            p.pitch_inertia.y,
            p.yaw_inertia.z + p.roll_inertia.z + p.pitch_inertia.z,
        ));
        assert!((m - expected).amax() < 1e-17, "{m}");
        assert!((m[(0, 0)] - 0.03373).abs() < 1e-5 && (m[(2, 2)] - 0.08759).abs() < 1e-5);
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite_and_the_energys_hessian() {
        // ½ q̇ᵀ M q̇ is the kinetic energy on a still base, at any pose and rates.
        let angles = Vector3::new(0.7, -0.4, 2.1);
        let rates = Vector3::new(0.3, -1.2, 0.8);
        chain_at(angles, |c| {
            let m = c.mass_matrix();
            assert!((m - m.transpose()).amax() < 1e-17);
            assert!(m.cholesky().is_some());
            let energy = c.kinetic_energy(&rates, &Vector3::zeros());
            assert!((0.5 * rates.dot(&(m * rates)) - energy).abs() < 1e-16);
        });
    }

    #[test]
    fn a_platform_turning_with_the_base_needs_no_torque_beyond_its_own_gyroscopics() {
        // Joints locked (q̇ = q̈ = 0) on a base turning at a constant rate about z: the whole
        // gimbal is one rigid body; with the platform inertia at the zero pose the total torque
        // is ω × Iω = 0 for a rate about a principal axis.
        let base = BaseMotion {
            rate: Vector3::new(0.0, 0.0, 2.0),
            acceleration: Vector3::zeros(),
        };
        let torque = chain_at(Vector3::zeros(), |c| {
            c.inverse_dynamics(&Vector3::zeros(), &Vector3::zeros(), &base)
        });
        assert!(torque.amax() < 1e-16, "{torque}");
        // A base accelerating about z needs the yaw motor to turn everything with it.
        let spin_up = BaseMotion {
            rate: Vector3::zeros(),
            acceleration: Vector3::new(0.0, 0.0, 1.0),
        };
        let (torque, m) = chain_at(Vector3::zeros(), |c| {
            let t = c.inverse_dynamics(&Vector3::zeros(), &Vector3::zeros(), &spin_up);
            (t, c.mass_matrix())
        });
        assert!((torque.z - m[(2, 2)]).abs() < 1e-17 && torque.x.abs() < 1e-17);
    }
}
