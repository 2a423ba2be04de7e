//! Fixed-step integration of the plant: RK4 is fourth order and Euler first order on a smooth,
//! strongly coupled frictionless run, at `f32` and `f64`.

mod common;

use common::{f64_of, plant_with};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    FrictionParams, H11Reading, H33Reading, Integrator, PlantParams, PlantState, PlatformParams,
    Real, Stepping, Vector3,
};

/// Control samples of the run and their length, s (the run lasts 1 s).
const SAMPLES: usize = 10;
const SAMPLE: f64 = 0.1;

/// Frictionless plant from a tilted, spinning start (every coupling term of G and H acts: roll
/// ends at 1.14 rad and 1.68 rad/s) under a constant motor torque and a smooth disturbance
/// torque passed as a closure; returns the state after 1 s. The H readings `eq6`/`printed` give
/// this milder run (the default readings spin roll up to 3.8 rad/s), for which these steps lie in
/// RK4's asymptotic range even at f32; the integrator is the same for every reading.
fn simulate<T: Real>(integrator: Integrator, substeps: u32) -> PlantState<T> {
    let params = PlantParams {
        platform: PlatformParams {
            h11: H11Reading::Eq6,
            h33: H33Reading::Printed,
            ..PlatformParams::default()
        },
        friction: FrictionParams::frictionless(),
        integrator,
        substeps,
        // The order of the integrator is measured on fixed steps.
        stepping: Stepping::Fixed,
        ..PlantParams::default()
    };
    let initial = PlantState {
        angles: Vector3::new(lit(0.2), lit(-0.3), lit(0.5)),
        rates: Vector3::new(lit(0.3), lit(-0.4), lit(0.5)),
    };
    let mut plant = plant_with(params, initial);
    let torque = Vector3::new(lit(0.01), lit(-0.008), lit(0.012));
    let disturbance = |t: T| {
        Vector3::new(
            lit::<T>(0.02) * (T::two_pi() * t).sin(),
            lit::<T>(0.015) * (lit::<T>(3.0) * t).cos(),
            lit::<T>(-0.01) * (T::pi() * t).sin(),
        )
    };
    let dt: T = lit(SAMPLE);
    for k in 0..SAMPLES {
        plant
            .step(&torque, dt * lit(k as f64), dt, disturbance)
            .expect("plant step");
    }
    *plant.state()
}

/// Largest state error (angles and rates) against the f64 reference.
fn error<T: Real>(state: &PlantState<T>, reference: &PlantState<f64>) -> f64 {
    (0..3)
        .flat_map(|i| {
            [
                f64_of(state.angles[i]) - reference.angles[i],
                f64_of(state.rates[i]) - reference.rates[i],
            ]
        })
        .map(f64::abs)
        .fold(0.0, f64::max)
}

/// Error ratio between `substeps` and `2·substeps`, against RK4 with 1024 sub-steps at f64
/// (its own error is ~(1024/16)^-4 of the finest one compared here: negligible).
fn ratio<T: Real>(integrator: Integrator, substeps: u32) -> f64 {
    let reference = simulate::<f64>(Integrator::Rk4, 1024);
    let coarse = error(&simulate::<T>(integrator, substeps), &reference);
    let fine = error(&simulate::<T>(integrator, 2 * substeps), &reference);
    println!(
        "{integrator:?}, h = {SAMPLE}/{substeps}: error {coarse:e}, at h/2 {fine:e}, ratio {}",
        coarse / fine
    );
    coarse / fine
}

/// RK4: the error falls 16× per halving of the step; asserted within [12, 20].
/// Measured: f64 h = 0.1/4 → 0.1/8: 1.81e-6 → 1.16e-7, ratio 15.6; f32 at h = 0.1/2 → 0.1/4
/// (larger steps, so that the error 1.8e-6 stays above f32 rounding, ~3e-7): ratio 15.5 (16.7
/// before a rounding-only refactor of the plant: f32 rounding moves it by ~±1.5; f64 gives 15.0).
fn rk4_is_fourth_order<T: Real>(substeps: u32) {
    let r = ratio::<T>(Integrator::Rk4, substeps);
    assert!(
        (12.0..=20.0).contains(&r),
        "RK4 error ratio {r}, expected about 16"
    );
}

#[test]
fn rk4_is_fourth_order_f64() {
    rk4_is_fourth_order::<f64>(4);
}

#[test]
fn rk4_is_fourth_order_f32() {
    rk4_is_fourth_order::<f32>(2);
}

/// Euler: the error halves per halving of the step; asserted within [1.6, 2.4].
/// Measured at h = 0.1/16 → 0.1/32: 2.6e-2 → 1.3e-2, ratio 1.97 at f64 and f32.
fn euler_is_first_order<T: Real>() {
    let r = ratio::<T>(Integrator::Euler, 16);
    assert!(
        (1.6..=2.4).contains(&r),
        "Euler error ratio {r}, expected about 2"
    );
}

#[test]
fn euler_is_first_order_f64() {
    euler_is_first_order::<f64>();
}

#[test]
fn euler_is_first_order_f32() {
    euler_is_first_order::<f32>();
}
