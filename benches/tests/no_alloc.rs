//! The per-step paths of the bindings allocate nothing.
//!
//! By construction the core has no heap: without its `std` feature it is `no_std` and does not
//! link `alloc` (`make test-rust` builds it so). This check counts the allocator calls around the
//! calls the bindings make per step: `ClosedLoop::step` of `simulate` (on
//! `ClosedLoop<f64, AnyController<f64, 7>>`), `Controller::update` of `Controller.update` and
//! `Plant::step` of `Plant.step`. Each path is warmed up, then called `CALLS` times inside a
//! counting region of a global allocator that wraps `System`; any allocation, reallocation or
//! deallocation fails the check.
//!
//! The counters are global, so the check runs without the test harness (`harness = false`): no
//! other thread runs while it counts.

use std::alloc::System;
use std::hint::black_box;
use std::process::ExitCode;

use gimbalctl_benches::{AnyCtl, Kind, Recorded, SAMPLE_TIME, Steps, closed_loop, plant, recorded};
use gimbalctl_core::{Controller, FrictionModel, LoopParams};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Calls counted on each path.
const CALLS: usize = 5000;

/// How the plant steps: the default adaptive stepping, which takes both the coarse and the fine
/// paths on the sine-tracking run.
const STEPS: Steps = Steps::DEFAULT;

/// Calls made before counting starts.
const WARM_UP: usize = 10;

/// Allocator calls (allocations, reallocations, deallocations) made by `CALLS` calls of `call`
/// after `WARM_UP` uncounted ones.
fn allocator_calls(mut call: impl FnMut(usize)) -> usize {
    for k in 0..WARM_UP {
        call(k);
    }
    let region = Region::new(GLOBAL);
    for k in WARM_UP..WARM_UP + CALLS {
        call(k);
    }
    let change = region.change();
    change.allocations + change.reallocations + change.deallocations
}

/// Replays the recorded inputs through a fresh controller of `kind`.
fn controller_update(kind: Kind, inputs: &[Recorded<f64>]) -> usize {
    let mut controller: AnyCtl<f64> = kind.build();
    allocator_calls(|k| {
        let input = &inputs[k];
        let out = controller.update(&input.measurement, &input.reference, SAMPLE_TIME);
        black_box(out.expect("recorded inputs are finite"));
    })
}

fn main() -> ExitCode {
    let inputs = recorded::<f64>(WARM_UP + CALLS, STEPS);
    let disturbance = LoopParams::<f64>::sine_tracking().disturbance;
    let mut checks: Vec<(String, usize, usize)> = Vec::new();
    // The counter itself: one allocation and one deallocation per call.
    let counted = allocator_calls(|_| drop(black_box(Vec::<u8>::with_capacity(16))));
    checks.push((
        "counting allocator (one Vec per call)".into(),
        counted,
        2 * CALLS,
    ));
    for kind in [Kind::Nnftsmc, Kind::Pid] {
        let mut closed = closed_loop::<f64>(kind, STEPS);
        let calls = allocator_calls(|_| {
            black_box(closed.step().expect("the sine-tracking loop steps"));
        });
        checks.push((format!("ClosedLoop::step ({})", kind.name()), calls, 0));
    }
    for kind in Kind::ALL {
        let calls = controller_update(kind, &inputs);
        checks.push((format!("Controller::update ({})", kind.name()), calls, 0));
    }
    for model in [FrictionModel::StickSlip, FrictionModel::Smooth] {
        let mut plant = plant::<f64>(STEPS, model);
        let calls = allocator_calls(|k| {
            let input = &inputs[k];
            let friction = plant.step(&input.torque, input.time, SAMPLE_TIME, |t| {
                disturbance.value(t)
            });
            black_box(friction.expect("the recorded torques keep the plant clear of gimbal lock"));
        });
        checks.push((format!("Plant::step ({model:?} friction)"), calls, 0));
    }
    let failed = checks
        .iter()
        .filter(|(_, calls, expected)| calls != expected)
        .count();
    for (name, calls, expected) in &checks {
        let verdict = if calls == expected { "ok" } else { "FAILED" };
        println!(
            "{name}: {calls} allocator calls in {CALLS} calls, expected {expected} ... {verdict}"
        );
    }
    println!(
        "no_alloc: {} passed, {failed} failed",
        checks.len() - failed
    );
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
