//! A controller written in Python inside a run of the Rust loop.
//!
//! The plant, reference, disturbance, noise, sub-stepping, torque limit and recording stay in
//! Rust; once per sample the loop takes the GIL, calls the object's `update` and releases it.
//! What goes wrong in the object (an exception, a result that is not a torque) is kept in a
//! shared slot and ends the run; the caller turns it into one line naming the object.

use crate::args::{arg_record_every, arg_settling_time, to_py_err};
use crate::config::{self, field_error};
use crate::record::{OUTPUT_TERMS, Recording, WeightNorms, into_dict, output_terms, vector3};
use crate::stepwise::PyControlOutput;
use gc::{ControlOutput, Measurement, Reference, TorqueLimit, Vector3};
use gimbalctl_core as gc;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::sync::{Arc, Mutex, PoisonError};

/// Why a Python controller ended a run: what it did, and the exception it raised, if any.
pub(crate) struct Failure {
    /// One line: `update raised ZeroDivisionError: division by zero`, or what was wrong with
    /// the returned value.
    pub description: String,
    /// The exception itself, handed back so that the caller can chain it.
    pub exception: Option<PyErr>,
}

/// A Python object with `update(angles, rates, reference, dt, *, reference_rate=None,
/// reference_acceleration=None)` (the signature of `_core.Controller.update`) as a core
/// [`gc::Controller`].
///
/// `update` returns the torque (3 numbers, N·m), a dict with `"torque"` and optionally any
/// other named term of a controller output and `"saturated"`, or the `ControlOutput` of a
/// built-in `_core.Controller`; the loop's torque limit is applied to the torque afterwards. Clones share the object: the loop steps a copy and
/// commits it, and the object's own state is the object's.
#[derive(Clone)]
pub(crate) struct PythonController {
    update: Arc<Py<PyAny>>,
    reset: Option<Arc<Py<PyAny>>>,
    torque_limit: TorqueLimit<f64>,
    failure: Arc<Mutex<Option<Failure>>>,
}

/// Returned to the loop when the object failed, which ends the run; the caller reports the
/// [`Failure`] instead.
const FAILED: gc::Error = gc::Error::InvalidParameter {
    name: "controller",
    allowed: "an object whose update returns a finite torque",
};

impl PythonController {
    /// Wraps `object` (its `update` must be callable; a callable `reset` is used if present).
    pub fn new(object: &Bound<'_, PyAny>, torque_limit: TorqueLimit<f64>) -> PyResult<Self> {
        let py = object.py();
        let update = object
            .getattr_opt(intern!(py, "update"))?
            .filter(|u| u.is_callable())
            .ok_or_else(|| {
                field_error(
                    "controller",
                    "must be a label, a controller table or an object with a callable \
                     update(angles, rates, reference, dt, *, reference_rate=None, \
                     reference_acceleration=None)",
                )
            })?;
        let reset = object
            .getattr_opt(intern!(py, "reset"))?
            .filter(|r| r.is_callable());
        Ok(Self {
            update: Arc::new(update.unbind()),
            reset: reset.map(|r| Arc::new(r.unbind())),
            torque_limit,
            failure: Arc::new(Mutex::new(None)),
        })
    }

    /// The failure that ended the run, if the object caused it (taken: a second call gives `None`).
    pub fn take_failure(&self) -> Option<Failure> {
        self.failure
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }

    fn fail(&self, failure: Failure) -> gc::Error {
        *self.failure.lock().unwrap_or_else(PoisonError::into_inner) = Some(failure);
        FAILED
    }

    fn call(
        &self,
        py: Python<'_>,
        measurement: &Measurement<f64>,
        reference: &Reference<f64>,
        dt: f64,
    ) -> Result<ControlOutput<f64>, Failure> {
        let array = |v: &Vector3<f64>| PyArray1::from_slice(py, v.as_slice());
        let args = (
            array(&measurement.angles),
            array(&measurement.rates),
            array(&reference.angles),
            dt,
        );
        let on_error = |e: PyErr| raised(py, "update", e);
        let kwargs = PyDict::new(py);
        kwargs
            .set_item(
                intern!(py, "reference_rate"),
                reference.rates.as_ref().map(array),
            )
            .map_err(on_error)?;
        kwargs
            .set_item(
                intern!(py, "reference_acceleration"),
                reference.accelerations.as_ref().map(array),
            )
            .map_err(on_error)?;
        let returned = self
            .update
            .bind(py)
            .call(args, Some(&kwargs))
            .map_err(on_error)?;
        let mut output = read_output(&returned).map_err(|description| Failure {
            description: format!("update {description}"),
            exception: None,
        })?;
        let (torque, saturated) = self.torque_limit.apply(output.torque);
        output.torque = torque;
        for (flag, limited) in output.saturated.iter_mut().zip(saturated) {
            *flag |= limited;
        }
        Ok(output)
    }
}

/// `<what> raised <ExceptionType>: <message>` on one line.
fn raised(py: Python<'_>, what: &str, error: PyErr) -> Failure {
    let kind = error
        .get_type(py)
        .qualname()
        .map_or_else(|_| "an exception".to_owned(), |n| n.to_string());
    let message = error
        .value(py)
        .str()
        .map_or_else(|_| String::new(), |s| s.to_string());
    let message = message.split_whitespace().collect::<Vec<_>>().join(" ");
    let description = if message.is_empty() {
        format!("{what} raised {kind}")
    } else {
        format!("{what} raised {kind}: {message}")
    };
    Failure {
        description,
        exception: Some(error),
    }
}

/// What `update` may return: the torque, or a dict of named terms with `"torque"` among them.
const RETURNS: &str = "must return the torque (3 finite numbers, N·m) or a dict with \"torque\"";

/// Reads what `update` returned; `Err` says what was wrong with it.
fn read_output(returned: &Bound<'_, PyAny>) -> Result<ControlOutput<f64>, String> {
    if let Ok(built_in) = returned.cast::<PyControlOutput>() {
        // A built-in controller's output, whole (its terms are finite by the core's contract).
        return Ok(built_in.get().output());
    }
    let mut output = ControlOutput::zero();
    let Ok(dict) = returned.cast::<PyDict>() else {
        output.torque = finite_triple(returned, "torque")?;
        return Ok(output);
    };
    let names: [&str; OUTPUT_TERMS] = output_terms(&output).map(|(name, _)| name);
    let mut has_torque = false;
    for (key, value) in dict.iter() {
        let key = key
            .cast::<PyString>()
            .map(|k| k.to_string())
            .map_err(|_| format!("{RETURNS}; its keys must be strings"))?;
        if key == "saturated" {
            let flags: [bool; 3] = value
                .extract()
                .map_err(|_| "returned \"saturated\" that is not 3 booleans".to_owned())?;
            output.saturated = flags;
            continue;
        }
        let term = names.iter().position(|n| *n == key).ok_or_else(|| {
            format!(
                "returned an unknown key {key:?}; allowed: saturated, {}",
                names.join(", ")
            )
        })?;
        let v = finite_triple(&value, &key)?;
        *term_mut(&mut output, term) = v;
        has_torque |= key == "torque";
    }
    if has_torque {
        Ok(output)
    } else {
        Err(format!("returned a dict without \"torque\"; it {RETURNS}"))
    }
}

/// The term of `output` at position `index` of [`output_terms`].
fn term_mut(output: &mut ControlOutput<f64>, index: usize) -> &mut Vector3<f64> {
    match index {
        0 => &mut output.torque,
        1 => &mut output.surface,
        2 => &mut output.equivalent,
        3 => &mut output.reaching,
        4 => &mut output.compensation,
        5 => &mut output.proportional,
        6 => &mut output.integral,
        7 => &mut output.derivative,
        8 => &mut output.reference_rate,
        _ => &mut output.reference_acceleration,
    }
}

/// The three values of a contiguous 1-D float64 NumPy array of length 3, read in place (the
/// common return value; the general reader goes element by element, three times slower).
fn float_array_triple(value: &Bound<'_, PyAny>) -> Option<[f64; 3]> {
    let array = value.cast::<PyArray1<f64>>().ok()?.try_readonly().ok()?;
    <[f64; 3]>::try_from(array.as_slice().ok()?).ok()
}

/// Three finite numbers, or what was wrong with `value` (returned as `name`).
fn finite_triple(value: &Bound<'_, PyAny>, name: &str) -> Result<Vector3<f64>, String> {
    let described = || {
        let shape = value
            .getattr("shape")
            .ok()
            .and_then(|s| s.str().ok())
            .map(|s| format!(" of shape {s}"))
            .unwrap_or_default();
        let kind = value
            .get_type()
            .qualname()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string());
        format!("returned {name} as {kind}{shape}; it {RETURNS}")
    };
    let numbers = float_array_triple(value)
        .map_or_else(|| config::triple(value, name), Ok)
        .map_err(|_| described())?;
    if numbers.iter().all(|x| x.is_finite()) {
        Ok(vector3(numbers))
    } else {
        Err(format!(
            "returned a non-finite {name} {numbers:?}; it {RETURNS}"
        ))
    }
}

/// An object's weights are its own: a recording's `weight_norm` is zero.
impl WeightNorms for PythonController {
    fn weight_norms(&self) -> Vector3<f64> {
        Vector3::zeros()
    }
}

impl gc::Controller<f64> for PythonController {
    fn update(
        &mut self,
        measurement: &Measurement<f64>,
        reference: &Reference<f64>,
        dt: f64,
    ) -> Result<ControlOutput<f64>, gc::Error> {
        Python::attach(|py| self.call(py, measurement, reference, dt)).map_err(|f| self.fail(f))
    }

    fn reset(&mut self) {
        if let Some(reset) = &self.reset {
            let result = Python::attach(|py| {
                reset
                    .bind(py)
                    .call0()
                    .map(drop)
                    .map_err(|e| raised(py, "reset", e))
            });
            if let Err(failure) = result {
                self.fail(failure);
            }
        }
    }
}

/// Closed-loop run of a Python controller object (see [`PythonController`]) in the loop of
/// `loop` and `plant`, recorded as by `simulate` (`record`, `record_every`, `settling_time`).
/// The GIL is held only while `update` runs.
///
/// The object's `reset`, if it has one, is called first. Besides `simulate`'s arrays the dict
/// holds `controller_failure`: `None`, or, when the object ended the run, one line such as
/// `"t = <time> s: update raised <Type>: <message>"` or what was wrong with the returned
/// value; and `controller_exception`, the exception it raised (else `None`).
#[pyfunction]
#[pyo3(signature = (controller, r#loop, plant=None, *, torque_limit=None, record=None, record_every=1, settling_time=1.0))]
#[allow(clippy::too_many_arguments)] // the Python signature: positional plus keyword-only
pub(crate) fn simulate_object<'py>(
    py: Python<'py>,
    controller: &Bound<'py, PyAny>,
    r#loop: &Bound<'py, PyAny>,
    plant: Option<&Bound<'py, PyAny>>,
    torque_limit: Option<&Bound<'py, PyAny>>,
    record: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = arg_record_every)] record_every: u64,
    #[pyo3(from_py_with = arg_settling_time)] settling_time: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let options = crate::record::record_options(record, record_every, settling_time)?;
    let plant_config = config::plant(plant, "plant")?;
    let (loop_params, samples) = config::loop_params(r#loop, "loop")?;
    config::check_run(samples, &loop_params, &plant_config.params, "loop", "plant")?;
    let series = config::recorded(r#loop, "loop")?;
    series.check(&plant_config.params, "loop", "plant")?;
    let recorded = series.recorded()?;
    crate::record::check_recording(samples, &options, "loop")?;
    let object = PythonController::new(controller, read_torque_limit(torque_limit)?)?;
    let model = gc::Plant::new(plant_config.params, plant_config.initial).map_err(to_py_err)?;
    let mut closed = gc::ClosedLoop::new(model, object.clone(), loop_params).map_err(to_py_err)?;
    // The object's reset, if it has one, before every run (one object, many runs).
    closed.reset();
    let reset_failure = object.take_failure();
    let (recording, end) = if reset_failure.is_some() {
        (
            Recording::run(&mut closed, 0, &options, &recorded, &mut || false),
            0.0,
        )
    } else {
        py.detach(|| {
            // The object's own Python code sees Ctrl-C at its next call.
            let recording =
                Recording::run(&mut closed, samples, &options, &recorded, &mut || false);
            (recording, closed.time())
        })
    };
    let out = into_dict(py, recording)?;
    let (failure, exception) = match reset_failure.or_else(|| object.take_failure()) {
        None => (None, None),
        Some(f) => (
            Some(format!("t = {end:.6} s: {}", f.description)),
            f.exception.map(|e| e.into_value(py)),
        ),
    };
    out.set_item("controller_failure", failure)?;
    out.set_item("controller_exception", exception)?;
    Ok(out)
}

/// The `torque_limit` argument: `None` (unlimited), a number or 3 numbers, each > 0 (N·m).
fn read_torque_limit(value: Option<&Bound<'_, PyAny>>) -> PyResult<TorqueLimit<f64>> {
    let limit = config::torque_limit_at(value, "torque_limit")?;
    limit
        .validate()
        .map_err(|_| field_error("torque_limit", "must be > 0 (N·m)"))?;
    Ok(limit)
}
