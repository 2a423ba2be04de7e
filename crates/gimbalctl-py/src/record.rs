//! Logged signals of a closed-loop run and their conversion to numpy arrays.

use gc::{ClosedLoop, ControlOutput, Controller, Vector3};
use gimbalctl_core as gc;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `[f64; 3]` → core vector.
pub fn vector3(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// A sequence of 3-vectors as a signal-major `(3, n)` array.
pub fn columns<'py>(py: Python<'py>, values: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    numpy::ndarray::Array2::from_shape_fn((3, values.len()), |(i, k)| values[k][i]).into_pyarray(py)
}

/// Number of named per-axis terms of a controller output ([`output_terms`]).
pub const OUTPUT_TERMS: usize = 10;

/// The named per-axis terms of a controller output, in a fixed order.
pub fn output_terms(out: &ControlOutput<f64>) -> [(&'static str, Vector3<f64>); OUTPUT_TERMS] {
    [
        ("torque", out.torque),
        ("surface", out.surface),
        ("equivalent", out.equivalent),
        ("reaching", out.reaching),
        ("compensation", out.compensation),
        ("proportional", out.proportional),
        ("integral", out.integral),
        ("derivative", out.derivative),
        ("reference_rate_used", out.reference_rate),
        ("reference_acceleration_used", out.reference_acceleration),
    ]
}

/// The per-axis signals a [`Recording`] can log besides the controller's [`output_terms`]
/// (`error` is `angles - reference`, the paper's e of eq. 17; `angles` and `rates` are the
/// platform's inertial attitude, the joint state on a still base).
const STATE_SIGNALS: [&str; 9] = [
    "reference",
    "reference_rate",
    "angles",
    "rates",
    "measured_angles",
    "measured_rates",
    "error",
    "friction",
    "disturbance",
];

/// Logged only when asked for: `weight_norm`, `‖Ŵᵢ‖`, the norm of each axis's network weights
/// (eq. 34), zero without a network; `motor_torque`, the torque the motor driver held over the
/// sample (the command itself without an actuator); `joint_angles` and `joint_rates`, the plant's
/// own state (the `angles` and `rates` on a still base, where those are the platform's inertial
/// attitude); `base_angles`, the base's attitude.
const OPTIONAL_SIGNALS: [&str; 5] = [
    "weight_norm",
    "motor_torque",
    "joint_angles",
    "joint_rates",
    "base_angles",
];

/// Number of signals a run can record.
pub const SIGNAL_COUNT: usize = STATE_SIGNALS.len() + OUTPUT_TERMS + OPTIONAL_SIGNALS.len();

/// Every signal a run can record, in the order of the returned dict.
pub fn signal_names() -> [&'static str; SIGNAL_COUNT] {
    let terms = output_terms(&ControlOutput::zero());
    std::array::from_fn(|j| match j {
        j if j < STATE_SIGNALS.len() => STATE_SIGNALS[j],
        j if j < STATE_SIGNALS.len() + OUTPUT_TERMS => terms[j - STATE_SIGNALS.len()].0,
        j => OPTIONAL_SIGNALS[j - STATE_SIGNALS.len() - OUTPUT_TERMS],
    })
}

/// Controllers whose network weights a recording can log.
pub trait WeightNorms {
    /// `‖Ŵᵢ‖` per axis (zero without a network).
    fn weight_norms(&self) -> Vector3<f64>;
}

impl<const N: usize> WeightNorms for gc::AnyController<f64, N> {
    fn weight_norms(&self) -> Vector3<f64> {
        self.network().map_or_else(Vector3::zeros, |network| {
            Vector3::from_fn(|i, _| network.weights().column(i).norm())
        })
    }
}

/// What a run records: which signals, and every how many samples (the metrics always cover
/// every sample).
#[derive(Debug, Clone, Copy)]
pub struct RecordOptions {
    /// Per entry of [`signal_names`], whether it is recorded.
    pub signals: [bool; SIGNAL_COUNT],
    /// Record samples `0, every, 2·every, …`.
    pub every: usize,
    /// `max |e|` of the metrics is taken after this time, s.
    pub settling_time: f64,
}

impl RecordOptions {
    /// Bytes per recorded sample: the time, three axes of every recorded signal and the three
    /// saturation flags.
    pub fn bytes_per_sample(&self) -> usize {
        let recorded = self.signals.iter().filter(|&&on| on).count();
        size_of::<f64>() * (1 + 3 * recorded) + size_of::<[bool; 3]>()
    }

    /// Samples kept of a run of `samples`: none when no signal is recorded (metrics only).
    pub fn kept(&self, samples: usize) -> usize {
        if self.signals.contains(&true) {
            samples.div_ceil(self.every)
        } else {
            0
        }
    }
}

/// Reads `simulate`'s recording arguments: `record`, a list of names of [`signal_names`]
/// (`None`: every signal but the optional ones, `weight_norm` and `motor_torque`; empty:
/// metrics only), `record_every` ≥ 1 and the
/// metrics' `settling_time`.
pub fn record_options(
    record: Option<&Bound<'_, PyAny>>,
    every: u64,
    settling_time: f64,
) -> PyResult<RecordOptions> {
    use crate::config::field_error;
    let names = signal_names();
    let mut signals = names.map(|n| !OPTIONAL_SIGNALS.contains(&n));
    if let Some(list) = record.filter(|r| !r.is_none()) {
        let known = || names.join(", ");
        if list.is_instance_of::<pyo3::types::PyString>() {
            return Err(field_error(
                "record",
                format!(
                    "must be a list of signal names, not one string; known: {}",
                    known()
                ),
            ));
        }
        let items = list.try_iter().map_err(|_| {
            field_error(
                "record",
                format!("must be a list of signal names; known: {}", known()),
            )
        })?;
        signals = [false; SIGNAL_COUNT];
        for (k, item) in items.enumerate() {
            let path = format!("record[{k}]");
            let name: String = item?.extract().map_err(|_| {
                field_error(&path, format!("must be a signal name; known: {}", known()))
            })?;
            let j = names.iter().position(|n| *n == name).ok_or_else(|| {
                field_error(
                    &path,
                    format!("unknown signal {name:?}; known: {}", known()),
                )
            })?;
            signals[j] = true;
        }
    }
    let every = usize::try_from(every)
        .ok()
        .filter(|&e| e >= 1)
        .ok_or_else(|| field_error("record_every", "must be an integer >= 1 (samples)"))?;
    if !(settling_time.is_finite() && settling_time >= 0.0) {
        return Err(field_error(
            "settling_time",
            "must be a finite number >= 0 (s)",
        ));
    }
    Ok(RecordOptions {
        signals,
        every,
        settling_time,
    })
}

/// Checks that recording a run of `samples` samples as `options` say stays within
/// [`crate::config::MAX_RECORDING_BYTES`] (`loop_path`: the loop table the count came from),
/// before anything is allocated.
pub fn check_recording(samples: usize, options: &RecordOptions, loop_path: &str) -> PyResult<()> {
    use crate::config::{MAX_RECORDING_BYTES, field_error, join};
    let per_sample = options.bytes_per_sample();
    let kept = options.kept(samples);
    let bytes = kept as u64 * per_sample as u64;
    if bytes > MAX_RECORDING_BYTES {
        let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
        return Err(field_error(
            &join(loop_path, "duration"),
            format!(
                "recording {kept} samples needs {:.1} GiB ({per_sample} bytes per sample); at \
                 most {:.0} GiB per recorded run (MAX_RECORDING_BYTES): record fewer signals or \
                 every n-th sample (record, record_every), shorten the duration or raise the \
                 sample time",
                gib(bytes),
                gib(MAX_RECORDING_BYTES)
            ),
        ));
    }
    Ok(())
}

/// Samples between two checks for an interrupt (Ctrl-C) in a long run: about 50 ms of the
/// default run.
pub const INTERRUPT_PERIOD: usize = 1 << 15;

/// Asks Python whether a signal (Ctrl-C) is pending, from a thread without the GIL; keeps the
/// error (`KeyboardInterrupt`) to raise once the run has stopped.
pub fn python_signals(pending: &mut Option<PyErr>) -> bool {
    let result = Python::attach(|py| py.check_signals());
    if let Err(error) = result {
        *pending = Some(error);
        true
    } else {
        false
    }
}

/// The recorded signals of a run, axis-major per signal (row `i` of a signal is
/// `values[i·kept ..][..kept]`), and the metrics over every sample.
pub struct Recording {
    time: Vec<f64>,
    signals: Vec<(&'static str, Vec<f64>)>,
    saturated: Vec<bool>,
    stopped: Option<String>,
    metrics: gc::RunMetrics<f64>,
}

/// Moves rows `1..3` of an axis-major buffer sized for `capacity` samples next to row 0 when
/// only `used` were filled, so the buffer becomes a dense `(3, used)` array without a copy.
fn compact<V: Copy>(values: &mut Vec<V>, capacity: usize, used: usize) {
    if used < capacity {
        for axis in 1..3 {
            values.copy_within(axis * capacity..axis * capacity + used, axis * used);
        }
        values.truncate(3 * used);
    }
}

impl Recording {
    /// Steps `closed` for `samples` samples (or until it fails, or `interrupted`, asked every
    /// [`INTERRUPT_PERIOD`] samples, says to stop), recording as `options` say.
    pub fn run<C: Controller<f64> + WeightNorms>(
        closed: &mut ClosedLoop<f64, C>,
        samples: usize,
        options: &RecordOptions,
        recorded: &gc::Recorded<'_, f64>,
        interrupted: &mut dyn FnMut() -> bool,
    ) -> Self {
        let capacity = options.kept(samples);
        let selected: Vec<usize> = (0..SIGNAL_COUNT).filter(|&j| options.signals[j]).collect();
        let names = signal_names();
        // Zeroed allocations are mapped lazily: a run that stops early touches only its pages.
        let mut signals: Vec<(&'static str, Vec<f64>)> = selected
            .iter()
            .map(|&j| (names[j], vec![0.0; 3 * capacity]))
            .collect();
        let mut time = Vec::with_capacity(capacity);
        let mut saturated = vec![false; 3 * capacity];
        let mut metrics = gc::MetricsAccumulator::new(options.settling_time);
        let mut stopped = None;
        for k in 0..samples {
            if k % INTERRUPT_PERIOD == INTERRUPT_PERIOD - 1 && interrupted() {
                break;
            }
            let s = match closed.step_recorded(recorded) {
                Ok(s) => s,
                Err(e) => {
                    stopped = Some(format!("t = {:.6} s: {e}", closed.time()));
                    break;
                }
            };
            let error = s.attitude.angles - s.reference;
            metrics.add(s.time, &error, &s.output.torque, &s.output.saturated);
            if capacity == 0 || k % options.every != 0 {
                continue;
            }
            let slot = time.len();
            time.push(s.time);
            let terms = output_terms(&s.output);
            // In the order of `STATE_SIGNALS`.
            let state: [Vector3<f64>; STATE_SIGNALS.len()] = [
                s.reference,
                s.reference_rate,
                s.attitude.angles,
                s.attitude.rates,
                s.measurement.angles,
                s.measurement.rates,
                error,
                s.friction,
                s.disturbance,
            ];
            let value = |j: usize| match j.checked_sub(state.len()) {
                None => state[j],
                Some(term) if term < OUTPUT_TERMS => terms[term].1,
                Some(OUTPUT_TERMS) => closed.controller().weight_norms(),
                Some(j) => match j - OUTPUT_TERMS {
                    1 => s.motor_torque,
                    2 => s.state.angles,
                    3 => s.state.rates,
                    _ => s.base_angles,
                },
            };
            for ((_, values), &j) in signals.iter_mut().zip(&selected) {
                let v = value(j);
                for axis in 0..3 {
                    values[axis * capacity + slot] = v[axis];
                }
            }
            for axis in 0..3 {
                saturated[axis * capacity + slot] = s.output.saturated[axis];
            }
        }
        let used = time.len();
        for (_, values) in &mut signals {
            compact(values, capacity, used);
        }
        compact(&mut saturated, capacity, used);
        Self {
            time,
            signals,
            saturated,
            stopped,
            metrics: metrics.finish(closed.params().sample_time),
        }
    }
}

/// The recording as a dict of numpy arrays (see `simulate`); the buffers move into numpy
/// without a copy.
pub fn into_dict(py: Python<'_>, r: Recording) -> PyResult<Bound<'_, PyDict>> {
    use numpy::ndarray::Array2;
    let shape_error =
        |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
    let out = PyDict::new(py);
    let n = r.time.len();
    out.set_item("time", r.time.into_pyarray(py))?;
    for (name, values) in r.signals {
        let array = Array2::from_shape_vec((3, n), values).map_err(shape_error)?;
        out.set_item(name, array.into_pyarray(py))?;
    }
    let saturated = Array2::from_shape_vec((3, n), r.saturated).map_err(shape_error)?;
    out.set_item("saturated", saturated.into_pyarray(py))?;
    out.set_item("stopped", r.stopped)?;
    let metrics = PyDict::new(py);
    for (name, value) in r.metrics.named() {
        metrics.set_item(name, value.as_slice().to_vec().into_pyarray(py))?;
    }
    out.set_item("metrics", metrics)?;
    out.set_item("samples", r.metrics.samples)?;
    Ok(out)
}

/// Per-run metrics, `bounded`, `stopped` and `samples` of `outcomes` as a dict, each array shaped
/// `leading` (+ `(3,)` for per-axis metrics); `outcomes` are in row-major order of `leading`.
pub fn outcome_dict<'py>(
    py: Python<'py>,
    outcomes: &[crate::batch::RunOutcome],
    leading: &[usize],
) -> PyResult<Bound<'py, PyDict>> {
    use numpy::ndarray::{ArrayD, IxDyn};
    let shape_error =
        |e: numpy::ndarray::ShapeError| pyo3::exceptions::PyRuntimeError::new_err(e.to_string());
    let out = PyDict::new(py);
    let per_axis: Vec<usize> = leading.iter().copied().chain([3]).collect();
    for (j, name) in gc::RunMetrics::<f64>::NAMES.iter().enumerate() {
        let flat: Vec<f64> = outcomes
            .iter()
            .flat_map(|o| o.metrics.named()[j].1.iter().copied().collect::<Vec<_>>())
            .collect();
        let values = ArrayD::from_shape_vec(IxDyn(&per_axis), flat).map_err(shape_error)?;
        out.set_item(*name, values.into_pyarray(py))?;
    }
    let bounded: Vec<bool> = outcomes.iter().map(|o| o.bounded).collect();
    let bounded = ArrayD::from_shape_vec(IxDyn(leading), bounded).map_err(shape_error)?;
    out.set_item("bounded", bounded.into_pyarray(py))?;
    let samples: Vec<u64> = outcomes.iter().map(|o| o.metrics.samples).collect();
    let samples = ArrayD::from_shape_vec(IxDyn(leading), samples).map_err(shape_error)?;
    out.set_item("samples", samples.into_pyarray(py))?;
    let stopped: Vec<Option<String>> = outcomes
        .iter()
        .map(|o| {
            o.stopped
                .map(|e| format!("after {} samples: {e}", o.metrics.samples))
        })
        .collect();
    out.set_item("stopped", stopped)?;
    Ok(out)
}

/// Batch outcomes as a dict of numpy arrays (see `batch`).
pub fn batch_dict<'py>(
    py: Python<'py>,
    outcomes: &[crate::batch::RunOutcome],
) -> PyResult<Bound<'py, PyDict>> {
    use numpy::ndarray::{Array2, Array3};
    let n = outcomes.len();
    let out = outcome_dict(py, outcomes, &[n])?;
    let k = crate::batch::FACTORS;
    out.set_item(
        "factors",
        Array2::from_shape_fn((n, k), |(r, j)| outcomes[r].factors[j]).into_pyarray(py),
    )?;
    out.set_item("factor_names", crate::batch::FACTOR_NAMES.to_vec())?;
    if let Some(len) = outcomes
        .iter()
        .filter_map(|o| o.trajectory.as_ref())
        .map(|t| t.angles.len())
        .max()
    {
        // Runs that stopped early are padded with NaN after their last sample.
        let pick = |signal: fn(&crate::batch::Trajectory) -> &Vec<Vector3<f64>>| {
            Array3::from_shape_fn((n, 3, len), |(r, i, k)| {
                let logged = outcomes[r]
                    .trajectory
                    .as_ref()
                    .and_then(|t| signal(t).get(k));
                logged.map_or(f64::NAN, |v| v[i])
            })
        };
        out.set_item("angles", pick(|t| &t.angles).into_pyarray(py))?;
        out.set_item("torque", pick(|t| &t.torque).into_pyarray(py))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
