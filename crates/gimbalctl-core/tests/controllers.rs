//! Controller behaviour against closed forms and invariants: the GFTSMC reaching law (eq. 22),
//! PID anti-windup, reset and the torque limit, at `f32` and `f64`.

mod common;

use common::{
    all_controllers, assert_bitwise_eq, default_plant, f64_of, loop_params, plant_with,
    proptest_config, run, samples_in, sine_reference, vector,
};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    AxisSignal, ClosedLoop, Controller, FrictionParams, LoopParams, Measurement, NoiseKind,
    NoiseParams, Pid, PidParams, PlantParams, PlantState, RbfParams, Real, Reference,
    ReferenceDerivatives, SensorParams, Signal3, SlidingMode, SlidingModeParams, TorqueLimit,
    Vector3, Waveform,
};
use proptest::prelude::*;

/// Time for `ṡ = -Ψ s - Φ sig^(n/m)(s)` to bring `|s|` to zero from `s` (eq. 22):
/// `m / (Ψ (m - n)) · ln((Ψ |s|^((m-n)/m) + Φ) / Φ)`.
fn reaching_time(s: f64, psi: f64, phi: f64, n: f64, m: f64) -> f64 {
    m / (psi * (m - n)) * ((psi * s.abs().powf((m - n) / m) + phi) / phi).ln()
}

/// Reaching law of GFTSMC on the exact model: the controller's nominal platform is the plant's,
/// the plant is frictionless, no disturbance or noise, reference zero with exact derivatives,
/// 10 kHz control with 4 plant sub-steps. Each axis starts with an error and a rate of the same
/// sign (s0 = 2.08, -1.64, 1.91 rad/s); the time at which |s_i| first falls below
/// s_th = 1e-3 rad/s must match `t(s0) - t(s_th)` (0.110, 0.131, 0.240 s) with that axis's Ψ_i, Φ_i.
/// Measured: the simulation is early by 2.5, 1.6, 1.1 sample times, shrinking in proportion to dt
/// (at dt = 2e-4 and 5e-5: 4.5e-4/1.0e-4 s on roll), the zero-order hold's O(dt) lead plus
/// observing the crossing on the sample grid. Tolerance: 4 sample times (4e-4 s, 0.4 % of the roll
/// time). Without the power term the roll time would be 0.167 s; with a sign error no crossing.
fn reaching_law_matches_closed_form<T: Real>() {
    let dt = 1e-4;
    let mut params = SlidingModeParams::<T>::gftsmc();
    params.surface.singularity_band = lit(1e-6);
    let plant_params = PlantParams {
        friction: FrictionParams::frictionless(),
        substeps: 4,
        ..PlantParams::default()
    };
    params.nominal = plant_params.platform;
    let initial = PlantState {
        angles: Vector3::new(lit(0.2), lit(-0.15), lit(0.1)),
        rates: Vector3::new(lit(1.0), lit(-0.5), lit(0.8)),
    };
    let lp = LoopParams {
        reference: Signal3::zero(),
        disturbance: Signal3::zero(),
        base_motion: Signal3::zero(),
        noise: NoiseParams::default(),
        sensors: SensorParams::default(),
        sample_time: lit(dt),
        reference_derivatives: ReferenceDerivatives::Exact,
    };
    let controller = SlidingMode::new(params).expect("valid GFTSMC");
    let mut closed_loop =
        ClosedLoop::new(plant_with(plant_params, initial), controller, lp).expect("valid loop");
    let samples = run(&mut closed_loop, 6000);
    let threshold = 1e-3;
    let (n, m) = (f64::from(params.reaching.n), f64::from(params.reaching.m));
    for i in 0..3 {
        let s0 = f64_of(samples[0].output.surface[i]);
        let crossing = samples
            .iter()
            .position(|s| f64_of(s.output.surface[i]).abs() < threshold)
            .unwrap_or_else(|| panic!("axis {i}: |s| never fell below {threshold}"));
        let simulated = crossing as f64 * dt;
        let (psi, phi) = (
            f64_of(params.reaching.proportional[i]),
            f64_of(params.reaching.power[i]),
        );
        let expected = reaching_time(s0, psi, phi, n, m) - reaching_time(threshold, psi, phi, n, m);
        println!("axis {i}: s0 = {s0:.4}, simulated {simulated:.5} s, closed form {expected:.5} s");
        assert!(
            (simulated - expected).abs() <= 4.0 * dt,
            "axis {i}: reaching time {simulated} s vs {expected} s"
        );
        // s keeps its sign until it reaches the band: no overshoot past zero before the threshold.
        assert!(
            samples[..crossing]
                .iter()
                .all(|s| f64_of(s.output.surface[i]) * s0 > 0.0)
        );
    }
}

#[test]
fn reaching_law_matches_closed_form_f64() {
    reaching_law_matches_closed_form::<f64>();
}

#[test]
fn reaching_law_matches_closed_form_f32() {
    reaching_law_matches_closed_form::<f32>();
}

/// PID with `|T| ≤ 0.2 N·m`, driven directly through `Controller::update` at 1 kHz.
fn limited_pid<T: Real>() -> Pid<T> {
    Pid::new(PidParams {
        torque_limit: TorqueLimit::uniform(lit(0.2)),
        ..PidParams::default()
    })
    .expect("valid PID")
}

/// Anti-windup against synthetic measurements: the platform held at rest at zero while the
/// reference asks for `error` for 10 s. Every sample: |integral_i| ≤ 0.2 and |T_i| ≤ 0.2 (exact,
/// the limit is a clamp). At the end every axis pushes at the limit: within one integral increment
/// (ki·|e|·dt ≤ 1.1e-3 N·m, tolerance 2e-3 N·m) for the small errors, where conditional
/// integration holds the output just below it, and saturated for the large one. Then the error is
/// removed, or reversed: within 2 samples (measured: the first) no axis may push in the old
/// direction with more than 0.9 of the limit. A PID that integrated through saturation would carry
/// ki·|e|·10 s (6.3 N·m on roll for e = 5 mrad) and stay at the limit for ~10 s.
fn pid_does_not_wind_up<T: Real>() {
    let dt: T = lit(1e-3);
    let limit = 0.2;
    let at_rest = Measurement::at_rest(Vector3::zeros());
    // Small errors (P alone below the limit: the integral does build up to the remainder) and a
    // large one (P alone saturates from the first sample).
    let errors = [
        Vector3::new(lit(0.005), lit(-0.004), lit(0.003)),
        Vector3::new(lit(1.0), lit(-1.0), lit(1.0)),
    ];
    for error in errors {
        for after in [Vector3::zeros(), -error] {
            let mut pid = limited_pid::<T>();
            let mut last = None;
            for _ in 0..10_000 {
                let out = pid
                    .update(&at_rest, &Reference::angles(error), dt)
                    .expect("update");
                // Compared in T: the limit is a clamp to the T value of 0.2.
                let within = |v: &Vector3<T>| v.iter().all(|x| x.abs() <= lit::<T>(limit));
                assert!(
                    within(&out.integral),
                    "integral {:?} beyond the limit",
                    out.integral
                );
                assert!(
                    within(&out.torque),
                    "torque {:?} beyond the limit",
                    out.torque
                );
                last = Some(out.torque);
            }
            let pushed = last.expect("ran");
            for i in 0..3 {
                let t = f64_of(pushed[i]);
                assert!(
                    t.abs() >= limit - 2e-3,
                    "axis {i}: {t} N·m is not at the limit after 10 s"
                );
            }
            let released = (1..=5).find(|_| {
                let out = pid
                    .update(&at_rest, &Reference::angles(after), dt)
                    .expect("update");
                (0..3).all(|i| f64_of(out.torque[i] * pushed[i].signum()) < 0.9 * limit)
            });
            println!("error {error:?} → {after:?}: released after {released:?} samples");
            assert!(
                matches!(released, Some(k) if k <= 2),
                "still at the limit after the error changed"
            );
        }
    }
}

#[test]
fn pid_does_not_wind_up_f64() {
    pid_does_not_wind_up::<f64>();
}

#[test]
fn pid_does_not_wind_up_f32() {
    pid_does_not_wind_up::<f32>();
}

/// Largest overshoot over the axes of a 0.2 rad step on every axis (default plant, 2 s), as a
/// fraction of the step, and the number of samples with a saturated axis.
fn step_overshoot<T: Real>(params: PidParams<T>) -> (f64, usize) {
    let step = 0.2;
    let reference = Signal3::uniform(AxisSignal::always(Waveform::constant(lit(step))));
    let lp = loop_params(reference, Signal3::zero());
    let mut closed_loop =
        ClosedLoop::new(default_plant(), Pid::new(params).expect("valid PID"), lp).expect("loop");
    let samples = run(&mut closed_loop, samples_in(2.0));
    let peak = samples
        .iter()
        .map(|s| {
            s.state
                .angles
                .iter()
                .map(|a| f64_of(*a))
                .fold(f64::MIN, f64::max)
        })
        .fold(f64::MIN, f64::max);
    let saturated = samples
        .iter()
        .filter(|s| s.output.saturated.iter().any(|b| *b))
        .count();
    (peak / step - 1.0, saturated)
}

/// A torque-limited step response overshoots no more than the unlimited one plus 2 points of the
/// step. Measured: unlimited 23.7 % (the integral zero of the pole-placement design), limited to
/// 0.2 N·m 2.4 % with 719 saturated samples (an integral that kept growing through those samples
/// would have to be unwound by an overshoot).
fn limited_step_does_not_overshoot_more<T: Real>() {
    let (unlimited, _) = step_overshoot::<T>(PidParams::default());
    let (limited, saturated) = step_overshoot::<T>(PidParams {
        torque_limit: TorqueLimit::uniform(lit(0.2)),
        ..PidParams::default()
    });
    println!(
        "overshoot unlimited {unlimited:.4}, limited {limited:.4} ({saturated} saturated samples)"
    );
    assert!(
        saturated > 100,
        "the limit should be active during the step, {saturated} samples"
    );
    assert!(
        limited <= unlimited + 0.02,
        "limited overshoot {limited:.4} vs unlimited {unlimited:.4}"
    );
}

#[test]
fn limited_step_does_not_overshoot_more_f64() {
    limited_step_does_not_overshoot_more::<f64>();
}

#[test]
fn limited_step_does_not_overshoot_more_f32() {
    limited_step_does_not_overshoot_more::<f32>();
}

/// A synthetic measurement and reference at sample `k` (1 kHz): a moving platform and the sine
/// reference, so that every controller's state (integral, filter, differentiator, network) moves.
fn synthetic<T: Real>(k: usize) -> (Measurement<T>, Reference<T>) {
    let t = k as f64 * 1e-3;
    let angles = Vector3::from_fn(|i, _| lit(0.3 * (2.0 * t + i as f64).sin()));
    let rates = Vector3::from_fn(|i, _| lit(0.6 * (2.0 * t + i as f64).cos()));
    (
        Measurement { angles, rates },
        Reference::angles(sine_reference::<T>().value(lit(t))),
    )
}

/// `reset()` restores the first output exactly (bitwise equal `ControlOutput`) for every
/// controller after 300 updates; without the reset the same input gives a different output (so
/// the state did move and the comparison can fail).
fn reset_restores_the_first_output<T: Real>() {
    let dt: T = lit(1e-3);
    let (m0, r0) = synthetic::<T>(0);
    for (name, mut controller) in all_controllers::<T>() {
        let first = controller.update(&m0, &r0, dt).expect("update");
        for k in 1..300 {
            let (m, r) = synthetic::<T>(k);
            controller.update(&m, &r, dt).expect("update");
        }
        let mut stale = controller;
        assert_ne!(
            stale.update(&m0, &r0, dt).expect("update"),
            first,
            "{name}: state did not move"
        );
        controller.reset();
        let again = controller.update(&m0, &r0, dt).expect("update");
        assert_bitwise_eq(&again, &first, name);
    }
}

#[test]
fn reset_restores_the_first_output_f64() {
    reset_restores_the_first_output::<f64>();
}

#[test]
fn reset_restores_the_first_output_f32() {
    reset_restores_the_first_output::<f32>();
}

/// `ClosedLoop::reset` replays a noisy run bit for bit (100 samples of section 5.2 with uniform
/// measurement noise, every controller).
fn closed_loop_reset_replays_the_run<T: Real>() {
    let mut lp = common::sine_tracking::<T>();
    lp.noise = NoiseParams {
        angle_amplitude: lit(1e-3),
        rate_amplitude: lit(1e-2),
        kind: NoiseKind::Uniform,
        seed: 7,
    };
    for (name, controller) in all_controllers::<T>() {
        let mut closed_loop = ClosedLoop::new(default_plant(), controller, lp).expect("loop");
        let first = run(&mut closed_loop, 100);
        closed_loop.reset();
        let again = run(&mut closed_loop, 100);
        assert_bitwise_eq(&again, &first, name);
    }
}

#[test]
fn closed_loop_reset_replays_the_run_f64() {
    closed_loop_reset_replays_the_run::<f64>();
}

#[test]
fn closed_loop_reset_replays_the_run_f32() {
    closed_loop_reset_replays_the_run::<f32>();
}

/// Random sliding-mode gains, limits and inputs.
#[derive(Debug, Clone)]
struct SlidingCase {
    alpha: [f64; 3],
    beta: [f64; 3],
    psi: [f64; 3],
    phi: [f64; 3],
    switching: [f64; 3],
    boundary_layer: f64,
    /// Torque limit as a fraction of the first unlimited torque, per axis.
    limit: [f64; 3],
    network: bool,
    inputs: Vec<([f64; 3], [f64; 3], [f64; 3])>,
}

fn axis(range: core::ops::Range<f64>) -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(range)
}

/// Measured angles (roll within ±1.4 rad, clear of the lock), rates, reference angles.
fn inputs() -> impl Strategy<Value = Vec<([f64; 3], [f64; 3], [f64; 3])>> {
    let angles = (-1.4f64..1.4, -3.0f64..3.0, -3.0f64..3.0).prop_map(|(a, b, c)| [a, b, c]);
    prop::collection::vec((angles, axis(-10.0..10.0), axis(-2.0..2.0)), 1..8)
}

fn sliding_case() -> impl Strategy<Value = SlidingCase> {
    (
        (
            axis(0.01..20.0),
            axis(0.0..20.0),
            axis(0.0..100.0),
            axis(0.0..10.0),
            axis(0.01..50.0),
        ),
        (0.0f64..0.1, axis(0.1..0.9), any::<bool>(), inputs()),
    )
        .prop_map(
            |((alpha, beta, psi, phi, switching), (boundary_layer, limit, network, inputs))| {
                SlidingCase {
                    alpha,
                    beta,
                    psi,
                    phi,
                    switching,
                    boundary_layer,
                    limit,
                    network,
                    inputs,
                }
            },
        )
}

/// The torque limit reached and held. `limited(limit)` builds the controller with a limit (None:
/// unlimited). The limit is `fraction` of `drive`, a part of the unlimited controller's first
/// output that the limited one puts out in full (the whole torque of a sliding-mode controller;
/// the proportional term of a PID, whose integral anti-windup may hold back), so the first update
/// must saturate every axis: torque exactly `±limit` with the sign of `drive`.
/// Over the rest of the inputs, `|T_i| ≤ limit_i` (exact: a clamp), and the torque is the clamp
/// of the output's own terms, saturated exactly where they exceed the limit. Cases whose `drive`
/// is below 1e-6 N·m on some axis (gains near zero) are rejected; a controller that put out no
/// torque would reject them all and fail.
fn check_limit<T: Real, C: Controller<T>>(
    limited: impl Fn(Option<Vector3<T>>) -> Result<C, TestCaseError>,
    drive: impl Fn(&gimbalctl_core::ControlOutput<T>) -> Vector3<T>,
    terms: impl Fn(&gimbalctl_core::ControlOutput<T>) -> Vector3<T>,
    fraction: [f64; 3],
    inputs: &[([f64; 3], [f64; 3], [f64; 3])],
) -> Result<(), TestCaseError> {
    let update = |controller: &mut C,
                  (angles, rates, reference): &([f64; 3], [f64; 3], [f64; 3])| {
        let measurement = Measurement {
            angles: vector(*angles),
            rates: vector(*rates),
        };
        controller
            .update(
                &measurement,
                &Reference::angles(vector(*reference)),
                lit(1e-3),
            )
            .map_err(|e| TestCaseError::fail(format!("{e}")))
    };
    let first = drive(&update(&mut limited(None)?, &inputs[0])?);
    prop_assume!(first.iter().all(|t| f64_of(*t).abs() > 1e-6));
    let limit = Vector3::from_fn(|i, _| first[i].abs() * lit(fraction[i]));
    let mut controller = limited(Some(limit))?;
    for (k, input) in inputs.iter().enumerate() {
        let out = update(&mut controller, input)?;
        let wanted = terms(&out);
        for i in 0..3 {
            prop_assert!(
                out.torque[i].abs() <= limit[i],
                "axis {i}: |T| = {:?} > {:?}",
                out.torque[i],
                limit[i]
            );
            prop_assert_eq!(out.torque[i], wanted[i].clamp(-limit[i], limit[i]));
            prop_assert_eq!(out.saturated[i], wanted[i].abs() > limit[i]);
            if k == 0 {
                prop_assert!(out.saturated[i], "axis {i}: the first update must saturate");
                prop_assert_eq!(out.torque[i], limit[i] * first[i].signum());
            }
        }
    }
    Ok(())
}

fn sliding_limit_holds<T: Real>(case: &SlidingCase) -> Result<(), TestCaseError> {
    let mut params = SlidingModeParams::<T>::gftsmc();
    params.surface.linear = vector(case.alpha);
    params.surface.terminal = vector(case.beta);
    params.reaching.proportional = vector(case.psi);
    params.reaching.power = vector(case.phi);
    params.reaching.switching = vector(case.switching);
    params.reaching.boundary_layer = lit(case.boundary_layer);
    params.network = case.network.then(RbfParams::default);
    let build = |limit: Option<Vector3<T>>| {
        SlidingMode::new(SlidingModeParams {
            torque_limit: TorqueLimit(limit),
            ..params
        })
        .map_err(|e| TestCaseError::fail(format!("{e}")))
    };
    let terms = |o: &gimbalctl_core::ControlOutput<T>| o.equivalent + o.reaching + o.compensation;
    check_limit(build, |o| o.torque, terms, case.limit, &case.inputs)
}

fn pid_limit_holds<T: Real>(
    gains: ([f64; 3], [f64; 3], [f64; 3], f64),
    fraction: [f64; 3],
    inputs: &[([f64; 3], [f64; 3], [f64; 3])],
) -> Result<(), TestCaseError> {
    let (kp, ki, kd, filter) = gains;
    let build = |limit: Option<Vector3<T>>| {
        Pid::new(PidParams {
            kp: vector(kp),
            ki: vector(ki),
            kd: vector(kd),
            derivative_filter: lit(filter),
            torque_limit: TorqueLimit(limit),
            ..PidParams::default()
        })
        .map_err(|e| TestCaseError::fail(format!("{e}")))
    };
    let terms = |o: &gimbalctl_core::ControlOutput<T>| o.proportional + o.integral + o.derivative;
    check_limit(build, |o| o.proportional, terms, fraction, inputs)
}

fn pid_gains() -> impl Strategy<Value = ([f64; 3], [f64; 3], [f64; 3], f64)> {
    (
        axis(0.0..100.0),
        axis(0.0..1000.0),
        axis(0.0..10.0),
        0.0f64..0.05,
    )
}

proptest! {
    #![proptest_config(proptest_config(256))]

    /// The limit reached and held (see `check_limit`) for random sliding-mode gains (with and
    /// without the network), limits and inputs (tolerance: none, the limit is a clamp).
    #[test]
    fn sliding_mode_respects_the_torque_limit_f64(case in sliding_case()) {
        sliding_limit_holds::<f64>(&case)?;
    }

    #[test]
    fn sliding_mode_respects_the_torque_limit_f32(case in sliding_case()) {
        sliding_limit_holds::<f32>(&case)?;
    }

    /// The same for random PID gains, filter constants, limits and inputs.
    #[test]
    fn pid_respects_the_torque_limit_f64(gains in pid_gains(), fraction in axis(0.1..0.9), inputs in inputs()) {
        pid_limit_holds::<f64>(gains, fraction, &inputs)?;
    }

    #[test]
    fn pid_respects_the_torque_limit_f32(gains in pid_gains(), fraction in axis(0.1..0.9), inputs in inputs()) {
        pid_limit_holds::<f32>(gains, fraction, &inputs)?;
    }
}
