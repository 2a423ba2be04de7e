//! What the core rejects and says, checked against the documented contract: each validation
//! branch the other tests leave out returns the error naming its parameter, a failing controller
//! leaves the closed loop where it was, the error messages read as documented, and the small
//! accessors and derivatives return what they say.

mod common;

use common::{default_plant, invalid, loop_params};
use core::f64::consts::PI;
use gimbalctl_core::{
    AnyController, AxisSignal, ClosedLoop, Error, FrictionModel, FrictionParams, LoopParams,
    MetricsAccumulator, NoiseParams, Pid, PidParams, Plant, PlantParams, PlantState,
    PlatformParams, RbfParams, Signal3, SlidingMode, SlidingModeParams, Stepping, TdParams,
    TwoStageDifferentiator, TwoStageParams, Vector3, Waveform,
};

#[test]
fn platform_rejects_inertias_without_finite_reciprocals() {
    let base = PlatformParams::<f32>::default();
    // A subnormal f32 JPyy is positive but 1/JPyy overflows.
    let mut tiny_pitch = base;
    tiny_pitch.pitch_inertia.y = 1e-40;
    assert_eq!(invalid(tiny_pitch.validate()), "pitch_inertia");
    // JRxx·JYzz = 1e-44 rounds to a subnormal whose product with the margin has no reciprocal.
    let mut tiny_block = base;
    tiny_block.roll_inertia.x = 1e-22;
    tiny_block.yaw_inertia.z = 1e-22;
    assert_eq!(invalid(tiny_block.validate()), "roll_inertia, yaw_inertia");
    // JRxx·JYzz = 1e-36 has a finite reciprocal, but at the margin (1e-4) the determinant
    // reaches 1e-40, whose reciprocal overflows: the margin scales the smallest determinant down.
    let mut small_block = base;
    small_block.roll_inertia.x = 1e-18;
    small_block.yaw_inertia.z = 1e-18;
    assert_eq!(invalid(small_block.validate()), "roll_inertia, yaw_inertia");
    // And at f64, JRxx·JYzz overflowing.
    let mut huge = PlatformParams::<f64>::default();
    huge.roll_inertia.x = 1e200;
    huge.yaw_inertia.z = 1e200;
    assert_eq!(invalid(huge.validate()), "roll_inertia, yaw_inertia");
    assert!(PlatformParams::<f64>::default().validate().is_ok());
}

/// The gimbal-lock margin must lie strictly inside (0, 1); a zero margin is refused by name,
/// not only through the determinant check it would also fail.
#[test]
fn platform_margin_is_strictly_inside_the_unit_interval() {
    for margin in [0.0, -1e-4, 1.0, f64::NAN, f64::INFINITY] {
        let p = PlatformParams::<f64> {
            gimbal_lock_margin: margin,
            ..Default::default()
        };
        assert_eq!(invalid(p.validate()), "gimbal_lock_margin", "{margin}");
    }
    let p = PlatformParams::<f64> {
        gimbal_lock_margin: 0.999,
        ..Default::default()
    };
    assert!(p.validate().is_ok());
}

#[test]
fn frame_rejects_non_finite_angles() {
    let p = PlatformParams::<f64>::default();
    let rates = Vector3::zeros();
    for angles in [
        Vector3::new(f64::NAN, 0.0, 0.0),
        Vector3::new(0.0, f64::INFINITY, 0.0),
    ] {
        assert!(matches!(
            p.frame(&angles, &rates),
            Err(Error::NonFinite { name: "angles" })
        ));
    }
}

#[test]
fn network_validation_names_each_parameter() {
    assert_eq!(
        invalid(RbfParams::<f64, 0>::default().validate()),
        "neurons"
    );
    let base = RbfParams::<f64, 7>::default();
    let mut centres = base;
    centres.centres[(2, 1)] = f64::NAN;
    assert_eq!(invalid(centres.validate()), "centres");
    let mut weights = base;
    weights.initial_weights[(0, 0)] = f64::INFINITY;
    assert_eq!(invalid(weights.validate()), "initial_weights");
    weights.initial_weights[(0, 0)] = 1e300; // finite, beyond the magnitude limit
    assert_eq!(invalid(weights.validate()), "initial_weights");
    // A width whose 2 b² is subnormal in f32 (positive, but 1/(2b²) overflows).
    let mut widths = RbfParams::<f32, 7>::default();
    widths.widths[3] = 1e-22;
    assert_eq!(invalid(widths.validate()), "widths");
    // One neuron sits at the origin of every input (the span's midpoint).
    let single = RbfParams::<f64, 1>::default();
    assert_eq!(single.centres, nalgebra_zeros());
    assert!(single.validate().is_ok());
}

fn nalgebra_zeros() -> gimbalctl_core::nalgebra::SMatrix<f64, 3, 1> {
    gimbalctl_core::nalgebra::SMatrix::zeros()
}

#[test]
fn sliding_mode_validation_names_each_parameter() {
    let base = SlidingModeParams::<f64, 7>::gftsmc();
    // α + β = 0 on yaw leaves no surface there.
    let mut surface = base;
    surface.surface.linear.z = 0.0;
    surface.surface.terminal.z = 0.0;
    assert_eq!(invalid(surface.validate()), "alpha, beta");
    // Ψ + Φ + K = 0 on pitch leaves no reaching law there.
    let mut reaching = base;
    reaching.reaching.proportional.y = 0.0;
    reaching.reaching.power.y = 0.0;
    assert_eq!(invalid(reaching.validate()), "psi, phi, switching");
    // An f32 band of 1e-30: ε^(r-2) = 1e-30^(-13/9) overflows, so l2 is -inf.
    let mut band = SlidingModeParams::<f32, 7>::gftsmc();
    band.surface.singularity_band = 1e-30;
    assert_eq!(invalid(band.validate()), "singularity_band");
    assert!(SlidingMode::new(band).is_err());
    let law = SlidingMode::<f64, 7>::new(base).expect("valid");
    assert_eq!(law.params(), &base);
    // p > q strictly: q/p = 1 would make the terminal term linear.
    let mut equal = base;
    (equal.surface.q, equal.surface.p) = (5, 5);
    assert_eq!(invalid(equal.validate()), "p, q");
    // Any one reaching gain suffices on an axis.
    for (psi, phi, k) in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)] {
        let mut one = base;
        one.reaching.proportional.x = psi;
        one.reaching.power.x = phi;
        one.reaching.switching.x = k;
        assert!(
            one.validate().is_ok(),
            "psi {psi}, phi {phi}, switching {k}"
        );
    }
    // The band must be finite and positive: at +inf both band constants would be 0 (finite),
    // at 0 they overflow; each is refused by the first check, with its own message.
    for band in [f64::INFINITY, 0.0, -1e-3] {
        let mut p = base;
        p.surface.singularity_band = band;
        assert_eq!(
            p.validate(),
            Err(Error::invalid("singularity_band", "finite and > 0")),
            "band {band}"
        );
    }
}

#[test]
fn differentiator_validation_names_each_parameter() {
    for speed in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let p = TdParams {
            speed,
            filter_factor: 1.0,
        };
        assert_eq!(invalid(p.validate()), "speed");
    }
    // r·h0 at the longest step (1 s) must be finite: 1e300·1e10 is not.
    let p = TdParams {
        speed: 1e300,
        filter_factor: 1e10,
    };
    assert_eq!(invalid(p.validate()), "speed, filter_factor");
    // The cascade checks both stages, and a sliding-mode law its cascade.
    let bad = TdParams::new(0.0);
    let good = TwoStageParams::<f64>::default();
    for cascade in [
        TwoStageParams { first: bad, ..good },
        TwoStageParams {
            second: bad,
            ..good
        },
    ] {
        assert_eq!(invalid(cascade.validate()), "speed");
        let law = SlidingModeParams::<f64, 7> {
            differentiator: cascade,
            ..SlidingModeParams::nnftsmc()
        };
        assert_eq!(invalid(law.validate()), "speed");
    }
    assert!(good.validate().is_ok());
    // Built directly, the cascade rejects a bad stage, first or second.
    assert!(TwoStageDifferentiator::new(TwoStageParams { first: bad, ..good }).is_err());
    assert!(
        TwoStageDifferentiator::new(TwoStageParams {
            second: bad,
            ..good
        })
        .is_err()
    );
}

#[test]
fn loop_validation_names_each_signal() {
    let base = loop_params::<f64>(Signal3::zero(), Signal3::zero());
    let mut window = base;
    window.disturbance = Signal3::uniform(AxisSignal::windowed(
        Waveform::zero(),
        Waveform::sine(1.0, 1.0),
        f64::NAN,
        1.0,
    ));
    assert_eq!(invalid(window.validate()), "disturbance");
    let mut noise = base;
    noise.noise = NoiseParams {
        rate_amplitude: -1e-3,
        ..NoiseParams::default()
    };
    assert_eq!(invalid(noise.validate()), "noise.rate_amplitude");
    let mut amplitude = base;
    amplitude.reference = Signal3::uniform(AxisSignal::always(Waveform::sine(f64::NAN, 1.0)));
    assert_eq!(invalid(amplitude.validate()), "reference");
}

/// A PID whose proportional term overflows at the second sample (Kp = 1e308, e =
/// sin(π·1e-3)·1000 = 3.14, Kp e = 3.1e308): the step fails with the term's name, and
/// controller, plant and time are those before it.
#[test]
fn failing_controller_leaves_the_loop_unchanged() {
    let pid = Pid::new(PidParams {
        kp: Vector3::repeat(1e308),
        ki: Vector3::zeros(),
        kd: Vector3::zeros(),
        ..PidParams::default()
    })
    .expect("valid PID");
    let reference = Signal3::uniform(AxisSignal::always(Waveform::sine(1000.0, 0.5)));
    let params = loop_params(reference, Signal3::zero());
    let mut closed = ClosedLoop::new(default_plant(), pid, params).expect("loop");
    closed.step().expect("e = 0 at t = 0");
    let before = closed.clone();
    assert_eq!(
        closed.step().map(|_| ()),
        Err(Error::NonFinite {
            name: "proportional"
        })
    );
    assert_eq!(closed.controller(), before.controller());
    assert_eq!(closed.plant().state(), before.plant().state());
    assert_eq!(closed.time(), before.time());
    assert_eq!(closed.params(), &params);
}

#[test]
fn error_messages_read_as_documented() {
    let cases = [
        (
            Error::invalid("kp", ">= 0"),
            "invalid parameter `kp`: must be >= 0",
        ),
        (
            Error::NonFinite { name: "torque" },
            "non-finite value in `torque`",
        ),
        (
            Error::OutOfRange { name: "rates" },
            "value in `rates` exceeds the largest accepted magnitude (half the square root of \
             the largest finite float)",
        ),
        (
            Error::InvalidStep { name: "dt" },
            "invalid step `dt`: must be finite and > 0 (and at most 1 s for a controller)",
        ),
        (
            Error::GimbalLock,
            "gimbal lock: |cos(roll)| is below `gimbal_lock_margin`, G(theta) is singular",
        ),
    ];
    for (error, message) in cases {
        assert_eq!(error.to_string(), message);
    }
}

#[test]
fn only_nnftsmc_has_a_network() {
    let pid = AnyController::<f64, 7>::Pid(Pid::new(PidParams::default()).expect("valid"));
    assert!(pid.network().is_none());
    let gftsmc = AnyController::SlidingMode(
        SlidingMode::<f64, 7>::new(SlidingModeParams::gftsmc()).unwrap(),
    );
    assert!(gftsmc.network().is_none());
    let nnftsmc = AnyController::SlidingMode(
        SlidingMode::<f64, 7>::new(SlidingModeParams::nnftsmc()).unwrap(),
    );
    let network = nnftsmc.network().expect("NNFTSMC has a network");
    assert_eq!(
        network.weights(),
        &gimbalctl_core::nalgebra::SMatrix::<f64, 7, 3>::zeros()
    );
}

/// A sine `A sin(ωt + φ)` (A = 2, ω = π, φ = 0) at t = 0.1: the k-th derivative is
/// `A ω^k sin(ωt + kπ/2)`, so -2π² sin(0.1π), -2π³ cos(0.1π), 2π⁴ sin(0.1π), 2π⁵ cos(0.1π).
#[test]
fn sine_derivatives_of_every_order() {
    let w = Waveform::sine(2.0, 0.5);
    let (s, c) = ((0.1 * PI).sin(), (0.1 * PI).cos());
    let expected = [
        2.0 * s,
        2.0 * PI * c,
        -2.0 * PI.powi(2) * s,
        -2.0 * PI.powi(3) * c,
        2.0 * PI.powi(4) * s,
        2.0 * PI.powi(5) * c,
    ];
    for (order, value) in expected.into_iter().enumerate() {
        let got = w.derivative(0.1, order as u32);
        assert!(
            (got - value).abs() <= 1e-12 * value.abs(),
            "order {order}: {got} vs {value}"
        );
    }
}

/// Three samples, e = (1, -2, 0.5)·(1, 1, 1), u = (0, 3, -1) on roll only, dt = 0.1, settling at
/// 0.15 s: IAE sum 3.5, ISE sum 5.25, variation |3 - 0| + |-1 - 3| = 7 (roll; 0 elsewhere),
/// peak torque 3, the settled maximum |e| over t ≥ 0.15 (t = 0.2 only) 0.5.
#[test]
fn metrics_by_name_and_variation() {
    let mut acc = MetricsAccumulator::<f64>::new(0.15);
    for (k, (e, u)) in [(1.0, 0.0), (-2.0, 3.0), (0.5, -1.0)]
        .into_iter()
        .enumerate()
    {
        acc.add(
            0.1 * k as f64,
            &Vector3::repeat(e),
            &Vector3::new(u, 0.0, 0.0),
            &[false; 3],
        );
    }
    assert_eq!(acc.variation(), Vector3::new(7.0, 0.0, 0.0));
    let named = acc.finish(0.1).named();
    let get = |name: &str| named.iter().find(|(n, _)| *n == name).expect(name).1;
    assert_eq!(get("iae_sum"), Vector3::repeat(3.5));
    assert_eq!(get("ise_sum"), Vector3::repeat(5.25));
    assert_eq!(get("chattering"), Vector3::new(7.0, 0.0, 0.0));
    assert_eq!(get("peak_torque"), Vector3::new(3.0, 0.0, 0.0));
    assert_eq!(get("max_error_settled"), Vector3::repeat(0.5));
    assert_eq!(named.len(), 11);
    assert!(LoopParams::<f64>::sine_tracking().validate().is_ok());
}

/// A finite torque whose acceleration overflows (1e308 N·m on pitch: 1e308 / JPyy = 9e309):
/// the step fails as non-finite and the plant stays where it was.
#[test]
fn overflowing_plant_step_leaves_the_state() {
    let mut plant = default_plant::<f64>();
    let before = *plant.state();
    let result = plant.step(&Vector3::new(0.0, 1e308, 0.0), 0.0, 1e-3, |_| {
        Vector3::zeros()
    });
    assert!(matches!(result, Err(Error::NonFinite { .. })), "{result:?}");
    assert_eq!(plant.state(), &before);
}

/// Fixed sub-steps with smooth friction, roll 5e-3 rad short of 90° turning at 10 rad/s: the
/// first stage of the 1 ms RK4 step is fine (|cos θR| = 5e-3), the second sits at θR + h/2·10 =
/// 90°, where |cos θR| is below the margin 1e-4: the stage's dynamics fail with gimbal lock and
/// the plant stays where it was.
#[test]
fn gimbal_lock_inside_a_sub_step_leaves_the_state() {
    let params = PlantParams {
        friction: FrictionParams {
            model: FrictionModel::Smooth,
            ..FrictionParams::default()
        },
        stepping: Stepping::Fixed,
        substeps: 1,
        ..PlantParams::default()
    };
    let initial = PlantState {
        angles: Vector3::new(PI / 2.0 - 5e-3, 0.0, 0.0),
        rates: Vector3::new(10.0, 0.0, 0.0),
    };
    let mut plant = Plant::new(params, initial).expect("valid plant");
    let result = plant.step(&Vector3::zeros(), 0.0, 1e-3, |_| Vector3::zeros());
    assert_eq!(result, Err(Error::GimbalLock));
    assert_eq!(plant.state(), &initial);
}

/// A signal anchored at t = 0.3 s (2 sin(πt) on every axis): its time, value, first derivative
/// and a value 0.2 ms later against the closed forms, to rounding.
#[test]
fn anchored_signal_reads_the_closed_form() {
    let prepared = gimbalctl_core::PreparedSignal::new(Signal3::uniform(AxisSignal::always(
        Waveform::sine(2.0, 0.5),
    )));
    let t = 0.3;
    let anchored = prepared.anchored(t);
    assert_eq!(anchored.time(), t);
    let close = |got: Vector3<f64>, want: f64| (got - Vector3::repeat(want)).amax() < 1e-13;
    assert!(close(anchored.value(), 2.0 * (PI * t).sin()));
    assert!(close(anchored.derivative(1), 2.0 * PI * (PI * t).cos()));
    assert!(close(
        anchored.value_at(t + 2e-4),
        2.0 * (PI * (t + 2e-4)).sin()
    ));
}

#[test]
fn a_step_that_is_not_positive_and_finite_is_refused_and_leaves_the_state() {
    let mut plant = Plant::<f64>::new(
        PlantParams::default(),
        PlantState {
            angles: Vector3::new(0.1, -0.2, 0.3),
            rates: Vector3::new(1.0, -0.5, 0.25),
        },
    )
    .unwrap();
    let before = *plant.state();
    for dt in [0.0, -0.0, -1e-3, f64::NAN, f64::INFINITY] {
        let result = plant.step(&Vector3::new(0.5, 0.0, 0.0), 0.0, dt, |_| Vector3::zeros());
        assert_eq!(result, Err(Error::InvalidStep { name: "dt" }), "dt = {dt}");
        assert_eq!(*plant.state(), before);
    }
    assert!(
        plant
            .step(&Vector3::zeros(), 0.0, 1e-3, |_| Vector3::zeros())
            .is_ok()
    );
    assert_ne!(*plant.state(), before);
}
