//! Platform dynamics (eqs. 3-10): the determinant identity of eq. (9), `B = G⁻¹`, `A = -G⁻¹H`,
//! gimbal lock and non-finite inputs, at `f32` and `f64`.

mod common;

use common::{eps, f64_of, proptest_config, vector};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    Error, G32Reading, Matrix3, PlantParams, PlantState, PlatformParams, Real, Vector3,
};
use proptest::prelude::*;

/// Both readings of `g32`.
const READINGS: [G32Reading; 2] = [G32Reading::SinRoll, G32Reading::CosRoll];

fn platform<T: Real>(g32: G32Reading) -> PlatformParams<T> {
    PlatformParams {
        g32,
        ..PlatformParams::default()
    }
}

/// Frobenius norm as `f64`.
fn norm<T: Real>(m: &Matrix3<T>) -> f64 {
    f64_of(m.norm())
}

/// det G = JRxx·JPyy·JYzz·cos θR (eq. 9), `G·B = I`, `G·A = -H`, and the `g32` entry, at one state.
fn check_state<T: Real>(angles: [f64; 3], rates: [f64; 3]) -> Result<(), TestCaseError> {
    let (angles, rates) = (vector::<T>(angles), vector::<T>(rates));
    for reading in READINGS {
        let p = platform::<T>(reading);
        let d = p
            .dynamics(&angles, &rates)
            .map_err(|e| TestCaseError::fail(format!("{e}")))?;
        let j = p.axis_inertia();
        let expected = f64_of(j.x * j.y * j.z * angles.x.cos());
        let det = f64_of(d.g.determinant());
        // The two terms of the cofactor expansion share the sign of cos θR (no cancellation), so
        // the determinant is exact to a few roundings (measured ≤ 2.3 eps): relative tolerance 16 eps.
        prop_assert!(
            (det - expected).abs() <= 16.0 * eps::<T>() * expected.abs(),
            "{reading:?}: det G = {det:e}, expected {expected:e}"
        );
        // Residual of an inverse: a few eps times cond(G) = ‖G‖·‖B‖ (measured ≤ 0.9 eps·cond);
        // tolerance 8 eps·cond.
        let cond = norm(&d.g) * norm(&d.b);
        let residual = norm(&(d.g * d.b - Matrix3::identity()));
        prop_assert!(
            residual <= 8.0 * eps::<T>() * cond,
            "{reading:?}: ‖GB - I‖ = {residual:e}, cond {cond:e}"
        );
        // A = -G⁻¹H ⇔ G·A + H = 0; same rounding argument scaled by ‖G‖‖A‖ + ‖H‖ (measured
        // ≤ 0.2 eps·cond·scale); tolerance 8 eps·cond·scale.
        let scale = norm(&d.g) * norm(&d.a) + norm(&d.h);
        let residual = norm(&(d.g * d.a + d.h));
        prop_assert!(
            residual <= 8.0 * eps::<T>() * cond * scale,
            "{reading:?}: ‖GA + H‖ = {residual:e}"
        );
        // The g32 reading selects sin or cos of the roll angle (exact: one multiplication).
        let g32 = match reading {
            G32Reading::SinRoll => p.yaw_inertia.z * angles.x.sin(),
            G32Reading::CosRoll => p.yaw_inertia.z * angles.x.cos(),
        };
        prop_assert_eq!(d.g[(2, 1)], g32);
    }
    Ok(())
}

/// Angles with |cos θR| > 1e-3 (away from the lock) and pitch, yaw anywhere on a few turns.
fn angles() -> impl Strategy<Value = [f64; 3]> {
    let roll = (-10.0f64..10.0).prop_filter("|cos θR| > 1e-3", |r| r.cos().abs() > 1e-3);
    (roll, -10.0f64..10.0, -10.0f64..10.0).prop_map(|(r, p, y)| [r, p, y])
}

fn rates() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-20.0f64..20.0)
}

proptest! {
    #![proptest_config(proptest_config(512))]

    #[test]
    fn determinant_inverse_and_a_matrix_f64(a in angles(), r in rates()) {
        check_state::<f64>(a, r)?;
    }

    #[test]
    fn determinant_inverse_and_a_matrix_f32(a in angles(), r in rates()) {
        check_state::<f32>(a, r)?;
    }
}

/// Roll within 1e-3 rad of ±π/2: either gimbal lock or a finite result, never NaN.
fn check_near_lock<T: Real>(offset: f64, sign: f64) -> Result<(), TestCaseError> {
    let angles = vector::<T>([sign * core::f64::consts::FRAC_PI_2 + offset, 0.3, -0.2]);
    let rates = vector::<T>([0.5, -0.4, 0.3]);
    for reading in READINGS {
        match platform::<T>(reading).dynamics(&angles, &rates) {
            Err(e) => prop_assert_eq!(e, Error::GimbalLock),
            Ok(d) => {
                // The margin 1e-4 bounds cond(G) by ~1e4·(J ratio): everything stays finite.
                prop_assert!(angles.x.cos().abs() >= lit(1e-4));
                let mut all =
                    d.g.iter()
                        .chain(d.h.iter())
                        .chain(d.a.iter())
                        .chain(d.b.iter());
                prop_assert!(
                    all.all(|v| v.is_finite()),
                    "non-finite dynamics at roll {:?}",
                    angles.x
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(proptest_config(256))]

    #[test]
    fn near_gimbal_lock_never_nan_f64(offset in -1e-3f64..1e-3, sign in prop::sample::select(vec![1.0, -1.0])) {
        check_near_lock::<f64>(offset, sign)?;
    }

    #[test]
    fn near_gimbal_lock_never_nan_f32(offset in -1e-3f64..1e-3, sign in prop::sample::select(vec![1.0, -1.0])) {
        check_near_lock::<f32>(offset, sign)?;
    }
}

/// θR = ±π/2 exactly and π/2 ± 1e-6: |cos θR| ≤ 1e-6 < margin 1e-4, so `GimbalLock` (an exact
/// error value, no tolerance), from the dynamics, the plant derivative and the plant constructor.
fn gimbal_lock_is_an_error<T: Real>() {
    let half_pi = core::f64::consts::FRAC_PI_2;
    for roll in [half_pi, -half_pi, half_pi + 1e-6, half_pi - 1e-6] {
        let angles = vector::<T>([roll, 0.1, 0.2]);
        let rates = vector::<T>([0.1, 0.2, 0.3]);
        for reading in READINGS {
            let p = platform::<T>(reading);
            assert_eq!(
                p.dynamics(&angles, &rates),
                Err(Error::GimbalLock),
                "roll {roll}, {reading:?}"
            );
            let plant = PlantParams {
                platform: p,
                ..PlantParams::default()
            };
            let state = PlantState { angles, rates };
            let torque = Vector3::repeat(lit(0.1));
            assert_eq!(
                plant.derivative(&state, &torque, &Vector3::zeros()),
                Err(Error::GimbalLock)
            );
            assert_eq!(
                gimbalctl_core::Plant::new(plant, state),
                Err(Error::GimbalLock)
            );
        }
    }
}

#[test]
fn gimbal_lock_is_an_error_f64() {
    gimbal_lock_is_an_error::<f64>();
}

#[test]
fn gimbal_lock_is_an_error_f32() {
    gimbal_lock_is_an_error::<f32>();
}

/// NaN and ±inf in angles or rates give `NonFinite` naming the input (exact error values).
fn non_finite_inputs_are_errors<T: Real>() {
    let p = PlatformParams::<T>::default();
    let ok = vector::<T>([0.1, 0.2, 0.3]);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..3 {
            let mut v = ok;
            v[i] = lit(bad);
            assert_eq!(
                p.dynamics(&v, &ok),
                Err(Error::NonFinite { name: "angles" })
            );
            assert_eq!(p.dynamics(&ok, &v), Err(Error::NonFinite { name: "rates" }));
        }
    }
}

#[test]
fn non_finite_inputs_are_errors_f64() {
    non_finite_inputs_are_errors::<f64>();
}

#[test]
fn non_finite_inputs_are_errors_f32() {
    non_finite_inputs_are_errors::<f32>();
}
