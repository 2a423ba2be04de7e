//! Property-based fuzzing of the robustness contract of every controller and of the plant:
//! an update either returns finite outputs (the torque and every reported term) or an error
//! with the state exactly unchanged, and no input, accepted or rejected, leaves a controller in
//! a state from which later valid samples fail.
//!
//! Each case is a random sequence of operations on one controller (or plant) kind: runs of
//! valid samples (a moving platform tracking a moving reference at 1 kHz), and samples whose
//! inputs have a few components replaced by wild values: raw bit patterns, special values
//! (±0, subnormals, ±inf, NaN, the largest float, the magnitude limit and just past it,
//! `MAX_STEP` and just past it) or moderate numbers, so that both extreme accepted inputs and
//! rejected ones are followed by valid samples. 256 cases per property by default;
//! `PROPTEST_CASES` sets the count for a long run. Each property prints how many updates it made.

mod common;

use std::sync::atomic::{AtomicU64, Ordering};

use common::{eps, every_term_finite, f64_of, ftsmc_params, output_terms, smc_params};
use gimbalctl_core::math::{lit, magnitude_limit};
use gimbalctl_core::{
    AnyController, ControlOutput, Controller, DerivativeOn, DisturbanceInput, ErrorReference,
    EsoForm, EsoParams, FrictionModel, Integrator, Ladrc, LadrcParams, MAX_STEP, Measurement, Pid,
    PidParams, Plant, PlantParams, PlantState, RbfParams, Real, Reference, SlidingMode,
    SlidingModeParams, TorqueLimit, Vector3, fhan,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

/// 256 cases unless `PROPTEST_CASES` says otherwise (proptest reads it in `Config::default`);
/// no regression files in the tree.
fn config() -> Config {
    Config {
        failure_persistence: None,
        ..Config::default()
    }
}

/// The step of the valid samples, s (the paper's 1 kHz).
const DT: f64 = 1e-3;

/// A wild scalar: `kind` picks raw bits of the scalar type, a special value, or a moderate value.
#[derive(Debug, Clone, Copy)]
struct Wild {
    kind: u8,
    bits: u64,
}

/// Special values in `f64`; the magnitude limit of the scalar type and its neighbours are added
/// in [`Wild::value`].
const SPECIAL: [f64; 22] = [
    0.0,
    -0.0,
    5e-324,
    f64::MIN_POSITIVE,
    1e-300,
    1e-45,
    1e-3,
    1.0,
    MAX_STEP,
    MAX_STEP * (1.0 + f64::EPSILON),
    1e30,
    -1e30,
    1e154,
    1e300,
    1e306,
    1.79e308,
    f64::MAX,
    -1e308,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    3.0e38,
];

impl Wild {
    fn value<T: Real>(self) -> T {
        let f32_type = core::mem::size_of::<T>() == 4;
        match self.kind {
            // Any bit pattern of the scalar type: NaNs, infinities, subnormals, anything.
            0 if f32_type => lit(f64::from(f32::from_bits(self.bits as u32))),
            0 => lit(f64::from_bits(self.bits)),
            // A special value, or the magnitude limit and just past it, either sign.
            1 => {
                let limit = magnitude_limit::<T>();
                let past = limit * lit(1.0 + 4.0 * eps::<T>());
                let extra = [limit, -limit, past, -past];
                let index = (self.bits % (SPECIAL.len() + extra.len()) as u64) as usize;
                match SPECIAL.get(index) {
                    Some(v) => lit(*v),
                    None => extra[index - SPECIAL.len()],
                }
            }
            // A moderate value in (-10, 10).
            _ => lit((self.bits % 2_000_001) as f64 * 1e-5 - 10.0),
        }
    }
}

fn wild() -> impl Strategy<Value = Wild> {
    (0u8..3, any::<u64>()).prop_map(|(kind, bits)| Wild { kind, bits })
}

/// [`wild`], but exactly 0 a quarter of the time (`SPECIAL[0]`), so that several arguments are
/// zero together: the degenerate corners of `fhan`.
fn wild_or_zero() -> impl Strategy<Value = Wild> {
    prop_oneof![1 => Just(Wild { kind: 1, bits: 0 }), 3 => wild()]
}

/// One operation of a case.
#[derive(Debug, Clone)]
enum Op {
    /// This many valid samples.
    Valid(u16),
    /// One sample whose inputs (see the slot numbers of each driver) are the valid ones with the
    /// listed components replaced.
    Wild(Vec<(usize, Wild)>),
    /// One sample whose inputs are the valid ones all multiplied by one wild factor (the step
    /// excepted), so that products of inputs overflow together.
    Scaled(Wild),
}

/// Up to `most` operations for a driver with `slots` input slots, the last being the step (drawn
/// more often: a quarter of the replacements), with valid runs of up to `longest_run` samples.
fn ops(slots: usize, longest_run: u16, most: usize) -> impl Strategy<Value = Vec<Op>> {
    let slot = prop_oneof![3 => 0..slots, 1 => Just(slots - 1)];
    let op = prop_oneof![
        2 => (1..=longest_run).prop_map(Op::Valid),
        5 => prop::collection::vec((slot, wild()), 1..6).prop_map(Op::Wild),
        1 => wild().prop_map(Op::Scaled),
    ];
    prop::collection::vec(op, 1..=most)
}

/// A valid sample `k`: a moving platform and a moving reference (with exact derivatives on every
/// third sample, derived by the controller otherwise), all within a few rad, rad/s, rad/s².
fn valid<T: Real>(k: u64) -> (Measurement<T>, Reference<T>) {
    let t = k as f64 * DT;
    let axis = |f: &dyn Fn(f64) -> f64| Vector3::from_fn(|i, _| lit::<T>(f(i as f64)));
    let measurement = Measurement {
        angles: axis(&|i| 0.2 * (3.0 * t + i).sin()),
        rates: axis(&|i| 0.6 * (3.0 * t + i).cos()),
    };
    let w = core::f64::consts::PI;
    let angles = axis(&|i| (w * t).sin() * (i + 1.0) / 3.0);
    let reference = if k.is_multiple_of(3) {
        Reference::with_derivatives(
            angles,
            axis(&|i| w * (w * t).cos() * (i + 1.0) / 3.0),
            axis(&|i| -w * w * (w * t).sin() * (i + 1.0) / 3.0),
        )
    } else {
        Reference::angles(angles)
    };
    (measurement, reference)
}

/// Every controller kind, with the variants that take other code paths: PID (default; torque
/// limit with the derivative on the unfiltered error), SMC, FTSMC, GFTSMC, NNFTSMC (default;
/// projection, leakage and a torque limit; error from the differentiator with a filter factor),
/// NNFTSMC-ESO limited, GFTSMC with Han's observer, STSMC limited, LADRC limited.
fn controller<T: Real>(kind: usize) -> AnyController<T> {
    let sliding = |p| AnyController::SlidingMode(SlidingMode::new(p).expect("valid parameters"));
    match kind {
        0 => AnyController::Pid(Pid::new(PidParams::default()).expect("valid PID")),
        1 => AnyController::Pid(
            Pid::new(PidParams {
                derivative_on: DerivativeOn::Error,
                derivative_filter: T::zero(),
                torque_limit: TorqueLimit::uniform(lit(0.3)),
                ..PidParams::default()
            })
            .expect("valid PID"),
        ),
        2 => sliding(smc_params()),
        3 => sliding(ftsmc_params()),
        4 => sliding(SlidingModeParams::gftsmc()),
        5 => sliding(SlidingModeParams::nnftsmc()),
        6 => sliding(SlidingModeParams {
            network: Some(RbfParams {
                weight_bound: lit(0.05),
                leakage: lit(0.1),
                ..RbfParams::default()
            }),
            torque_limit: TorqueLimit::uniform(lit(0.5)),
            ..SlidingModeParams::nnftsmc()
        }),
        7 => {
            let mut p = SlidingModeParams::nnftsmc();
            p.error_reference = ErrorReference::Differentiator;
            p.differentiator.first.filter_factor = lit(3.0);
            sliding(p)
        }
        8 => sliding(SlidingModeParams {
            torque_limit: TorqueLimit::uniform(lit(0.5)),
            ..SlidingModeParams::nnftsmc_eso()
        }),
        9 => sliding(SlidingModeParams {
            observer: Some(EsoParams {
                form: EsoForm::fal(lit(1e-3)),
                ..EsoParams::default()
            }),
            ..SlidingModeParams::gftsmc()
        }),
        10 => sliding(SlidingModeParams {
            torque_limit: TorqueLimit::uniform(lit(0.5)),
            ..SlidingModeParams::stsmc()
        }),
        _ => AnyController::Ladrc(
            Ladrc::new(LadrcParams {
                torque_limit: TorqueLimit::uniform(lit(0.5)),
                ..LadrcParams::default()
            })
            .expect("valid LADRC"),
        ),
    }
}
const CONTROLLER_KINDS: usize = 12;

/// Two outputs equal bit for bit (`-0.0` differs from `0.0`).
fn same_bits<T: Real>(a: &ControlOutput<T>, b: &ControlOutput<T>) -> bool {
    let bits = |o| output_terms(o).map(|v| v.map(|x| f64_of(x).to_bits()));
    a.saturated == b.saturated && bits(a) == bits(b)
}

/// The inputs of a wild operation at sample `k`. Slots: 0-2 measured angles, 3-5 measured
/// rates, 6-8 reference angles, 9-11 reference rates, 12-14 reference accelerations (the
/// derivatives are given when a slot of either is replaced), 15 the step.
fn wild_inputs<T: Real>(k: u64, op: &Op) -> (Measurement<T>, Reference<T>, T) {
    let (mut m, mut r) = valid::<T>(k);
    let mut dt: T = lit(DT);
    let overrides = match op {
        Op::Wild(overrides) => &overrides[..],
        Op::Scaled(w) => {
            let f = w.value::<T>();
            let scale = |v: Vector3<T>| v * f;
            m = Measurement {
                angles: scale(m.angles),
                rates: scale(m.rates),
            };
            r = Reference {
                angles: scale(r.angles),
                rates: r.rates.map(scale),
                accelerations: r.accelerations.map(scale),
            };
            &[]
        }
        Op::Valid(_) => &[],
    };
    let (mut rates, mut accelerations) = (
        r.rates.unwrap_or_else(Vector3::zeros),
        r.accelerations.unwrap_or_else(Vector3::zeros),
    );
    for &(slot, w) in overrides {
        let v = w.value::<T>();
        match slot {
            0..3 => m.angles[slot] = v,
            3..6 => m.rates[slot - 3] = v,
            6..9 => r.angles[slot - 6] = v,
            9..12 => rates[slot - 9] = v,
            12..15 => accelerations[slot - 12] = v,
            _ => dt = v,
        }
        if (9..15).contains(&slot) {
            r = Reference::with_derivatives(r.angles, rates, accelerations);
        }
    }
    (m, r, dt)
}

/// Runs `ops` on `controller`, checking the contract at every update; returns the update count.
fn drive<T: Real>(mut controller: AnyController<T>, ops: &[Op]) -> Result<u64, TestCaseError> {
    let (mut k, mut updates) = (0u64, 0u64);
    let dt: T = lit(DT);
    for op in ops {
        match op {
            Op::Valid(n) => {
                for _ in 0..*n {
                    let (m, r) = valid::<T>(k);
                    let out = controller.update(&m, &r, dt);
                    prop_assert!(
                        matches!(&out, Ok(o) if every_term_finite(o)),
                        "valid sample {k} gave {out:?}"
                    );
                    k += 1;
                    updates += 1;
                }
            }
            wild_op => {
                let (m, r, step) = wild_inputs::<T>(k, wild_op);
                let before = controller;
                let out = controller.update(&m, &r, step);
                updates += 1;
                match out {
                    Ok(o) => prop_assert!(every_term_finite(&o), "accepted {wild_op:?}: {o:?}"),
                    Err(e) => {
                        prop_assert!(controller == before, "{e:?} changed the state");
                        // The next valid sample is the one an untouched copy gives, bit for bit.
                        let (m, r) = valid::<T>(k);
                        let mut untouched = before;
                        let expected = untouched.update(&m, &r, dt);
                        let got = controller.update(&m, &r, dt);
                        prop_assert!(
                            matches!((&got, &expected), (Ok(a), Ok(b)) if same_bits(a, b)),
                            "valid sample after {e:?} gave {got:?}, an untouched copy {expected:?}"
                        );
                        k += 1;
                        updates += 1;
                    }
                }
            }
        }
    }
    Ok(updates)
}

/// Runs one property over `strategy` with the fuzz configuration, prints the update count.
fn run<S: Strategy>(
    label: &str,
    strategy: S,
    case: impl Fn(S::Value) -> Result<u64, TestCaseError>,
) {
    let mut runner = TestRunner::new(config());
    let updates = AtomicU64::new(0);
    let start = std::time::Instant::now();
    let result = runner.run(&strategy, |value| {
        updates.fetch_add(case(value)?, Ordering::Relaxed);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{label}: {e}");
    }
    println!(
        "fuzz {label}: {} cases, {} updates in {:.1} s",
        runner.config().cases,
        updates.load(Ordering::Relaxed),
        start.elapsed().as_secs_f64()
    );
}

fn controllers_keep_the_contract<T: Real>(label: &str) {
    run(
        label,
        (0..CONTROLLER_KINDS, ops(16, 100, 24)),
        |(kind, ops)| drive(controller::<T>(kind), &ops),
    );
}

#[test]
fn controllers_keep_the_contract_f64() {
    controllers_keep_the_contract::<f64>("controllers f64");
}

#[test]
fn controllers_keep_the_contract_f32() {
    controllers_keep_the_contract::<f32>("controllers f32");
}

/// Plant kinds: the default (stick-slip, RK4, 10 sub-steps), Karnopp with Euler, smooth
/// friction with one RK4 step, stick-slip with the disturbance as an acceleration.
fn plant<T: Real>(kind: usize) -> Plant<T> {
    let mut p = PlantParams::<T>::default();
    match kind {
        0 => {}
        1 => {
            (p.friction.model, p.integrator, p.substeps) =
                (FrictionModel::Karnopp, Integrator::Euler, 2)
        }
        2 => (p.friction.model, p.substeps) = (FrictionModel::Smooth, 1),
        _ => (p.platform.disturbance_input, p.substeps) = (DisturbanceInput::Acceleration, 2),
    }
    Plant::new(p, PlantState::default()).expect("valid plant")
}
const PLANT_KINDS: usize = 4;

/// The torque of the valid plant steps: a PD law toward rest at zero with the poles at -20 rad/s
/// (`Kp = J ω²`, `Kd = 2 J ω` on each axis inertia), N·m.
fn pd_torque<T: Real>(state: &PlantState<T>) -> Vector3<T> {
    let inertia = PlantParams::<T>::default().platform.axis_inertia();
    let w: T = lit(20.0);
    -(state.angles * (w * w) + state.rates * (lit::<T>(2.0) * w)).component_mul(&inertia)
}

/// True for a state from which the PD steps bring the plant back to rest without reaching gimbal
/// lock: roll and pitch within 1 rad, yaw within 3 rad, rates within 5 rad/s (a critically damped
/// axis leaving 1 rad at 5 rad/s peaks at 1.02 rad). An accepted wild step may leave this
/// region (an absurd torque spins the platform up, which is physics, not a fault, and the valid
/// steps need not recover from it); the driver then continues from the state before that step.
fn recoverable<T: Real>(state: &PlantState<T>) -> bool {
    let (a, r) = (&state.angles, &state.rates);
    let small = |v: T, bound: f64| f64_of(v).abs() <= bound;
    small(a.x, 1.0) && small(a.y, 1.0) && small(a.z, 3.0) && r.iter().all(|v| small(*v, 5.0))
}

/// Runs `ops` on a plant. Slots: 0-2 torque, 3 time, 4 step (a scaled operation scales the
/// torque). The disturbance is
/// `0.05 sin(t)` on every axis (NaN for a non-finite time, which the plant must reject).
fn drive_plant<T: Real>(mut plant: Plant<T>, ops: &[Op]) -> Result<u64, TestCaseError> {
    let (mut k, mut updates) = (0u64, 0u64);
    let dt: T = lit(DT);
    let disturbance = |t: T| Vector3::repeat(lit::<T>(0.05) * t.sin());
    for op in ops {
        let (n, overrides, scale) = match op {
            Op::Valid(n) => (*n, &[][..], None),
            Op::Wild(overrides) => (1, &overrides[..], None),
            Op::Scaled(w) => (1, &[][..], Some(w.value::<T>())),
        };
        let wild = !overrides.is_empty() || scale.is_some();
        for _ in 0..n {
            let (mut torque, mut t, mut step) = (pd_torque(plant.state()), dt * lit(k as f64), dt);
            if let Some(f) = scale {
                torque *= f;
            }
            for &(slot, w) in overrides {
                match slot {
                    0..3 => torque[slot] = w.value(),
                    3 => t = w.value(),
                    _ => step = w.value(),
                }
            }
            let before = plant;
            let result = plant.step(&torque, t, step, disturbance);
            updates += 1;
            match result {
                Ok(friction) => {
                    let s = plant.state();
                    prop_assert!(
                        friction
                            .iter()
                            .chain(s.angles.iter())
                            .chain(s.rates.iter())
                            .all(|v| v.is_finite()),
                        "accepted step gave friction {friction:?}, state {s:?}"
                    );
                    if wild && !recoverable(s) {
                        plant = before;
                    }
                }
                Err(e) => {
                    prop_assert!(wild, "valid step {k} failed: {e:?}");
                    prop_assert!(plant == before, "{e:?} changed the state");
                }
            }
            k += 1;
        }
    }
    Ok(updates)
}

fn plant_keeps_the_contract<T: Real>(label: &str) {
    run(label, (0..PLANT_KINDS, ops(5, 20, 12)), |(kind, ops)| {
        drive_plant(plant::<T>(kind), &ops)
    });
}

#[test]
fn plant_keeps_the_contract_f64() {
    plant_keeps_the_contract::<f64>("plant f64");
}

#[test]
fn plant_keeps_the_contract_f32() {
    plant_keeps_the_contract::<f32>("plant f32");
}

/// `v` itself when finite, otherwise the finite number with the top exponent bit flipped (inf
/// becomes 1, a NaN a number in [1, 2)): wild values mapped into a domain without rejections.
fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        f64::from_bits(v.to_bits() ^ (1 << 62))
    }
}

proptest! {
    #![proptest_config(config())]

    /// `|fhan| ≤ r` for any finite arguments with `r > 0`, `h0 ≥ 0` and `r·h0` finite, including
    /// `h0 = 0` and `r·h0` below the smallest float (tolerance: the final `r·a/d` rounds twice).
    #[test]
    fn fhan_is_bounded_for_any_bits(
        x1 in wild_or_zero(), x2 in wild_or_zero(), r in wild(), h0 in wild_or_zero(),
    ) {
        let (x1, x2) = (finite(x1.value()), finite(x2.value()));
        let r = finite(r.value::<f64>()).abs().max(f64::from_bits(1));
        let mut h0 = finite(h0.value::<f64>()).abs();
        if !(r * h0).is_finite() {
            // Only for r > 1, where f64::MAX / r is finite.
            h0 = f64::MAX / r / 2.0;
        }
        let f = fhan(x1, x2, r, h0);
        prop_assert!(f.is_finite() && f.abs() <= r * (1.0 + 4.0 * f64::EPSILON), "fhan = {f:e}");
    }
}
