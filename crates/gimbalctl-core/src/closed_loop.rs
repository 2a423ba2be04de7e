//! Closed-loop stepping: reference, measurement noise, controller and plant, one sample at a time.

use crate::Error;
use crate::controller::{ControlOutput, Controller, Measurement, Reference};
use crate::math::{Real, Vector3, ensure_control_step, lit, magnitude_limit};
use crate::plant::attitude::base_motion;
use crate::plant::{Plant, PlantInputs, PlantModel, PlantState};
use crate::sensor::{SensorParams, Sensors};
use crate::signal::{
    AxisSignal, NoiseParams, NoiseSource, PreparedSignal, Recorded, Series, Signal3, SineTerm,
    Waveform,
};

/// Where the controller's reference derivatives come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReferenceDerivatives {
    /// The controller derives them itself (its tracking differentiator), as in Figure 2. Default.
    #[default]
    Controller,
    /// The reference signal's exact analytic derivatives are passed to the controller.
    Exact,
}

/// The experiment around the plant and the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopParams<T> {
    /// Desired angles `xd(t)`, rad.
    pub reference: Signal3<T>,
    /// External disturbance `d_t(t)` (read as the plant's `disturbance_input` says).
    pub disturbance: Signal3<T>,
    /// The base's (the vehicle's) attitude `[roll, pitch, yaw]` (rad, the chain's angles,
    /// [`crate::plant::attitude`]), whose derivatives give its rate and acceleration; only a
    /// [`PlantModel::RigidBody`] plant has a base. Zero by default.
    pub base_motion: Signal3<T>,
    /// Measurement noise, added to what the sensors read.
    pub noise: NoiseParams<T>,
    /// The angle and rate sensors between the plant and the controller. Default: perfect, the
    /// measurement is the true state plus `noise`.
    pub sensors: SensorParams<T>,
    /// Control sample time, s (section 5: 1 kHz, 1e-3 s).
    pub sample_time: T,
    /// Source of `ẋd`, `ẍd`.
    pub reference_derivatives: ReferenceDerivatives,
}

impl<T: Real> LoopParams<T> {
    /// Section 5.2, sine tracking: `xd = sin(πt)` on each axis, `d_t = sin(πt) + 0.1 sin(20πt)`,
    /// 1 kHz, no noise, the controller deriving `ẋd`, `ẍd`.
    pub fn sine_tracking() -> Self {
        let sine = Waveform::sine(T::one(), lit(0.5));
        let disturbance = sine.with_term(1, SineTerm::new(lit(0.1), lit(10.0)));
        Self::section_5(
            Signal3::uniform(AxisSignal::always(sine)),
            Signal3::uniform(AxisSignal::always(disturbance)),
        )
    }

    /// Section 5.3, attitude locking: `xd = 0`; `d_t = 0.5 sin(πt)` on every axis, except on
    /// `3 ≤ t ≤ 3.2` s where `d_tx = d_ty = sin(5πt)` (`d_tz` stays `0.5 sin(πt)`); 1 kHz.
    pub fn attitude_locking() -> Self {
        let base = Waveform::sine(lit(0.5), lit(0.5));
        let burst = Waveform::sine(T::one(), lit(2.5));
        let windowed = AxisSignal::windowed(base, burst, lit(3.0), lit(3.2));
        Self::section_5(
            Signal3::zero(),
            Signal3 {
                axes: [windowed, windowed, AxisSignal::always(base)],
            },
        )
    }

    /// The loop of section 5 around `reference` and `disturbance`.
    fn section_5(reference: Signal3<T>, disturbance: Signal3<T>) -> Self {
        Self {
            reference,
            disturbance,
            base_motion: Signal3::zero(),
            noise: NoiseParams::default(),
            sensors: SensorParams::default(),
            sample_time: lit(1e-3),
            reference_derivatives: ReferenceDerivatives::Controller,
        }
    }

    /// Validates the signals, the noise, the sensors and the sample time (in `(0, MAX_STEP]`,
    /// what the controllers accept, [`crate::MAX_STEP`]).
    pub fn validate(&self) -> Result<(), Error> {
        self.reference.validate("reference")?;
        self.disturbance.validate("disturbance")?;
        // What a sample evaluates and records stays finite and within what the controllers
        // accept: the reference with the two derivatives they may be given, and the disturbance.
        let limit = magnitude_limit::<T>();
        if (0..=2).any(|order| self.reference.derivative_bound(order) > limit) {
            return Err(Error::invalid(
                "reference",
                "|offset| + sum of |amplitude| <= 6.7e153 (f32: 9.2e18), and sum of |amplitude| (2 pi frequency)^k too for k = 1, 2",
            ));
        }
        if self.disturbance.derivative_bound(0) > limit {
            return Err(Error::invalid(
                "disturbance",
                "|offset| + sum of |amplitude| <= 6.7e153 (f32: 9.2e18)",
            ));
        }
        self.base_motion.validate("base_motion")?;
        if (0..=2).any(|order| self.base_motion.derivative_bound(order) > limit) {
            return Err(Error::invalid(
                "base_motion",
                "|offset| + sum of |amplitude| <= 6.7e153 (f32: 9.2e18), and sum of |amplitude| (2 pi frequency)^k too for k = 1, 2",
            ));
        }
        self.noise.validate()?;
        ensure_control_step(self.sample_time, "sample_time")
            .map_err(|_| Error::invalid("sample_time", "finite, > 0 and <= MAX_STEP (1 s)"))?;
        // The sensors' filters are discretized for the sample time, and checked with it.
        Sensors::new(&self.sensors, self.sample_time).map(|_| ())
    }
}

/// Everything logged at one sample `t_k = k·dt`: the state at `t_k`, what the controller saw and
/// did, and the true friction and disturbance at `t_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<T> {
    /// `t_k`, s.
    pub time: T,
    /// `xd(t_k)`, rad.
    pub reference: Vector3<T>,
    /// Exact `ẋd(t_k)`, rad/s.
    pub reference_rate: Vector3<T>,
    /// True plant state at `t_k`: joint angles and rates.
    pub state: PlantState<T>,
    /// The platform's inertial attitude and its angle rates at `t_k`, what the tracking error is
    /// taken on: the joint state itself on a still base.
    pub attitude: PlantState<T>,
    /// The base's attitude at `t_k` (zero on a still base), rad.
    pub base_angles: Vector3<T>,
    /// Measured state (what the sensors read, plus the noise).
    pub measurement: Measurement<T>,
    /// The controller's output, commanded over `[t_k, t_k + dt)`.
    pub output: ControlOutput<T>,
    /// The torque the motor driver held over `[t_k, t_k + dt)`, before its ripple: the command
    /// itself without an actuator ([`crate::PlantParams::actuator`]), N·m.
    pub motor_torque: Vector3<T>,
    /// True friction at `t_k` under the applied torque, N·m.
    pub friction: Vector3<T>,
    /// `d_t(t_k)`.
    pub disturbance: Vector3<T>,
}

/// A plant, a controller and an experiment, stepped one control sample at a time.
#[derive(Debug, Clone)]
pub struct ClosedLoop<T: Real, C> {
    plant: Plant<T>,
    controller: C,
    params: LoopParams<T>,
    reference: PreparedSignal<T>,
    disturbance: PreparedSignal<T>,
    noise: NoiseSource,
    /// The sensors, when they change what the controller sees.
    sensors: Option<Sensors<T>>,
    /// The base's attitude, when it moves.
    base: Option<PreparedSignal<T>>,
    index: u64,
    /// The disturbance has a term too fast for a coarse plant step
    /// ([`crate::PlantParams::coarse_steps_resolve`]).
    fast_disturbance: bool,
}

impl<T: Real, C: Controller<T>> ClosedLoop<T, C> {
    /// A loop after validating `params` (the plant and controller validated at their construction).
    pub fn new(plant: Plant<T>, controller: C, params: LoopParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let noise = NoiseSource::new(params.noise.kind, params.noise.seed);
        let sensors = if params.sensors.is_on() {
            Some(Sensors::new(&params.sensors, params.sample_time)?)
        } else {
            None
        };
        let moving = !params.base_motion.is_zero();
        if moving && plant.params().model != PlantModel::RigidBody {
            return Err(Error::invalid(
                "base_motion",
                "zero unless the plant's model is rigid_body (the paper's model has no base)",
            ));
        }
        let fastest = params
            .disturbance
            .highest_frequency()
            .max(params.base_motion.highest_frequency());
        let fast_disturbance = !plant.params().coarse_steps_resolve(fastest);
        Ok(Self {
            fast_disturbance,
            plant,
            controller,
            reference: PreparedSignal::new(params.reference),
            disturbance: PreparedSignal::new(params.disturbance),
            base: moving.then(|| PreparedSignal::new(params.base_motion)),
            params,
            noise,
            sensors,
            index: 0,
        })
    }

    /// Time of the next sample, s.
    pub fn time(&self) -> T {
        // k·dt rather than a running sum, so long runs do not accumulate rounding.
        self.params.sample_time * lit::<T>(self.index as f64)
    }

    /// The plant.
    pub fn plant(&self) -> &Plant<T> {
        &self.plant
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The experiment's parameters.
    pub fn params(&self) -> &LoopParams<T> {
        &self.params
    }

    /// Back to `t = 0`: plant, controller, sensors and noise generator restart.
    pub fn reset(&mut self) {
        self.plant.reset();
        self.controller.reset();
        if let Some(sensors) = self.sensors.as_mut() {
            sensors.reset();
        }
        self.noise = NoiseSource::new(self.params.noise.kind, self.params.noise.seed);
        self.index = 0;
    }

    /// One control sample: measure, control, advance the plant by `sample_time`.
    /// On error (gimbal lock in the plant or the controller's model, an input or result the
    /// controller or plant rejects) the loop stays exactly where it was: noise generator,
    /// sensors, controller, plant and time are stepped as copies and committed only when all
    /// succeed.
    pub fn step(&mut self) -> Result<Sample<T>, Error> {
        self.sample(None)
    }

    /// [`ClosedLoop::step`] with recorded signals added to the reference, the disturbance and
    /// the base's attitude ([`Series`]; the derivatives of a series are those of its
    /// interpolant). A recorded base motion needs a [`PlantModel::RigidBody`] plant
    /// ([`Error::InvalidParameter`] naming `series.base_motion` otherwise); a sample that
    /// holds a sample of a recorded disturbance or base motion takes the plant's fine steps.
    pub fn step_recorded(&mut self, recorded: &Recorded<'_, T>) -> Result<Sample<T>, Error> {
        self.sample(Some(recorded))
    }

    /// One sample, with or without recorded signals: inlined into [`ClosedLoop::step`] with
    /// `None`, where every branch on them folds away and the loop is what it was before them.
    #[inline(always)]
    fn sample(&mut self, recorded: Option<&Recorded<'_, T>>) -> Result<Sample<T>, Error> {
        let (reference_series, disturbance_series, base_series) = match recorded {
            None => (None, None, None),
            Some(r) => (
                r.reference.as_ref(),
                r.disturbance.as_ref(),
                r.base_motion.as_ref(),
            ),
        };
        let p = &self.params;
        let t = self.time();
        let dt = p.sample_time;
        if base_series.is_some() && self.plant.params().model != PlantModel::RigidBody {
            return Err(Error::invalid(
                "series.base_motion",
                "none unless the plant's model is rigid_body (the paper's model has no base)",
            ));
        }
        let mut noise = self.noise.clone();
        let state = *self.plant.state();
        let base = &self.base;
        // The base's attitude and its derivatives: the signal's plus the recording's.
        let base_at = |time: T, order: u32| {
            let signal = base
                .as_ref()
                .map_or_else(Vector3::zeros, |b| b.derivative(time, order));
            base_series.map_or(signal, |s| signal + s.derivative(time, order))
        };
        let moving = base.is_some() || base_series.is_some();
        let (attitude, base_angles) = if moving {
            let angles = base_at(t, 0);
            let rate = base_motion(&angles, &base_at(t, 1), &base_at(t, 2)).rate;
            (
                self.plant.params().attitude(&state, &angles, &rate)?,
                angles,
            )
        } else {
            (state, Vector3::zeros())
        };
        let reading = self
            .sensors
            .as_ref()
            .map(|sensors| sensors.read(&attitude.angles, &attitude.rates, dt));
        let (angles, rates) = reading
            .as_ref()
            .map_or((attitude.angles, attitude.rates), |r| r.measured());
        let measurement = Measurement {
            angles: angles + noise.sample3(p.noise.angle_amplitude),
            rates: rates + noise.sample3(p.noise.rate_amplitude),
        };
        // One `sin_cos` per sine term and sample; the plant's stages shift from these.
        let reference_at = self.reference.anchored(t);
        let mut reference_angles = reference_at.value();
        let mut reference_rate = reference_at.derivative(1);
        if let Some(series) = reference_series {
            reference_angles += series.value(t);
            reference_rate += series.derivative(t, 1);
        }
        let reference = match p.reference_derivatives {
            ReferenceDerivatives::Controller => Reference::angles(reference_angles),
            ReferenceDerivatives::Exact => Reference::with_derivatives(
                reference_angles,
                reference_rate,
                reference_series.map_or(reference_at.derivative(2), |s| {
                    reference_at.derivative(2) + s.derivative(t, 2)
                }),
            ),
        };
        // The controller steps in place and is restored from a copy if the sample fails; a
        // failed plant step leaves the plant as it was.
        let before = self.controller.clone();
        let output = match self.controller.update(&measurement, &reference, dt) {
            Ok(output) => output,
            Err(e) => {
                self.controller = before;
                return Err(e);
            }
        };
        let knots =
            |series: Option<&Series<'_, T>>| series.is_some_and(|s| s.has_sample_in(t, t + dt));
        let jumps = self.disturbance.has_edge_in(t, t + dt)
            || self.base.as_ref().is_some_and(|b| b.has_edge_in(t, t + dt))
            || knots(disturbance_series)
            || knots(base_series);
        let smooth = !(self.fast_disturbance || jumps);
        let disturbance = self.disturbance.anchored(t);
        let disturbance_at = |time: T| {
            let value = disturbance.value_at(time);
            disturbance_series.map_or(value, |s| value + s.value(time))
        };
        let stepped = if moving {
            self.plant.step_driven(
                &output.torque,
                t,
                dt,
                |time| PlantInputs {
                    disturbance: disturbance_at(time),
                    base: base_motion(&base_at(time, 0), &base_at(time, 1), &base_at(time, 2)),
                },
                smooth,
            )
        } else {
            self.plant
                .step_with(&output.torque, t, dt, disturbance_at, smooth)
        };
        let friction = stepped.inspect_err(|_| self.controller = before)?;
        self.noise = noise;
        if let (Some(sensors), Some(reading)) = (self.sensors.as_mut(), reading) {
            sensors.commit(reading);
        }
        self.index += 1;
        Ok(Sample {
            time: t,
            reference: reference_angles,
            reference_rate,
            state,
            attitude,
            base_angles,
            measurement,
            output,
            motor_torque: *self.plant.motor_torque(),
            friction,
            disturbance: disturbance_at(t),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurements_are_the_state_plus_the_seeded_noise() {
        // The noise of each sample is the next draw of a generator with the loop's seed: three
        // for the angles, then three for the rates, scaled by their amplitudes and added.
        use crate::pid::{Pid, PidParams};
        use crate::plant::PlantParams;
        use crate::signal::NoiseKind;
        let mut params = LoopParams::<f64>::sine_tracking();
        params.noise = NoiseParams {
            angle_amplitude: 1e-3,
            rate_amplitude: 1e-2,
            kind: NoiseKind::Uniform,
            seed: 3,
        };
        let plant = Plant::new(PlantParams::default(), PlantState::default()).unwrap();
        let controller = Pid::new(PidParams::default()).unwrap();
        let mut closed = ClosedLoop::new(plant, controller, params).unwrap();
        let mut expected = NoiseSource::new(NoiseKind::Uniform, 3);
        for _ in 0..3 {
            let sample = closed.step().unwrap();
            let angles = expected.sample3(1e-3);
            let rates = expected.sample3(1e-2);
            let m = &sample.measurement;
            assert!(
                (m.angles - sample.state.angles - angles).amax() < 1e-17,
                "{m:?}"
            );
            assert!(
                (m.rates - sample.state.rates - rates).amax() < 1e-16,
                "{m:?}"
            );
            assert!(
                angles.amax() > 1e-5 && rates.amax() > 1e-4,
                "the noise is not vacuous"
            );
        }
    }

    #[test]
    fn section_5_signals_match_the_paper() {
        use core::f64::consts::PI;
        let sine = LoopParams::<f64>::sine_tracking();
        let t = 0.3;
        assert!((sine.reference.value(t).y - (PI * t).sin()).abs() < 1e-15);
        let d = (PI * t).sin() + 0.1 * (20.0 * PI * t).sin();
        assert!((sine.disturbance.value(t).z - d).abs() < 1e-15);
        let locking = LoopParams::<f64>::attitude_locking();
        let (inside, outside) = (3.1, 2.0 + 1.0 / 3.0);
        let burst = locking.disturbance.value(inside);
        assert!((burst.x - (5.0 * PI * inside).sin()).abs() < 1e-14);
        assert!((burst.z - 0.5 * (PI * inside).sin()).abs() < 1e-14);
        assert!((locking.disturbance.value(outside).y - 0.5 * (PI * outside).sin()).abs() < 1e-15);
        assert_eq!(locking.reference.value(inside), Vector3::zeros());
    }
}
