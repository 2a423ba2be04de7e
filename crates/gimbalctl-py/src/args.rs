//! Readers of pyfunction arguments and the error conversions the bindings share.

use crate::config::{self, field_error};
use gimbalctl_core as gc;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// Readers of arguments that name the argument in their errors and refuse booleans (PyO3
/// alone takes `True` for 1 wherever a number or a count is expected).
macro_rules! readers {
    ($($name:ident: $t:ty = $read:path, $label:literal;)*) => {
        $(pub(crate) fn $name(v: &Bound<'_, PyAny>) -> PyResult<$t> {
            $read(v, $label)
        })*
    };
}

pub(crate) fn optional_triple(v: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<[f64; 3]>> {
    if v.is_none() {
        Ok(None)
    } else {
        config::triple(v, name).map(Some)
    }
}

readers! {
    arg_angles: [f64; 3] = config::triple, "angles";
    arg_rates: [f64; 3] = config::triple, "rates";
    arg_torque: [f64; 3] = config::triple, "torque";
    arg_disturbance: [f64; 3] = config::triple, "disturbance";
    arg_base_rate: [f64; 3] = config::triple, "base_rate";
    arg_base_acceleration: [f64; 3] = config::triple, "base_acceleration";
    arg_known_acceleration: [f64; 3] = config::triple, "known_acceleration";
    arg_surface_b: [f64; 3] = config::triple, "surface_b";
    arg_reference: [f64; 3] = config::triple, "reference";
    arg_reference_rate: Option<[f64; 3]> = optional_triple, "reference_rate";
    arg_reference_acceleration: Option<[f64; 3]> = optional_triple, "reference_acceleration";
    arg_dt: f64 = config::number, "dt";
    arg_t: f64 = config::number, "t";
    arg_sample_time: f64 = config::number, "sample_time";
    arg_settling_time: f64 = config::number, "settling_time";
    arg_error_bound: f64 = config::number, "error_bound";
    arg_speed_first: f64 = config::number, "speed_first";
    arg_speed_second: f64 = config::number, "speed_second";
    arg_filter_factor_first: f64 = config::number, "filter_factor_first";
    arg_filter_factor_second: f64 = config::number, "filter_factor_second";
    arg_x1: f64 = config::number, "x1";
    arg_x2: f64 = config::number, "x2";
    arg_r: f64 = config::number, "r";
    arg_h0: f64 = config::number, "h0";
    arg_runs: u64 = config::count, "runs";
    arg_first_run: u64 = config::count, "first_run";
    arg_seed: u64 = config::count, "seed";
    arg_threads: u64 = config::count, "threads";
    arg_record_every: u64 = config::count, "record_every";
}

/// Checks the metric settings of `batch` and `batch_gains`.
pub(crate) fn check_metric_settings(settling_time: f64, error_bound: f64) -> PyResult<()> {
    if !(settling_time.is_finite() && settling_time >= 0.0) {
        return Err(field_error(
            "settling_time",
            "must be a finite number >= 0 (s)",
        ));
    }
    if error_bound.is_nan() || error_bound <= 0.0 {
        return Err(field_error("error_bound", "must be a number > 0 (rad)"));
    }
    Ok(())
}

pub(crate) fn to_py_err(error: gc::Error) -> PyErr {
    PyValueError::new_err(error.to_string())
}
