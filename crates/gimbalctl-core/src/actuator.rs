//! The motor driver between a controller's torque command and the torque on the joint: a
//! slew-rate limit, a first-order current-loop lag, and a torque ripple (cogging) that depends
//! on the joint angle. None of it is in the paper, whose motor torque is the command itself;
//! every part is off by default ([`ActuatorParams::default`]), and then the plant applies the
//! command unchanged, bit for bit.
//!
//! Per control sample of length `h`, with the command `u` held over it (what the controller
//! output, already within its torque limit):
//! 1. slew limit: `c_k = c_{k-1} + clamp(u - c_{k-1}, ±R·h)` (`R` the slew rate, N·m/s);
//! 2. current-loop lag `τ̇ = (c_k - τ)/T`, solved exactly over the sample:
//!    `τ(t_k + s) = c_k + (τ_k - c_k) e^{-s/T}`. The plant holds one torque over the sample, and
//!    holds the lag's mean over it, `c_k + (τ_k - c_k) (1 - e^{-h/T}) T/h`, so that the impulse
//!    the joint receives over every sample is the lag's exact one;
//! 3. ripple `A sin(n θ + φ)` on each joint (`n` periods per revolution of the joint angle θ),
//!    added to the held torque at every integrator stage, so it follows the angle within the
//!    sample.
//!
//! The lag's output is a weighted mean of commands within the torque limit, so it stays within
//! it; the ripple is the motor's own and is added beyond it.

use crate::Error;
use crate::math::{Real, Vector3, ensure_non_negative};

/// A torque ripple `amplitude · sin(periods · θ + phase)` per joint (cogging of the motor, or
/// the ripple of its commutation), added to the motor torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ripple<T> {
    /// Amplitude per joint, N·m (≥ 0; zero everywhere turns the ripple off). Default 0.
    pub amplitude: Vector3<T>,
    /// Periods per revolution of the joint angle (a motor's cogging has the least common
    /// multiple of its slot and pole counts). Default 0.
    pub periods: Vector3<T>,
    /// Phase per joint, rad. Default 0.
    pub phase: Vector3<T>,
}

impl<T: Real> Default for Ripple<T> {
    fn default() -> Self {
        Self {
            amplitude: Vector3::zeros(),
            periods: Vector3::zeros(),
            phase: Vector3::zeros(),
        }
    }
}

impl<T: Real> Ripple<T> {
    /// True when some joint has a ripple.
    pub fn is_on(&self) -> bool {
        self.amplitude.iter().any(|a| *a != T::zero())
    }

    /// The ripple torque at the joint angles `angles`, N·m (joints without one give exactly 0).
    pub fn torque(&self, angles: &Vector3<T>) -> Vector3<T> {
        Vector3::from_fn(|i, _| {
            let amplitude = self.amplitude[i];
            if amplitude == T::zero() {
                T::zero()
            } else {
                amplitude
                    * (self.periods[i] * angles[i] + self.phase[i])
                        .sin_cos_native()
                        .0
            }
        })
    }
}

/// The motor driver: every part off by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorParams<T> {
    /// Time constant of the first-order current-loop lag per joint, s (≥ 0; 0: no lag).
    /// Default 0.
    pub time_constant: Vector3<T>,
    /// Largest rate of change of the torque command per joint, N·m/s (≥ 0; 0: no limit).
    /// Default 0.
    pub slew_rate: Vector3<T>,
    /// Torque ripple as a function of the joint angle. Default none.
    pub ripple: Ripple<T>,
}

impl<T: Real> Default for ActuatorParams<T> {
    fn default() -> Self {
        Self {
            time_constant: Vector3::zeros(),
            slew_rate: Vector3::zeros(),
            ripple: Ripple::default(),
        }
    }
}

impl<T: Real> ActuatorParams<T> {
    /// Checks that every time constant, slew rate and ripple amplitude is finite and `≥ 0`, and
    /// the ripple's periods and phases finite.
    pub fn validate(&self) -> Result<(), Error> {
        ensure_non_negative(&self.time_constant, "actuator.time_constant")?;
        ensure_non_negative(&self.slew_rate, "actuator.slew_rate")?;
        ensure_non_negative(&self.ripple.amplitude, "actuator.ripple.amplitude")?;
        for (values, name) in [
            (&self.ripple.periods, "actuator.ripple.periods"),
            (&self.ripple.phase, "actuator.ripple.phase"),
        ] {
            if !values.iter().all(|v| v.is_finite()) {
                return Err(Error::invalid(name, "finite"));
            }
        }
        Ok(())
    }

    /// True when the command reaches the joint through a slew limit or a lag.
    pub fn shapes_command(&self) -> bool {
        self.time_constant
            .iter()
            .chain(self.slew_rate.iter())
            .any(|v| *v != T::zero())
    }
}

/// What the driver carries from one sample to the next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorState<T> {
    /// The slew-limited command of the last sample, `c_{k-1}`, N·m.
    pub command: Vector3<T>,
    /// The lag's torque at the start of the next sample, `τ_k`, N·m.
    pub torque: Vector3<T>,
}

impl<T: Real> Default for ActuatorState<T> {
    /// At rest: no command, no torque.
    fn default() -> Self {
        Self {
            command: Vector3::zeros(),
            torque: Vector3::zeros(),
        }
    }
}

impl<T: Real> ActuatorParams<T> {
    /// One sample of `h` (s) under the command `command`: the torque to hold over it and the
    /// state after it (module docs). `h` is a checked, positive step.
    pub fn advance(
        &self,
        state: &ActuatorState<T>,
        command: &Vector3<T>,
        h: T,
    ) -> (Vector3<T>, ActuatorState<T>) {
        let mut held = Vector3::zeros();
        let mut next = *state;
        for i in 0..3 {
            let rate = self.slew_rate[i];
            let slewed = if rate == T::zero() {
                command[i]
            } else {
                let most = rate * h;
                state.command[i] + (command[i] - state.command[i]).clamp(-most, most)
            };
            let tau = self.time_constant[i];
            let (mean, end) = if tau == T::zero() {
                (slewed, slewed)
            } else {
                // 1 - e^{-h/T} by exp_m1, exact where h/T is small.
                let ratio = h / tau;
                let decayed = -(-ratio).exp_m1();
                let gap = state.torque[i] - slewed;
                (
                    slewed + gap * decayed / ratio,
                    slewed + gap * (T::one() - decayed),
                )
            };
            held[i] = mean;
            next.command[i] = slewed;
            next.torque[i] = end;
        }
        (held, next)
    }
}

/// The ripple of `params` at `angles` added to `torque`, or `torque` itself when there is none.
#[inline(always)]
pub(crate) fn with_ripple<T: Real>(
    params: &ActuatorParams<T>,
    torque: &Vector3<T>,
    angles: &Vector3<T>,
) -> Vector3<T> {
    if params.ripple.is_on() {
        rippled(&params.ripple, torque, angles)
    } else {
        *torque
    }
}

/// `torque` plus the ripple, out of line: the plant's derivative stays small without one.
#[cold]
#[inline(never)]
fn rippled<T: Real>(ripple: &Ripple<T>, torque: &Vector3<T>, angles: &Vector3<T>) -> Vector3<T> {
    torque + ripple.torque(angles)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::lit;

    fn lagged(tau: f64) -> ActuatorParams<f64> {
        ActuatorParams {
            time_constant: Vector3::repeat(tau),
            ..Default::default()
        }
    }

    #[test]
    fn lag_follows_the_closed_form_step_response() {
        // A unit command from rest: τ(t) = 1 - e^{-t/T}, and the mean over [t, t + h] is
        // 1 - T/h (e^{-t/T} - e^{-(t+h)/T}).
        let (tau, h) = (4e-3, 1e-3);
        let params = lagged(tau);
        let mut state = ActuatorState::default();
        for k in 0..20 {
            let t = h * f64::from(k);
            let (mean, next) = params.advance(&state, &Vector3::repeat(1.0), h);
            let expected_mean = 1.0 - tau / h * ((-t / tau).exp() - (-(t + h) / tau).exp());
            let expected_end = 1.0 - (-(t + h) / tau).exp();
            assert!((mean.x - expected_mean).abs() < 1e-14, "{k}: {mean:?}");
            assert!(
                (next.torque.z - expected_end).abs() < 1e-14,
                "{k}: {next:?}"
            );
            state = next;
        }
        assert!(state.torque.x > 0.99, "the lag settles: {state:?}");
    }

    #[test]
    fn slew_limit_ramps_at_the_rate() {
        let params = ActuatorParams {
            slew_rate: Vector3::new(100.0, 1e9, 100.0),
            ..Default::default()
        };
        let mut state = ActuatorState::default();
        for k in 1..=5 {
            let (held, next) = params.advance(&state, &Vector3::repeat(1.0), 1e-3);
            // 0.1 N·m per millisecond at 100 N·m/s; the fast axis reaches the command at once.
            assert!((held.x - 0.1 * f64::from(k)).abs() < 1e-15, "{held:?}");
            assert_eq!(held.y, 1.0);
            state = next;
        }
        let (held, _) = params.advance(&state, &Vector3::repeat(-1.0), 1e-3);
        assert!(
            (held.z - 0.4).abs() < 1e-15,
            "down at the same rate: {held:?}"
        );
    }

    #[test]
    fn everything_off_passes_the_command_through_bit_for_bit() {
        let params = ActuatorParams::<f64>::default();
        assert!(!params.shapes_command() && !params.ripple.is_on());
        let command = Vector3::new(0.1234567, -3.0, 1e-300);
        let (held, next) = params.advance(&ActuatorState::default(), &command, 1e-3);
        assert_eq!(held, command);
        assert_eq!(next.torque, command);
        assert_eq!(
            with_ripple(&params, &command, &Vector3::repeat(1.0)),
            command
        );
    }

    #[test]
    fn ripple_is_the_sine_of_the_joint_angle() {
        let params = ActuatorParams {
            ripple: Ripple {
                amplitude: Vector3::new(0.01, 0.0, 0.02),
                periods: Vector3::new(12.0, 5.0, 36.0),
                phase: Vector3::new(0.0, 0.0, 0.5),
            },
            ..Default::default()
        };
        let angles = Vector3::new(0.3, 0.7, -0.2);
        let ripple = with_ripple(&params, &Vector3::zeros(), &angles);
        assert!((ripple.x - 0.01 * (12.0_f64 * 0.3).sin()).abs() < 1e-17);
        assert_eq!(ripple.y, 0.0);
        assert!((ripple.z - 0.02 * (36.0_f64 * -0.2 + 0.5).sin()).abs() < 1e-17);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let mut params = lagged(-1.0);
        assert_eq!(
            params.validate(),
            Err(Error::invalid("actuator.time_constant", "finite and >= 0"))
        );
        params = lagged(0.0);
        params.ripple.phase.y = f64::NAN;
        assert_eq!(
            params.validate(),
            Err(Error::invalid("actuator.ripple.phase", "finite"))
        );
    }

    #[test]
    fn f32_lag_matches_f64() {
        let p32 = ActuatorParams::<f32> {
            time_constant: Vector3::repeat(2e-3),
            slew_rate: Vector3::repeat(50.0),
            ..Default::default()
        };
        let p64 = ActuatorParams::<f64> {
            time_constant: Vector3::repeat(2e-3),
            slew_rate: Vector3::repeat(50.0),
            ..Default::default()
        };
        let (mut s32, mut s64) = (ActuatorState::default(), ActuatorState::default());
        for _ in 0..10 {
            let (h32, n32) = p32.advance(&s32, &Vector3::repeat(0.5), lit(1e-3));
            let (h64, n64) = p64.advance(&s64, &Vector3::repeat(0.5), 1e-3);
            assert!((f64::from(h32.x) - h64.x).abs() < 1e-6);
            (s32, s64) = (n32, n64);
        }
    }
}
