//! Stribeck friction of eqs. (1)-(2) between the frames, and a smooth variant.
//!
//! Eq. (2) (slip, `|θ̇| ≥ α`): `F_f = kv θ̇ + (Fc + (Fm - Fc) e^(-α1 |θ̇|)) sgn θ̇`.
//! Eq. (1) (stick, `|θ̇| < α`): `F_f = clamp(F, -Fm, Fm)` where `F` is the driving torque.
//! The stick branch needs the whole coupled plant to know `F`; [`crate::plant`] evaluates it.
//! Here live the parameters, the slip law and the smooth law.

use crate::Error;
use crate::math::{Axis, Real, Vector3, ensure_non_negative, lit, sign};

/// Form of the Stribeck exponent, an open reading of eq. (2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StribeckForm {
    /// `e^(-α1 |θ̇|)`, the form of the servo examples the model comes from. Default.
    #[default]
    Product,
    /// `e^(-|θ̇| / α1)`: α1 read as a Stribeck velocity (rad/s).
    Quotient,
}

/// How the stick branch of eq. (1) is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrictionModel {
    /// Stick-slip with a stuck state (default). Inside the stick band the friction holds the
    /// axis exactly (eq. 1); at the start of every plant sub-step an axis inside the band (or whose
    /// rate changed sign over the last sub-step) whose holding torque is within `Fm` is stuck:
    /// its rate is set to exactly zero, so it stays at rest until the driving torque exceeds `Fm`.
    /// Results converge as the plant step is refined.
    #[default]
    StickSlip,
    /// Eqs. (1)-(2) evaluated literally at every stage (a Karnopp band): inside the band the
    /// friction cancels the driving torque, but the rate is never reset, so an axis that enters
    /// the band keeps creeping at whatever rate below `α` it entered with.
    Karnopp,
    /// Continuous friction: eq. (2) with `sgn θ̇` replaced by `tanh(θ̇ / smoothing)`, no stick
    /// branch. For users who want a smooth right-hand side.
    Smooth,
}

/// Parameters of the friction between the frames, per axis where Table 1 gives a number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionParams<T> {
    /// Maximum static friction `Fm`, N·m (Table 1, item 10: 0.06).
    pub max_static: Vector3<T>,
    /// Coulomb friction `Fc`, N·m. Not in the paper; default `0.75 Fm = 0.045`, the ratio of the
    /// servo examples the Stribeck model is taken from (docs/readings.md). Must be in `[0, Fm]`.
    pub coulomb: Vector3<T>,
    /// Viscous coefficient `kv`, N·m/(rad/s) (Table 1, item 11: 0.5).
    pub viscous: Vector3<T>,
    /// Stick band `α`, rad/s: eq. (1) applies for `|θ̇| < α`. Default 0.01 (docs/readings.md).
    pub stick_band: T,
    /// Stribeck constant `α1` of eq. (2) per axis (the paper gives one value for all three).
    /// Default 1 (docs/readings.md); its unit follows `form`.
    pub stribeck: Vector3<T>,
    /// Form of the Stribeck exponent.
    pub form: StribeckForm,
    /// How the stick branch is integrated.
    pub model: FrictionModel,
    /// Rate scale of the `tanh` in [`FrictionModel::Smooth`], rad/s. Default 0.01 (= `α`).
    pub smoothing: T,
}

impl<T: Real> Default for FrictionParams<T> {
    fn default() -> Self {
        let fm: T = lit(0.06);
        Self {
            max_static: Vector3::repeat(fm),
            coulomb: Vector3::repeat(fm * lit(0.75)),
            viscous: Vector3::repeat(lit(0.5)),
            stick_band: lit(0.01),
            stribeck: Vector3::repeat(lit(1.0)),
            form: StribeckForm::Product,
            model: FrictionModel::StickSlip,
            smoothing: lit(0.01),
        }
    }
}

impl<T: Real> FrictionParams<T> {
    /// No friction at all (every coefficient zero), for tests and idealised studies.
    pub fn frictionless() -> Self {
        Self {
            max_static: Vector3::zeros(),
            coulomb: Vector3::zeros(),
            viscous: Vector3::zeros(),
            ..Self::default()
        }
    }

    /// Checks ranges: `Fm ≥ 0`, `0 ≤ Fc ≤ Fm`, `kv ≥ 0`, `α > 0`, `α1 > 0`, `smoothing > 0`.
    pub fn validate(&self) -> Result<(), Error> {
        ensure_non_negative(&self.max_static, "max_static")?;
        ensure_non_negative(&self.coulomb, "coulomb")?;
        ensure_non_negative(&self.viscous, "viscous")?;
        if self
            .coulomb
            .iter()
            .zip(self.max_static.iter())
            .any(|(c, m)| c > m)
        {
            return Err(Error::invalid("coulomb", "<= max_static on every axis"));
        }
        for (value, name) in [
            (self.stick_band, "stick_band"),
            (self.stribeck.x, "stribeck"),
            (self.stribeck.y, "stribeck"),
            (self.stribeck.z, "stribeck"),
            (self.smoothing, "smoothing"),
        ] {
            if !(value.is_finite() && value > T::zero()) {
                return Err(Error::invalid(name, "finite and > 0"));
            }
        }
        Ok(())
    }

    /// Friction beyond the viscous part at rate `rate`: `Fc + (Fm - Fc) e^(...)` of eq. (2).
    fn stribeck_level(&self, axis: Axis, rate: T) -> T {
        let i = axis.index();
        let decay = match self.form {
            StribeckForm::Product => -self.stribeck[i] * rate.abs(),
            StribeckForm::Quotient => -rate.abs() / self.stribeck[i],
        };
        let (fm, fc) = (self.max_static[i], self.coulomb[i]);
        fc + (fm - fc) * decay.exp()
    }

    /// Slip friction of eq. (2) on one axis, N·m, opposing `rate` (rad/s). The axis is an
    /// [`Axis`], not an index, so it cannot be out of range.
    pub fn slip(&self, axis: Axis, rate: T) -> T {
        self.viscous[axis.index()] * rate + self.stribeck_level(axis, rate) * sign(rate)
    }

    /// The continuous variant: eq. (2) with `sgn` replaced by `tanh(rate / smoothing)`.
    pub fn smooth(&self, axis: Axis, rate: T) -> T {
        self.viscous[axis.index()] * rate
            + self.stribeck_level(axis, rate) * (rate / self.smoothing).tanh()
    }

    /// True when `rate` is inside the stick band of eq. (1).
    pub fn in_stick_band(&self, rate: T) -> bool {
        rate.abs() < self.stick_band
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slip_law_matches_hand_values() {
        let f = FrictionParams::<f64>::default();
        // At 1 rad/s: 0.5·1 + (0.045 + 0.015·e^-1) = 0.5 + 0.045 + 0.0055182 = 0.5505182
        let expected = 0.5 + 0.045 + 0.015 * (-1.0f64).exp();
        assert!((f.slip(Axis::Roll, 1.0) - expected).abs() < 1e-15);
        assert!((f.slip(Axis::Pitch, -1.0) + expected).abs() < 1e-15);
        // Just outside the band the slip law is close to Fm (continuity of eq. 1 and eq. 2).
        assert!((f.slip(Axis::Yaw, 0.01) - 0.06).abs() < 0.006);
    }

    #[test]
    fn validation_names_the_parameter() {
        let mut f = FrictionParams::<f32>::default();
        f.coulomb.x = 1.0;
        assert_eq!(
            f.validate(),
            Err(Error::invalid("coulomb", "<= max_static on every axis"))
        );
        let f = FrictionParams::<f32> {
            stick_band: 0.0,
            ..Default::default()
        };
        assert_eq!(
            f.validate(),
            Err(Error::invalid("stick_band", "finite and > 0"))
        );
    }
}
