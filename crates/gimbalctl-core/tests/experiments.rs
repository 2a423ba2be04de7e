//! The closed-loop experiments of section 5 (5.2 sine tracking, 5.3 attitude locking) with every
//! controller: stability and finite torque, the RBF friction estimate learning, and f32 against
//! f64. Each 5 s run takes about 2 s in a debug build; the NNFTSMC sine runs are computed once and
//! shared by the tests that need them.

mod common;

use std::sync::OnceLock;

use common::{
    RUN_TIME, all_controllers, attitude_locking, max_abs, max_angle_error, plant_with, run,
    samples_in, sine_tracking,
};
use gimbalctl_core::{
    AnyController, ClosedLoop, DisturbanceInput, LoopParams, PlantParams, PlantState, Real, Sample,
};

/// The plant of the section-5 runs: `PlantParams::default()` (d_t read as a torque), or the same
/// plant with d_t read as an angular acceleration, as eq. (10) prints it.
fn plant_params<T: Real>(input: DisturbanceInput) -> PlantParams<T> {
    let mut params = PlantParams::default();
    params.platform.disturbance_input = input;
    params
}

/// Runs the controller named `name` (see [`all_controllers`]) for 5 s of `experiment`.
fn experiment<T: Real>(
    name: &str,
    experiment: LoopParams<T>,
    input: DisturbanceInput,
) -> Vec<Sample<T>> {
    let controller: AnyController<T> = all_controllers()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, c)| c)
        .expect("known controller");
    let plant = plant_with(plant_params(input), PlantState::default());
    let mut closed_loop = ClosedLoop::new(plant, controller, experiment).expect("valid loop");
    run(&mut closed_loop, samples_in(RUN_TIME))
}

/// Cached NNFTSMC section-5.2 runs, per precision and disturbance reading.
macro_rules! cached_nnftsmc_sine {
    ($($fn:ident: $t:ty, $input:expr;)*) => {$(
        fn $fn() -> &'static [Sample<$t>] {
            static RUN: OnceLock<Vec<Sample<$t>>> = OnceLock::new();
            RUN.get_or_init(|| experiment("NNFTSMC", sine_tracking(), $input))
        }
    )*};
}

cached_nnftsmc_sine! {
    nnftsmc_sine_f64: f64, DisturbanceInput::Torque;
    nnftsmc_sine_f32: f32, DisturbanceInput::Torque;
    nnftsmc_sine_acceleration_f64: f64, DisturbanceInput::Acceleration;
    nnftsmc_sine_acceleration_f32: f32, DisturbanceInput::Acceleration;
}

/// The stability bound of the section-5 runs: max |xd - x1| below π/2 rad on every axis over the
/// 5 s, and every torque finite. This is a stability check (bounded error, away from the
/// singularity of G at roll ±π/2), not a performance check: how well each controller tracks is
/// what the reproduction report compares. That the loop ran to the end already says the plant
/// never reached gimbal lock and its state stayed finite.
const ERROR_BOUND: f64 = core::f64::consts::FRAC_PI_2;

fn assert_stable<T: Real>(label: &str, samples: &[Sample<T>]) {
    let per_second: Vec<String> = samples
        .chunks(1000)
        .map(|c| format!("{:.3}", max_angle_error(c)))
        .collect();
    let torque = samples
        .iter()
        .map(|s| max_abs(&s.output.torque))
        .fold(0.0, f64::max);
    println!("{label}: max |e| per second {per_second:?} rad, max |T| {torque:.3} N·m");
    assert!(
        samples
            .iter()
            .all(|s| s.output.torque.iter().all(|v| v.is_finite())),
        "{label}: non-finite torque"
    );
    let error = max_angle_error(samples);
    assert!(
        error < ERROR_BOUND,
        "{label}: max |e| = {error:.4} rad >= {ERROR_BOUND} rad"
    );
}

/// One test per controller, experiment and precision on the default plant. Measured max |e| (rad;
/// f32 and f64 agree to 3 digits): 5.2 sine tracking PID 0.165, SMC 1.415, FTSMC 1.454,
/// GFTSMC 1.143, NNFTSMC 0.593; 5.3 attitude locking PID 0.055, SMC 0.279, FTSMC 0.238,
/// GFTSMC 0.106, NNFTSMC 0.124. Max |T| ≤ 10.3 N·m (FTSMC sine).
macro_rules! stability_tests {
    ($($test:ident: $name:literal, $experiment:ident, $t:ty;)*) => {$(
        #[test]
        fn $test() {
            let samples = experiment::<$t>($name, $experiment(), DisturbanceInput::Torque);
            assert_stable(concat!($name, " ", stringify!($experiment), " ", stringify!($t)), &samples);
        }
    )*};
}

stability_tests! {
    pid_sine_tracking_f64: "PID", sine_tracking, f64;
    pid_sine_tracking_f32: "PID", sine_tracking, f32;
    smc_sine_tracking_f64: "SMC", sine_tracking, f64;
    smc_sine_tracking_f32: "SMC", sine_tracking, f32;
    ftsmc_sine_tracking_f64: "FTSMC", sine_tracking, f64;
    ftsmc_sine_tracking_f32: "FTSMC", sine_tracking, f32;
    gftsmc_sine_tracking_f64: "GFTSMC", sine_tracking, f64;
    gftsmc_sine_tracking_f32: "GFTSMC", sine_tracking, f32;
    pid_attitude_locking_f64: "PID", attitude_locking, f64;
    pid_attitude_locking_f32: "PID", attitude_locking, f32;
    smc_attitude_locking_f64: "SMC", attitude_locking, f64;
    smc_attitude_locking_f32: "SMC", attitude_locking, f32;
    ftsmc_attitude_locking_f64: "FTSMC", attitude_locking, f64;
    ftsmc_attitude_locking_f32: "FTSMC", attitude_locking, f32;
    gftsmc_attitude_locking_f64: "GFTSMC", attitude_locking, f64;
    gftsmc_attitude_locking_f32: "GFTSMC", attitude_locking, f32;
    nnftsmc_attitude_locking_f64: "NNFTSMC", attitude_locking, f64;
    nnftsmc_attitude_locking_f32: "NNFTSMC", attitude_locking, f32;
}

#[test]
fn nnftsmc_sine_tracking_f64() {
    assert_stable("NNFTSMC sine_tracking f64", nnftsmc_sine_f64());
}

#[test]
fn nnftsmc_sine_tracking_f32() {
    assert_stable("NNFTSMC sine_tracking f32", nnftsmc_sine_f32());
}

/// Section 5.2 with d_t read as an angular acceleration (eq. 10 as printed): every controller
/// stays within the same bound. Measured max |e|: SMC 0.898, FTSMC 0.887,
/// GFTSMC 0.447, NNFTSMC 0.241 rad (PID 0.174, already within the bound on the default plant, is
/// not rerun). f64 only (the f32 runs above agree with f64 to 3 digits; each run costs ~2 s in
/// debug).
macro_rules! acceleration_reading_tests {
    ($($test:ident: $name:literal;)*) => {$(
        #[test]
        fn $test() {
            let samples = experiment::<f64>($name, sine_tracking(), DisturbanceInput::Acceleration);
            assert_stable(concat!($name, " sine_tracking, d_t as acceleration"), &samples);
        }
    )*};
}

acceleration_reading_tests! {
    smc_sine_tracking_acceleration_reading: "SMC";
    ftsmc_sine_tracking_acceleration_reading: "FTSMC";
    gftsmc_sine_tracking_acceleration_reading: "GFTSMC";
}

#[test]
fn nnftsmc_sine_tracking_acceleration_reading() {
    assert_stable(
        "NNFTSMC sine_tracking, d_t as acceleration",
        nnftsmc_sine_acceleration_f64(),
    );
}

/// Mean over the samples of `[t0, t0 + 1 s)` and the axes of |Ŵᵀh - δ| (the network's
/// compensation against the true friction), N·m, per axis.
fn compensation_error<T: Real>(samples: &[Sample<T>], start: f64) -> [f64; 3] {
    let window = &samples[samples_in(start)..samples_in(start + 1.0)];
    core::array::from_fn(|i| {
        window
            .iter()
            .map(|s| common::f64_of(s.output.compensation[i] - s.friction[i]).abs())
            .sum::<f64>()
            / window.len() as f64
    })
}

/// The network learns the friction: mean |compensation - friction| over the last second is below
/// half that over the first second on every axis. Run with d_t read as an acceleration: the
/// network estimates the whole matched uncertainty, and a torque disturbance (the default
/// reading, up to 1.1 N·m in 5.2) is part of it, so there its output is not the friction alone
/// (the yaw estimate then drifts from the friction, 0.995 → 2.163 N·m). Measured (d_t as acceleration, f32 and f64
/// alike): roll 0.502 → 0.114, pitch 0.491 → 0.143, yaw 0.992 → 0.411 N·m (ratios 0.23-0.41).
fn friction_estimate_improves(samples: &[Sample<impl Real>]) {
    let (first, last) = (
        compensation_error(samples, 0.0),
        compensation_error(samples, RUN_TIME - 1.0),
    );
    println!("mean |Ŵᵀh - δ| first second {first:.3?} N·m, last second {last:.3?} N·m");
    for i in 0..3 {
        assert!(
            last[i] < 0.5 * first[i],
            "axis {i}: {:.3} N·m in the last second vs {:.3} in the first",
            last[i],
            first[i]
        );
    }
}

#[test]
fn rbf_friction_estimate_improves_f64() {
    friction_estimate_improves(nnftsmc_sine_acceleration_f64());
}

#[test]
fn rbf_friction_estimate_improves_f32() {
    friction_estimate_improves(nnftsmc_sine_acceleration_f32());
}

/// f32 and f64 closed loops agree: max over 5 s of NNFTSMC sine tracking of the largest angle
/// difference. Measured 3.6e-6 rad; tolerance 1e-4 rad (f32 rounds at ~1e-7 relative; the loop
/// amplifies it ~30×, the margin is another ~30×).
#[test]
fn f32_and_f64_closed_loops_agree() {
    let (double, single) = (nnftsmc_sine_f64(), nnftsmc_sine_f32());
    let difference = double
        .iter()
        .zip(single)
        .flat_map(|(a, b)| {
            (0..3).map(move |i| (a.state.angles[i] - f64::from(b.state.angles[i])).abs())
        })
        .fold(0.0, f64::max);
    println!("max |θ_f64 - θ_f32| = {difference:e} rad");
    assert_eq!(double.len(), single.len());
    assert!(
        difference < 1e-4,
        "f32 and f64 differ by {difference:e} rad"
    );
}
