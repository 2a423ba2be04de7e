//! Validation: constructors reject bad parameters with errors that name them, and
//! `Controller::update` rejects non-finite inputs and bad steps without touching its state.

mod common;

use common::{all_controllers, assert_bitwise_eq, default_plant, sine_tracking};
use gimbalctl_core::math::lit;
use gimbalctl_core::{
    ClosedLoop, Controller, Error, FrictionParams, Measurement, Pid, PidParams, Plant, PlantParams,
    PlantState, PlatformParams, RbfParams, Real, Reference, SlidingMode, SlidingModeParams,
    TdParams, TorqueLimit, TrackingDifferentiator, Vector3,
};

/// The name carried by an `InvalidParameter` error, or a panic naming what came instead.
#[track_caller]
fn rejected_name<V: core::fmt::Debug>(result: Result<V, Error>) -> &'static str {
    match result {
        Err(Error::InvalidParameter { name, .. }) => name,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

fn sliding<T: Real>(edit: impl FnOnce(&mut SlidingModeParams<T>)) -> &'static str {
    let mut params = SlidingModeParams::<T>::nnftsmc();
    edit(&mut params);
    rejected_name(SlidingMode::new(params))
}

fn plant_rejection<T: Real>(edit: impl FnOnce(&mut PlantParams<T>)) -> &'static str {
    let mut params = PlantParams::<T>::default();
    edit(&mut params);
    rejected_name(Plant::new(params, PlantState::default()))
}

/// Each bad parameter is rejected with its own name (exact string match).
fn constructors_name_the_bad_parameter<T: Real>() {
    // Exponents: p, q odd with p > q > 0; m, n odd with m > n > 0 and m + n even.
    assert_eq!(sliding::<T>(|p| p.surface.p = 8), "p, q");
    assert_eq!(sliding::<T>(|p| p.surface.q = 4), "p, q");
    assert_eq!(
        sliding::<T>(|p| (p.surface.q, p.surface.p) = (9, 5)),
        "p, q"
    );
    assert_eq!(sliding::<T>(|p| p.reaching.n = 2), "m, n");
    assert_eq!(
        sliding::<T>(|p| (p.reaching.n, p.reaching.m) = (7, 5)),
        "m, n"
    );
    assert_eq!(
        sliding::<T>(|p| (p.reaching.n, p.reaching.m) = (5, 5)),
        "m, n"
    );
    // Gains and bands.
    assert_eq!(sliding::<T>(|p| p.surface.linear.x = lit(-1.0)), "alpha");
    assert_eq!(sliding::<T>(|p| p.surface.terminal.y = lit(-1.0)), "beta");
    assert_eq!(
        sliding::<T>(|p| p.reaching.proportional.z = lit(-1.0)),
        "psi"
    );
    assert_eq!(sliding::<T>(|p| p.reaching.power.x = lit(f64::NAN)), "phi");
    assert_eq!(
        sliding::<T>(|p| p.surface.singularity_band = T::zero()),
        "singularity_band"
    );
    assert_eq!(
        sliding::<T>(|p| p.reaching.boundary_layer = lit(-0.1)),
        "boundary_layer"
    );
    assert_eq!(
        sliding::<T>(|p| p.torque_limit = TorqueLimit::uniform(T::zero())),
        "torque_limit"
    );
    // The network: negative width, zero gain.
    let with_network = |edit: fn(&mut RbfParams<T, 7>)| {
        sliding::<T>(|p| {
            let mut network = RbfParams::default();
            edit(&mut network);
            p.network = Some(network);
        })
    };
    assert_eq!(with_network(|n| n.widths[3] = lit(-4.0)), "widths");
    assert_eq!(with_network(|n| n.gain.y = T::zero()), "gain");
    // The nominal model inside the controller and the true plant: negative inertia.
    assert_eq!(
        sliding::<T>(|p| p.nominal.roll_inertia.x = lit(-0.01)),
        "roll_inertia"
    );
    assert_eq!(
        plant_rejection::<T>(|p| p.platform.pitch_inertia.y = lit(-0.01)),
        "pitch_inertia"
    );
    assert_eq!(
        plant_rejection::<T>(|p| p.platform.yaw_inertia.z = T::zero()),
        "yaw_inertia"
    );
    assert_eq!(
        plant_rejection::<T>(|p| p.platform.gimbal_lock_margin = T::one()),
        "gimbal_lock_margin"
    );
    // Friction and integration.
    assert_eq!(
        plant_rejection::<T>(|p| p.friction.stick_band = T::zero()),
        "stick_band"
    );
    assert_eq!(
        plant_rejection::<T>(|p| p.friction.coulomb.x = lit(0.07)),
        "coulomb"
    );
    assert_eq!(
        plant_rejection::<T>(|p| p.friction.viscous.y = lit(-0.5)),
        "viscous"
    );
    assert_eq!(plant_rejection::<T>(|p| p.substeps = 0), "substeps");
    // PID and the differentiator.
    let pid = |edit: fn(&mut PidParams<T>)| {
        let mut params = PidParams::<T>::default();
        edit(&mut params);
        rejected_name(Pid::new(params))
    };
    assert_eq!(pid(|p| p.kp.x = lit(-1.0)), "kp");
    assert_eq!(pid(|p| p.ki.y = lit(f64::INFINITY)), "ki");
    assert_eq!(
        pid(|p| p.derivative_filter = lit(-1e-3)),
        "derivative_filter"
    );
    assert_eq!(
        pid(|p| p.torque_limit = TorqueLimit::uniform(lit(-0.2))),
        "torque_limit"
    );
    assert_eq!(
        rejected_name(TrackingDifferentiator::new(TdParams::<T>::new(T::zero()))),
        "speed"
    );
    let low_filter = TdParams {
        speed: lit(40.0),
        filter_factor: lit(0.5),
    };
    assert_eq!(
        rejected_name(TrackingDifferentiator::<T>::new(low_filter)),
        "filter_factor"
    );
    // The loop: a zero sample time.
    let mut lp = sine_tracking::<T>();
    lp.sample_time = T::zero();
    let pid = Pid::new(PidParams::default()).expect("valid PID");
    assert_eq!(
        rejected_name(ClosedLoop::new(default_plant::<T>(), pid, lp)),
        "sample_time"
    );
    // And the defaults themselves are valid.
    assert!(PlatformParams::<T>::default().validate().is_ok());
    assert!(FrictionParams::<T>::default().validate().is_ok());
}

#[test]
fn constructors_name_the_bad_parameter_f64() {
    constructors_name_the_bad_parameter::<f64>();
}

#[test]
fn constructors_name_the_bad_parameter_f32() {
    constructors_name_the_bad_parameter::<f32>();
}

/// A valid measurement and reference at sample `k` (a moving platform, a moving reference).
fn valid<T: Real>(k: usize) -> (Measurement<T>, Reference<T>) {
    let t = k as f64 * 1e-3;
    let angles = Vector3::from_fn(|i, _| lit(0.2 * (3.0 * t + i as f64).sin()));
    let rates = Vector3::from_fn(|i, _| lit(0.6 * (3.0 * t + i as f64).cos()));
    let reference =
        Vector3::from_fn(|i, _| lit((core::f64::consts::PI * t).sin() * (i as f64 + 1.0) / 3.0));
    (Measurement { angles, rates }, Reference::angles(reference))
}

/// The invalid calls and the error each must return (exact error values).
fn invalid_calls<T: Real>() -> Vec<(Measurement<T>, Reference<T>, T, Error)> {
    let (m, r) = valid::<T>(0);
    let nan: T = lit(f64::NAN);
    let mut bad_angles = m;
    bad_angles.angles.y = nan;
    let mut bad_rates = m;
    bad_rates.rates.z = lit(f64::INFINITY);
    let mut bad_reference = r;
    bad_reference.angles.x = nan;
    let bad_reference_rate =
        Reference::with_derivatives(r.angles, Vector3::repeat(nan), Vector3::zeros());
    let dt: T = lit(1e-3);
    vec![
        (
            bad_angles,
            r,
            dt,
            Error::NonFinite {
                name: "measurement.angles",
            },
        ),
        (
            bad_rates,
            r,
            dt,
            Error::NonFinite {
                name: "measurement.rates",
            },
        ),
        (
            m,
            bad_reference,
            dt,
            Error::NonFinite {
                name: "reference.angles",
            },
        ),
        (
            m,
            bad_reference_rate,
            dt,
            Error::NonFinite {
                name: "reference.rates",
            },
        ),
        (m, r, T::zero(), Error::InvalidStep { name: "dt" }),
        (m, r, -dt, Error::InvalidStep { name: "dt" }),
        (m, r, nan, Error::InvalidStep { name: "dt" }),
        (m, r, lit(f64::INFINITY), Error::InvalidStep { name: "dt" }),
    ]
}

/// For every controller, fresh and after 50 updates: each invalid call returns its error and leaves
/// the controller bitwise unchanged, so the next valid update equals (bitwise) the one an untouched
/// copy gives.
fn bad_updates_leave_the_state_unchanged<T: Real>() {
    let dt: T = lit(1e-3);
    for (name, fresh) in all_controllers::<T>() {
        let mut warmed = fresh;
        for k in 0..50 {
            let (m, r) = valid::<T>(k);
            warmed.update(&m, &r, dt).expect("valid update");
        }
        for (label, start, next) in [("fresh", fresh, 0), ("after 50 updates", warmed, 50)] {
            let mut controller = start;
            for (m, r, step, expected) in invalid_calls::<T>() {
                assert_eq!(
                    controller.update(&m, &r, step),
                    Err(expected),
                    "{name} {label}"
                );
                assert_bitwise_eq(
                    &controller,
                    &start,
                    &format!("{name} {label}: state after {expected:?}"),
                );
            }
            let (m, r) = valid::<T>(next);
            let mut untouched = start;
            let reference_output = untouched.update(&m, &r, dt).expect("valid update");
            let output = controller.update(&m, &r, dt).expect("valid update");
            assert_bitwise_eq(
                &output,
                &reference_output,
                &format!("{name} {label}: next valid update"),
            );
        }
    }
}

#[test]
fn bad_updates_leave_the_state_unchanged_f64() {
    bad_updates_leave_the_state_unchanged::<f64>();
}

#[test]
fn bad_updates_leave_the_state_unchanged_f32() {
    bad_updates_leave_the_state_unchanged::<f32>();
}

/// The network's leakage σ and weight bound: finite and ≥ 0, 0 admitted (off), and σ at most the
/// magnitude limit, which itself is admitted (exact error values, no tolerance).
/// `RbfNetwork::params` gives back what the network was built with.
fn network_leakage_and_bound_ranges<T: Real>() {
    use gimbalctl_core::RbfNetwork;
    use gimbalctl_core::math::magnitude_limit;
    let network = |edit: &dyn Fn(&mut RbfParams<T, 7>)| {
        let mut params = RbfParams::default();
        edit(&mut params);
        RbfNetwork::new(params).map(|n| *n.params() == params)
    };
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(rejected_name(network(&|p| p.leakage = lit(bad))), "leakage");
        assert_eq!(
            rejected_name(network(&|p| p.weight_bound = lit(bad))),
            "weight_bound"
        );
    }
    let limit = magnitude_limit::<T>();
    assert_eq!(
        rejected_name(network(&|p| p.leakage = limit * lit(2.0))),
        "leakage"
    );
    for edit in [
        &(|p: &mut RbfParams<T, 7>| p.leakage = T::zero()) as &dyn Fn(&mut RbfParams<T, 7>),
        &|p| p.leakage = limit,
        &|p| p.weight_bound = T::zero(),
        &|p| p.weight_bound = lit(5.0),
    ] {
        assert_eq!(network(edit), Ok(true));
    }
}

#[test]
fn network_leakage_and_bound_ranges_f64() {
    network_leakage_and_bound_ranges::<f64>();
}

#[test]
fn network_leakage_and_bound_ranges_f32() {
    network_leakage_and_bound_ranges::<f32>();
}
