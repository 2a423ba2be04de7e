//! The closed-loop experiments of section 5 (5.2 sine tracking, 5.3 attitude locking) with every
//! controller: finite torque and an error well below the open loop's, the RBF friction estimate
//! learning, and f32 against f64. Each 5 s run takes about 2 s in a debug build; the NNFTSMC sine runs are computed once and
//! shared by the tests that need them.

mod common;

use std::sync::{Mutex, OnceLock};

use common::{
    RUN_TIME, all_controllers, attitude_locking, max_abs, max_angle_error, plant_with, run,
    samples_in, sine_tracking,
};
use gimbalctl_core::{
    AnyController, ClosedLoop, ControlOutput, Controller, DisturbanceInput, Error, LoopParams,
    Measurement, PlantParams, PlantState, Real, Reference, Sample,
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

/// No control: the torque is zero at every sample, for the open-loop error the bounds below are
/// set against.
#[derive(Debug, Clone, Copy)]
struct ZeroTorque;

impl<T: Real> Controller<T> for ZeroTorque {
    fn update(
        &mut self,
        _: &Measurement<T>,
        _: &Reference<T>,
        _: T,
    ) -> Result<ControlOutput<T>, Error> {
        Ok(ControlOutput::zero())
    }

    fn reset(&mut self) {}
}

/// RMS over the samples and the three axes of `xd - x1`, rad.
fn rms_error<T: Real>(samples: &[Sample<T>]) -> f64 {
    common::rms(
        samples
            .iter()
            .flat_map(|s| (0..3).map(move |i| common::f64_of(s.reference[i] - s.state.angles[i]))),
    )
}

/// RMS error of 5 s of `experiment` with zero torque (f64), cached per experiment and reading.
/// Measured: sine tracking 0.954 rad (d_t a torque) and 0.707 rad (d_t an acceleration: the
/// platform never leaves rest, the error is the reference itself, 1/√2); attitude locking 0.292 rad.
fn open_loop_rms(experiment: fn() -> LoopParams<f64>, input: DisturbanceInput) -> f64 {
    static CACHE: Mutex<Vec<(LoopParams<f64>, DisturbanceInput, f64)>> = Mutex::new(Vec::new());
    let key = experiment();
    let mut cache = CACHE.lock().expect("cache");
    if let Some((_, _, rms)) = cache.iter().find(|(k, i, _)| *k == key && *i == input) {
        return *rms;
    }
    let plant = plant_with(plant_params(input), PlantState::default());
    let mut closed_loop = ClosedLoop::new(plant, ZeroTorque, key).expect("valid loop");
    let rms = rms_error(&run(&mut closed_loop, samples_in(RUN_TIME)));
    cache.push((key, input, rms));
    rms
}

/// The section-5 runs against no control: every torque finite, and the RMS error (over 5 s and
/// the three axes) below `bound` times that of the same run with zero torque. The bounds are the
/// measured ratios plus a quarter, so a controller that lost a term, a sign or most of its gain
/// fails, while changes of the plant's integration at the 1e-6 level do not matter. That the loop
/// ran to the end already says the plant never reached gimbal lock and its state stayed finite.
fn assert_beats_open_loop<T: Real>(label: &str, samples: &[Sample<T>], open_loop: f64, bound: f64) {
    let per_second: Vec<String> = samples
        .chunks(1000)
        .map(|c| format!("{:.3}", max_angle_error(c)))
        .collect();
    let torque = samples
        .iter()
        .map(|s| max_abs(&s.output.torque))
        .fold(0.0, f64::max);
    let ratio = rms_error(samples) / open_loop;
    println!(
        "{label}: max |e| per second {per_second:?} rad, max |T| {torque:.3} N·m, RMS error \
         {ratio:.4} of the open loop's {open_loop:.4} rad"
    );
    assert!(
        samples
            .iter()
            .all(|s| s.output.torque.iter().all(|v| v.is_finite())),
        "{label}: non-finite torque"
    );
    assert!(
        ratio < bound,
        "{label}: RMS error {ratio:.4} of the open loop's, bound {bound}"
    );
}

/// One test per controller, experiment and precision on the default plant, with the bound on the
/// RMS error as a fraction of the open loop's. Measured ratios (f32 and f64 agree to 3 digits):
/// 5.2 sine tracking PID 0.090, SMC 0.661, FTSMC 0.665, GFTSMC 0.446, NNFTSMC 0.238; 5.3 attitude
/// locking PID 0.036, SMC 0.389, FTSMC 0.325, GFTSMC 0.171, NNFTSMC 0.124. Max |T| ≤ 10.3 N·m
/// (FTSMC sine).
macro_rules! stability_tests {
    ($($test:ident: $name:literal, $experiment:ident, $t:ty, $bound:literal;)*) => {$(
        #[test]
        fn $test() {
            let samples = experiment::<$t>($name, $experiment(), DisturbanceInput::Torque);
            let open_loop = open_loop_rms($experiment, DisturbanceInput::Torque);
            let label = concat!($name, " ", stringify!($experiment), " ", stringify!($t));
            assert_beats_open_loop(label, &samples, open_loop, $bound);
        }
    )*};
}

stability_tests! {
    pid_sine_tracking_f64: "PID", sine_tracking, f64, 0.12;
    pid_sine_tracking_f32: "PID", sine_tracking, f32, 0.12;
    smc_sine_tracking_f64: "SMC", sine_tracking, f64, 0.83;
    smc_sine_tracking_f32: "SMC", sine_tracking, f32, 0.83;
    ftsmc_sine_tracking_f64: "FTSMC", sine_tracking, f64, 0.83;
    ftsmc_sine_tracking_f32: "FTSMC", sine_tracking, f32, 0.83;
    gftsmc_sine_tracking_f64: "GFTSMC", sine_tracking, f64, 0.56;
    gftsmc_sine_tracking_f32: "GFTSMC", sine_tracking, f32, 0.56;
    pid_attitude_locking_f64: "PID", attitude_locking, f64, 0.05;
    pid_attitude_locking_f32: "PID", attitude_locking, f32, 0.05;
    smc_attitude_locking_f64: "SMC", attitude_locking, f64, 0.49;
    smc_attitude_locking_f32: "SMC", attitude_locking, f32, 0.49;
    ftsmc_attitude_locking_f64: "FTSMC", attitude_locking, f64, 0.41;
    ftsmc_attitude_locking_f32: "FTSMC", attitude_locking, f32, 0.41;
    gftsmc_attitude_locking_f64: "GFTSMC", attitude_locking, f64, 0.22;
    gftsmc_attitude_locking_f32: "GFTSMC", attitude_locking, f32, 0.22;
    nnftsmc_attitude_locking_f64: "NNFTSMC", attitude_locking, f64, 0.16;
    nnftsmc_attitude_locking_f32: "NNFTSMC", attitude_locking, f32, 0.16;
}

/// NNFTSMC sine tracking: measured ratio 0.238.
const NNFTSMC_SINE_BOUND: f64 = 0.30;

#[test]
fn nnftsmc_sine_tracking_f64() {
    let open_loop = open_loop_rms(sine_tracking, DisturbanceInput::Torque);
    let samples = nnftsmc_sine_f64();
    assert_beats_open_loop(
        "NNFTSMC sine_tracking f64",
        samples,
        open_loop,
        NNFTSMC_SINE_BOUND,
    );
}

#[test]
fn nnftsmc_sine_tracking_f32() {
    let open_loop = open_loop_rms(sine_tracking, DisturbanceInput::Torque);
    let samples = nnftsmc_sine_f32();
    assert_beats_open_loop(
        "NNFTSMC sine_tracking f32",
        samples,
        open_loop,
        NNFTSMC_SINE_BOUND,
    );
}

/// Section 5.2 with d_t read as an angular acceleration (eq. 10 as printed), where the open loop
/// never leaves rest (RMS error 1/√2 rad). Measured ratios: SMC 0.679, FTSMC 0.658, GFTSMC 0.340,
/// NNFTSMC 0.134 (PID, 0.119, is not rerun). f64 only (the f32 runs above agree with f64 to 3
/// digits; each run costs ~2 s in debug).
macro_rules! acceleration_reading_tests {
    ($($test:ident: $name:literal, $bound:literal;)*) => {$(
        #[test]
        fn $test() {
            let samples = experiment::<f64>($name, sine_tracking(), DisturbanceInput::Acceleration);
            let open_loop = open_loop_rms(sine_tracking, DisturbanceInput::Acceleration);
            let label = concat!($name, " sine_tracking, d_t as acceleration");
            assert_beats_open_loop(label, &samples, open_loop, $bound);
        }
    )*};
}

acceleration_reading_tests! {
    smc_sine_tracking_acceleration_reading: "SMC", 0.85;
    ftsmc_sine_tracking_acceleration_reading: "FTSMC", 0.83;
    gftsmc_sine_tracking_acceleration_reading: "GFTSMC", 0.43;
}

#[test]
fn nnftsmc_sine_tracking_acceleration_reading() {
    let open_loop = open_loop_rms(sine_tracking, DisturbanceInput::Acceleration);
    assert_beats_open_loop(
        "NNFTSMC sine_tracking, d_t as acceleration",
        nnftsmc_sine_acceleration_f64(),
        open_loop,
        0.17,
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
