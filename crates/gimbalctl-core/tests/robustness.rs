//! One regression test per robustness case found in review: huge but finite inputs and steps,
//! an outlier training the network, a loop failing at gimbal lock, exponent overflow in
//! validation, per-axis friction, parameters whose derived constants are not finite, `fhan`
//! without a grid, and plant overflow. Each test reproduces the exact case; the property tests
//! of `fuzz.rs` cover the contract at large.

mod common;

use common::{assert_bitwise_eq, every_term_finite, f64_of};
use gimbalctl_core::math::{lit, magnitude_limit};
use gimbalctl_core::{
    AnyController, Axis, ClosedLoop, ControlOutput, Controller, Error, FrictionParams, LoopParams,
    MAX_STEP, Measurement, NoiseKind, NoiseParams, Pid, PidParams, Plant, PlantParams, PlantState,
    RbfParams, Real, Reference, SlidingMode, SlidingModeParams, TdParams, TorqueLimit,
    TrackingDifferentiator, Vector3, fhan,
};

/// A normal sample: small moving platform, sine reference, derivatives left to the controller.
fn normal<T: Real>(k: u32) -> (Measurement<T>, Reference<T>) {
    let t = f64::from(k) * 1e-3;
    let measurement = Measurement {
        angles: Vector3::from_fn(|i, _| lit(0.1 * (2.0 * t + i as f64).sin())),
        rates: Vector3::from_fn(|i, _| lit(0.2 * (2.0 * t + i as f64).cos())),
    };
    let reference = Reference::angles(Vector3::repeat(lit((core::f64::consts::PI * t).sin())));
    (measurement, reference)
}

/// One update under the contract: `Ok` has every term finite; `Err` leaves the controller
/// bitwise unchanged. Then the next normal sample (`k`) succeeds with finite terms, and after an
/// error equals bit for bit what an untouched copy gives. Returns the checked update's result.
#[track_caller]
fn contract<T: Real, C: Controller<T> + core::fmt::Debug>(
    controller: &mut C,
    measurement: &Measurement<T>,
    reference: &Reference<T>,
    dt: T,
    k: u32,
) -> Result<ControlOutput<T>, Error> {
    let before = controller.clone();
    let result = controller.update(measurement, reference, dt);
    match &result {
        Ok(out) => assert!(
            every_term_finite(out),
            "accepted with non-finite terms: {out:?}"
        ),
        Err(e) => assert_bitwise_eq(controller, &before, &format!("state after {e:?}")),
    }
    let (m, r) = normal::<T>(k);
    let next = controller.update(&m, &r, lit(1e-3));
    assert!(
        matches!(&next, Ok(o) if every_term_finite(o)),
        "next normal sample gave {next:?}"
    );
    if result.is_err() {
        let mut untouched = before;
        assert_bitwise_eq(&next, &untouched.update(&m, &r, lit(1e-3)), "next sample");
    }
    result
}

fn pid(edit: impl FnOnce(&mut PidParams<f64>)) -> Pid<f64> {
    let mut params = PidParams::default();
    edit(&mut params);
    Pid::new(params).expect("valid PID")
}

fn nnftsmc(edit: impl FnOnce(&mut SlidingModeParams<f64>)) -> SlidingMode<f64> {
    let mut params = SlidingModeParams::nnftsmc();
    edit(&mut params);
    SlidingMode::new(params).expect("valid NNFTSMC")
}

/// Measured angle 1e308 against reference -1e308: the error overflowed to -inf, the PID
/// returned inf torque and kept it. Now the input is out of range; at the limit itself the
/// update is accepted with finite (absurd) terms; neither poisons the controller.
#[test]
fn pid_huge_opposite_angles() {
    let mut controller = pid(|_| {});
    let (m, r) = (
        Measurement::at_rest(Vector3::repeat(1e308)),
        Reference::angles(Vector3::repeat(-1e308)),
    );
    let result = contract(&mut controller, &m, &r, 1e-3, 0);
    assert_eq!(
        result,
        Err(Error::OutOfRange {
            name: "measurement.angles"
        })
    );
    let limit = magnitude_limit::<f64>();
    let (m, r) = (
        Measurement::at_rest(Vector3::repeat(limit)),
        Reference::angles(Vector3::repeat(-limit)),
    );
    assert!(contract(&mut controller, &m, &r, 1e-3, 1).is_ok());
}

/// `dt = 5e-324` after a normal update: the derivative (Δx/dt) overflowed. Now rejected with the
/// derivative named, also with a torque limit that used to clip the torque but not the terms.
#[test]
fn pid_subnormal_step_after_a_normal_update() {
    for limit in [TorqueLimit::none(), TorqueLimit::uniform(0.3)] {
        let mut controller = pid(|p| p.torque_limit = limit);
        let (m, r) = normal(0);
        controller.update(&m, &r, 1e-3).expect("normal update");
        let (m, r) = normal(1);
        let result = contract(&mut controller, &m, &r, 5e-324, 2);
        assert_eq!(result, Err(Error::NonFinite { name: "derivative" }));
    }
}

/// `dt = 1e306` four times wound the integral up to inf. Now past `MAX_STEP` (1 s) it is
/// rejected, and `MAX_STEP` itself is accepted.
#[test]
fn pid_huge_step_four_times() {
    let mut controller = pid(|_| {});
    let (m, r) = normal(0);
    for k in 0..4 {
        assert_eq!(
            contract(&mut controller, &m, &r, 1e306, k),
            Err(Error::InvalidStep { name: "dt" })
        );
    }
    let past = MAX_STEP * (1.0 + f64::EPSILON);
    assert!(contract(&mut controller, &m, &r, past, 4).is_err());
    assert!(contract(&mut controller, &m, &r, MAX_STEP, 5).is_ok());
}

/// Accumulated state saturates instead of overflowing: an integral gain of 1e306 at 1 s steps
/// would reach inf after 180 updates and then fail on every positive error; a network gain of
/// 1e300 would overflow the weights. Both stay finite and later normal samples succeed.
#[test]
fn accumulated_state_saturates_at_the_magnitude_limit() {
    let limit = magnitude_limit::<f64>();
    let mut controller = pid(|p| p.ki = Vector3::repeat(1e306));
    let (m, r) = (
        Measurement::default(),
        Reference::angles(Vector3::repeat(1.0)),
    );
    for k in 0..300 {
        let out = contract(&mut controller, &m, &r, 1.0, k).expect("saturated, not overflowed");
        assert!(out.integral.iter().all(|v| v.abs() <= limit));
    }
    let mut controller = nnftsmc(|p| {
        p.network = Some(RbfParams {
            gain: Vector3::repeat(1e300),
            ..RbfParams::default()
        })
    });
    let m = Measurement::at_rest(Vector3::repeat(0.5));
    for k in 0..50 {
        contract(
            &mut controller,
            &m,
            &Reference::angles(Vector3::zeros()),
            1.0,
            k,
        )
        .expect("saturated weights");
    }
    let weights = controller.network().expect("network").weights();
    assert!(weights.iter().all(|w| w.abs() <= limit) && weights.amax() == limit);
}

/// NNFTSMC after `dt = 1.79e308`, and with projection on after one -1e300 angle, returned
/// non-finite output from then on. Both are rejected now; an angle of -1e150 is accepted, and
/// the projection still bounds the weights.
#[test]
fn nnftsmc_huge_step_and_projection_outlier() {
    let mut controller = nnftsmc(|_| {});
    let (m, r) = normal(0);
    assert_eq!(
        contract(&mut controller, &m, &r, 1.79e308, 1),
        Err(Error::InvalidStep { name: "dt" })
    );
    let bound = 0.05;
    let mut controller = nnftsmc(|p| {
        p.network = Some(RbfParams {
            weight_bound: bound,
            ..RbfParams::default()
        })
    });
    for (angle, expected_ok) in [(-1e300, false), (-1e150, true)] {
        let mut m = m;
        m.angles.x = angle;
        assert_eq!(
            contract(&mut controller, &m, &r, 1e-3, 2).is_ok(),
            expected_ok
        );
        let norm = controller.network().expect("network").weights().norm();
        assert!(norm <= bound * (1.0 + 1e-12), "‖W‖ = {norm:e}");
    }
}

/// One finite outlier (yaw 1e30) trained the unbounded weights, and the next normal update
/// commanded 6.9e27 N·m. That torque is finite, so valid output, but the weights and every term
/// must stay finite; and an update whose weight step overflows (network gain at the largest
/// float, which overflows for any s ≠ 0) is rejected with the state unchanged.
#[test]
fn outlier_trains_the_network_but_never_to_non_finite() {
    let mut controller = nnftsmc(|_| {});
    let (mut m, r) = normal(0);
    m.angles.z = 1e30;
    contract(&mut controller, &m, &r, 1e-3, 1).expect("a finite outlier is accepted");
    let weights = controller.network().expect("network").weights();
    assert!(weights.iter().all(|w| w.is_finite()) && weights.amax() > 1e20);
    let mut controller = nnftsmc(|p| {
        p.network = Some(RbfParams {
            gain: Vector3::repeat(f64::MAX),
            ..RbfParams::default()
        })
    });
    let before = controller;
    let (m, r) = normal(3);
    assert_eq!(
        controller.update(&m, &r, 1e-3),
        Err(Error::NonFinite { name: "weights" })
    );
    assert_bitwise_eq(
        &controller,
        &before,
        "state after the overflowing weight step",
    );
    // At s = 0 the step is 0 and the update succeeds.
    let at_rest = (Measurement::default(), Reference::angles(Vector3::zeros()));
    assert!(controller.update(&at_rest.0, &at_rest.1, 1e-3).is_ok());
}

/// At gimbal lock the controller had already been updated and the noise drawn when the plant
/// step failed, against `step`'s documentation. Now the whole loop is unchanged: roll 0.01 rad
/// below 90° rising at 30 rad/s crosses lock within the sample while the controller (whose
/// model is still 0.01 rad away) succeeds.
#[test]
fn closed_loop_failing_at_gimbal_lock_is_unchanged() {
    let initial = PlantState {
        angles: Vector3::new(core::f64::consts::FRAC_PI_2 - 0.01, 0.0, 0.0),
        rates: Vector3::new(30.0, 0.0, 0.0),
    };
    let plant = Plant::new(PlantParams::default(), initial).expect("valid plant");
    let mut params = LoopParams::sine_tracking();
    params.noise = NoiseParams {
        angle_amplitude: 1e-4,
        rate_amplitude: 1e-3,
        kind: NoiseKind::Gaussian,
        seed: 1,
    };
    let controller = AnyController::SlidingMode(nnftsmc(|_| {}));
    let mut closed_loop = ClosedLoop::new(plant, controller, params).expect("valid loop");
    let before = closed_loop.clone();
    assert_eq!(closed_loop.step().map(|s| s.time), Err(Error::GimbalLock));
    assert_bitwise_eq(&closed_loop, &before, "loop after a failed step");
    assert_eq!(closed_loop.time(), 0.0);
    // A sample time past MAX_STEP is rejected when the loop is built.
    params.sample_time = 2.0;
    let pid = Pid::new(PidParams::default()).expect("valid PID");
    assert!(matches!(
        ClosedLoop::new(*before.plant(), pid, params),
        Err(Error::InvalidParameter {
            name: "sample_time",
            ..
        })
    ));
}

/// `m + n` overflowed u32 in validation with m = 4294967295: a panic in debug builds, wrapped
/// in release. Now checked and rejected.
#[test]
fn reaching_exponent_sum_overflow_is_rejected() {
    for n in [1, 3] {
        let mut params = SlidingModeParams::<f64>::gftsmc();
        (params.reaching.n, params.reaching.m) = (n, u32::MAX);
        assert_eq!(
            params.validate(),
            Err(Error::invalid("m, n", "m + n <= u32::MAX"))
        );
    }
}

/// `slip(3, ..)` panicked on the index. The axis is an [`Axis`] now, so there is no index 3 to
/// pass; each axis reads its own coefficients.
#[test]
fn friction_is_per_axis_by_type() {
    let friction = FrictionParams::<f64> {
        viscous: Vector3::new(0.1, 0.2, 0.3),
        ..FrictionParams::default()
    };
    for axis in Axis::ALL {
        let viscous = friction.viscous[axis.index()];
        let level = friction.coulomb[axis.index()]
            + (friction.max_static[axis.index()] - friction.coulomb[axis.index()]) * (-1f64).exp();
        assert_eq!(friction.slip(axis, 1.0), viscous + level, "{axis:?}");
        assert_eq!(friction.smooth(axis, 0.0), 0.0, "{axis:?}");
    }
}

/// `f32` parameters that validated but made the first update at zero error and rate fail:
/// a singularity band of 1e-30 (l2 = -inf), an RBF width of 1e-23 (2 b² = 0), a differentiator
/// speed of 1e-45 (subnormal, d = r·h0 = 0), inertias whose smallest |det G| underflows. Now
/// rejected at construction; in `f64` the same values have finite derived constants and work.
#[test]
fn tiny_parameters_with_non_finite_derived_constants() {
    fn rejected<T: Real>(edit: impl Fn(&mut SlidingModeParams<T>)) -> Option<&'static str> {
        let mut params = SlidingModeParams::<T>::nnftsmc();
        edit(&mut params);
        match SlidingMode::new(params) {
            Err(Error::InvalidParameter { name, .. }) => Some(name),
            Err(other) => panic!("unexpected {other:?}"),
            Ok(mut controller) => {
                let (m, r) = (Measurement::default(), Reference::angles(Vector3::zeros()));
                let out = controller
                    .update(&m, &r, lit(1e-3))
                    .expect("update at e = 0");
                assert!(every_term_finite(&out));
                None
            }
        }
    }
    fn cases<T: Real>() -> [Option<&'static str>; 4] {
        [
            rejected::<T>(|p| p.surface.singularity_band = lit(1e-30)),
            rejected::<T>(|p| {
                let mut network = RbfParams::default();
                network.widths[3] = lit(1e-23);
                p.network = Some(network);
            }),
            rejected::<T>(|p| p.differentiator.first.speed = lit(1e-45)),
            rejected::<T>(|p| {
                p.nominal.roll_inertia.x = lit(1e-23);
                p.nominal.yaw_inertia.z = lit(1e-23);
            }),
        ]
    }
    assert_eq!(
        cases::<f32>(),
        [
            Some("singularity_band"),
            Some("widths"),
            Some("speed"),
            Some("roll_inertia, yaw_inertia")
        ]
    );
    assert_eq!(cases::<f64>(), [None; 4]);
    let td = TrackingDifferentiator::<f32>::new(TdParams::new(1e-45));
    assert!(matches!(
        td,
        Err(Error::InvalidParameter { name: "speed", .. })
    ));
}

/// `fhan(.., h0 = 0)` returned NaN (0/0) against its documented `|fhan| ≤ r`. Without a grid it
/// is the bang-bang law `-r sign(a)`, 0 at rest at the origin.
#[test]
fn fhan_with_zero_filter_step() {
    assert_eq!(fhan(0.0f64, 0.0, 40.0, 0.0), 0.0);
    assert_eq!(fhan(0.0f64, 0.5, 40.0, 0.0), -40.0);
    assert_eq!(fhan(-1.0f64, 0.0, 40.0, 0.0), 40.0);
    // r·h0 below the smallest f32 (1e-45·1e-3): the same law, not NaN.
    assert_eq!(fhan(0.0f32, 0.0, 1e-45, 1e-3), 0.0);
    // r² h0 overflows in r·a/d although |a| ≤ d: still bounded by r.
    let f = fhan(0.0f64, 1e150, 1e200, 1e-40);
    assert!(f.is_finite() && f.abs() <= 1e200, "{f:e}");
}

/// `PlantParams::derivative` returned `Ok([NaN, inf, 0])` for a torque of 1e308. Now an error,
/// and `Plant::step` leaves the state unchanged.
#[test]
fn plant_overflow_is_an_error() {
    let params = PlantParams::<f64>::default();
    let torque = Vector3::new(1e308, 0.0, 0.0);
    assert_eq!(
        params.derivative(&PlantState::default(), &torque, &Vector3::zeros()),
        Err(Error::NonFinite {
            name: "acceleration"
        })
    );
    let mut plant = Plant::new(params, PlantState::default()).expect("valid plant");
    let before = plant;
    assert!(
        plant
            .step(&torque, 0.0, 1e-3, |_| Vector3::zeros())
            .is_err()
    );
    assert_eq!(plant, before);
    let friction = plant
        .step(&Vector3::new(0.1, 0.0, 0.0), 0.0, 1e-3, |_| {
            Vector3::zeros()
        })
        .expect("a normal step after it");
    assert!(friction.iter().all(|f| f.is_finite()) && f64_of(plant.state().rates.x) > 0.0);
}
