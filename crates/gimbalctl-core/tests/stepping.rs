//! Adaptive stepping of the plant: where it takes one coarse step, where it falls back to the fine
//! sub-steps, and how far its runs lie from a fixed-step reference four times finer.

mod common;

use common::{
    SAMPLE_TIME, assert_bitwise_eq, attitude_locking, plant_with, run, samples_in, sine_tracking,
};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    AxisSignal, ClosedLoop, Error, FrictionModel, FrictionParams, Integrator, LoopParams, Pid,
    PidParams, PlantParams, PlantState, Real, Signal3, SlidingMode, SlidingModeParams, Stepping,
    Vector3, Waveform,
};

fn params<T: Real>(stepping: Stepping, substeps: u32) -> PlantParams<T> {
    PlantParams {
        stepping,
        substeps,
        ..PlantParams::default()
    }
}

/// One sample of `dt` from `initial` under `torque` and a 0.1 sin(20πt) N·m disturbance (the
/// fast term of section 5.2); the state after it.
fn one_sample<T: Real>(
    params: PlantParams<T>,
    initial: PlantState<T>,
    torque: [f64; 3],
    dt: f64,
) -> PlantState<T> {
    let mut plant = plant_with(params, initial);
    let torque = Vector3::new(lit(torque[0]), lit(torque[1]), lit(torque[2]));
    plant
        .step(&torque, lit(0.2), lit(dt), |t: T| {
            Vector3::repeat((t * lit(20.0 * core::f64::consts::PI)).sin() * lit(0.1))
        })
        .expect("a valid step");
    *plant.state()
}

fn moving<T: Real>(rates: [f64; 3]) -> PlantState<T> {
    PlantState {
        angles: Vector3::new(lit(0.1), lit(-0.2), lit(0.3)),
        rates: Vector3::new(lit(rates[0]), lit(rates[1]), lit(rates[2])),
    }
}

/// Every axis slipping at ±0.5 rad/s under 0.05 N·m: over 1 ms the rates change by about
/// 0.03 rad/s (|ω̇| ≲ 30 rad/s² with J ≈ 0.02 kg·m² and 0.55 N·m of friction), far from the
/// 0.01 rad/s band, so the sample is one RK4 step of 1 ms: the fixed path with one sub-step,
/// bit for bit, and not the ten-step result.
fn smooth_sample_is_one_step<T: Real>() {
    let start = moving::<T>([0.5, -0.5, 0.5]);
    let torque = [0.05, 0.05, -0.05];
    let adaptive = one_sample(params(Stepping::Adaptive, 10), start, torque, SAMPLE_TIME);
    let one = one_sample(params(Stepping::Fixed, 1), start, torque, SAMPLE_TIME);
    let ten = one_sample(params(Stepping::Fixed, 10), start, torque, SAMPLE_TIME);
    assert_bitwise_eq(&adaptive, &one, "adaptive against one fixed step");
    assert_ne!(adaptive, ten, "the coarse path was taken");
}

#[test]
fn smooth_sample_is_one_step_f64() {
    smooth_sample_is_one_step::<f64>();
}

#[test]
fn smooth_sample_is_one_step_f32() {
    smooth_sample_is_one_step::<f32>();
}

/// Samples where the friction is not smooth take the fine path, bit for bit the fixed one:
/// a rate of 0.3 rad/s driven through zero by 10 N·m (|ω̇| ≈ 500 rad/s²: the sign changes
/// within the sample), a start inside the stick band, and, for the smooth model, a start below
/// 3 × `smoothing` (0.02 < 0.03 rad/s).
fn events_take_the_fine_steps<T: Real>() {
    let cases: [(FrictionModel, [f64; 3], [f64; 3]); 3] = [
        (FrictionModel::StickSlip, [0.3, 0.5, 0.5], [-10.0, 0.0, 0.0]),
        (FrictionModel::StickSlip, [0.005, 0.5, 0.5], [0.0, 0.0, 0.0]),
        (FrictionModel::Smooth, [0.02, 0.5, 0.5], [0.0, 0.0, 0.0]),
    ];
    for (model, rates, torque) in cases {
        let with_model = |stepping| PlantParams {
            friction: FrictionParams {
                model,
                ..FrictionParams::default()
            },
            ..params::<T>(stepping, 10)
        };
        let start = moving::<T>(rates);
        let adaptive = one_sample(with_model(Stepping::Adaptive), start, torque, SAMPLE_TIME);
        let fixed = one_sample(with_model(Stepping::Fixed), start, torque, SAMPLE_TIME);
        assert_bitwise_eq(&adaptive, &fixed, &format!("{model:?} from {rates:?}"));
    }
    // The first case did reverse (or stick): the fine path had work to do.
    let start = moving::<T>([0.3, 0.5, 0.5]);
    let end = one_sample(
        params(Stepping::Adaptive, 10),
        start,
        [-10.0, 0.0, 0.0],
        SAMPLE_TIME,
    );
    assert!(end.rates.x <= T::zero());
}

#[test]
fn events_take_the_fine_steps_f64() {
    events_take_the_fine_steps::<f64>();
}

#[test]
fn events_take_the_fine_steps_f32() {
    events_take_the_fine_steps::<f32>();
}

/// A 4 ms sample with `max_step` 1 ms is four steps of 1 ms where the friction is smooth.
#[test]
fn max_step_splits_a_long_sample() {
    let start = moving::<f64>([0.5, -0.5, 0.5]);
    let torque = [0.05, 0.05, -0.05];
    let adaptive = one_sample(params(Stepping::Adaptive, 10), start, torque, 4e-3);
    let four = one_sample(params(Stepping::Fixed, 4), start, torque, 4e-3);
    assert_bitwise_eq(&adaptive, &four, "4 ms in steps of 1 ms");
    let mut invalid = params::<f64>(Stepping::Adaptive, 10);
    for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        invalid.max_step = bad;
        assert_eq!(
            invalid.validate(),
            Err(Error::invalid("max_step", "finite and > 0 (s)"))
        );
    }
}

/// Σ|e| over the three axes of a 5 s NNFTSMC run with the paper's gains.
fn total_error(plant: PlantParams<f64>, loop_params: LoopParams<f64>) -> f64 {
    let controller = SlidingMode::new(SlidingModeParams::<f64>::nnftsmc()).expect("valid law");
    let mut closed = ClosedLoop::new(
        plant_with(plant, PlantState::default()),
        controller,
        loop_params,
    )
    .expect("valid loop");
    run(&mut closed, samples_in(5.0))
        .iter()
        .map(|s| (s.state.angles - s.reference).abs().sum())
        .sum()
}

/// Both section-5 experiments (sine tracking slips most of the time and reverses twice a
/// second per axis; attitude locking sits in the stick band most of the time): the adaptive run
/// lies as close to a fixed-step reference of 40 sub-steps as the fixed 10-step run does, within
/// a factor 2, and within 1e-4 relative in absolute terms (the report's check is 1e-3).
#[test]
fn adaptive_runs_match_a_fine_fixed_reference() {
    for (name, loop_params) in [
        ("sine tracking", sine_tracking()),
        ("attitude locking", attitude_locking()),
    ] {
        let reference = total_error(params(Stepping::Fixed, 40), loop_params);
        let fixed = (total_error(params(Stepping::Fixed, 10), loop_params) - reference).abs();
        let adaptive = (total_error(params(Stepping::Adaptive, 10), loop_params) - reference).abs();
        assert!(
            adaptive <= 1e-4 * reference && adaptive <= 2.0 * fixed.max(1e-9 * reference),
            "{name}: adaptive {adaptive:.3e}, fixed {fixed:.3e}, reference {reference:.6}"
        );
    }
}

/// One 1 ms sample of a PID loop from `initial` with `disturbance`, stepping as `stepping`
/// says (10 sub-steps where fine): the plant state after it.
fn loop_sample(
    stepping: Stepping,
    integrator: Integrator,
    disturbance: Signal3<f64>,
    samples: usize,
) -> PlantState<f64> {
    let plant = PlantParams {
        integrator,
        ..params(stepping, 10)
    };
    let initial = moving::<f64>([0.5, -0.5, 0.5]);
    let controller = Pid::new(PidParams::default()).expect("valid PID");
    let loop_params = common::loop_params(Signal3::zero(), disturbance);
    let mut closed =
        ClosedLoop::new(plant_with(plant, initial), controller, loop_params).expect("valid loop");
    run(&mut closed, samples);
    *closed.plant().state()
}

/// The loop tells the plant where the disturbance is not smooth: a window edge inside the
/// sample (0.3 N·m more from t = 0.5 ms) and a term faster than 50 coarse steps per period
/// (25 Hz at 1 ms) make the sample take the fine steps, bit for bit as fixed stepping; the same
/// loop with the edge outside the sample, or a 10 Hz term, takes the coarse step.
#[test]
fn loop_takes_fine_steps_where_the_disturbance_is_not_smooth() {
    let edge_at = |start: f64| {
        Signal3::uniform(AxisSignal::windowed(
            Waveform::zero(),
            Waveform::constant(0.3),
            start,
            10.0,
        ))
    };
    let sine = |hz: f64| Signal3::uniform(AxisSignal::always(Waveform::sine(0.05, hz)));
    for (what, disturbance, samples, fine) in [
        ("edge inside the sample", edge_at(5e-4), 1, true),
        ("edge after the sample", edge_at(0.5), 1, false),
        ("25 Hz term", sine(25.0), 20, true),
        ("10 Hz term", sine(10.0), 20, false),
    ] {
        let adaptive = loop_sample(Stepping::Adaptive, Integrator::Rk4, disturbance, samples);
        let fixed = loop_sample(Stepping::Fixed, Integrator::Rk4, disturbance, samples);
        assert_eq!(adaptive == fixed, fine, "{what}");
    }
}

/// Euler, first order, is never stepped coarsely: its error grows with the step.
#[test]
fn euler_always_takes_the_fine_steps() {
    let disturbance = Signal3::zero();
    let adaptive = loop_sample(Stepping::Adaptive, Integrator::Euler, disturbance, 20);
    let fixed = loop_sample(Stepping::Fixed, Integrator::Euler, disturbance, 20);
    assert_bitwise_eq(&adaptive, &fixed, "Euler, adaptive against fixed");
}

/// A sample that jumps over gimbal lock: roll 0.01 rad below 90° rising at 30 rad/s passes
/// cos θR = 0 a third of the way through a 1 ms sample, with no RK4 stage within the margin of
/// it, and every axis moving so that the adaptive path takes its coarse step. Both paths refuse
/// the sample and leave the plant where it was.
#[test]
fn a_sample_over_gimbal_lock_is_refused_on_either_path() {
    let initial = PlantState {
        angles: Vector3::new(core::f64::consts::FRAC_PI_2 - 0.01, 0.3, 0.0),
        rates: Vector3::new(30.0, 2.0, -2.0),
    };
    for stepping in [Stepping::Adaptive, Stepping::Fixed] {
        let mut plant = plant_with(params::<f64>(stepping, 10), initial);
        let step = plant.step(&Vector3::zeros(), 0.0, SAMPLE_TIME, |_| Vector3::zeros());
        assert_eq!(step, Err(Error::GimbalLock), "{stepping:?}");
        assert_eq!(*plant.state(), initial, "{stepping:?}");
    }
}

/// A sample whose end state overflows though every stage is finite. With `JRyy = JRzz` and
/// `JYyy = JYxx` H vanishes (each of its entries carries one of these differences), and without
/// viscous friction nothing couples the yaw rate into the accelerations; yaw then starts at
/// the largest float (1.8e308 rad) moving at 1e300 rad/s and ends past it, as its last RK4 stage
/// (which no derivative reads) does. Both paths refuse the sample and leave the plant as it was.
#[test]
fn a_sample_whose_end_state_overflows_is_refused_on_either_path() {
    let initial = PlantState {
        angles: Vector3::new(0.1, 0.2, f64::MAX),
        rates: Vector3::new(0.5, 0.5, 1e300),
    };
    for stepping in [Stepping::Adaptive, Stepping::Fixed] {
        let mut p = params::<f64>(stepping, 10);
        p.platform.roll_inertia.z = p.platform.roll_inertia.y;
        p.platform.yaw_inertia.y = p.platform.yaw_inertia.x;
        p.friction.viscous = Vector3::zeros();
        let mut plant = plant_with(p, initial);
        let step = plant.step(&Vector3::zeros(), 0.0, SAMPLE_TIME, |_| Vector3::zeros());
        assert!(
            matches!(step, Err(Error::NonFinite { .. })),
            "{stepping:?}: {step:?}"
        );
        assert_eq!(*plant.state(), initial, "{stepping:?}");
    }
}
