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

/// The per-axis signals a [`Recording`] logs besides the controller's [`output_terms`].
const STATE_SIGNALS: [&str; 8] = [
    "reference",
    "reference_rate",
    "angles",
    "rates",
    "measured_angles",
    "measured_rates",
    "friction",
    "disturbance",
];

/// Bytes a [`Recording`] takes per sample: the time, three axes of every signal and the three
/// saturation flags (443 bytes; the numpy arrays of [`into_dict`] take as much again).
pub const BYTES_PER_SAMPLE: usize =
    size_of::<f64>() * (1 + 3 * (STATE_SIGNALS.len() + OUTPUT_TERMS)) + size_of::<[bool; 3]>();

/// Checks that recording `samples` samples stays within [`crate::config::MAX_RECORDING_BYTES`]
/// (`loop_path`: the loop table the count came from), before anything is allocated.
pub fn check_recording(samples: usize, loop_path: &str) -> PyResult<()> {
    use crate::config::{MAX_RECORDING_BYTES, field_error, join};
    let bytes = samples as u64 * BYTES_PER_SAMPLE as u64;
    if bytes > MAX_RECORDING_BYTES {
        let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
        return Err(field_error(
            &join(loop_path, "duration"),
            format!(
                "recording {samples} samples needs {:.1} GiB ({BYTES_PER_SAMPLE} bytes per \
                 sample); at most {:.0} GiB per recorded run (MAX_RECORDING_BYTES): shorten the \
                 duration or raise the sample time",
                gib(bytes),
                gib(MAX_RECORDING_BYTES)
            ),
        ));
    }
    Ok(())
}

/// Every signal of a run, sample by sample.
pub struct Recording {
    time: Vec<f64>,
    /// Per signal, one row per axis, filled as the run goes (no transposition afterwards).
    signals: Vec<(&'static str, [Vec<f64>; 3])>,
    saturated: Vec<[bool; 3]>,
    stopped: Option<String>,
}

impl Recording {
    /// Steps `closed` for `samples` samples (or until it fails) and records everything.
    pub fn run<C: Controller<f64>>(closed: &mut ClosedLoop<f64, C>, samples: usize) -> Self {
        let mut signals: Vec<(&'static str, [Vec<f64>; 3])> = STATE_SIGNALS
            .iter()
            .chain(output_terms(&ControlOutput::zero()).iter().map(|(n, _)| n))
            .map(|n| (*n, std::array::from_fn(|_| Vec::with_capacity(samples))))
            .collect();
        let mut time = Vec::with_capacity(samples);
        let mut saturated = Vec::with_capacity(samples);
        let mut stopped = None;
        for _ in 0..samples {
            match closed.step() {
                Ok(s) => {
                    time.push(s.time);
                    let fixed = [
                        s.reference,
                        s.reference_rate,
                        s.state.angles,
                        s.state.rates,
                        s.measurement.angles,
                        s.measurement.rates,
                        s.friction,
                        s.disturbance,
                    ];
                    let terms = output_terms(&s.output);
                    let values = fixed.iter().copied().chain(terms.iter().map(|(_, v)| *v));
                    for ((_, rows), value) in signals.iter_mut().zip(values) {
                        for (row, v) in rows.iter_mut().zip(value.iter()) {
                            row.push(*v);
                        }
                    }
                    saturated.push(s.output.saturated);
                }
                Err(e) => {
                    stopped = Some(format!("t = {:.6} s: {e}", closed.time()));
                    break;
                }
            }
        }
        Self {
            time,
            signals,
            saturated,
            stopped,
        }
    }
}

/// The recording as a dict of numpy arrays (see `simulate`).
pub fn into_dict<'py>(py: Python<'py>, r: &Recording) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("time", r.time.clone().into_pyarray(py))?;
    for (name, rows) in &r.signals {
        let flat: Vec<f64> = rows.concat();
        let array = numpy::ndarray::Array2::from_shape_vec((3, r.time.len()), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        out.set_item(*name, array.into_pyarray(py))?;
    }
    let saturated =
        numpy::ndarray::Array2::from_shape_fn((3, r.saturated.len()), |(i, k)| r.saturated[k][i]);
    out.set_item("saturated", saturated.into_pyarray(py))?;
    out.set_item("stopped", r.stopped.clone())?;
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
        .map(|o| o.stopped.map(|e| e.to_string()))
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
