//! The stuck-state logic of [`FrictionModel::StickSlip`] against an independent event-driven
//! closed form for one axis, at plant sub-steps coarse enough that a stopping axis jumps over the
//! stick band: only the sign-change stick condition can catch it.
//!
//! The pitch axis is decoupled (the pitch rows of G and H are `[0, JPyy, 0]` and 0, eqs. 8-9), and
//! with roll and yaw at rest at θ = 0 nothing couples into them, so pitch obeys
//! `JPyy ω̇ = u - kv ω - F sgn ω` while slipping (eq. 2 with `Fc = Fm = F`: no Stribeck dip, which
//! gives the closed form) and eq. (1) at rest: it stays stuck while `|u| ≤ F`.

mod common;

use common::{f64_of, plant_with};
use gimbalctl_core::math::lit;
use gimbalctl_core::{FrictionModel, FrictionParams, PlantParams, PlantState, Real, Vector3};

/// `JPyy` (Table 1), kg·m².
const INERTIA: f64 = 1.112e-2;
/// `kv` (Table 1), N·m/(rad/s).
const VISCOUS: f64 = 0.5;
/// `Fc = Fm` (Table 1's `Fm`), N·m.
const STATIC: f64 = 0.06;
/// Control sample, s; one plant sub-step per sample.
const SAMPLE: f64 = 2e-3;
/// Stick band α, rad/s.
const BAND: f64 = 6e-3;

/// Pitch angle and rate, rad and rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxisState {
    angle: f64,
    rate: f64,
}

/// The exact motion of the pitch axis over `duration` s under a held torque `u`, from `start`:
/// piecewise closed forms joined at the events (a stop, a breakaway). While slipping in direction
/// `σ`, `ω(t) = ω∞ + (ω0 - ω∞) e^(-t/τ)`, `θ(t) = θ0 + ω∞ t + (ω0 - ω∞) τ (1 - e^(-t/τ))`, with
/// `τ = J/kv`, `ω∞ = (u - Fσ)/kv`; ω reaches 0 at `τ ln(1 - ω0/ω∞)` when ω∞ has the opposite sign.
/// At rest the axis stays while `|u| ≤ F` (eq. 1), else slips towards `sgn u`.
fn exact(start: AxisState, u: f64, duration: f64) -> AxisState {
    let tau = INERTIA / VISCOUS;
    let (mut state, mut left) = (start, duration);
    while left > 0.0 {
        let direction = if state.rate != 0.0 {
            state.rate.signum()
        } else if u.abs() > STATIC {
            u.signum()
        } else {
            return state;
        };
        let terminal = (u - STATIC * direction) / VISCOUS;
        let stop = if terminal * direction < 0.0 {
            tau * (1.0 - state.rate / terminal).ln()
        } else {
            f64::INFINITY
        };
        let t = left.min(stop);
        let decay = (-t / tau).exp();
        state.angle += terminal * t + (state.rate - terminal) * tau * (1.0 - decay);
        state.rate = if t == stop {
            0.0
        } else {
            terminal + (state.rate - terminal) * decay
        };
        left -= t;
    }
    state
}

/// The torque programme (N·m, each held for the given seconds) from pitch rate 0.5 rad/s:
/// 1. coast to a stop, caught by the band (near rest a sub-step changes the rate by
///    `h·Fm/J` = 1.08e-2 rad/s, less than the band's width 2α);
/// 2. hold below `Fm` (stuck, the in-band branch held);
/// 3. break away above `Fm` (the in-band branch released);
/// 4. brake with -0.055 N·m (below `Fm`) to a stop and stay held;
/// 5. break away backwards, then 6. reverse under 0.2 N·m > `Fm`: the sign changes but the axis
///    is not held; 7. coast to a stop again;
/// 8. break away with 0.5 N·m for one sample, which leaves the band at once (0.076 rad/s), and
///    9. coast: the rate before that sample was 0, so `ω·ω_before` is 0, not negative, and the
///    sliding axis is not held until it stops (11 ms later); 10., 11. the same backwards.
const PROGRAMME: [(f64, f64); 11] = [
    (0.0, 0.1),
    (0.05, 0.05),
    (0.1, 0.1),
    (-0.055, 0.1),
    (-0.2, 0.1),
    (0.2, 0.15),
    (0.0, 0.1),
    (0.5, SAMPLE),
    (0.0, 0.05),
    (-0.5, SAMPLE),
    (0.0, 0.05),
];

/// The plant's pitch angle and rate and the closed form's at every sample of [`PROGRAMME`].
fn run_programme<T: Real>() -> Vec<(AxisState, AxisState)> {
    let friction = FrictionParams {
        coulomb: Vector3::repeat(lit(STATIC)),
        stick_band: lit(BAND),
        model: FrictionModel::StickSlip,
        ..FrictionParams::default()
    };
    let params = PlantParams {
        friction,
        substeps: 1,
        ..PlantParams::default()
    };
    let start = AxisState {
        angle: 0.0,
        rate: 0.5,
    };
    let initial = PlantState {
        angles: Vector3::zeros(),
        rates: Vector3::new(T::zero(), lit(start.rate), T::zero()),
    };
    let mut plant = plant_with(params, initial);
    let (mut reference, mut k) = (start, 0usize);
    let mut samples = Vec::new();
    for (u, seconds) in PROGRAMME {
        for _ in 0..(seconds / SAMPLE).round() as usize {
            let t: T = lit(k as f64 * SAMPLE);
            plant
                .step(
                    &Vector3::new(T::zero(), lit(u), T::zero()),
                    t,
                    lit(SAMPLE),
                    |_| Vector3::zeros(),
                )
                .expect("plant step");
            reference = exact(reference, u, SAMPLE);
            let s = plant.state();
            assert!(
                [s.angles.x, s.angles.z, s.rates.x, s.rates.z]
                    .iter()
                    .all(|v| *v == T::zero()),
                "roll and yaw left rest at sample {k}: {s:?}"
            );
            let pitch = AxisState {
                angle: f64_of(s.angles.y),
                rate: f64_of(s.rates.y),
            };
            samples.push((pitch, reference));
            k += 1;
        }
    }
    samples
}

/// Tolerances from the stick band, not from RK4 (its error on `e^(-t/τ)`, τ = J/kv = 22 ms, at
/// 2 ms steps is ~1e-7 relative). Where an RK4 stage falls inside the band, eq. (1) replaces
/// eq. (2) for that stage: with a driving torque above `Fm` the friction is `Fm` in the
/// direction of that torque, which for a reversing axis is the wrong sign while the rate has not
/// yet crossed zero, and at most for one sub-step. That is a rate error of at most
/// `2 Fm h / J` = 2.2e-2 rad/s per band crossing, decaying with τ, so an angle error of at most
/// `2 Fm h τ / J` = 4.8e-4 rad. Measured (f64 and f32 alike): 4.4e-5 rad, 1.8e-3 rad/s right after
/// the reversal, and 4.2e-3 rad/s at a stop, where the plant holds the axis as soon as its rate
/// is in the band (`|ω| < α`) while the closed form still moves. Asserted: 1e-4 rad and α; stuck,
/// the rate must be exactly 0 wherever the closed form has been at rest for two samples (the
/// plant stops in the sub-step after).
const ANGLE_TOLERANCE: f64 = 1e-4;
const RATE_TOLERANCE: f64 = BAND;

/// The plant against the event-driven closed form over [`PROGRAMME`].
fn follows_the_closed_form<T: Real>() {
    let samples = run_programme::<T>();
    let (mut worst_angle, mut worst_rate, mut stuck) = (0.0f64, 0.0f64, 0usize);
    for (k, window) in samples.windows(2).enumerate() {
        let [(_, before), (plant, exact)] = [window[0], window[1]];
        worst_angle = worst_angle.max((plant.angle - exact.angle).abs());
        if exact.rate == 0.0 && before.rate == 0.0 {
            stuck += 1;
            assert_eq!(
                plant.rate,
                0.0,
                "sample {}: at rest in the closed form",
                k + 1
            );
        } else {
            worst_rate = worst_rate.max((plant.rate - exact.rate).abs());
        }
    }
    println!("max |Δθ| {worst_angle:e} rad, max |Δω| slipping {worst_rate:e} rad/s, {stuck} stuck");
    // Rest after the first stop and during the hold (0.1 s of 2 ms samples), after the braking
    // stop (~0.045 s), after the seventh segment's stop (~0.07 s) and after the last two
    // (~0.036 s each): 176 samples measured.
    assert!(stuck > 160, "only {stuck} samples at rest");
    assert!(
        worst_angle < ANGLE_TOLERANCE,
        "angle off by {worst_angle:e} rad"
    );
    assert!(
        worst_rate < RATE_TOLERANCE,
        "rate off by {worst_rate:e} rad/s"
    );
}

#[test]
fn stick_slip_follows_the_closed_form_f64() {
    follows_the_closed_form::<f64>();
}

#[test]
fn stick_slip_follows_the_closed_form_f32() {
    follows_the_closed_form::<f32>();
}

/// The sign-change stick condition: pitch at 0.011 rad/s (just outside the default band, 0.01)
/// braked by -0.055 N·m (below `Fm`) over one 10 ms sub-step. The closed form stops it after
/// `τ ln(1 - ω0/ω∞)` = 1.0 ms and holds it; the RK4 step overshoots to about -0.028 rad/s,
/// outside the band, so only the sign change tells that the axis stopped. At the next sub-step
/// it must be held: rate exactly 0, angle kept. Without the condition the axis slips back towards
/// 0 and is still moving (by about 1e-2 rad/s) after the second sub-step. The condition must hold
/// across samples too (each sample is one sub-step here).
fn sign_change_holds_an_axis_that_jumps_the_band<T: Real>() {
    let params = PlantParams {
        substeps: 1,
        ..PlantParams::default()
    };
    let initial = PlantState {
        angles: Vector3::zeros(),
        rates: Vector3::new(T::zero(), lit(0.011), T::zero()),
    };
    let mut plant = plant_with(params, initial);
    let torque = Vector3::new(T::zero(), lit(-0.055), T::zero());
    let dt: T = lit(1e-2);
    plant
        .step(&torque, T::zero(), dt, |_| Vector3::zeros())
        .expect("step");
    let overshoot = f64_of(plant.state().rates.y);
    assert!(
        overshoot < -0.01,
        "the sub-step should jump over the band, rate {overshoot:e}"
    );
    let angle = plant.state().angles.y;
    for k in 1..4 {
        plant
            .step(&torque, dt * lit(k as f64), dt, |_| Vector3::zeros())
            .expect("step");
        assert_eq!(plant.state().rates.y, T::zero(), "sub-step {k}: not held");
        assert_eq!(plant.state().angles.y, angle, "sub-step {k}: moved");
    }
}

#[test]
fn sign_change_holds_an_axis_that_jumps_the_band_f64() {
    sign_change_holds_an_axis_that_jumps_the_band::<f64>();
}

#[test]
fn sign_change_holds_an_axis_that_jumps_the_band_f32() {
    sign_change_holds_an_axis_that_jumps_the_band::<f32>();
}

/// The holding torque of eq. (1) on a coupled axis: yaw at rest while roll and pitch slip
/// (θ = (0.3, -0.5, 0.2) rad, θ̇ = (1.2, 0.4, 0) rad/s, T_M = (0.3, -0.2, -1.0) N·m). Worked out
/// with NumPy from eq. (10): with ẋ2_Y = 0 the unknowns are ẋ2_R, ẋ2_P and δ_Y in
/// `G ẋ2 = T_M - H θ̇ - δ`, δ_R, δ_P from eq. (2) (0.649518, 0.255055 N·m): ẋ2_R = -25.74544154179481,
/// ẋ2_P = -40.92219430670276 rad/s², δ_Y = 0.028065981644798548 N·m, within Fm, so yaw is held.
/// The velocity terms matter here (H θ̇ = (0.0072, 0, -0.0017) N·m; without them, or with their
/// sign flipped, δ_Y is 0.0041). Tolerance 64 eps of the largest term (41 rad/s², 1 N·m): the
/// yaw row cancels a 1 N·m torque against the coupling of the other two.
fn coupled_axis_is_held_by_its_holding_torque<T: Real>() {
    let state = PlantState {
        angles: Vector3::new(lit(0.3), lit(-0.5), lit(0.2)),
        rates: Vector3::new(lit(1.2), lit(0.4), T::zero()),
    };
    let torque = Vector3::new(lit(0.3), lit(-0.2), lit(-1.0));
    let derivative = PlantParams::<T>::default()
        .derivative(&state, &torque, &Vector3::zeros())
        .expect("derivative");
    assert_eq!(derivative.held, [false, false, true]);
    assert_eq!(derivative.rates.z, T::zero());
    let eps = 64.0 * common::eps::<T>();
    let close = |got: T, want: f64, scale: f64, what: &str| {
        let got = f64_of(got);
        assert!(
            (got - want).abs() <= eps * scale,
            "{what}: {got:e}, expected {want:e}"
        );
    };
    close(
        derivative.rates.x,
        -25.74544154179481,
        41.0,
        "roll acceleration",
    );
    close(
        derivative.rates.y,
        -40.92219430670276,
        41.0,
        "pitch acceleration",
    );
    close(
        derivative.friction.z,
        0.028065981644798548,
        1.0,
        "yaw holding torque",
    );
}

#[test]
fn coupled_axis_is_held_by_its_holding_torque_f64() {
    coupled_axis_is_held_by_its_holding_torque::<f64>();
}

#[test]
fn coupled_axis_is_held_by_its_holding_torque_f32() {
    coupled_axis_is_held_by_its_holding_torque::<f32>();
}

/// `Plant::reset` returns to the initial state: a replay of the sign-change programme above is
/// bit for bit the first run. `Plant::params` gives back the parameters it was built with.
#[test]
fn reset_replays_the_plant_bit_for_bit() {
    let params = PlantParams::<f64> {
        substeps: 1,
        ..PlantParams::default()
    };
    let initial = PlantState {
        angles: Vector3::zeros(),
        rates: Vector3::new(0.0, 0.011, 0.0),
    };
    let mut plant = plant_with(params, initial);
    assert_eq!(*plant.params(), params);
    let torque = Vector3::new(0.0, -0.055, 0.0);
    let run = |plant: &mut gimbalctl_core::Plant<f64>| -> Vec<PlantState<f64>> {
        (0..4)
            .map(|k| {
                plant
                    .step(&torque, f64::from(k) * 1e-2, 1e-2, |_| Vector3::zeros())
                    .expect("step");
                *plant.state()
            })
            .collect()
    };
    let first = run(&mut plant);
    plant.reset();
    assert_eq!(*plant.state(), initial);
    common::assert_bitwise_eq(&run(&mut plant), &first, "replay after reset");
}
