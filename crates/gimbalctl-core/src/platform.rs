//! Coupled three-axis platform dynamics, eqs. (3)-(10) and Table 1 of Feng & Zhang (2021).
//!
//! The state is `x1 = [θR, θP, θY]` (roll, pitch, yaw platform angles, rad) and
//! `x2 = [ωR, ωP, ωY]` (their rates, rad/s). As in the paper, the frame angles that enter
//! G(θ) and H(θ, θ̇) are the platform angles themselves: `θR = x1[0]`, `θP = x1[1]`,
//! `θ̇R = x2[0]`, `θ̇P = x2[1]` (eq. 10 identifies the platform rates with ω_P).
//!
//! # Signs restored from the extracted text
//! The extraction lost minus signs but kept plus signs, so a missing operator between two
//! terms is read as a minus, and a leading sign is fixed by the identities the paper states:
//! - `g31 = -JYzz cos θR sin θP`: the only sign for which det G = JRxx·JPyy·JYzz·cos θR (eq. 9).
//! - `g13 = +JRxx sin θP` (eq. 6, printed with `+`).
//! - `g32`: the list prints `JYzz cos θR`, eq. (5) prints `ω̇Py JYzz sin θR`; see [`G32Reading`].
//! - `h13 = θ̇P (JRyy - JRzz) cos θP`: eq. (6) subtracts `θ̇P (JRzz - JRyy) cos θP ωPz`, and the
//!   list under eq. (8) prints `θ̇P (JRyy JRzz) cos θP`; both give this one reading.
//! - `h11`: eq. (6) subtracts `θ̇P (JRzz - JRyy) sin θP ωPx`, so `h11 = θ̇P (JRyy - JRzz) sin θP`;
//!   the list prints `θ̇P (JRzz JRyy) sin θP`, the difference in the other order than its own
//!   h13, so `h11 = θ̇P (JRzz - JRyy) sin θP`. Opposite signs; see [`H11Reading`].
//! - `h31 = (JYyy - JYxx)(θ̇R sin θR sin θP - θ̇P cos θR cos θP)` and
//!   `h32 = (JYyy - JYxx) θ̇R cos θR`, as the list prints them (the lost operator a minus). The
//!   ωPx and ωPy terms of eq. (5) are garbled beyond use as alternatives (`θ̇P` where the list has
//!   `θ̇R`, and `sin θR · sin θR`), so these two have no option.
//! - `h33`: the list prints `(JYyy JYxx)(θ̇P cos θR sin θP θ̇R sin θR cos θP)`. Read with only
//!   the operator lost it is `(JYyy - JYxx)(θ̇P cos θR sin θP - θ̇R sin θR cos θP)`; read with the
//!   bracket's leading minus lost as well it is
//!   `-(JYyy - JYxx)(θ̇P cos θR sin θP + θ̇R sin θR cos θP)`. Eq. (5) joins its two ωPz terms,
//!   `θ̇P sin θR (… + wPz cos θP) + θ̇P cos θR (wPz sin θP + …)`, by printed plus signs (which the
//!   extraction keeps): the same sign for both terms, as in the second reading. See
//!   [`H33Reading`].
//!
//! # The rule for the defaults: H is the gyroscopic derivative of G
//! Every entry of H that the paper prints unambiguously is a constant times the time derivative
//! of the same entry of G along the motion, row by row:
//!
//! `H = diag(kR, 0, kY) · dG/dt`, `dG/dt = ∂G/∂θR · θ̇R + ∂G/∂θP · θ̇P`,
//! `kR = (JRyy - JRzz) / JRxx`, `kY = (JYyy - JYxx) / JYzz`:
//! h13 = kR·d/dt(JRxx sin θP), h31 = kY·d/dt(-JYzz cos θR sin θP) and, with g32 = JYzz sin θR,
//! h32 = kY·d/dt(JYzz sin θR); the pitch row of G is constant and that of H zero. For each open
//! entry the default is the printed reading that keeps this structure: `h11 = kR·d/dt(JRxx cos θP)`
//! is the list's reading ([`H11Reading::List`]), not eq. (6)'s, and
//! `h33 = kY·d/dt(JYzz cos θR cos θP)` is [`H33Reading::Derivative`]. The other readings are
//! kept as options; with any of them (or with [`G32Reading::CosRoll`]) the structure fails.
//!
//! For the roll row Euler's equation (eq. 3) gives the same answer independently: the roll
//! frame turns against the platform about the pitch axis, so its rate about its own x axis is
//! `cos θP ωPx + sin θP ωPz` (the G row over JRxx) and about its z axis
//! `±(-sin θP ωPx + cos θP ωPz)`; the gyroscopic term `(JRzz - JRyy) ωRy ωRz`, with `ωRy` the
//! pitch joint rate `±θ̇P` to first order, makes `h11 : h13 = -sin θP : cos θP` whatever the
//! signs. The list has that ratio, eq. (6) has `sin θP : cos θP`, which no single product gives.

use crate::Error;
use crate::math::{
    Matrix3, Real, SMALL_ANGLE, Vector3, ensure_finite, ensure_positive, has_finite_reciprocal,
    lit, small_sin_cos,
};

/// The open reading of `g32` (docs/readings.md: printed `JYzz cos θR` in the list, `JYzz sin θR` in eq. 5).
/// It does not enter det G.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum G32Reading {
    /// `g32 = JYzz sin θR`, as eq. (5) writes the `ω̇Py` term. Default: the equation is the
    /// derivation, the list a transcription of it; `h32 = (JYyy - JYxx) θ̇R cos θR` is also the
    /// derivative of `sin θR`, which supports this reading.
    #[default]
    SinRoll,
    /// `g32 = JYzz cos θR`, as printed in the list under eq. (8).
    CosRoll,
}

/// The open reading of `h11`, the `θ̇P ωPx` term of the roll row: eq. (6) and the list under
/// eq. (8) print it with opposite signs (module docs). `h13` is the same in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum H11Reading {
    /// `h11 = θ̇P (JRzz - JRyy) sin θP`, as the list under eq. (8) prints it. Default: with it the
    /// roll row of H is `(JRyy - JRzz)/JRxx` times the time derivative of the roll row of G,
    /// `[JRxx cos θP, 0, JRxx sin θP]`, the structure every unambiguous entry of H has (module
    /// docs); h13 already is that derivative in both printings.
    #[default]
    List,
    /// `h11 = θ̇P (JRyy - JRzz) sin θP`, from eq. (6), which subtracts
    /// `θ̇P (JRzz - JRyy) sin θP ωPx` (the code's only reading before this option existed).
    Eq6,
}

/// The open reading of `h33`, the `ωPz` term of the yaw row: the list under eq. (8) prints
/// `(JYyy JYxx)(θ̇P cos θR sin θP θ̇R sin θR cos θP)` with every minus sign lost (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum H33Reading {
    /// `h33 = -(JYyy - JYxx)(θ̇P cos θR sin θP + θ̇R sin θR cos θP)`
    /// `= (JYyy - JYxx)/JYzz · d/dt (JYzz cos θR cos θP)`: the list with the bracket's leading
    /// minus lost as well as its operator. Default: it makes the yaw row of H the derivative of
    /// the yaw row of G times `(JYyy - JYxx)/JYzz`, as h31 and h32 are, and it matches the signs
    /// of eq. (5), which joins its two ωPz terms with printed plus signs.
    #[default]
    Derivative,
    /// `h33 = (JYyy - JYxx)(θ̇P cos θR sin θP - θ̇R sin θR cos θP)`: the list with only the
    /// operator inside the bracket lost (the code's only reading before this option existed).
    /// Its `θ̇P` term has the opposite sign of `d/dt g33`.
    Printed,
}

/// How the external disturbance `d_t` of eq. (10) enters the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DisturbanceInput {
    /// `ẋ2 = A x2 + B (T_M - δ) + d_t`: `d_t` is an angular acceleration (rad/s²), as the state
    /// equation (10) is printed.
    Acceleration,
    /// `ẋ2 = A x2 + B (T_M - δ + d_t)`: `d_t` is a torque (N·m) acting beside the motor. Default:
    /// read as an acceleration, the attitude-locking disturbance of section 5.3 (`J·0.5 rad/s²`,
    /// 0.008-0.02 N·m) never exceeds the static friction `Fm = 0.06 N·m`, so the platform never
    /// leaves rest and every controller scores exactly zero, while Figures 11-15 show motion.
    /// As a torque (0.5-1 N·m) it breaks the platform loose, as the figures show.
    #[default]
    Torque,
}

/// Physical parameters of the platform: the diagonal frame inertias of Table 1 and the model
/// readings that the paper leaves open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformParams<T> {
    /// Roll frame inertia `diag(JRxx, JRyy, JRzz)`, kg·m² (Table 1, items 1-3).
    pub roll_inertia: Vector3<T>,
    /// Pitch frame inertia `diag(JPxx, JPyy, JPzz)`, kg·m² (Table 1, items 4-6).
    pub pitch_inertia: Vector3<T>,
    /// Yaw frame inertia `diag(JYxx, JYyy, JYzz)`, kg·m² (Table 1, items 7-9).
    pub yaw_inertia: Vector3<T>,
    /// Reading of `g32`, see [`G32Reading`].
    pub g32: G32Reading,
    /// Reading of `h11`, see [`H11Reading`].
    pub h11: H11Reading,
    /// Reading of `h33`, see [`H33Reading`].
    pub h33: H33Reading,
    /// How `d_t` enters, see [`DisturbanceInput`].
    pub disturbance_input: DisturbanceInput,
    /// Smallest admitted `|cos θR|`; below it the dynamics return [`Error::GimbalLock`]
    /// instead of inverting a near-singular G. Default `1e-4` (θR within 0.006° of ±90°).
    pub gimbal_lock_margin: T,
}

impl<T: Real> Default for PlatformParams<T> {
    /// Table 1 of the paper. The extracted `1.579 × 10 2` is `1.579e-2` kg·m² (docs/readings.md).
    fn default() -> Self {
        Self {
            roll_inertia: Vector3::new(lit(1.579e-2), lit(5.125e-2), lit(1.980e-2)),
            pitch_inertia: Vector3::new(lit(1.794e-2), lit(1.112e-2), lit(2.482e-2)),
            yaw_inertia: Vector3::new(lit(4.763e-2), lit(5.929e-2), lit(4.297e-2)),
            g32: G32Reading::SinRoll,
            h11: H11Reading::List,
            h33: H33Reading::Derivative,
            disturbance_input: DisturbanceInput::Torque,
            gimbal_lock_margin: lit(1e-4),
        }
    }
}

/// G(θ), H(θ, θ̇) and the state-space matrices of eq. (10) at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics<T> {
    /// Inertia matrix G(θ) of eq. (8)-(9).
    pub g: Matrix3<T>,
    /// Velocity matrix H(θ, θ̇) of eq. (8)-(9).
    pub h: Matrix3<T>,
    /// `B = G⁻¹` (eq. 10).
    pub b: Matrix3<T>,
    /// `A = -G⁻¹ H` (eq. 10).
    pub a: Matrix3<T>,
}

impl<T: Real> PlatformParams<T> {
    /// Checks that every inertia is finite and positive and the gimbal-lock margin is in (0, 1),
    /// and that what [`Frame::solve`] divides by has a finite reciprocal: `JPyy`, and the
    /// determinant `JRxx·JYzz·cos θR` of the roll-yaw block down to its smallest admitted value
    /// `JRxx·JYzz·gimbal_lock_margin` (tiny `f32` inertias would make it 0, and G⁻¹·0 NaN).
    pub fn validate(&self) -> Result<(), Error> {
        ensure_positive(&self.roll_inertia, "roll_inertia")?;
        ensure_positive(&self.pitch_inertia, "pitch_inertia")?;
        ensure_positive(&self.yaw_inertia, "yaw_inertia")?;
        let m = self.gimbal_lock_margin;
        if !(m.is_finite() && m > T::zero() && m < T::one()) {
            return Err(Error::invalid("gimbal_lock_margin", "in (0, 1)"));
        }
        if !has_finite_reciprocal(self.pitch_inertia.y) {
            return Err(Error::invalid(
                "pitch_inertia",
                "JPyy with a finite reciprocal",
            ));
        }
        let det = self.roll_inertia.x * self.yaw_inertia.z;
        if !(det.is_finite() && has_finite_reciprocal(det * m)) {
            return Err(Error::invalid(
                "roll_inertia, yaw_inertia",
                "JRxx * JYzz finite and JRxx * JYzz * gimbal_lock_margin with a finite reciprocal",
            ));
        }
        Ok(())
    }

    /// The diagonal of G at θ = 0, `[JRxx, JPyy, JYzz]`: the inertia each motor sees at rest.
    pub fn axis_inertia(&self) -> Vector3<T> {
        Vector3::new(
            self.roll_inertia.x,
            self.pitch_inertia.y,
            self.yaw_inertia.z,
        )
    }

    /// Inertia matrix G(θ), eqs. (8)-(9), with the signs restored as the module docs say.
    pub fn g_matrix(&self, angles: &Vector3<T>) -> Matrix3<T> {
        self.g_from(&Trig::new(angles))
    }

    /// Velocity matrix H(θ, θ̇), eqs. (8)-(9), with the signs restored as the module docs say.
    pub fn h_matrix(&self, angles: &Vector3<T>, rates: &Vector3<T>) -> Matrix3<T> {
        self.h_from(&Trig::new(angles), rates)
    }

    fn g_from(&self, t: &Trig<T>) -> Matrix3<T> {
        let j_rxx = self.roll_inertia.x;
        let j_pyy = self.pitch_inertia.y;
        let j_yzz = self.yaw_inertia.z;
        let g32 = match self.g32 {
            G32Reading::SinRoll => j_yzz * t.s_r,
            G32Reading::CosRoll => j_yzz * t.c_r,
        };
        #[rustfmt::skip]
        let g = Matrix3::new(
            j_rxx * t.c_p,              T::zero(), j_rxx * t.s_p,
            T::zero(),                  j_pyy,     T::zero(),
            -j_yzz * t.c_r * t.s_p,     g32,       j_yzz * t.c_r * t.c_p,
        );
        g
    }

    fn h_from(&self, t: &Trig<T>, rates: &Vector3<T>) -> Matrix3<T> {
        let (rate_r, rate_p) = (rates.x, rates.y);
        let (j_r, j_y) = (&self.roll_inertia, &self.yaw_inertia);
        let roll_diff = j_r.y - j_r.z; // JRyy - JRzz
        let yaw_diff = j_y.y - j_y.x; // JYyy - JYxx
        let h11 = match self.h11 {
            H11Reading::List => rate_p * (j_r.z - j_r.y) * t.s_p,
            H11Reading::Eq6 => rate_p * roll_diff * t.s_p,
        };
        let h33 = match self.h33 {
            H33Reading::Derivative => -yaw_diff * (rate_p * t.c_r * t.s_p + rate_r * t.s_r * t.c_p),
            H33Reading::Printed => yaw_diff * (rate_p * t.c_r * t.s_p - rate_r * t.s_r * t.c_p),
        };
        #[rustfmt::skip]
        let h = Matrix3::new(
            h11,        T::zero(), rate_p * roll_diff * t.c_p,
            T::zero(),  T::zero(), T::zero(),
            yaw_diff * (rate_r * t.s_r * t.s_p - rate_p * t.c_r * t.c_p),
            yaw_diff * rate_r * t.c_r,
            h33,
        );
        h
    }

    /// G and H at one state, checked: [`Error::GimbalLock`] when `|cos θR| < gimbal_lock_margin`
    /// (det G = JRxx·JPyy·JYzz·cos θR vanishes there), [`Error::NonFinite`] for non-finite inputs.
    pub fn frame(&self, angles: &Vector3<T>, rates: &Vector3<T>) -> Result<Frame<T>, Error> {
        ensure_finite(*angles, "angles")?;
        self.frame_from(&Trig::new(angles), rates)
    }

    /// [`PlatformParams::frame`] from the sines and cosines of the angles.
    pub(crate) fn frame_from(&self, trig: &Trig<T>, rates: &Vector3<T>) -> Result<Frame<T>, Error> {
        ensure_finite(*rates, "rates")?;
        if !trig.is_finite() {
            return Err(Error::NonFinite { name: "angles" });
        }
        if trig.c_r.abs() < self.gimbal_lock_margin {
            return Err(Error::GimbalLock);
        }
        Ok(Frame {
            g: self.g_from(trig),
            h: self.h_from(trig, rates),
        })
    }

    /// G, H, `B = G⁻¹` and `A = -G⁻¹H` (eq. 10) at one state, with the checks of
    /// [`PlatformParams::frame`], so the result never holds NaN or inf.
    pub fn dynamics(&self, angles: &Vector3<T>, rates: &Vector3<T>) -> Result<Dynamics<T>, Error> {
        let frame = self.frame(angles, rates)?;
        let b = frame.inverse();
        Ok(Dynamics {
            g: frame.g,
            h: frame.h,
            b,
            a: -(b * frame.h),
        })
    }
}

/// Sines and cosines of roll and pitch, computed once per state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Trig<T> {
    pub(crate) s_r: T,
    pub(crate) c_r: T,
    pub(crate) s_p: T,
    pub(crate) c_p: T,
}

impl<T: Real> Trig<T> {
    pub(crate) fn new(angles: &Vector3<T>) -> Self {
        let (s_r, c_r) = angles.x.sin_cos_native();
        let (s_p, c_p) = angles.y.sin_cos_native();
        Self { s_r, c_r, s_p, c_p }
    }

    pub(crate) fn is_finite(&self) -> bool {
        self.s_r.is_finite() && self.c_r.is_finite() && self.s_p.is_finite() && self.c_p.is_finite()
    }

    /// The trig of `angles + delta`, where `self` is that of `angles`: by the angle-addition
    /// formulas with [`small_sin_cos`] of the increments when both are within [`SMALL_ANGLE`]
    /// (the RK4 stages of a plant step: 0.1 rad is 100 rad/s over 1 ms), which saves two
    /// `sin_cos` per stage; `sin_cos` of the sum otherwise.
    pub(crate) fn shifted(&self, angles: &Vector3<T>, delta: &Vector3<T>) -> Self {
        let limit: T = lit(SMALL_ANGLE);
        if !(delta.x.abs() <= limit && delta.y.abs() <= limit) {
            return Self::new(&(angles + delta));
        }
        let (sd_r, cd_r) = small_sin_cos(delta.x);
        let (sd_p, cd_p) = small_sin_cos(delta.y);
        Self {
            s_r: self.s_r * cd_r + self.c_r * sd_r,
            c_r: self.c_r * cd_r - self.s_r * sd_r,
            s_p: self.s_p * cd_p + self.c_p * sd_p,
            c_p: self.c_p * cd_p - self.s_p * sd_p,
        }
    }
}

/// G(θ) and H(θ, θ̇) at one state, away from gimbal lock (see [`PlatformParams::frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame<T> {
    /// Inertia matrix G(θ) of eqs. (8)-(9).
    pub g: Matrix3<T>,
    /// Velocity matrix H(θ, θ̇) of eqs. (8)-(9).
    pub h: Matrix3<T>,
}

impl<T: Real> Frame<T> {
    /// `G⁻¹ rhs` by the structure of G (pitch row decoupled, roll and yaw a 2×2 system with
    /// determinant `g11 g33 - g13 g31 = JRxx·JYzz·cos θR`): cheaper than a general inverse.
    pub fn solve(&self, rhs: &Vector3<T>) -> Vector3<T> {
        let g = &self.g;
        let pitch = rhs.y / g[(1, 1)];
        let yaw_rhs = rhs.z - g[(2, 1)] * pitch;
        let det = g[(0, 0)] * g[(2, 2)] - g[(0, 2)] * g[(2, 0)];
        let roll = (rhs.x * g[(2, 2)] - g[(0, 2)] * yaw_rhs) / det;
        let yaw = (g[(0, 0)] * yaw_rhs - g[(2, 0)] * rhs.x) / det;
        Vector3::new(roll, pitch, yaw)
    }

    /// `G⁻ᵀ rhs` (that is `Bᵀ rhs`, the transpose of `rhsᵀ B`), by the same structure.
    pub fn solve_transposed(&self, rhs: &Vector3<T>) -> Vector3<T> {
        // Gᵀ = [[g11, 0, g31], [0, g22, g32], [g13, 0, g33]]: roll and yaw first, then pitch.
        let g = &self.g;
        let det = g[(0, 0)] * g[(2, 2)] - g[(0, 2)] * g[(2, 0)];
        let roll = (rhs.x * g[(2, 2)] - g[(2, 0)] * rhs.z) / det;
        let yaw = (g[(0, 0)] * rhs.z - g[(0, 2)] * rhs.x) / det;
        let pitch = (rhs.y - g[(2, 1)] * yaw) / g[(1, 1)];
        Vector3::new(roll, pitch, yaw)
    }

    /// `B = G⁻¹`, column by column through [`Frame::solve`].
    pub fn inverse(&self) -> Matrix3<T> {
        Matrix3::from_columns(&[
            self.solve(&Vector3::x()),
            self.solve(&Vector3::y()),
            self.solve(&Vector3::z()),
        ])
    }

    /// Angular acceleration of eq. (10), `ẋ2 = G⁻¹(T_M (+ d_t) - δ - H x2)` (that is
    /// `A x2 + B (T_M - δ) + d_t` for an acceleration `d_t`), for motor torque `torque` (N·m),
    /// friction `friction` (N·m, against the motor) and disturbance `disturbance`.
    pub fn acceleration(
        &self,
        rates: &Vector3<T>,
        torque: &Vector3<T>,
        friction: &Vector3<T>,
        disturbance: &Vector3<T>,
        input: DisturbanceInput,
    ) -> Vector3<T> {
        self.net_acceleration(
            rates,
            &self.applied_torque(torque, disturbance, input),
            friction,
        )
    }

    /// [`Frame::acceleration`] from the applied torque `T_M (+ d_t)` of
    /// [`Frame::applied_torque`]: `G⁻¹(applied - δ - H x2)`.
    pub fn net_acceleration(
        &self,
        rates: &Vector3<T>,
        applied: &Vector3<T>,
        friction: &Vector3<T>,
    ) -> Vector3<T> {
        self.solve(&(applied - friction - self.h * rates))
    }

    /// The generalised torque that is not friction, `T_M (+ d_t)` in torque space: what the
    /// stick branch of eq. (1) compares with the static friction limit.
    pub fn applied_torque(
        &self,
        torque: &Vector3<T>,
        disturbance: &Vector3<T>,
        input: DisturbanceInput,
    ) -> Vector3<T> {
        match input {
            DisturbanceInput::Acceleration => torque + self.g * disturbance,
            DisturbanceInput::Torque => torque + disturbance,
        }
    }
}

#[cfg(test)]
mod tests;
