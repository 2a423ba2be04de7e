//! The rigid-body plant against what physics conserves without friction: the kinetic energy on
//! a still base, and the Jacobi integral `T2 - T0` on a base turning at a constant rate (the
//! Lagrangian in base axes then does not depend on time, so `q̇·∂L/∂q̇ - L` is constant; `T2` is
//! the kinetic energy of the joint rates alone, `T0` that of the base's rate alone). And the
//! model's place in the loop: a still base gives the joint state as the attitude, a moving base
//! needs the rigid-body model.

use gimbalctl_core::{
    AxisSignal, BaseMotion, ClosedLoop, Error, FrictionModel, FrictionParams, LoopParams, Pid,
    PidParams, Plant, PlantInputs, PlantModel, PlantParams, PlantState, Signal3, Stepping, Vector3,
    Waveform,
};

fn frictionless() -> PlantParams<f64> {
    PlantParams {
        model: PlantModel::RigidBody,
        friction: FrictionParams {
            max_static: Vector3::zeros(),
            coulomb: Vector3::zeros(),
            viscous: Vector3::zeros(),
            model: FrictionModel::Smooth,
            ..FrictionParams::default()
        },
        stepping: Stepping::Fixed,
        ..PlantParams::default()
    }
}

fn start() -> PlantState<f64> {
    PlantState {
        angles: Vector3::new(0.2, -0.5, 0.8),
        rates: Vector3::new(0.1, -0.4, 0.6),
    }
}

/// Runs 2 s of 1 ms samples (10 RK4 steps each) with no torque on a base turning at `rate`,
/// and returns the largest relative change of `conserved(state)`.
fn drift(
    rate: Vector3<f64>,
    conserved: impl Fn(&PlantParams<f64>, &PlantState<f64>) -> f64,
) -> f64 {
    let params = frictionless();
    let mut plant = Plant::new(params, start()).unwrap();
    let base = PlantInputs {
        disturbance: Vector3::zeros(),
        base: BaseMotion {
            rate,
            acceleration: Vector3::zeros(),
        },
    };
    let initial = conserved(&params, plant.state());
    let mut worst: f64 = 0.0;
    for k in 0..2000 {
        let t = 1e-3 * f64::from(k);
        plant
            .step_driven(&Vector3::zeros(), t, 1e-3, |_| base, true)
            .unwrap_or_else(|e| panic!("{e} at {t} s: {:?}", plant.state()));
        worst = worst.max((conserved(&params, plant.state()) / initial - 1.0).abs());
    }
    worst
}

#[test]
fn energy_is_conserved_on_a_still_base() {
    let energy = |p: &PlantParams<f64>, s: &PlantState<f64>| p.kinetic_energy(s, &Vector3::zeros());
    // RK4 at 0.1 ms on motions of a few rad/s: the drift is rounding and O(h⁴) truncation.
    let worst = drift(Vector3::zeros(), energy);
    assert!(worst < 1e-9, "energy drift {worst:e}");
}

#[test]
fn the_jacobi_integral_is_conserved_under_a_constant_base_rate() {
    let rate = Vector3::new(0.4, -0.7, 1.1);
    let jacobi = |p: &PlantParams<f64>, s: &PlantState<f64>| {
        let joints = p.kinetic_energy(s, &Vector3::zeros());
        let locked = PlantState {
            rates: Vector3::zeros(),
            ..*s
        };
        joints - p.kinetic_energy(&locked, &rate)
    };
    let worst = drift(rate, jacobi);
    assert!(worst < 1e-9, "Jacobi integral drift {worst:e}");
    // The kinetic energy itself is not conserved then: the base does work on the gimbal.
    let energy = |p: &PlantParams<f64>, s: &PlantState<f64>| p.kinetic_energy(s, &rate);
    assert!(drift(rate, energy) > 1e-3, "the check is not vacuous");
}

fn loop_on(model: PlantModel, base: Signal3<f64>) -> Result<ClosedLoop<f64, Pid<f64>>, Error> {
    let plant = Plant::new(
        PlantParams {
            model,
            ..PlantParams::default()
        },
        PlantState::default(),
    )?;
    let mut params = LoopParams::sine_tracking();
    params.base_motion = base;
    ClosedLoop::new(plant, Pid::new(PidParams::default())?, params)
}

#[test]
fn a_moving_base_needs_the_rigid_body_model_and_moves_the_attitude() {
    let sway = Signal3::uniform(AxisSignal::always(Waveform::sine(0.05, 2.0)));
    assert_eq!(
        loop_on(PlantModel::Paper, sway).err(),
        Some(Error::invalid(
            "base_motion",
            "zero unless the plant's model is rigid_body (the paper's model has no base)"
        ))
    );
    let mut still = loop_on(PlantModel::RigidBody, Signal3::zero()).unwrap();
    let mut moving = loop_on(PlantModel::RigidBody, sway).unwrap();
    for _ in 0..300 {
        let s = still.step().unwrap();
        assert_eq!(
            s.attitude, s.state,
            "a still base: the attitude is the joint state"
        );
        let m = moving.step().unwrap();
        assert!(
            (m.base_angles - Vector3::repeat((4.0 * core::f64::consts::PI * m.time).sin() * 0.05))
                .amax()
                < 1e-15
        );
    }
    let m = moving.step().unwrap();
    assert!(
        (m.attitude.angles - m.state.angles).amax() > 1e-3,
        "the base turns the platform"
    );
}

/// A PID that fails once, at the sample the shared flag is armed for.
#[derive(Clone)]
struct FailsOnce<'a> {
    pid: Pid<f64>,
    armed: &'a core::cell::Cell<Option<u32>>,
    calls: u32,
}

impl gimbalctl_core::Controller<f64> for FailsOnce<'_> {
    fn update(
        &mut self,
        measurement: &gimbalctl_core::Measurement<f64>,
        reference: &gimbalctl_core::Reference<f64>,
        dt: f64,
    ) -> Result<gimbalctl_core::ControlOutput<f64>, Error> {
        if self.armed.get() == Some(self.calls) {
            self.armed.set(None);
            return Err(Error::NonFinite { name: "test" });
        }
        self.calls += 1;
        self.pid.update(measurement, reference, dt)
    }

    fn reset(&mut self) {
        self.pid.reset();
        self.calls = 0;
    }
}

#[test]
fn a_failed_sample_leaves_sensors_driver_and_base_as_they_were() {
    // With every part on, a sample whose controller fails is retried: the run is bit for bit
    // the run that never failed (nothing of the sensors, noise, driver or plant moved).
    use gimbalctl_core::{ActuatorParams, ChannelParams, FilterOrder, Ripple};
    let run = |fail_at: Option<u32>| {
        let armed = core::cell::Cell::new(fail_at);
        let plant = Plant::new(
            PlantParams {
                model: PlantModel::RigidBody,
                actuator: ActuatorParams {
                    time_constant: Vector3::repeat(1e-3),
                    slew_rate: Vector3::repeat(100.0),
                    ripple: Ripple {
                        amplitude: Vector3::repeat(0.005),
                        periods: Vector3::repeat(12.0),
                        phase: Vector3::zeros(),
                    },
                },
                ..PlantParams::default()
            },
            PlantState::default(),
        )
        .unwrap();
        let mut params = LoopParams::sine_tracking();
        params.base_motion = Signal3::uniform(AxisSignal::always(Waveform::sine(0.03, 1.5)));
        let noisy = ChannelParams {
            delay: 2,
            bandwidth: 80.0,
            filter_order: FilterOrder::Second,
            noise_density: Vector3::repeat(1e-4),
            bias_walk: Vector3::repeat(1e-4),
            ..ChannelParams::default()
        };
        params.sensors.angle = noisy;
        params.sensors.rate = noisy;
        let controller = FailsOnce {
            pid: Pid::new(PidParams::default()).unwrap(),
            armed: &armed,
            calls: 0,
        };
        let mut closed = ClosedLoop::new(plant, controller, params).unwrap();
        let mut samples = Vec::new();
        while samples.len() < 400 {
            if let Ok(s) = closed.step() {
                samples.push((s, *closed.plant().motor_torque()));
            }
        }
        samples
    };
    let clean = run(None);
    let retried = run(Some(150));
    assert_eq!(clean, retried);
    assert!(
        clean[399].0.measurement.rates != clean[399].0.attitude.rates,
        "sensors are on"
    );
}
