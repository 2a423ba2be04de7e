//! Criterion benchmarks of `gimbalctl-core` on the sine-tracking experiment of section 5.2.
//!
//! Groups are named `<thing>_<op>_<f32|f64>`:
//! - `controller_update_*`: one `Controller::update` of each controller (as the bindings hold it,
//!   `AnyController<T, 7>`), fed the next of 1024 recorded measurements of an NNFTSMC run with the
//!   reference angles alone, so the tracking differentiator runs; the controller restarts each
//!   time the recording does.
//! - `closed_loop_step_*`: one `ClosedLoop::step` of NNFTSMC on the RK4 plant with the default
//!   stick-slip friction, stepping adaptively (the default: one step where the friction is
//!   smooth, 10 sub-steps where not), fixed at 10 and fixed at 1; the loop restarts every 5 s.
//! - `closed_loop_run_f64`: a whole 5 s, 1 kHz run (5000 steps) of that loop, adaptive and
//!   fixed at 10.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use gimbalctl_benches::{Kind, RUN_SAMPLES, SAMPLE_TIME, Steps, closed_loop, recorded, run};
use gimbalctl_core::math::lit;
use gimbalctl_core::{Controller, Real};

/// Samples of the recorded run (10 sub-steps) replayed by `controller_update_*`.
const RECORDED: usize = 1024;

/// `f32` or `f64`, for the group names.
fn precision<T>() -> &'static str {
    std::any::type_name::<T>()
}

fn controller_update<T: Real>(c: &mut Criterion) {
    let inputs = recorded::<T>(RECORDED, Steps::DEFAULT);
    let dt: T = lit(SAMPLE_TIME);
    let mut group = c.benchmark_group(format!("controller_update_{}", precision::<T>()));
    for kind in Kind::ALL {
        let mut controller = kind.build::<T>();
        let mut next = 0;
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                if next == inputs.len() {
                    controller.reset();
                    next = 0;
                }
                let input = &inputs[next];
                next += 1;
                let out = controller.update(
                    black_box(&input.measurement),
                    black_box(&input.reference),
                    dt,
                );
                black_box(out.expect("recorded inputs are finite"))
            });
        });
    }
    group.finish();
}

fn closed_loop_step<T: Real>(c: &mut Criterion) {
    let mut group = c.benchmark_group(format!("closed_loop_step_{}", precision::<T>()));
    for how in [Steps::DEFAULT, Steps::fixed(10), Steps::fixed(1)] {
        let mut closed = closed_loop::<T>(Kind::Nnftsmc, how);
        let mut steps = 0;
        group.bench_function(format!("nnftsmc_{}", how.name()), |b| {
            b.iter(|| {
                if steps == RUN_SAMPLES {
                    closed.reset();
                    steps = 0;
                }
                steps += 1;
                black_box(closed.step().expect("the sine-tracking loop steps"))
            });
        });
    }
    group.finish();
}

fn closed_loop_run(c: &mut Criterion) {
    let mut group = c.benchmark_group("closed_loop_run_f64");
    // A run takes milliseconds: few samples of one run each.
    group.sample_size(20).sampling_mode(SamplingMode::Flat);
    for how in [Steps::DEFAULT, Steps::fixed(10)] {
        let mut closed = closed_loop::<f64>(Kind::Nnftsmc, how);
        group.bench_function(format!("nnftsmc_5s_1khz_{}", how.name()), |b| {
            b.iter(|| {
                closed.reset();
                black_box(run(&mut closed, RUN_SAMPLES))
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    targets =
        controller_update::<f32>,
        controller_update::<f64>,
        closed_loop_step::<f32>,
        closed_loop_step::<f64>,
        closed_loop_run,
}
criterion_main!(benches);
