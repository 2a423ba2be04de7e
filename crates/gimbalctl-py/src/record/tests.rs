use super::*;
use crate::config::NEURONS;

fn closed(initial: gc::PlantState<f64>) -> ClosedLoop<f64, gc::AnyController<f64>> {
    let controller = gc::AnyController::Pid(gc::Pid::new(gc::PidParams::default()).unwrap());
    closed_with(gc::PlantParams::default(), initial, controller)
}

fn closed_with(
    plant: gc::PlantParams<f64>,
    initial: gc::PlantState<f64>,
    controller: gc::AnyController<f64>,
) -> ClosedLoop<f64, gc::AnyController<f64>> {
    let plant = gc::Plant::new(plant, initial).unwrap();
    ClosedLoop::new(plant, controller, gc::LoopParams::sine_tracking()).unwrap()
}

fn every_signal(every: usize) -> RecordOptions {
    RecordOptions {
        signals: [true; SIGNAL_COUNT],
        every,
        settling_time: 0.0,
    }
}

fn record(initial: gc::PlantState<f64>, samples: usize, every: usize) -> Recording {
    record_loop(&mut closed(initial), samples, every)
}

fn record_loop(
    closed: &mut ClosedLoop<f64, gc::AnyController<f64>>,
    samples: usize,
    every: usize,
) -> Recording {
    let mut never = || false;
    Recording::run(
        closed,
        samples,
        &every_signal(every),
        &gc::Recorded::none(),
        &mut never,
    )
}

/// GFTSMC-ESO at the paper's gains with Han's observer at a 1e-4 rad band loses sine
/// tracking to gimbal lock after about 1.6 s (docs/observers.md): the buffers sized for
/// 3000 samples are compacted to the samples recorded, each axis's row where a run of
/// exactly that many samples puts it.
#[test]
fn a_run_that_stops_early_is_compacted_axis_by_axis() {
    let mut params = gc::SlidingModeParams::<f64, NEURONS>::gftsmc();
    params.observer = Some(gc::EsoParams {
        bandwidth: Vector3::repeat(150.0),
        form: gc::EsoForm::fal(1e-4),
    });
    let plant = gc::PlantParams {
        friction: gc::FrictionParams {
            model: gc::FrictionModel::Smooth,
            ..gc::FrictionParams::default()
        },
        ..gc::PlantParams::default()
    };
    let make = || {
        let controller = gc::AnyController::SlidingMode(gc::SlidingMode::new(params).unwrap());
        closed_with(plant, gc::PlantState::default(), controller)
    };
    let stopped = record_loop(&mut make(), 3000, 1);
    assert!(
        stopped
            .stopped
            .as_deref()
            .is_some_and(|s| s.contains("gimbal lock"))
    );
    let used = stopped.time.len();
    assert!((1000..3000).contains(&used), "{used} samples");
    let exact = record_loop(&mut make(), used, 1);
    assert!(exact.stopped.is_none());
    assert_eq!(stopped.time, exact.time);
    for ((name, values), (_, expected)) in stopped.signals.iter().zip(&exact.signals) {
        assert_eq!(values.len(), 3 * used, "{name}");
        assert_eq!(values, expected, "{name}");
    }
    assert_eq!(stopped.saturated, exact.saturated);
}

#[test]
fn every_kth_sample_is_kept_and_the_metrics_see_all() {
    let recording = record(gc::PlantState::default(), 10, 3);
    let times: Vec<f64> = [0.0, 3.0, 6.0, 9.0].iter().map(|k| k * 1e-3).collect();
    assert_eq!(recording.time, times);
    assert!(recording.signals.iter().all(|(_, v)| v.len() == 12));
    assert_eq!(recording.metrics.samples, 10);
    let compact_every_one = record(gc::PlantState::default(), 10, 1);
    let angles = |r: &Recording| {
        r.signals
            .iter()
            .find(|(n, _)| *n == "angles")
            .unwrap()
            .1
            .clone()
    };
    let (sparse, dense) = (angles(&recording), angles(&compact_every_one));
    for axis in 0..3 {
        for (slot, k) in [0, 3, 6, 9].into_iter().enumerate() {
            assert_eq!(sparse[axis * 4 + slot], dense[axis * 10 + k]);
        }
    }
}

#[test]
fn an_interrupt_ends_the_run_where_it_is_asked() {
    let mut asked = 0;
    let mut interrupted = || {
        asked += 1;
        true
    };
    let recording = Recording::run(
        &mut closed(gc::PlantState::default()),
        3 * INTERRUPT_PERIOD,
        &every_signal(1),
        &gc::Recorded::none(),
        &mut interrupted,
    );
    assert_eq!(asked, 1);
    assert_eq!(recording.time.len(), INTERRUPT_PERIOD - 1);
    assert_eq!(recording.metrics.samples, (INTERRUPT_PERIOD - 1) as u64);
    assert!(recording.stopped.is_none());
}
