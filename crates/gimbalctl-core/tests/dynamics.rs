//! Platform dynamics (eqs. 3-10): the determinant identity of eq. (9), `B = G⁻¹`, `A = -G⁻¹H`,
//! the derivative structure of H (the rule for the default `h11`, `h33` readings) and the printed
//! formulas of the other readings, gimbal lock and non-finite inputs, at `f32` and `f64`.

mod common;

use common::{eps, f64_of, proptest_config, vector};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    Error, G32Reading, H11Reading, H33Reading, Matrix3, PlantParams, PlantState, PlatformParams,
    Real, Vector3,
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
        // The g32 reading selects sin or cos of the roll angle: JYzz times it, against the
        // double-precision value of the same argument, within the core's sine (2 ulps at f32,
        // the platform's at f64) and the product's rounding: 4 eps·JYzz.
        let (roll, j_yzz) = (f64_of(angles.x), f64_of(p.yaw_inertia.z));
        let g32 = match reading {
            G32Reading::SinRoll => j_yzz * roll.sin(),
            G32Reading::CosRoll => j_yzz * roll.cos(),
        };
        prop_assert!(
            (f64_of(d.g[(2, 1)]) - g32).abs() <= 4.0 * eps::<T>() * j_yzz,
            "{reading:?}: g32 = {:e}, expected {g32:e}",
            f64_of(d.g[(2, 1)])
        );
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

/// Largest angle magnitude the strategies produce (rad), for the rounding bound below.
const ANGLE_RANGE: f64 = 10.0;

/// How far `p`'s H departs from the derivative structure of the module docs,
/// `H = diag(kR, 0, kY) · dG/dt` with `kR = (JRyy - JRzz)/JRxx`, `kY = (JYyy - JYxx)/JYzz`,
/// measured independently of H's formulas: dG/dt is the central difference of `g_matrix` along
/// the trajectory `θ(t) = θ0 + θ̇ t` over `t = ±τ`, `τ = step / Ω`, `Ω = |θ̇R| + |θ̇P|` (so the
/// angles move by at most `step`). Returns the largest `|h_ij - k_i ΔG_ij / 2τ|` over the
/// tolerance of row i (pitch row: H must be exactly 0, G constant):
///
/// `tol_i = |k_i| J_i Ω (step²/6 + eps (2·ANGLE_RANGE + 6) / step)`, `J_i` = JRxx, JPyy, JYzz.
///
/// Every entry of G is `J_i` times a product of two sines or cosines of θR, θP, so along the
/// trajectory its third derivative is at most `J_i Ω³`: the truncation of the central difference
/// is at most `J_i Ω³ τ²/6 = J_i Ω step²/6`. Rounding: each angle `θ0 ± θ̇τ` is within
/// `eps (|θ| + step)` and each G entry within `J_i eps (2|θ| + 5)` (two trig factors carrying the
/// angle error, their own 1 ulp, two products); the difference of two such entries over 2τ is
/// off by at most `J_i eps (2|θ| + 5) Ω / step`, and H's own rounding adds under `J_i eps Ω`.
/// Measured over 20000 random states: at most 0.17 (f64) and 0.39 (f32) of the tolerance.
fn derivative_mismatch<T: Real>(
    p: &PlatformParams<T>,
    angles: [f64; 3],
    rates: [f64; 3],
    step: f64,
) -> f64 {
    let (theta, rate) = (vector::<T>(angles), vector::<T>(rates));
    let omega = f64_of(rate.x.abs() + rate.y.abs());
    let tau: T = lit(step / omega);
    let g_plus = p.g_matrix(&(theta + rate * tau));
    let g_minus = p.g_matrix(&(theta - rate * tau));
    let h = p.h_matrix(&theta, &rate);
    let (jr, jp, jy) = (p.roll_inertia, p.pitch_inertia, p.yaw_inertia);
    let factor = [
        f64_of(jr.y - jr.z) / f64_of(jr.x),
        0.0,
        f64_of(jy.y - jy.x) / f64_of(jy.z),
    ];
    let inertia = [f64_of(jr.x), f64_of(jp.y), f64_of(jy.z)];
    let rounding = eps::<T>() * (2.0 * ANGLE_RANGE + 6.0) / step;
    let mut worst = 0.0f64;
    for i in 0..3 {
        let tol = factor[i].abs() * inertia[i] * omega * (step * step / 6.0 + rounding);
        for j in 0..3 {
            let dg = (f64_of(g_plus[(i, j)]) - f64_of(g_minus[(i, j)])) / (2.0 * f64_of(tau));
            let err = (f64_of(h[(i, j)]) - factor[i] * dg).abs();
            let ratio = if err == 0.0 { 0.0 } else { err / tol };
            worst = worst.max(ratio);
        }
    }
    worst
}

/// Central-difference step (largest angle increment, rad) per type: near the optimum
/// `(3 eps (2·ANGLE_RANGE + 6))^(1/3)` for `f32` (tolerance 2.2e-4 of |k| J Ω); small for `f64`
/// (tolerance 5.9e-10 of |k| J Ω).
fn derivative_step<T: Real>() -> f64 {
    if eps::<T>() > 1e-10 { 2e-2 } else { 1e-5 }
}

/// Rates with `Ω = |θ̇R| + |θ̇P|` away from 0 (the step is `step / Ω`).
fn moving_rates() -> impl Strategy<Value = [f64; 3]> {
    rates().prop_filter("Ω > 1e-3", |r| r[0].abs() + r[1].abs() > 1e-3)
}

/// The default readings (`g32` sin, `h11` list, `h33` derivative) satisfy the structure.
fn check_default_is_derivative<T: Real>(
    angles: [f64; 3],
    rates: [f64; 3],
) -> Result<(), TestCaseError> {
    let worst = derivative_mismatch(
        &PlatformParams::<T>::default(),
        angles,
        rates,
        derivative_step::<T>(),
    );
    prop_assert!(
        worst <= 1.0,
        "H departs from diag(kR, 0, kY)·dG/dt by {worst} tolerances"
    );
    Ok(())
}

proptest! {
    #![proptest_config(proptest_config(512))]

    #[test]
    fn default_h_is_derivative_of_g_f64(a in angles(), r in moving_rates()) {
        check_default_is_derivative::<f64>(a, r)?;
    }

    #[test]
    fn default_h_is_derivative_of_g_f32(a in angles(), r in moving_rates()) {
        check_default_is_derivative::<f32>(a, r)?;
    }
}

/// Each non-default reading breaks the structure at a generic state, by far more than the
/// tolerance (so the check above tells the readings apart): at this state the departures are
/// 2·|JRyy - JRzz|·|θ̇P sin θP| = 2.1e-2 (h11 eq. 6), 2·|JYyy - JYxx|·|θ̇P cos θR sin θP| = 7.5e-3
/// (h33 printed) and |JYyy - JYxx|·|θ̇R|·|cos θR + sin θR| = 1.7e-2 (g32 cos), against
/// tolerances below 2e-5; asserted above 100 tolerances.
fn non_default_readings_break_the_structure<T: Real>() {
    let (angles, rates) = ([0.3, -0.5, 0.2], [1.2, -0.7, 0.4]);
    let step = derivative_step::<T>();
    let default = PlatformParams::<T>::default();
    assert!(derivative_mismatch(&default, angles, rates, step) <= 1.0);
    for p in [
        PlatformParams {
            h11: H11Reading::Eq6,
            ..default
        },
        PlatformParams {
            h33: H33Reading::Printed,
            ..default
        },
        PlatformParams {
            g32: G32Reading::CosRoll,
            ..default
        },
    ] {
        let worst = derivative_mismatch(&p, angles, rates, step);
        assert!(worst > 100.0, "{p:?}: only {worst} tolerances off");
    }
}

#[test]
fn non_default_readings_break_the_structure_f64() {
    non_default_readings_break_the_structure::<f64>();
}

#[test]
fn non_default_readings_break_the_structure_f32() {
    non_default_readings_break_the_structure::<f32>();
}

/// Every reading of `h11` and `h33` at one state, against the printed formulas worked out by hand
/// (checked with python3). State θR = 0.3, θP = -0.5, θ̇R = 1.2, θ̇P = -0.7:
/// sin θR = 0.295520, cos θR = 0.955336, sin θP = -0.479426, cos θP = 0.877583,
/// JRyy - JRzz = 0.05125 - 0.01980 = 0.03145, JYyy - JYxx = 0.05929 - 0.04763 = 0.01166.
/// - Eq. (6): h11 = θ̇P (JRyy - JRzz) sin θP = (-0.7)(0.03145)(-0.479426) = 0.0105546.
/// - List (eq. 8): h11 = θ̇P (JRzz - JRyy) sin θP = -0.0105546.
/// - Printed: h33 = (JYyy - JYxx)(θ̇P cos θR sin θP - θ̇R sin θR cos θP)
///   = 0.01166 (0.320609 - 0.311212) = 1.09567e-4.
/// - Derivative: h33 = -(JYyy - JYxx)(θ̇P cos θR sin θP + θ̇R sin θR cos θP)
///   = -0.01166 (0.320609 + 0.311212) = -7.36703e-3.
/// - Common to all: h13 = θ̇P (JRyy - JRzz) cos θP = -1.93200e-2,
///   h31 = (JYyy - JYxx)(θ̇R sin θR sin θP - θ̇P cos θR cos θP) = 4.86053e-3,
///   h32 = (JYyy - JYxx) θ̇R cos θR = 1.33671e-2.
///
/// The literals are these values to 16 digits. Tolerance 16 eps of `|JYyy - JYxx|·(|θ̇R| + |θ̇P|)`
/// (the size of the terms, which cancel in the printed h33): rounding of the inputs, of the
/// inertia differences (1.6 eps relative) and of three products.
fn readings_give_printed_formulas<T: Real>() {
    let (angles, rates) = (vector::<T>([0.3, -0.5, 0.2]), vector::<T>([1.2, -0.7, 0.4]));
    let tol = 16.0 * eps::<T>() * 0.01166 * 1.9;
    let close = |got: T, want: f64, what: &str| {
        let got = f64_of(got);
        assert!(
            (got - want).abs() <= tol,
            "{what}: {got:e}, expected {want:e}"
        );
    };
    for h11 in [H11Reading::List, H11Reading::Eq6] {
        for h33 in [H33Reading::Derivative, H33Reading::Printed] {
            let p = PlatformParams::<T> {
                h11,
                h33,
                ..PlatformParams::default()
            };
            let h = p.h_matrix(&angles, &rates);
            let what = format!("{h11:?}, {h33:?}");
            let want_h11 = match h11 {
                H11Reading::List => -0.010554553232371526,
                H11Reading::Eq6 => 0.010554553232371526,
            };
            let want_h33 = match h33 {
                H33Reading::Derivative => -0.007367032319626412,
                H33Reading::Printed => 0.00010956717224478432,
            };
            close(h[(0, 0)], want_h11, &format!("h11 {what}"));
            close(h[(2, 2)], want_h33, &format!("h33 {what}"));
            close(h[(0, 2)], -0.01931998010001655, &format!("h13 {what}"));
            close(h[(2, 0)], 0.004860526145031334, &format!("h31 {what}"));
            close(h[(2, 1)], 0.013367068155845483, &format!("h32 {what}"));
            for (i, j) in [(0, 1), (1, 0), (1, 1), (1, 2)] {
                assert_eq!(h[(i, j)], T::zero(), "h{}{} {what}", i + 1, j + 1);
            }
        }
    }
}

#[test]
fn readings_give_printed_formulas_f64() {
    readings_give_printed_formulas::<f64>();
}

#[test]
fn readings_give_printed_formulas_f32() {
    readings_give_printed_formulas::<f32>();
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

/// The full `ẋ2` of eq. (10) at one moving state against values worked out independently of the
/// crate (NumPy, from the paper's formulas with the default readings): θ = (0.3, -0.5, 0.2) rad,
/// θ̇ = (1.2, -0.7, 0.4) rad/s, T_M = (0.3, -0.2, 0.1) N·m, d_t = (0.05, -0.02, 0.03).
/// - G = [[JRxx cθP, 0, JRxx sθP], [0, JPyy, 0], [-JYzz cθR sθP, JYzz sθR, JYzz cθR cθP]], H as in
///   `readings_give_printed_formulas` (h11 list, h33 derivative); cond(G) = 4.07.
/// - Every rate is outside the stick band, so δ is eq. (2): `kv θ̇ + (Fc + (Fm - Fc) e^(-|θ̇|)) sgn θ̇`
///   = (0.649517913178683, -0.402448779556871, 0.255054800690535) N·m.
/// - `ẋ2 = G⁻¹(T_M + d_t - δ - H θ̇)` (d_t a torque, the default) = (-19.331460985421355,
///   16.40726434863949, 1.4858198739787136) rad/s², and `G⁻¹(T_M - δ - H θ̇) + d_t` (d_t an
///   acceleration) = (-22.6774780581527, 18.18582549971863, 1.9043593586728624) rad/s²
///   (`numpy.linalg.solve`).
///
/// Tolerance 64 eps·22.7 rad/s² (the largest entry; cond(G) = 4 and a few roundings per term):
/// 3e-14 at f64, 1.7e-4 at f32. A sign flipped in any entry of G or H, or in the friction, moves
/// some entry by more than 0.1 rad/s².
fn acceleration_matches_hand_values<T: Real>() {
    use gimbalctl_core::DisturbanceInput;
    let state = PlantState {
        angles: vector::<T>([0.3, -0.5, 0.2]),
        rates: vector::<T>([1.2, -0.7, 0.4]),
    };
    let (torque, disturbance) = (
        vector::<T>([0.3, -0.2, 0.1]),
        vector::<T>([0.05, -0.02, 0.03]),
    );
    let tolerance = 64.0 * eps::<T>() * 22.7;
    for (input, expected) in [
        (
            DisturbanceInput::Torque,
            [-19.331460985421355, 16.40726434863949, 1.4858198739787136],
        ),
        (
            DisturbanceInput::Acceleration,
            [-22.6774780581527, 18.18582549971863, 1.9043593586728624],
        ),
    ] {
        let mut params = PlantParams::<T>::default();
        params.platform.disturbance_input = input;
        let derivative = params
            .derivative(&state, &torque, &disturbance)
            .expect("away from gimbal lock");
        assert_eq!(derivative.held, [false; 3], "{input:?}");
        for i in 0..3 {
            let got = f64_of(derivative.rates[i]);
            assert!(
                (got - expected[i]).abs() <= tolerance,
                "{input:?} axis {i}: ẋ2 = {got:e}, expected {:e}",
                expected[i]
            );
        }
        let friction = [0.649517913178683, -0.40244877955687114, 0.2550548006905346];
        for i in 0..3 {
            let got = f64_of(derivative.friction[i]);
            assert!(
                (got - friction[i]).abs() <= 16.0 * eps::<T>(),
                "δ axis {i}: {got:e}"
            );
        }
    }
}

#[test]
fn acceleration_matches_hand_values_f64() {
    acceleration_matches_hand_values::<f64>();
}

#[test]
fn acceleration_matches_hand_values_f32() {
    acceleration_matches_hand_values::<f32>();
}
