use super::*;
use crate::math::Matrix3;

/// The error dynamics `Φ (I - Lc C)` of one axis for bandwidth `w` and step `h`.
fn error_matrix(w: f64, h: f64) -> Matrix3<f64> {
    let params = EsoParams {
        bandwidth: Vector3::repeat(w),
        ..EsoParams::default()
    };
    let [l1, l2, l3] = params.gains(h);
    #[rustfmt::skip]
    let phi = Matrix3::new(
        1.0, h, h * h / 2.0,
        0.0, 1.0, h,
        0.0, 0.0, 1.0,
    );
    let mut correction = Matrix3::identity();
    correction[(0, 0)] -= l1.x;
    correction[(1, 0)] -= l2.x;
    correction[(2, 0)] -= l3.x;
    phi * correction
}

/// `det(zI - M) = (z - β)³`: trace 3β, sum of the principal 2×2 minors 3β², determinant β³.
#[test]
fn gains_place_the_three_poles_at_the_image_of_the_bandwidth() {
    for (w, h) in [(100.0, 1e-3), (1000.0, 1e-3), (5.0, 1e-4), (300.0, 1e-2)] {
        let m = error_matrix(w, h);
        let beta = f64::exp(-w * h);
        let minors = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)] + m[(0, 0)] * m[(2, 2)]
            - m[(0, 2)] * m[(2, 0)]
            + m[(1, 1)] * m[(2, 2)]
            - m[(1, 2)] * m[(2, 1)];
        let scale = 1e-12;
        assert!((m.trace() - 3.0 * beta).abs() < scale, "trace at {w}, {h}");
        assert!(
            (minors - 3.0 * beta * beta).abs() < scale,
            "minors at {w}, {h}"
        );
        assert!(
            (m.determinant() - beta.powi(3)).abs() < scale,
            "det at {w}, {h}"
        );
    }
}

/// The double integrator `θ̈ = a + f` sampled exactly: the observer's disturbance estimate
/// converges to a constant `f` exactly, and lags a ramp `f = c t` by `3c/ω_o` (the
/// continuous observer's steady-state error; the discrete one is within 2 % of it at
/// `ω_o h = 0.05`). The known acceleration `a` is a sine the observer is told of.
#[test]
fn disturbance_estimate_converges_to_a_constant_and_lags_a_ramp() {
    let (w, h) = (50.0, 1e-3);
    for ramp in [0.0, 2.0] {
        let constant = 0.7;
        let mut observer = ExtendedStateObserver::new(EsoParams {
            bandwidth: Vector3::repeat(w),
            ..EsoParams::default()
        })
        .unwrap();
        let (mut angle, mut rate) = (0.1, 0.0);
        let mut last = 0.0;
        for k in 0..4000 {
            let t = k as f64 * h;
            let estimate = observer.correct(&Vector3::repeat(angle), h).unwrap();
            last = estimate.disturbance.x - (constant + ramp * t);
            let known = (3.0 * t).sin();
            observer.predict(&Vector3::repeat(known), h).unwrap();
            // Exact over the sample: a held, f = constant + ramp·t linear in time.
            let f0 = constant + ramp * t;
            angle += rate * h + (known + f0) * h * h / 2.0 + ramp * h * h * h / 6.0;
            rate += (known + f0) * h + ramp * h * h / 2.0;
        }
        if ramp == 0.0 {
            assert!(last.abs() < 1e-9, "constant: error {last:e}");
        } else {
            let lag = -3.0 * ramp / w;
            assert!(
                (last - lag).abs() < 0.02 * lag.abs(),
                "ramp: {last} vs {lag}"
            );
        }
    }
}

#[test]
fn a_failed_update_changes_nothing() {
    let mut observer = ExtendedStateObserver::<f64>::new(EsoParams::default()).unwrap();
    observer.correct(&Vector3::repeat(0.2), 1e-3).unwrap();
    let before = observer;
    assert!(observer.correct(&Vector3::repeat(f64::NAN), 1e-3).is_err());
    assert!(
        observer
            .predict(&Vector3::repeat(f64::INFINITY), 1e-3)
            .is_err()
    );
    assert!(observer.correct(&Vector3::repeat(0.2), -1.0).is_err());
    assert_eq!(observer, before);
    let bad = EsoParams {
        bandwidth: Vector3::new(1.0, 0.0, 1.0),
        ..EsoParams::default()
    };
    assert!(ExtendedStateObserver::new(bad).is_err());
    for form in [
        EsoForm::fal(0.0),
        EsoForm::fal(f64::INFINITY),
        EsoForm::Fal {
            band: 1e-3,
            rate_exponent: 1.5,
            disturbance_exponent: 0.25,
        },
        EsoForm::Fal {
            band: 1e-3,
            rate_exponent: 0.5,
            disturbance_exponent: 0.0,
        },
    ] {
        let params = EsoParams {
            form,
            ..EsoParams::default()
        };
        assert!(ExtendedStateObserver::new(params).is_err(), "{form:?}");
    }
}

fn observer(form: EsoForm<f64>) -> ExtendedStateObserver<f64> {
    ExtendedStateObserver::new(EsoParams {
        bandwidth: Vector3::repeat(80.0),
        form,
    })
    .unwrap()
}

/// Han's `fal(e, α, δ)` written from its definition.
fn fal(e: f64, alpha: f64, delta: f64) -> f64 {
    if e.abs() <= delta {
        e / delta.powf(1.0 - alpha)
    } else {
        e.abs().powf(alpha) * e.signum()
    }
}

/// Inside the band the `fal` observer is the linear one to the last bit; beyond it, one
/// correction adds `Lc2 δ^(1-α2) fal(ε, α2, δ)` and `Lc3 δ^(1-α3) fal(ε, α3, δ)`.
#[test]
fn fal_corrections_are_linear_in_the_band_and_hans_beyond() {
    let (h, delta) = (1e-3, 1e-3);
    let [l1, l2, l3] = observer(EsoForm::Linear).params.gains(h);
    for innovation in [3e-4, -9.9e-4, 2e-3, -0.05, 0.7] {
        let mut linear = observer(EsoForm::Linear);
        let mut nonlinear = observer(EsoForm::fal(delta));
        for o in [&mut linear, &mut nonlinear] {
            o.start(&Vector3::zeros(), &Vector3::repeat(0.1)).unwrap();
        }
        let y = Vector3::new(innovation, -innovation, innovation / 2.0);
        let a = linear.correct(&y, h).unwrap();
        let b = nonlinear.correct(&y, h).unwrap();
        assert_eq!(a.angle, b.angle);
        if innovation.abs() <= delta {
            assert_eq!(a, b, "inside the band at {innovation}");
            continue;
        }
        for i in 0..3 {
            let e = y[i];
            let rate = 0.1 + l2[i] * delta.powf(0.5) * fal(e, 0.5, delta);
            let disturbance = l3[i] * delta.powf(0.75) * fal(e, 0.25, delta);
            assert!((b.rate[i] - rate).abs() < 1e-12 * rate.abs().max(1.0));
            assert!((b.disturbance[i] - disturbance).abs() < 1e-9 * disturbance.abs());
            assert!((b.angle[i] - l1[i] * e).abs() < 1e-15);
        }
    }
}

/// On the exactly sampled double integrator with a constant disturbance and a 0.2 rad error
/// at the start, both forms converge to the disturbance exactly; the `fal` observer's
/// estimate overshoots it less (Han's reason for the form).
#[test]
fn fal_observer_converges_with_less_peaking() {
    let (h, f) = (1e-3, 3.0);
    let mut peaks = [0.0f64; 2];
    for (k, form) in [EsoForm::Linear, EsoForm::fal(1e-3)]
        .into_iter()
        .enumerate()
    {
        let mut o = observer(form);
        o.start(&Vector3::repeat(0.2), &Vector3::zeros()).unwrap();
        let (mut angle, mut rate) = (0.0, 0.0);
        let mut last = 0.0;
        for _ in 0..6000 {
            let z = o.correct(&Vector3::repeat(angle), h).unwrap();
            peaks[k] = peaks[k].max((z.disturbance.x - f).abs());
            last = z.disturbance.x - f;
            o.predict(&Vector3::zeros(), h).unwrap();
            angle += rate * h + f * h * h / 2.0;
            rate += f * h;
        }
        assert!(last.abs() < 1e-6, "{form:?}: error {last:e}");
    }
    assert!(peaks[1] < 0.5 * peaks[0], "peaks {peaks:?}");
}
