//! Attitudes in the chain's own angles: a rotation `Rz(yaw)·Rx(roll)·Ry(pitch)` is written
//! `[roll, pitch, yaw]`, the order of the platform angles of eq. (10). The base's attitude is
//! given so, and the platform's inertial attitude is measured so: on a still base at zero it is
//! the joint angles themselves.
//!
//! A body turning with those angles has the body-axes rate `ω = E(φ) φ̇`, the columns of `E`
//! the roll, pitch and yaw axes seen from the body: `Ry(p)ᵀ x`, `y` and `Ry(p)ᵀ Rx(r)ᵀ z`,
//! `E = [[cos p, 0, -sin p cos r], [0, 1, sin r], [sin p, 0, cos p cos r]]`, `det E = cos r`.
//! The paper's G is `diag(JRxx, JPyy, JYzz)·Eᵀ` with the platform angles.

use super::rigid::{BaseMotion, Chain};
use super::{PlantParams, PlantState};
use crate::Error;
use crate::math::{Matrix3, Real, Vector3, all_finite};
use crate::platform::Trig;

/// `Rz(yaw)·Rx(roll)·Ry(pitch)` for `angles = [roll, pitch, yaw]`.
pub fn rotation<T: Real>(angles: &Vector3<T>) -> Matrix3<T> {
    let (s_r, c_r) = angles.x.sin_cos_native();
    let (s_p, c_p) = angles.y.sin_cos_native();
    let (s_y, c_y) = angles.z.sin_cos_native();
    let z = T::zero();
    let rz = Matrix3::new(c_y, -s_y, z, s_y, c_y, z, z, z, T::one());
    let rx = Matrix3::new(T::one(), z, z, z, c_r, -s_r, z, s_r, c_r);
    let ry = Matrix3::new(c_p, z, s_p, z, T::one(), z, -s_p, z, c_p);
    rz * rx * ry
}

/// `[roll, pitch, yaw]` of a rotation (roll in `[-π/2, π/2]`, pitch and yaw in `(-π, π]`):
/// row 3 of `Rz Rx Ry` is `[-cos r sin p, sin r, cos r cos p]`, column 2
/// `[-sin y cos r, cos y cos r, sin r]`.
pub fn angles_of<T: Real>(r: &Matrix3<T>) -> Vector3<T> {
    let roll = r[(2, 1)].clamp(-T::one(), T::one()).asin();
    let pitch = (-r[(2, 0)]).atan2(r[(2, 2)]);
    let yaw = (-r[(0, 1)]).atan2(r[(1, 1)]);
    Vector3::new(roll, pitch, yaw)
}

/// `E(φ)` of the module docs: body rate per angle rate.
pub fn rate_matrix<T: Real>(angles: &Vector3<T>) -> Matrix3<T> {
    let (s_r, c_r) = angles.x.sin_cos_native();
    let (s_p, c_p) = angles.y.sin_cos_native();
    let z = T::zero();
    Matrix3::new(c_p, z, -s_p * c_r, z, T::one(), s_r, s_p, z, c_p * c_r)
}

/// The base's rate and its derivative in base axes from its angles and their first two
/// derivatives: `ω = E φ̇`, `ω̇ = E φ̈ + (∂E/∂r ṙ + ∂E/∂p ṗ) φ̇`.
pub fn base_motion<T: Real>(
    angles: &Vector3<T>,
    rates: &Vector3<T>,
    accelerations: &Vector3<T>,
) -> BaseMotion<T> {
    let e = rate_matrix(angles);
    let (s_r, c_r) = angles.x.sin_cos_native();
    let (s_p, c_p) = angles.y.sin_cos_native();
    let (dr, dp) = (rates.x, rates.y);
    let z = T::zero();
    // dE/dt: the roll column moves with p, the yaw column with r and p.
    #[rustfmt::skip]
    let e_dot = Matrix3::new(
        -s_p * dp, z, s_p * s_r * dr - c_p * c_r * dp,
        z,         z, c_r * dr,
        c_p * dp,  z, -c_p * s_r * dr - s_p * c_r * dp,
    );
    BaseMotion {
        rate: e * rates,
        acceleration: e * accelerations + e_dot * rates,
    }
}

impl<T: Real> PlantParams<T> {
    /// The platform's inertial attitude and its angle rates, on a base at `base_angles` turning
    /// at `base_rate` (base axes): `R = R(base)·R(joints)`, and `φ̇ = E(φ)⁻¹ ω_platform` with the
    /// gyro's rate of the rigid chain. Pitch and yaw are taken on the turn (the multiple of 2π)
    /// nearest the base's angle plus the joint's, so that they do not jump by 2π as they pass
    /// ±π. [`Error::GimbalLock`] where `E` is singular (`|cos roll|` below the platform's
    /// `gimbal_lock_margin`).
    pub fn attitude(
        &self,
        state: &PlantState<T>,
        base_angles: &Vector3<T>,
        base_rate: &Vector3<T>,
    ) -> Result<PlantState<T>, Error> {
        let mut angles = angles_of(&(rotation(base_angles) * rotation(&state.angles)));
        let nominal = base_angles + state.angles;
        for i in [1, 2] {
            let turns = ((nominal[i] - angles[i]) / T::two_pi()).round();
            angles[i] += turns * T::two_pi();
        }
        if angles.x.cos().abs() < self.platform.gimbal_lock_margin {
            return Err(Error::GimbalLock);
        }
        let trig = Trig::new(&state.angles);
        let chain = Chain::new(&self.platform, &trig, state.angles.z);
        let rate = chain.platform_rate(&state.rates, base_rate);
        let rates = rate_matrix(&angles)
            .lu()
            .solve(&rate)
            .filter(all_finite)
            .ok_or(Error::GimbalLock)?;
        Ok(PlantState { angles, rates })
    }

    /// The rigid chain's kinetic energy `½ Σ ωᵀ I ω` at `state` on a base turning at
    /// `base_rate`, J (for the paper's model too, which has no energy of its own).
    pub fn kinetic_energy(&self, state: &PlantState<T>, base_rate: &Vector3<T>) -> T {
        let trig = Trig::new(&state.angles);
        Chain::new(&self.platform, &trig, state.angles.z).kinetic_energy(&state.rates, base_rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_and_rotations_are_inverse() {
        let angles = Vector3::new(0.4, -1.1, 2.5);
        let back = angles_of(&rotation(&angles));
        assert!((back - angles).amax() < 1e-15, "{back}");
        let r = rotation(&angles);
        assert!((r * r.transpose() - Matrix3::identity()).amax() < 1e-15);
    }

    #[test]
    fn rate_matrix_gives_the_body_rate_of_moving_angles() {
        // ω× = Rᵀ Ṙ, Ṙ by central differences of R along φ(t) = φ + φ̇ t.
        let (angles, rates) = (Vector3::new(0.3, 0.7, -0.5), Vector3::new(1.0, -0.4, 2.0));
        let h = 1e-6;
        let r_dot = (rotation(&(angles + rates * h)) - rotation(&(angles - rates * h))) / (2.0 * h);
        let skew = rotation(&angles).transpose() * r_dot;
        let omega = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
        assert!((rate_matrix(&angles) * rates - omega).amax() < 1e-9);
        assert!((rate_matrix(&angles).determinant() - 0.3_f64.cos()).abs() < 1e-15);
    }

    #[test]
    fn base_acceleration_is_the_derivative_of_its_rate() {
        let phi = |t: f64| Vector3::new(0.1 * (3.0 * t).sin(), 0.2 * t.cos(), 0.3 * t);
        let dphi = |t: f64| Vector3::new(0.3 * (3.0 * t).cos(), -0.2 * t.sin(), 0.3);
        let ddphi = |t: f64| Vector3::new(-0.9 * (3.0 * t).sin(), -0.2 * t.cos(), 0.0);
        let motion = |t: f64| base_motion(&phi(t), &dphi(t), &ddphi(t));
        let (t, h) = (0.8, 1e-6);
        let derivative = (motion(t + h).rate - motion(t - h).rate) / (2.0 * h);
        assert!((motion(t).acceleration - derivative).amax() < 1e-9);
    }

    #[test]
    fn the_attitude_turns_on_past_half_a_turn() {
        // Yaw 3.0 rad on the joint and 0.3 on the base: 3.3 rad, not 3.3 - 2π.
        let params = PlantParams::<f64>::default();
        let state = PlantState {
            angles: Vector3::new(0.0, 0.0, 3.0),
            rates: Vector3::zeros(),
        };
        let base = Vector3::new(0.02, -0.01, 0.3);
        let attitude = params.attitude(&state, &base, &Vector3::zeros()).unwrap();
        assert!(
            (attitude.angles.z - 3.3).abs() < 1e-3,
            "{}",
            attitude.angles
        );
        let back = rotation(&attitude.angles);
        assert!((back - rotation(&base) * rotation(&state.angles)).amax() < 1e-14);
    }

    #[test]
    fn on_a_still_base_the_attitude_is_the_joint_state() {
        let params = PlantParams::<f64>::default();
        let state = PlantState {
            angles: Vector3::new(0.2, -0.3, 0.4),
            rates: Vector3::new(0.5, 1.5, -0.7),
        };
        let attitude = params
            .attitude(&state, &Vector3::zeros(), &Vector3::zeros())
            .unwrap();
        assert!((attitude.angles - state.angles).amax() < 1e-15);
        assert!((attitude.rates - state.rates).amax() < 1e-14);
    }
}
