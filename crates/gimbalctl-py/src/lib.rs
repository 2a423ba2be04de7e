//! Python bindings of `gimbalctl-core`, built by maturin as `gimbalctl._core`.
//!
//! Configuration arrives as dictionaries (the tables of a scenario file) and is read by
//! [`config`], which names the field of every error. Whole runs execute in Rust with the GIL
//! released and return numpy arrays, signal-major: shape `(3, n)` for per-axis signals.

mod args;
mod batch;
mod blocks;
mod callback;
mod config;
mod export;
mod open_loop;
mod record;
mod stepwise;

use pyo3::prelude::*;

#[pymodule]
mod _core {
    use super::args::*;
    use super::config::{self, Section, field_error};
    use super::record::{Recording, into_dict, vector3};
    use gc::Vector3;
    use gimbalctl_core as gc;
    use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1};
    use pyo3::prelude::*;
    use pyo3::types::PyDict;

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("MAX_SUBSTEPS", config::MAX_SUBSTEPS)?;
        m.add("MAX_SAMPLES", config::MAX_SAMPLES)?;
        m.add("MAX_PLANT_STEPS", config::MAX_PLANT_STEPS)?;
        m.add("MAX_RECORDING_BYTES", config::MAX_RECORDING_BYTES)?;
        m.add("MAX_RUNS", config::MAX_RUNS)?;
        Ok(())
    }

    fn matrix<'py>(py: Python<'py>, m: &gc::Matrix3<f64>) -> Bound<'py, PyArray2<f64>> {
        numpy::ndarray::Array2::from_shape_fn((3, 3), |(i, j)| m[(i, j)]).into_pyarray(py)
    }

    /// G, H, A = -G⁻¹H and B = G⁻¹ of eqs. (8)-(10) at one state, as 3×3 arrays.
    #[pyfunction]
    #[pyo3(signature = (angles, rates, platform=None))]
    fn dynamics<'py>(
        py: Python<'py>,
        #[pyo3(from_py_with = arg_angles)] angles: [f64; 3],
        #[pyo3(from_py_with = arg_rates)] rates: [f64; 3],
        platform: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let section = platform
            .map(|p| Section::new(p, "platform", config::PLATFORM_KEYS))
            .transpose()?;
        let params = config::platform(section)?;
        let d = params
            .dynamics(&vector3(angles), &vector3(rates))
            .map_err(to_py_err)?;
        let out = PyDict::new(py);
        out.set_item("G", matrix(py, &d.g))?;
        out.set_item("H", matrix(py, &d.h))?;
        out.set_item("A", matrix(py, &d.a))?;
        out.set_item("B", matrix(py, &d.b))?;
        Ok(out)
    }

    /// State derivative of eq. (10) with the friction of eqs. (1)-(2): `angles` (= rates),
    /// `rates` (accelerations), `friction` and `held` (axes held by static friction).
    #[pyfunction]
    #[pyo3(signature = (angles, rates, torque, disturbance=[0.0; 3], plant=None))]
    fn derivative<'py>(
        py: Python<'py>,
        #[pyo3(from_py_with = arg_angles)] angles: [f64; 3],
        #[pyo3(from_py_with = arg_rates)] rates: [f64; 3],
        #[pyo3(from_py_with = arg_torque)] torque: [f64; 3],
        #[pyo3(from_py_with = arg_disturbance)] disturbance: [f64; 3],
        plant: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let plant = config::plant(plant, "plant")?;
        let state = gc::PlantState {
            angles: vector3(angles),
            rates: vector3(rates),
        };
        let d = plant
            .params
            .derivative(&state, &vector3(torque), &vector3(disturbance))
            .map_err(to_py_err)?;
        let out = PyDict::new(py);
        out.set_item("angles", d.angles.as_slice().to_vec().into_pyarray(py))?;
        out.set_item("rates", d.rates.as_slice().to_vec().into_pyarray(py))?;
        out.set_item("friction", d.friction.as_slice().to_vec().into_pyarray(py))?;
        out.set_item("held", d.held.to_vec())?;
        Ok(out)
    }

    /// Closed-loop run of one plant, one controller and one experiment (the tables of a scenario:
    /// `plant`, `controller`, `loop`), entirely in Rust with the GIL released.
    ///
    /// Returns a dict of numpy arrays, signal-major (`(3, n)` per-axis signals, `time` of length
    /// n), `saturated` `(3, n)`, `stopped` (`None`, or the error message if the run ended early:
    /// the arrays then hold the samples before it), `samples` (the samples run) and `metrics`
    /// (name → array of 3, over every sample run, `max_error_settled` after `settling_time`).
    /// `record` lists the signals to keep (default: all but the optional `weight_norm`,
    /// `motor_torque`, `joint_angles`, `joint_rates` and `base_angles`; empty: metrics
    /// only) and `record_every` keeps samples `0, k, 2k, …`.
    #[pyfunction]
    #[pyo3(signature = (controller, r#loop, plant=None, *, record=None, record_every=1, settling_time=1.0))]
    fn simulate<'py>(
        py: Python<'py>,
        controller: &Bound<'py, PyAny>,
        r#loop: &Bound<'py, PyAny>,
        plant: Option<&Bound<'py, PyAny>>,
        record: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = arg_record_every)] record_every: u64,
        #[pyo3(from_py_with = arg_settling_time)] settling_time: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let options = super::record::record_options(record, record_every, settling_time)?;
        let plant_config = config::plant(plant, "plant")?;
        let controller = config::controller(controller, "controller")?;
        let (loop_params, samples) = config::loop_params(r#loop, "loop")?;
        config::check_run(samples, &loop_params, &plant_config.params, "loop", "plant")?;
        let series = config::recorded(r#loop, "loop")?;
        series.check(&plant_config.params, "loop", "plant")?;
        let recorded = series.recorded()?;
        super::record::check_recording(samples, &options, "loop")?;
        let model = gc::Plant::new(plant_config.params, plant_config.initial).map_err(to_py_err)?;
        let mut closed = gc::ClosedLoop::new(model, controller, loop_params).map_err(to_py_err)?;
        let mut pending = None;
        let recording = py.detach(|| {
            let mut interrupted = || super::record::python_signals(&mut pending);
            Recording::run(&mut closed, samples, &options, &recorded, &mut interrupted)
        });
        if let Some(error) = pending {
            return Err(error);
        }
        into_dict(py, recording)
    }

    /// Batch of `runs` perturbed runs of one scenario (runs `first_run .. first_run + runs`),
    /// spread over `threads` threads (0: all cores) with the GIL released.
    ///
    /// `perturbations` holds relative half-widths of uniform factors `1 + U(-w, w)`: `inertia`,
    /// `max_static`, `coulomb`, `viscous`, `disturbance`, `nominal_inertia` (model mismatch),
    /// `base_motion`, `actuator_time_constant`, and `noise_seed` (bool, default true: every run
    /// its own noise and sensor seeds). Run `i` draws from a
    /// generator seeded by `(seed, i)`: the same seed gives the same results bit for bit however
    /// the runs are split. Returns per-run metrics `(runs, 3)`, `bounded` and `stopped` per run, the
    /// drawn `factors` `(runs, k)` with `factor_names`, and with `trajectories=True` the
    /// `angles` and `torque` `(runs, 3, n)`. With `stop_when_unbounded=True` a run ends at the
    /// first sample whose `|e|` exceeds `error_bound`.
    #[pyfunction]
    #[pyo3(signature = (controller, r#loop, plant=None, *, runs, first_run=0, seed=0, perturbations=None, threads=0, trajectories=false, settling_time=1.0, error_bound=10.0, stop_when_unbounded=false))]
    #[allow(clippy::too_many_arguments)] // the Python signature: positional plus keyword-only
    fn batch<'py>(
        py: Python<'py>,
        controller: &Bound<'py, PyAny>,
        r#loop: &Bound<'py, PyAny>,
        plant: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = arg_runs)] runs: u64,
        #[pyo3(from_py_with = arg_first_run)] first_run: u64,
        #[pyo3(from_py_with = arg_seed)] seed: u64,
        perturbations: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = arg_threads)] threads: u64,
        trajectories: bool,
        #[pyo3(from_py_with = arg_settling_time)] settling_time: f64,
        #[pyo3(from_py_with = arg_error_bound)] error_bound: f64,
        stop_when_unbounded: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        if runs > config::MAX_RUNS {
            return Err(field_error(
                "runs",
                format!(
                    "at most {} per call (MAX_RUNS), got {runs}: split the runs over calls with \
                     first_run",
                    config::MAX_RUNS
                ),
            ));
        }
        if first_run.checked_add(runs).is_none() {
            return Err(field_error("first_run", "first_run + runs must be < 2**64"));
        }
        check_metric_settings(settling_time, error_bound)?;
        let plant_config = config::plant(plant, "plant")?;
        let controller = config::controller(controller, "controller")?;
        let (loop_params, samples) = config::loop_params(r#loop, "loop")?;
        config::check_run(samples, &loop_params, &plant_config.params, "loop", "plant")?;
        config::refuse_recorded(r#loop, "loop")?;
        let perturbations = config::perturbations(perturbations)?;
        // Angles and torques: two 3-vectors per sample and run.
        let trajectory_bytes = runs * samples as u64 * 2 * size_of::<Vector3<f64>>() as u64;
        if trajectories && trajectory_bytes > config::MAX_RECORDING_BYTES {
            return Err(field_error(
                "runs",
                format!(
                    "trajectories of {runs} runs of {samples} samples need {:.1} GiB; at most \
                     {} GiB (MAX_RECORDING_BYTES): fewer runs per call, a shorter loop.duration \
                     or trajectories=False",
                    trajectory_bytes as f64 / f64::from(1u32 << 30),
                    config::MAX_RECORDING_BYTES >> 30
                ),
            ));
        }
        let job = super::batch::Batch {
            plant: plant_config.params,
            initial: plant_config.initial,
            controller,
            loop_params,
            samples,
            perturbations,
            seed,
            settling_time,
            error_bound,
            trajectories,
            stop_when_unbounded,
            variation_limit: None,
        };
        let mut pending = None;
        let outcomes = py
            .detach(|| {
                let mut interrupted = || super::record::python_signals(&mut pending);
                job.run_range(first_run, runs, thread_count(threads), &mut interrupted)
            })
            .map_err(to_py_err)?;
        let Some(outcomes) = outcomes else {
            return Err(pending.unwrap_or_else(interrupt_error));
        };
        super::record::batch_dict(py, &outcomes)
    }

    /// The error of a batch stopped by a signal whose exception was already taken.
    fn interrupt_error() -> PyErr {
        pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted")
    }

    /// `threads`, or every core for 0.
    fn thread_count(threads: u64) -> usize {
        if threads == 0 {
            std::thread::available_parallelism().map_or(1, usize::from)
        } else {
            usize::try_from(threads).unwrap_or(usize::MAX)
        }
    }

    /// Every controller table of `controllers` (a list: the gain sets of a tuner's population)
    /// on every scenario variant, unperturbed, spread over `threads` threads (0: all cores)
    /// with the GIL released.
    ///
    /// `variants` is a list of tables with `loop` and/or `plant`, each replacing the `loop` or
    /// `plant` given here for that variant, and optionally `variation_limit` (N·m, a number or
    /// three): the run ends at the first sample where the torque's total variation on an axis
    /// exceeds it. Without `variants` the one variant is (`loop`, `plant`).
    /// Run (c, v) equals `batch(controllers[c], loop_v, plant_v, runs=1,
    /// perturbations={"noise_seed": False})` bit for bit when both get the same
    /// `stop_when_unbounded` (the default here is true, there false). Returns every metric of
    /// `batch` with shape `(controllers, variants, 3)`, `bounded` and `samples` `(controllers, variants)` and
    /// `stopped` as a list of lists. With `stop_when_unbounded=True` (the default here) a run
    /// ends at the first sample whose `|e|` exceeds `error_bound`.
    #[pyfunction]
    #[pyo3(signature = (controllers, r#loop, plant=None, *, variants=None, threads=0, settling_time=1.0, error_bound=10.0, stop_when_unbounded=true))]
    #[allow(clippy::too_many_arguments)] // the Python signature: positional plus keyword-only
    fn batch_gains<'py>(
        py: Python<'py>,
        controllers: &Bound<'py, PyAny>,
        r#loop: &Bound<'py, PyAny>,
        plant: Option<&Bound<'py, PyAny>>,
        variants: Option<&Bound<'py, PyAny>>,
        #[pyo3(from_py_with = arg_threads)] threads: u64,
        #[pyo3(from_py_with = arg_settling_time)] settling_time: f64,
        #[pyo3(from_py_with = arg_error_bound)] error_bound: f64,
        stop_when_unbounded: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        use super::batch::{GainSets, Variant};
        check_metric_settings(settling_time, error_bound)?;
        let tables: Vec<Bound<'py, PyAny>> = controllers
            .extract()
            .map_err(|_| field_error("controllers", "must be a list of controller tables"))?;
        if tables.is_empty() {
            return Err(field_error("controllers", "must hold at least one table"));
        }
        let controllers = tables
            .iter()
            .enumerate()
            .map(|(i, t)| config::controller(t, &format!("controllers[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        let variant = |loop_table: &Bound<'py, PyAny>,
                       plant_table: Option<&Bound<'py, PyAny>>,
                       path: &str|
         -> PyResult<Variant> {
            let plant = config::plant(plant_table, &config::join(path, "plant"))?;
            let loop_path = config::join(path, "loop");
            let (loop_params, samples) = config::loop_params(loop_table, &loop_path)?;
            config::refuse_recorded(loop_table, &loop_path)?;
            let plant_path = config::join(path, "plant");
            config::check_run(
                samples,
                &loop_params,
                &plant.params,
                &loop_path,
                &plant_path,
            )?;
            Ok(Variant {
                plant: plant.params,
                initial: plant.initial,
                loop_params,
                samples,
                variation_limit: None,
            })
        };
        let variants = match variants {
            None => vec![variant(r#loop, plant, "")?],
            Some(list) => {
                let items: Vec<Bound<'py, PyAny>> = list.extract().map_err(|_| {
                    field_error(
                        "variants",
                        "must be a list of tables with loop and/or plant",
                    )
                })?;
                if items.is_empty() {
                    return Err(field_error("variants", "must hold at least one table"));
                }
                let mut out = Vec::with_capacity(items.len());
                for (i, item) in items.iter().enumerate() {
                    let path = format!("variants[{i}]");
                    let s = Section::new(item, &path, &["loop", "plant", "variation_limit"])?;
                    let loop_table = s.raw("loop")?;
                    let plant_table = s.raw("plant")?;
                    let mut one = variant(
                        loop_table.as_ref().unwrap_or(r#loop),
                        plant_table.as_ref().or(plant),
                        &path,
                    )?;
                    if s.raw("variation_limit")?.is_some() {
                        let limit = s.vector("variation_limit", Vector3::zeros())?;
                        if limit.iter().any(|l| *l <= 0.0) {
                            return Err(field_error(
                                &config::join(&path, "variation_limit"),
                                "must be > 0 (N·m)",
                            ));
                        }
                        one.variation_limit = Some(limit);
                    }
                    out.push(one);
                }
                out
            }
        };
        let (rows, columns) = (controllers.len(), variants.len());
        if (rows as u64).saturating_mul(columns as u64) > config::MAX_RUNS {
            return Err(field_error(
                "controllers",
                format!(
                    "{rows} controllers × {columns} variants is more than {} runs per call \
                     (MAX_RUNS): split the controllers over calls",
                    config::MAX_RUNS
                ),
            ));
        }
        let job = GainSets {
            controllers,
            variants,
            settling_time,
            error_bound,
            stop_when_unbounded,
        };
        let mut pending = None;
        let outcomes = py
            .detach(|| {
                let mut interrupted = || super::record::python_signals(&mut pending);
                job.run_all(thread_count(threads), &mut interrupted)
            })
            .map_err(to_py_err)?;
        let Some(outcomes) = outcomes else {
            return Err(pending.unwrap_or_else(interrupt_error));
        };
        let out = super::record::outcome_dict(py, &outcomes, &[rows, columns])?;
        let stopped: Vec<Vec<Option<String>>> = outcomes
            .chunks(columns)
            .map(|row| {
                row.iter()
                    .map(|o| o.stopped.map(|e| e.to_string()))
                    .collect()
            })
            .collect();
        out.set_item("stopped", stopped)?;
        Ok(out)
    }

    /// Runs the two-stage tracking differentiator (eqs. 26-27) over a sampled signal `samples`
    /// (1-D) at step `sample_time`. Returns `value`, `rate` and `acceleration` (1-D).
    #[pyfunction]
    #[pyo3(signature = (samples, sample_time, *, speed_first=40.0, speed_second=100.0, filter_factor_first=1.0, filter_factor_second=1.0))]
    fn differentiate<'py>(
        py: Python<'py>,
        samples: PyReadonlyArray1<'py, f64>,
        #[pyo3(from_py_with = arg_sample_time)] sample_time: f64,
        #[pyo3(from_py_with = arg_speed_first)] speed_first: f64,
        #[pyo3(from_py_with = arg_speed_second)] speed_second: f64,
        #[pyo3(from_py_with = arg_filter_factor_first)] filter_factor_first: f64,
        #[pyo3(from_py_with = arg_filter_factor_second)] filter_factor_second: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let params = super::blocks::two_stage(
            speed_first,
            speed_second,
            filter_factor_first,
            filter_factor_second,
        )?;
        let mut td = gc::TwoStageDifferentiator::new(params).map_err(to_py_err)?;
        let input: Vec<f64> = samples.as_array().iter().copied().collect();
        let result = py.detach(move || {
            let mut out = (Vec::new(), Vec::new(), Vec::new());
            for v in input {
                let d = td.update(&Vector3::repeat(v), sample_time)?;
                out.0.push(d.value.x);
                out.1.push(d.rate.x);
                out.2.push(d.acceleration.x);
            }
            Ok::<_, gc::Error>(out)
        });
        let (value, rate, acceleration) = result.map_err(to_py_err)?;
        let out = PyDict::new(py);
        out.set_item("value", value.into_pyarray(py))?;
        out.set_item("rate", rate.into_pyarray(py))?;
        out.set_item("acceleration", acceleration.into_pyarray(py))?;
        Ok(out)
    }

    /// The core's default tables, in the scenario-file layout: `plant`, `loop`, and
    /// `controllers` with one table per kind (the paper's gains for gftsmc and nnftsmc).
    #[pyfunction]
    fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        super::export::defaults(py)
    }

    /// Han's `fhan(x1, x2, r, h0)` (eqs. 28-29); every argument finite, and the result.
    #[pyfunction]
    fn fhan(
        #[pyo3(from_py_with = arg_x1)] x1: f64,
        #[pyo3(from_py_with = arg_x2)] x2: f64,
        #[pyo3(from_py_with = arg_r)] r: f64,
        #[pyo3(from_py_with = arg_h0)] h0: f64,
    ) -> PyResult<f64> {
        for (name, value) in [("x1", x1), ("x2", x2), ("r", r), ("h0", h0)] {
            if !value.is_finite() {
                return Err(field_error(name, "must be finite"));
            }
        }
        let value = gc::fhan(x1, x2, r, h0);
        if value.is_finite() {
            Ok(value)
        } else {
            Err(field_error(
                "fhan",
                "these arguments give no finite result (r > 0 and h0 > 0 of moderate size do)",
            ))
        }
    }

    #[pymodule_export]
    use super::callback::simulate_object;

    #[pymodule_export]
    use super::open_loop::simulate_open_loop;

    #[pymodule_export]
    use super::stepwise::{PyControlOutput, PyController, PyPlant};

    #[pymodule_export]
    use super::blocks::{PyExtendedStateObserver, PyRbfEstimator, PyTrackingDifferentiator};
}
