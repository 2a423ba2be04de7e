use super::*;

/// Section 5.2's sine tracking with PID under a torque `limit` (N·m), 1000 samples, no
/// perturbation.
fn sine_batch(limit: f64) -> Batch {
    let controller = gc::Pid::new(gc::PidParams {
        torque_limit: gc::TorqueLimit::uniform(limit),
        ..gc::PidParams::default()
    })
    .unwrap();
    Batch {
        plant: gc::PlantParams::default(),
        initial: gc::PlantState::default(),
        controller: gc::AnyController::Pid(controller),
        loop_params: gc::LoopParams::sine_tracking(),
        samples: 1000,
        perturbations: Perturbations::default(),
        seed: 0,
        settling_time: 0.5,
        error_bound: 10.0,
        trajectories: true,
        stop_when_unbounded: false,
        variation_limit: None,
    }
}

#[test]
fn a_run_stops_when_any_one_axis_is_over_its_variation_budget() {
    let full = sine_batch(2.0).run(0).unwrap();
    assert_eq!(full.metrics.samples, 1000);
    let variation = full.metrics.chattering;
    for axis in 0..3 {
        // Every axis but one with room to spare, that one at a tenth of what it used.
        let mut limit = variation * 10.0;
        limit[axis] = variation[axis] / 10.0;
        let batch = Batch {
            variation_limit: Some(limit),
            ..sine_batch(2.0)
        };
        let stopped = batch.run(0).unwrap();
        assert!(
            stopped.metrics.samples < 200,
            "axis {axis}: {} samples",
            stopped.metrics.samples
        );
        assert!(stopped.metrics.chattering[axis] > limit[axis]);
    }
}

#[test]
fn bounded_remembers_an_excursion_the_run_recovers_from() {
    // Started 0.3 rad off on roll, the error is over a 0.2 rad bound at first and within
    // it at the end.
    let batch = Batch {
        initial: gc::PlantState {
            angles: Vector3::new(0.3, 0.0, 0.0),
            rates: Vector3::zeros(),
        },
        error_bound: 0.2,
        ..sine_batch(2.0)
    };
    let run = batch.run(0).unwrap();
    let trajectory = run.trajectory.unwrap();
    let reference = |k: usize| (std::f64::consts::PI * k as f64 * 1e-3).sin();
    let last = trajectory.angles.len() - 1;
    assert!((trajectory.angles[last].x - reference(last)).abs() < 0.2);
    assert_eq!(run.metrics.samples, 1000);
    assert!(!run.bounded);
}

#[test]
fn saturated_share_counts_the_samples_at_the_limit() {
    let run = sine_batch(1.0).run(0).unwrap();
    let torques = run.trajectory.unwrap().torque;
    for axis in 0..3 {
        let at_limit = torques.iter().filter(|t| t[axis].abs() == 1.0).count();
        assert!(at_limit > 0, "axis {axis} never saturates");
        let share = at_limit as f64 / torques.len() as f64;
        assert!((run.metrics.saturated_share[axis] - share).abs() < 1e-12);
    }
}
