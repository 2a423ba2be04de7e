//! Batches of perturbed runs of one scenario, spread over threads (the core stays no_std; the
//! threads live here). Every run draws its perturbations from its own generator seeded by
//! `(seed, run index)`, so results do not depend on how runs are split over threads or machines.

use gc::{ClosedLoop, MetricsAccumulator, RunMetrics, Signal3, Vector3};
use gimbalctl_core as gc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::config::NEURONS;

/// Relative half-widths of uniform perturbations: each factor is `1 + U(-w, w)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Perturbations {
    /// Every plant inertia, independently.
    pub inertia: f64,
    /// Static friction `Fm` per axis.
    pub max_static: f64,
    /// Coulomb friction `Fc` per axis (kept ≤ `Fm`).
    pub coulomb: f64,
    /// Viscous coefficient `kv` per axis.
    pub viscous: f64,
    /// One scale on the whole disturbance signal.
    pub disturbance: f64,
    /// The controller's nominal inertias (model mismatch), independently of the plant's.
    pub nominal_inertia: f64,
    /// One scale on the whole base-motion signal.
    pub base_motion: f64,
    /// The motor driver's current-loop time constant per joint.
    pub actuator_time_constant: f64,
    /// Whether every run gets its own noise seed and sensor seed (derived from `seed` and the
    /// run index).
    pub vary_noise_seed: bool,
}

/// One batch: the scenario and what to perturb.
#[derive(Debug, Clone, Copy)]
pub struct Batch {
    /// Plant of the scenario.
    pub plant: gc::PlantParams<f64>,
    /// Initial state.
    pub initial: gc::PlantState<f64>,
    /// Controller of the scenario.
    pub controller: gc::AnyController<f64, NEURONS>,
    /// Loop of the scenario.
    pub loop_params: gc::LoopParams<f64>,
    /// Samples per run.
    pub samples: usize,
    /// Perturbations.
    pub perturbations: Perturbations,
    /// Base seed.
    pub seed: u64,
    /// `max |e|` is taken after this time, s.
    pub settling_time: f64,
    /// A run whose `|e|` ever exceeds this (rad) counts as unbounded.
    pub error_bound: f64,
    /// Whether to keep angles and torques of every run.
    pub trajectories: bool,
    /// Whether a run ends at the first sample whose `|e|` exceeds `error_bound` (its metrics then
    /// cover the samples up to that one): a tuner needs no more of a diverging run.
    pub stop_when_unbounded: bool,
    /// A run also ends at the first sample where `Σ|u_k - u_(k-1)|` on an axis exceeds this
    /// (N·m): a tuner's variation budget, already missed.
    pub variation_limit: Option<Vector3<f64>>,
}

/// The outcome of one run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// Metrics over the samples completed.
    pub metrics: RunMetrics<f64>,
    /// Completed every sample with `|e|` within the bound.
    pub bounded: bool,
    /// The error that stopped the run early, if any.
    pub stopped: Option<gc::Error>,
    /// The factors drawn, in the order of [`FACTOR_NAMES`].
    pub factors: [f64; FACTORS],
    /// Angles and torques per sample, when asked for.
    pub trajectory: Option<Trajectory>,
}

/// The logged samples of one run.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    /// Angles, rad.
    pub angles: Vec<Vector3<f64>>,
    /// Motor torques, N·m.
    pub torque: Vec<Vector3<f64>>,
}

/// Number of factors drawn per run.
pub const FACTORS: usize = 9 + 3 + 3 + 3 + 1 + 9 + 1 + 3;

/// Names of the factors, for the Python side.
pub const FACTOR_NAMES: [&str; FACTORS] = [
    "JRxx",
    "JRyy",
    "JRzz",
    "JPxx",
    "JPyy",
    "JPzz",
    "JYxx",
    "JYyy",
    "JYzz",
    "Fm_roll",
    "Fm_pitch",
    "Fm_yaw",
    "Fc_roll",
    "Fc_pitch",
    "Fc_yaw",
    "kv_roll",
    "kv_pitch",
    "kv_yaw",
    "disturbance",
    "nominal_JRxx",
    "nominal_JRyy",
    "nominal_JRzz",
    "nominal_JPxx",
    "nominal_JPyy",
    "nominal_JPzz",
    "nominal_JYxx",
    "nominal_JYyy",
    "nominal_JYzz",
    "base_motion",
    "time_constant_roll",
    "time_constant_pitch",
    "time_constant_yaw",
];

struct Draw {
    rng: oorandom::Rand64,
}

impl Draw {
    fn factor(&mut self, half_width: f64) -> f64 {
        1.0 + half_width * (2.0 * self.rng.rand_float() - 1.0)
    }

    fn vector(&mut self, half_width: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| self.factor(half_width))
    }
}

fn scale_signal(signal: &Signal3<f64>, factor: f64) -> Signal3<f64> {
    let mut out = *signal;
    for axis in &mut out.axes {
        for w in [&mut axis.outside, &mut axis.inside] {
            w.offset *= factor;
            for term in &mut w.terms {
                term.amplitude *= factor;
            }
        }
        let profile = &mut axis.profile;
        for step in &mut profile.steps {
            step.height *= factor;
        }
        for ramp in &mut profile.ramps {
            ramp.slope *= factor;
        }
        profile.chirp.amplitude *= factor;
    }
    out
}

fn scale_inertia(p: &mut gc::PlatformParams<f64>, f: &[f64]) {
    p.roll_inertia = p
        .roll_inertia
        .component_mul(&Vector3::new(f[0], f[1], f[2]));
    p.pitch_inertia = p
        .pitch_inertia
        .component_mul(&Vector3::new(f[3], f[4], f[5]));
    p.yaw_inertia = p.yaw_inertia.component_mul(&Vector3::new(f[6], f[7], f[8]));
}

impl Batch {
    /// Runs number `index` of the batch.
    pub fn run(&self, index: u64) -> Result<RunOutcome, gc::Error> {
        let p = &self.perturbations;
        let mut draw = Draw {
            rng: oorandom::Rand64::new((u128::from(self.seed) << 64) | u128::from(index)),
        };
        let mut factors = [1.0; FACTORS];
        for f in &mut factors[0..9] {
            *f = draw.factor(p.inertia);
        }
        let fm = draw.vector(p.max_static);
        let fc = draw.vector(p.coulomb);
        let kv = draw.vector(p.viscous);
        factors[9..12].copy_from_slice(fm.as_slice());
        factors[12..15].copy_from_slice(fc.as_slice());
        factors[15..18].copy_from_slice(kv.as_slice());
        factors[18] = draw.factor(p.disturbance);
        for f in &mut factors[19..28] {
            *f = draw.factor(p.nominal_inertia);
        }
        // Drawn after the others, so that sweeps without them draw what they drew before.
        factors[28] = draw.factor(p.base_motion);
        for f in &mut factors[29..32] {
            *f = draw.factor(p.actuator_time_constant);
        }

        let mut plant = self.plant;
        scale_inertia(&mut plant.platform, &factors[0..9]);
        let friction = &mut plant.friction;
        friction.max_static = friction.max_static.component_mul(&fm);
        friction.coulomb = friction
            .coulomb
            .component_mul(&fc)
            .inf(&friction.max_static);
        friction.viscous = friction.viscous.component_mul(&kv);
        plant.actuator.time_constant = plant.actuator.time_constant.component_mul(&Vector3::new(
            factors[29],
            factors[30],
            factors[31],
        ));
        let controller = match self.controller {
            gc::AnyController::SlidingMode(c) if p.nominal_inertia > 0.0 => {
                let mut params = *c.params();
                scale_inertia(&mut params.nominal, &factors[19..28]);
                gc::AnyController::SlidingMode(gc::SlidingMode::new(params)?)
            }
            gc::AnyController::Ladrc(c) if p.nominal_inertia > 0.0 => {
                let mut params = *c.params();
                scale_inertia(&mut params.nominal, &factors[19..28]);
                gc::AnyController::Ladrc(gc::Ladrc::new(params)?)
            }
            other => other,
        };
        let mut loop_params = self.loop_params;
        loop_params.disturbance = scale_signal(&loop_params.disturbance, factors[18]);
        loop_params.base_motion = scale_signal(&loop_params.base_motion, factors[28]);
        if p.vary_noise_seed {
            loop_params.noise.seed = self
                .seed
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(index);
            // Another stream than the loop's noise (a sensor-free run never reads it).
            loop_params.sensors.seed = loop_params.noise.seed.rotate_left(32) ^ 0x5EED;
        }
        let model = gc::Plant::new(plant, self.initial)?;
        let mut closed = ClosedLoop::new(model, controller, loop_params)?;
        let mut metrics = MetricsAccumulator::new(self.settling_time);
        let mut trajectory = self.trajectories.then(|| Trajectory {
            angles: Vec::with_capacity(self.samples),
            torque: Vec::with_capacity(self.samples),
        });
        let mut stopped = None;
        let mut within = true;
        for _ in 0..self.samples {
            match closed.step() {
                Ok(s) => {
                    let error = s.attitude.angles - s.reference;
                    within &= error.amax() <= self.error_bound;
                    metrics.add(s.time, &error, &s.output.torque, &s.output.saturated);
                    if let Some(t) = &mut trajectory {
                        t.angles.push(s.attitude.angles);
                        t.torque.push(s.output.torque);
                    }
                    if !within && self.stop_when_unbounded {
                        break;
                    }
                    if let Some(limit) = &self.variation_limit
                        && metrics
                            .variation()
                            .iter()
                            .zip(limit.iter())
                            .any(|(v, l)| v > l)
                    {
                        break;
                    }
                }
                Err(e) => {
                    stopped = Some(e);
                    break;
                }
            }
        }
        Ok(RunOutcome {
            metrics: metrics.finish(loop_params.sample_time),
            bounded: stopped.is_none() && within,
            stopped,
            factors,
            trajectory,
        })
    }

    /// Runs `first .. first + count` over `threads` threads, in order; `None` when
    /// `interrupted` (asked while the threads work) said to stop.
    pub fn run_range(
        &self,
        first: u64,
        count: u64,
        threads: usize,
        interrupted: &mut dyn FnMut() -> bool,
    ) -> Result<Option<Vec<RunOutcome>>, gc::Error> {
        let threads = threads.clamp(1, count.max(1) as usize);
        let per_thread = count.div_ceil(threads as u64);
        let stop = AtomicBool::new(false);
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads as u64)
                .map(|t| {
                    let start = first + t * per_thread;
                    let end = (start + per_thread).min(first + count);
                    let stop = &stop;
                    scope.spawn(move || {
                        (start..end)
                            .take_while(|_| !stop.load(Ordering::Relaxed))
                            .map(|i| self.run(i))
                            .collect::<Result<Vec<_>, _>>()
                    })
                })
                .collect();
            let parts = join_all(handles, &stop, interrupted)?;
            Ok(parts.map(|parts| parts.into_iter().flatten().collect()))
        })
    }
}

/// How often the thread that waits for a batch looks whether the workers are done (a batch
/// ends at most this late), and every how many looks it asks whether to stop (about 20 ms).
const POLL: std::time::Duration = std::time::Duration::from_millis(1);
const ASK_EVERY: u32 = 20;

/// The workers' results in order, or `None` when `interrupted` (asked every [`ASK_EVERY`]
/// polls while they work) said to stop: `stop` is set so that each ends after its current run.
fn join_all<T>(
    handles: Vec<std::thread::ScopedJoinHandle<'_, Result<T, gc::Error>>>,
    stop: &AtomicBool,
    interrupted: &mut dyn FnMut() -> bool,
) -> Result<Option<Vec<T>>, gc::Error> {
    let mut polls = 0u32;
    while !handles.iter().all(|h| h.is_finished()) {
        polls = polls.wrapping_add(1);
        if polls.is_multiple_of(ASK_EVERY) && !stop.load(Ordering::Relaxed) && interrupted() {
            stop.store(true, Ordering::Relaxed);
        }
        std::thread::sleep(POLL);
    }
    let mut parts = Vec::with_capacity(handles.len());
    for handle in handles {
        parts.push(
            handle
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic))?,
        );
    }
    Ok((!stop.load(Ordering::Relaxed)).then_some(parts))
}

/// One scenario variant of a gain-set batch: a plant, its initial state and a loop.
#[derive(Debug, Clone, Copy)]
pub struct Variant {
    /// Plant.
    pub plant: gc::PlantParams<f64>,
    /// Initial state.
    pub initial: gc::PlantState<f64>,
    /// Loop.
    pub loop_params: gc::LoopParams<f64>,
    /// Samples per run.
    pub samples: usize,
    /// Where the run stops for too much torque variation (see [`Batch::variation_limit`]).
    pub variation_limit: Option<Vector3<f64>>,
}

/// Every controller on every variant, unperturbed: what a tuner evaluates for one population.
#[derive(Debug, Clone)]
pub struct GainSets {
    /// The controllers (gain sets).
    pub controllers: Vec<gc::AnyController<f64, NEURONS>>,
    /// The scenario variants each controller runs on.
    pub variants: Vec<Variant>,
    /// `max |e|` is taken after this time, s.
    pub settling_time: f64,
    /// A run whose `|e|` ever exceeds this (rad) counts as unbounded.
    pub error_bound: f64,
    /// Whether an unbounded run stops at the bound (see [`Batch::stop_when_unbounded`]).
    pub stop_when_unbounded: bool,
}

impl GainSets {
    /// Run `index` (controller `index / variants`, variant `index % variants`) as the one
    /// unperturbed run of a [`Batch`], so it equals `batch(runs=1)` of that pair bit for bit.
    fn run(&self, index: usize) -> Result<RunOutcome, gc::Error> {
        let variant = &self.variants[index % self.variants.len()];
        let job = Batch {
            plant: variant.plant,
            initial: variant.initial,
            controller: self.controllers[index / self.variants.len()],
            loop_params: variant.loop_params,
            samples: variant.samples,
            perturbations: Perturbations::default(),
            seed: 0,
            settling_time: self.settling_time,
            error_bound: self.error_bound,
            trajectories: false,
            stop_when_unbounded: self.stop_when_unbounded,
            variation_limit: variant.variation_limit,
        };
        job.run(0)
    }

    /// Every run, controller-major, over `threads` threads that take the next run as they
    /// finish one (runs that diverge end early, so a static split would leave threads idle);
    /// `None` when `interrupted` (asked while the threads work) said to stop.
    pub fn run_all(
        &self,
        threads: usize,
        interrupted: &mut dyn FnMut() -> bool,
    ) -> Result<Option<Vec<RunOutcome>>, gc::Error> {
        let total = self.controllers.len() * self.variants.len();
        let next = AtomicUsize::new(0);
        let threads = threads.clamp(1, total.max(1));
        let stop = AtomicBool::new(false);
        let parts = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    scope.spawn(|| {
                        let mut mine = Vec::new();
                        loop {
                            let index = next.fetch_add(1, Ordering::Relaxed);
                            if index >= total || stop.load(Ordering::Relaxed) {
                                return Ok(mine);
                            }
                            mine.push((index, self.run(index)?));
                        }
                    })
                })
                .collect();
            join_all(handles, &stop, interrupted)
        })?;
        Ok(parts.map(|parts| {
            let mut done: Vec<(usize, RunOutcome)> = parts.into_iter().flatten().collect();
            done.sort_unstable_by_key(|(index, _)| *index);
            done.into_iter().map(|(_, outcome)| outcome).collect()
        }))
    }
}

#[cfg(test)]
mod tests;
