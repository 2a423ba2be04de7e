//! Scenario builders and small numeric helpers shared by the integration tests.
//!
//! Every test crate that declares `mod common;` compiles this file on its own and uses only part
//! of it, hence the `dead_code` allowance.
#![allow(dead_code)]

use gimbalctl_core::math::lit;
use gimbalctl_core::{
    AnyController, ClosedLoop, ControlOutput, Controller, Error, LoopParams, NoiseParams, Pid,
    PidParams, Plant, PlantParams, PlantState, Real, ReferenceDerivatives, Sample, SensorParams,
    Signal3, SlidingMode, SlidingModeParams, Vector3, Waveform,
};

/// The parameter an `InvalidParameter` error names; any other result fails the test.
pub fn invalid(result: Result<(), Error>) -> &'static str {
    match result {
        Err(Error::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

/// Control sample time of section 5 (1 kHz), s.
pub const SAMPLE_TIME: f64 = 1e-3;

/// Length of the section-5 runs, s.
pub const RUN_TIME: f64 = 5.0;

/// `sin(πt)`: a 0.5 Hz unit sine.
pub fn sin_pi_t<T: Real>(amplitude: f64) -> Waveform<T> {
    Waveform::sine(lit(amplitude), lit(0.5))
}

/// Section 5.2 reference: `xd = sin(πt)` on each axis, rad.
pub fn sine_reference<T: Real>() -> Signal3<T> {
    LoopParams::sine_tracking().reference
}

/// Loop parameters at 1 kHz, no noise, the controller deriving the reference derivatives.
pub fn loop_params<T: Real>(reference: Signal3<T>, disturbance: Signal3<T>) -> LoopParams<T> {
    LoopParams {
        reference,
        disturbance,
        base_motion: Signal3::zero(),
        noise: NoiseParams::default(),
        sensors: SensorParams::default(),
        sample_time: lit(SAMPLE_TIME),
        reference_derivatives: ReferenceDerivatives::Controller,
    }
}

/// Section 5.2: sine tracking (the core's preset).
pub fn sine_tracking<T: Real>() -> LoopParams<T> {
    LoopParams::sine_tracking()
}

/// Section 5.3: attitude locking (the core's preset).
pub fn attitude_locking<T: Real>() -> LoopParams<T> {
    LoopParams::attitude_locking()
}

/// The default plant (Table 1, stick-slip friction, RK4, 10 sub-steps) at rest at zero.
pub fn default_plant<T: Real>() -> Plant<T> {
    plant_with(PlantParams::default(), PlantState::default())
}

/// A plant from `params` and `initial`, which must be valid.
pub fn plant_with<T: Real>(params: PlantParams<T>, initial: PlantState<T>) -> Plant<T> {
    Plant::new(params, initial).expect("valid plant")
}

/// The SMC baseline of the comparison: `c = 10`, `K = 10`, boundary layer 0.05.
pub fn smc_params<T: Real>() -> SlidingModeParams<T> {
    SlidingModeParams::smc(
        Vector3::repeat(lit(10.0)),
        Vector3::repeat(lit(10.0)),
        lit(0.05),
    )
}

/// The FTSMC baseline of the comparison: `β = 10`, `K = 10`, boundary layer 0.05.
pub fn ftsmc_params<T: Real>() -> SlidingModeParams<T> {
    SlidingModeParams::ftsmc(
        Vector3::repeat(lit(10.0)),
        Vector3::repeat(lit(10.0)),
        lit(0.05),
    )
}

/// The five controllers of the comparison with their names: PID, SMC, FTSMC, GFTSMC, NNFTSMC.
pub fn all_controllers<T: Real>() -> [(&'static str, AnyController<T>); 5] {
    let sliding = |p: SlidingModeParams<T>| {
        AnyController::SlidingMode(SlidingMode::new(p).expect("valid sliding-mode params"))
    };
    [
        (
            "PID",
            AnyController::Pid(Pid::new(PidParams::default()).expect("valid PID params")),
        ),
        ("SMC", sliding(smc_params())),
        ("FTSMC", sliding(ftsmc_params())),
        ("GFTSMC", sliding(SlidingModeParams::gftsmc())),
        ("NNFTSMC", sliding(SlidingModeParams::nnftsmc())),
    ]
}

/// Steps `closed_loop` `samples` times and returns every sample; panics on a loop error.
pub fn run<T: Real, C: Controller<T>>(
    closed_loop: &mut ClosedLoop<T, C>,
    samples: usize,
) -> Vec<Sample<T>> {
    (0..samples)
        .map(|k| {
            closed_loop
                .step()
                .unwrap_or_else(|e| panic!("loop failed at sample {k}: {e}"))
        })
        .collect()
}

/// Number of samples in `seconds` at [`SAMPLE_TIME`].
pub fn samples_in(seconds: f64) -> usize {
    (seconds / SAMPLE_TIME).round() as usize
}

/// The scalar as an `f64` (exact for both `f32` and `f64`).
pub fn f64_of<T: Real>(value: T) -> f64 {
    nalgebra::try_convert::<T, f64>(value).expect("f32 and f64 convert to f64")
}

/// A 3-vector of the scalar type from `f64` entries.
pub fn vector<T: Real>(v: [f64; 3]) -> Vector3<T> {
    Vector3::new(lit(v[0]), lit(v[1]), lit(v[2]))
}

/// Largest absolute value of a sequence (0 when empty).
pub fn largest_abs(values: &[f64]) -> f64 {
    values.iter().map(|v| v.abs()).fold(0.0, f64::max)
}

/// Largest absolute entry of a 3-vector, as `f64`.
pub fn max_abs<T: Real>(v: &Vector3<T>) -> f64 {
    v.iter().map(|x| f64_of(*x).abs()).fold(0.0, f64::max)
}

/// Largest `|xd - x1|` over the samples, rad.
pub fn max_angle_error<T: Real>(samples: &[Sample<T>]) -> f64 {
    samples
        .iter()
        .map(|s| max_abs(&(s.reference - s.state.angles)))
        .fold(0.0, f64::max)
}

/// Root mean square of a sequence.
pub fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, count) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (sum / count as f64).sqrt()
}

/// Machine epsilon of the scalar type, as `f64`.
pub fn eps<T: Real>() -> f64 {
    if core::mem::size_of::<T>() == 4 {
        f64::from(f32::EPSILON)
    } else {
        f64::EPSILON
    }
}

/// A proptest configuration with `cases` cases that writes no regression files into the tree.
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        cases,
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}

/// Asserts `|actual - expected| <= tolerance`, naming `what` in the failure message.
#[track_caller]
pub fn assert_within(actual: f64, expected: f64, tolerance: f64, what: &str) {
    assert!(
        (actual - expected).abs() <= tolerance,
        "{what}: {actual:e} differs from {expected:e} by {:e} > tolerance {tolerance:e}",
        (actual - expected).abs()
    );
}

/// Bitwise equality of two values through their `Debug` text: Rust prints every float with the
/// shortest digits that round-trip, so equal text means equal bits (and `-0.0` differs from `0.0`).
#[track_caller]
pub fn assert_bitwise_eq<D: core::fmt::Debug>(a: &D, b: &D, what: &str) {
    let (a, b) = (format!("{a:?}"), format!("{b:?}"));
    assert_eq!(a, b, "{what}: not bitwise equal");
}

/// Every per-axis term of a controller output, torque first.
pub fn output_terms<T: Real>(o: &ControlOutput<T>) -> [Vector3<T>; 10] {
    [
        o.torque,
        o.surface,
        o.equivalent,
        o.reaching,
        o.compensation,
        o.proportional,
        o.integral,
        o.derivative,
        o.reference_rate,
        o.reference_acceleration,
    ]
}

/// Every term of the output finite.
pub fn every_term_finite<T: Real>(o: &ControlOutput<T>) -> bool {
    output_terms(o)
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
}
