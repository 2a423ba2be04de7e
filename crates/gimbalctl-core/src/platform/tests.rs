//! Tests of the platform dynamics that reach inside the module (the trig, the frame's checks).

use super::*;

#[test]
fn acceleration_is_eq_10() {
    // ẋ2 = A x2 + B (T_M - δ) + d_t with the matrices of `dynamics`, for d_t an acceleration
    // and as a torque (then B d_t); 1e-12 rad/s² covers the rounding of two solution paths.
    let p = PlatformParams::<f64>::default();
    let (angles, rates) = (Vector3::new(0.4, -0.7, 1.0), Vector3::new(1.5, -2.0, 0.5));
    let (torque, friction, d) = (
        Vector3::new(0.3, -0.2, 0.1),
        Vector3::new(0.05, 0.01, -0.02),
        Vector3::new(1.0, 2.0, -1.0),
    );
    let m = p.dynamics(&angles, &rates).unwrap();
    let frame = p.frame(&angles, &rates).unwrap();
    let as_acceleration = m.a * rates + m.b * (torque - friction) + d;
    let as_torque = m.a * rates + m.b * (torque - friction + d);
    let got = frame.acceleration(
        &rates,
        &torque,
        &friction,
        &d,
        DisturbanceInput::Acceleration,
    );
    assert!((got - as_acceleration).amax() < 1e-12);
    let got = frame.acceleration(&rates, &torque, &friction, &d, DisturbanceInput::Torque);
    assert!((got - as_torque).amax() < 1e-12);
}

/// A frame refuses trig with any one non-finite entry, naming the angles, and the gimbal
/// lock starts strictly below the margin: at `|cos θR|` equal to it the frame is built and
/// `G⁻¹` is finite (validation guarantees that much).
#[test]
fn frame_checks_each_trig_entry_and_the_margin_boundary() {
    let p = PlatformParams::<f64>::default();
    let rates = Vector3::new(0.1, -0.2, 0.3);
    let finite = Trig::new(&Vector3::new(0.2, -0.4, 0.0));
    for entry in 0..4 {
        let mut trig = finite;
        *[&mut trig.s_r, &mut trig.c_r, &mut trig.s_p, &mut trig.c_p][entry] = f64::NAN;
        assert!(
            matches!(
                p.frame_from(&trig, &rates),
                Err(Error::NonFinite { name: "angles" })
            ),
            "entry {entry}"
        );
    }
    let m = p.gimbal_lock_margin;
    let mut at_margin = finite;
    (at_margin.s_r, at_margin.c_r) = ((1.0 - m * m).sqrt(), m);
    let frame = p.frame_from(&at_margin, &rates).expect("at the margin");
    assert!(frame.inverse().iter().all(|v| v.is_finite()));
    at_margin.c_r = m * (1.0 - f64::EPSILON);
    assert!(matches!(
        p.frame_from(&at_margin, &rates),
        Err(Error::GimbalLock)
    ));
}

/// The structured solves against nalgebra's general LU of G and of Gᵀ, with the Table 1
/// inertias at states where every angle-dependent entry of G is non-zero (roll and pitch
/// away from multiples of π/2), so a wrong entry or sign in either solve shows.
#[test]
fn structured_solves_match_a_general_lu() {
    let p = PlatformParams::<f64>::default();
    let rhs = Vector3::new(0.7, -1.3, 2.1);
    for angles in [
        Vector3::new(0.4, -0.7, 1.0),
        Vector3::new(-1.2, 2.5, 0.0),
        Vector3::new(2.9, 0.3, -3.0),
    ] {
        let frame = p.frame(&angles, &Vector3::new(0.5, -0.2, 0.1)).unwrap();
        let direct = frame.g.lu().solve(&rhs).unwrap();
        let transposed = frame.g.transpose().lu().solve(&rhs).unwrap();
        assert!((frame.solve(&rhs) - direct).amax() < 1e-12 * direct.amax());
        assert!(
            (frame.solve_transposed(&rhs) - transposed).amax() < 1e-12 * transposed.amax(),
            "at {angles}"
        );
    }
}

#[test]
fn shifted_trig_matches_sin_cos() {
    // Increments up to the polynomial limit (0.1 rad) and past it (exact fallback). The
    // polynomial's own error is below 3e-19; what is left is the rounding of the two
    // products and the sum, a few ulps at 1 (2.2e-16 each).
    // The last three take the exact path because one increment (or both) is far past the
    // limit, where the polynomial would be wrong by far more than the tolerance.
    let steps = [0.1, -0.075, 1e-3, 3e-5, 0.0, 0.2]
        .map(|delta| (delta, -delta / 2.0))
        .into_iter()
        .chain([(3.0, 0.01), (0.01, -2.5), (1.5, 1.5)]);
    for (k, (roll_step, pitch_step)) in steps.enumerate() {
        let angles = Vector3::new(0.3 + k as f64, -1.1 + 0.4 * k as f64, 0.0);
        let step = Vector3::new(roll_step, pitch_step, 0.0);
        let shifted = Trig::new(&angles).shifted(&angles, &step);
        let exact = Trig::new(&(angles + step));
        for (a, b) in [
            (shifted.s_r, exact.s_r),
            (shifted.c_r, exact.c_r),
            (shifted.s_p, exact.s_p),
            (shifted.c_p, exact.c_p),
        ] {
            assert!((a - b).abs() < 6e-16, "{a} vs {b} at step {step}");
        }
    }
}
