//! Stick-slip friction (eqs. 1-2) in the plant: exact rest below the static limit, breakaway above
//! it with the slip law's terminal rate, and convergence of a stick-slip closed loop as the plant
//! step is refined.

mod common;

use common::{
    SAMPLE_TIME, assert_bitwise_eq, f64_of, loop_params, plant_with, run, samples_in, sin_pi_t,
};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    AxisSignal, ClosedLoop, FrictionModel, FrictionParams, Pid, PidParams, Plant, PlantParams,
    PlantState, Real, Sample, Signal3, Vector3,
};

/// The stick-slip models that hold an axis (the smooth model has no stick branch).
const STICKING_MODELS: [FrictionModel; 2] = [FrictionModel::StickSlip, FrictionModel::Karnopp];

fn sticking_plant<T: Real>(model: FrictionModel, initial: PlantState<T>) -> Plant<T> {
    let friction = FrictionParams {
        model,
        ..FrictionParams::default()
    };
    plant_with(
        PlantParams {
            friction,
            ..PlantParams::default()
        },
        initial,
    )
}

/// Steps `plant` under a constant motor torque and zero disturbance for `seconds`.
fn hold_torque<T: Real>(plant: &mut Plant<T>, torque: Vector3<T>, seconds: f64) {
    let dt: T = lit(SAMPLE_TIME);
    for k in 0..samples_in(seconds) {
        let t = dt * lit(k as f64);
        plant
            .step(&torque, t, dt, |_| Vector3::zeros())
            .expect("plant step");
    }
}

/// Below `Fm = 0.06 N·m` on every axis (0.05 N·m on roll, -0.04 on pitch, 0.055 on yaw) the platform
/// stays exactly at rest for 2 s under both sticking models: rates exactly zero and angles keeping
/// every bit (tolerance: none, bitwise). The tilted start makes the coupling terms of G act, so
/// holding needs the coupled solve of eq. (1).
fn stays_at_rest_below_static_friction<T: Real>() {
    let initial = PlantState::<T>::at_rest(Vector3::new(lit(0.3), lit(0.2), lit(-0.1)));
    let torque = Vector3::new(lit(0.05), lit(-0.04), lit(0.055));
    for model in STICKING_MODELS {
        let mut p = sticking_plant(model, initial);
        hold_torque(&mut p, torque, 2.0);
        assert_bitwise_eq(p.state(), &initial, &format!("{model:?}"));
    }
}

#[test]
fn stays_at_rest_below_static_friction_f64() {
    stays_at_rest_below_static_friction::<f64>();
}

#[test]
fn stays_at_rest_below_static_friction_f32() {
    stays_at_rest_below_static_friction::<f32>();
}

/// Terminal slip rate of the roll axis under torque `torque`: the root of
/// `kv ω + Fc + (Fm - Fc) e^(-α1 ω) = torque` (eq. 2, default parameters), by bisection.
fn terminal_rate(torque: f64) -> f64 {
    let friction = |w: f64| 0.5 * w + 0.045 + 0.015 * (-w).exp();
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if friction(mid) < torque {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

/// Above `Fm` (0.1 N·m on roll at θ = 0) the axis breaks away.
/// - Over the first 1 ms the rate is in the stick band, where the friction is `Fm`: the acceleration
///   is constant and RK4 exact, so `ω(1 ms) = (0.1 - 0.06)/JRxx · 1e-3` to rounding (measured
///   relative error 3e-16 at f64, 1.3e-8 at f32; tolerance 1e-12 at f64, 1e-6 at f32).
/// - After 0.5 s more (16 time constants J/kv) the rate is the slip law's terminal rate: tolerance
///   2e-6 relative at f64 (the transient left is e^-16 ≈ 1e-7; measured 2.0e-7) and 5e-5 at f32,
///   where `ω += h·ω̇` stalls once `h·ω̇` is below half an ulp of ω: ulp(0.082)/2 / (h·kv/J) ≈
///   1.2e-6 rad/s, 1.5e-5 relative (measured 1.45e-5).
/// - At θ = 0 with pitch and yaw rates zero nothing couples into them: they stay exactly at rest
///   (bitwise).
fn breaks_away_above_static_friction<T: Real>() {
    let single = core::mem::size_of::<T>() == 4;
    let (tolerance, terminal_tolerance) = if single { (1e-6, 5e-5) } else { (1e-12, 2e-6) };
    let torque = Vector3::new(lit(0.1), T::zero(), T::zero());
    let j_rxx = 1.579e-2;
    for model in STICKING_MODELS {
        let mut p = sticking_plant::<T>(model, PlantState::default());
        hold_torque(&mut p, torque, SAMPLE_TIME);
        let expected = (0.1 - 0.06) / j_rxx * SAMPLE_TIME;
        let rate = f64_of(p.state().rates.x);
        println!(
            "{model:?}: ω(1 ms) relative error {:e}",
            (rate - expected).abs() / expected
        );
        assert!(
            (rate - expected).abs() <= tolerance * expected,
            "{model:?}: ω(1 ms) = {rate:e}, expected {expected:e}"
        );

        hold_torque(&mut p, torque, 0.5);
        let (rate, expected) = (f64_of(p.state().rates.x), terminal_rate(0.1));
        println!(
            "{model:?}: terminal ω relative error {:e}",
            (rate - expected).abs() / expected
        );
        assert!(
            (rate - expected).abs() <= terminal_tolerance * expected,
            "{model:?}: terminal ω = {rate:e}, expected {expected:e}"
        );
        assert!(
            f64_of(p.state().angles.x) > 0.3 * expected,
            "{model:?}: roll did not advance"
        );
        let rest = |v: &Vector3<T>| [v.y, v.z];
        assert_bitwise_eq(
            &rest(&p.state().rates),
            &[T::zero(); 2],
            "pitch and yaw rates",
        );
        assert_bitwise_eq(
            &rest(&p.state().angles),
            &[T::zero(); 2],
            "pitch and yaw angles",
        );
    }
}

#[test]
fn breaks_away_above_static_friction_f64() {
    breaks_away_above_static_friction::<f64>();
}

#[test]
fn breaks_away_above_static_friction_f32() {
    breaks_away_above_static_friction::<f32>();
}

/// Attitude hold under `0.08 sin(πt)` N·m on each axis (above `Fm` only near the peaks, so the
/// platform sticks and slips), PID, 1 kHz, 3 s, with `substeps` plant sub-steps per sample.
fn attitude_hold(substeps: u32) -> Vec<Sample<f64>> {
    let params = PlantParams {
        substeps,
        ..PlantParams::default()
    };
    let disturbance = Signal3::uniform(AxisSignal::always(sin_pi_t(0.08)));
    let controller = Pid::new(PidParams::default()).expect("valid PID");
    let lp = loop_params(Signal3::zero(), disturbance);
    let mut closed_loop =
        ClosedLoop::new(plant_with(params, PlantState::default()), controller, lp)
            .expect("valid loop");
    run(&mut closed_loop, samples_in(3.0))
}

fn max_angle_difference(a: &[Sample<f64>], b: &[Sample<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| common::max_abs(&(x.state.angles - y.state.angles)))
        .fold(0.0, f64::max)
}

/// Stick-slip results converge as the plant step is refined. Measured (PID, StickSlip):
/// max |Δθ| 10 vs 20 sub-steps 1.28e-7 rad, 20 vs 40 7.53e-8 rad, on angles up to 2.9e-3 rad with
/// the rates exactly zero in ~60 % of the samples. Asserted: 20 vs 40 below 3e-7 rad (4× margin;
/// the Karnopp band gives ~2.4e-6 rad on a 2 s run of this loop, not shrinking from 10 vs 20) and
/// below 10 vs 20. PID rather than GFTSMC: with GFTSMC the differences are as small (6.7e-8,
/// 1.1e-7, then 4.5e-8 and 1.7e-8 for 40/80/160) but 10-20-40 is not yet monotone, because a stick
/// event falling in the last sub-step of a sample changes the rate the controller samples.
/// f64 only: the three runs cost ~15 s in debug, and f32 rounding accumulated over 1.2e5 sub-steps
/// is of the order of the differences measured.
#[test]
fn stick_slip_converges_under_step_refinement() {
    let runs: Vec<Vec<Sample<f64>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = [10, 20, 40]
            .map(|n| scope.spawn(move || attitude_hold(n)))
            .into_iter()
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("run"))
            .collect()
    });
    let stuck = runs[2]
        .iter()
        .filter(|s| s.state.rates.iter().any(|r| *r == 0.0))
        .count();
    assert!(
        stuck > runs[2].len() / 2,
        "the run should spend most samples stuck, got {stuck}"
    );
    let coarse = max_angle_difference(&runs[0], &runs[1]);
    let fine = max_angle_difference(&runs[1], &runs[2]);
    println!("max |Δθ|: 10 vs 20 {coarse:e} rad, 20 vs 40 {fine:e} rad, stuck samples {stuck}");
    assert!(fine < 3e-7, "20 vs 40 sub-steps differ by {fine:e} rad");
    assert!(
        fine < coarse,
        "no convergence: 20 vs 40 {fine:e} >= 10 vs 20 {coarse:e}"
    );
}

/// The friction laws off their defaults, against values worked out by hand (python3 `math`), with
/// 16 eps relative tolerance (an exp, a tanh and a few roundings):
/// - quotient form, α1 = 0.5 rad/s, at 1 rad/s: `0.5 + 0.045 + 0.015 e^(-1/0.5)` = 0.5470300292485493;
/// - smooth model at 0.005 rad/s: `0.5·0.005 + (0.045 + 0.015 e^(-0.005)) tanh(0.5)`
///   = 0.030192457151541792;
/// - smooth and quotient at -0.3 rad/s: `-(0.15 + (0.045 + 0.015 e^(-0.6)) tanh(30))`
///   = -0.2032321745414104;
/// - both laws at rest: exactly 0; the stick band `|θ̇| < α` open at ±α.
///
/// The smooth model also through the plant: pitch (decoupled) at rest at θ = 0 with rate 0.005
/// and 0.1 N·m on it accelerates by `(0.1 - 0.030192…)/JPyy`, with no axis held.
fn friction_laws_off_their_defaults<T: Real>() {
    use gimbalctl_core::{Axis, StribeckForm};
    let close = |got: T, want: f64, what: &str| {
        let got = f64_of(got);
        let tolerance = 16.0 * common::eps::<T>() * want.abs();
        assert!(
            (got - want).abs() <= tolerance,
            "{what}: {got:e}, expected {want:e}"
        );
    };
    let quotient = FrictionParams::<T> {
        form: StribeckForm::Quotient,
        stribeck: Vector3::repeat(lit(0.5)),
        ..FrictionParams::default()
    };
    close(
        quotient.slip(Axis::Roll, lit(1.0)),
        0.5470300292485493,
        "quotient slip",
    );
    // Eq. (1) is for |θ̇| < α: the band is open.
    let band = quotient.stick_band;
    assert!(quotient.in_stick_band(band * lit(0.999)) && !quotient.in_stick_band(band));
    assert!(!quotient.in_stick_band(-band));
    // At rest eq. (2) gives no friction (sgn 0 = 0), in both forms and both laws.
    for f in [quotient, FrictionParams::default()] {
        assert_eq!(f.slip(Axis::Pitch, T::zero()), T::zero());
        assert_eq!(f.smooth(Axis::Pitch, T::zero()), T::zero());
    }
    let smooth = FrictionParams::<T> {
        model: FrictionModel::Smooth,
        ..FrictionParams::default()
    };
    close(
        smooth.smooth(Axis::Pitch, lit(0.005)),
        0.030192457151541792,
        "smooth",
    );
    close(
        quotient.smooth(Axis::Yaw, lit(-0.3)),
        -0.2032321745414104,
        "smooth, quotient form",
    );
    let plant = PlantParams {
        friction: smooth,
        ..PlantParams::default()
    };
    let state = PlantState {
        angles: Vector3::zeros(),
        rates: Vector3::new(T::zero(), lit(0.005), T::zero()),
    };
    let torque = Vector3::new(T::zero(), lit(0.1), T::zero());
    let derivative = plant
        .derivative(&state, &torque, &Vector3::zeros())
        .expect("derivative");
    assert_eq!(derivative.held, [false; 3]);
    close(
        derivative.friction.y,
        0.030192457151541792,
        "plant friction",
    );
    let expected = (0.1 - 0.030192457151541792) / 1.112e-2;
    let got = f64_of(derivative.rates.y);
    assert!(
        (got - expected).abs() <= 64.0 * common::eps::<T>() * expected,
        "pitch acceleration {got:e}, expected {expected:e}"
    );
}

#[test]
fn friction_laws_off_their_defaults_f64() {
    friction_laws_off_their_defaults::<f64>();
}

#[test]
fn friction_laws_off_their_defaults_f32() {
    friction_laws_off_their_defaults::<f32>();
}

/// Each axis reads its own Stribeck constant: with `α1 = [0.5, 1, 2]` (product form) at 0.2 rad/s
/// the slip friction is `0.5·0.2 + 0.045 + 0.015 e^(-0.2 α1)` on each axis:
/// 0.1585725612705394, 0.15728096129616975, 0.1550548006905346 (Python's `math.exp`).
#[test]
fn stribeck_constant_per_axis() {
    use gimbalctl_core::Axis;
    let friction = FrictionParams::<f64> {
        stribeck: Vector3::new(0.5, 1.0, 2.0),
        ..FrictionParams::default()
    };
    let want = [0.1585725612705394, 0.15728096129616975, 0.1550548006905346];
    for (axis, want) in [Axis::Roll, Axis::Pitch, Axis::Yaw].into_iter().zip(want) {
        let got = friction.slip(axis, 0.2);
        assert!(
            (got - want).abs() <= 1e-15,
            "{axis:?}: {got:e}, expected {want:e}"
        );
    }
    let negative = FrictionParams::<f64> {
        stribeck: Vector3::new(1.0, -1.0, 1.0),
        ..FrictionParams::default()
    };
    assert!(negative.validate().is_err());
}
