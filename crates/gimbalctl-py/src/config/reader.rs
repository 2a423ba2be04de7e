//! Reading Python values at a named place of the configuration: tables with their allowed keys,
//! numbers that are not booleans, 3-vectors, and errors that carry the dotted field path.

use gc::Vector3;
use gimbalctl_core as gc;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};

/// A dictionary being read, with the dotted path of where it sits in the configuration.
pub struct Section<'py> {
    dict: Bound<'py, PyDict>,
    path: String,
}

/// `ValueError("<path>: <message>")`.
pub fn field_error(path: &str, message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{path}: {message}"))
}

impl<'py> Section<'py> {
    /// Reads `object` as a dictionary at `path`, rejecting keys outside `allowed`.
    pub fn new(object: &Bound<'py, PyAny>, path: &str, allowed: &[&str]) -> PyResult<Self> {
        let section = Self::any_keys(object, path)?;
        for key in section.dict.keys() {
            let key: String = key
                .extract()
                .map_err(|_| field_error(path, "keys must be strings"))?;
            if !allowed.contains(&key.as_str()) {
                return Err(field_error(
                    &join(path, &key),
                    format!("unknown key; allowed: {}", allowed.join(", ")),
                ));
            }
        }
        Ok(section)
    }

    /// Reads `object` as a dictionary at `path` without checking its keys (a caller that picks
    /// the allowed keys from one of them checks them with [`Section::new`] afterwards).
    pub fn any_keys(object: &Bound<'py, PyAny>, path: &str) -> PyResult<Self> {
        let dict = object
            .cast::<PyDict>()
            .map_err(|_| field_error(path, "must be a table (dict)"))?
            .clone();
        Ok(Self {
            dict,
            path: path.to_owned(),
        })
    }

    fn path_of(&self, key: &str) -> String {
        join(&self.path, key)
    }

    fn get(&self, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.dict.get_item(key)
    }

    /// A sub-table, if present.
    pub fn section(&self, key: &str, allowed: &[&str]) -> PyResult<Option<Section<'py>>> {
        self.get(key)?
            .map(|v| Section::new(&v, &self.path_of(key), allowed))
            .transpose()
    }

    /// A float, or `default`.
    pub fn float(&self, key: &str, default: f64) -> PyResult<f64> {
        match self.get(key)? {
            None => Ok(default),
            Some(v) => {
                let x = number(&v, &self.path_of(key))?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(field_error(&self.path_of(key), "must be finite"))
                }
            }
        }
    }

    /// An unsigned integer, or `default`.
    pub fn uint(&self, key: &str, default: u64) -> PyResult<u64> {
        match self.get(key)? {
            None => Ok(default),
            Some(v) => count(&v, &self.path_of(key)),
        }
    }

    /// A 3-vector given as a number (all axes) or three numbers, or `default`.
    pub fn vector(&self, key: &str, default: Vector3<f64>) -> PyResult<Vector3<f64>> {
        match self.get(key)? {
            None => Ok(default),
            Some(v) => vector_from(&v, &self.path_of(key)),
        }
    }

    /// One of `choices` (by name), or `default`.
    pub fn choice<T: Copy>(&self, key: &str, choices: &[(&str, T)], default: T) -> PyResult<T> {
        match self.get(key)? {
            None => Ok(default),
            Some(v) => {
                let names: Vec<&str> = choices.iter().map(|(n, _)| *n).collect();
                let allowed = format!("must be one of {}", names.join(", "));
                let name: String = v
                    .extract()
                    .map_err(|_| field_error(&self.path_of(key), &allowed))?;
                choices
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, value)| *value)
                    .ok_or_else(|| field_error(&self.path_of(key), &allowed))
            }
        }
    }

    /// The raw value at `key`.
    pub fn raw(&self, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.get(key)
    }

    /// The dotted path of this section.
    pub fn path(&self) -> &str {
        &self.path
    }
}

pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_owned()
    } else {
        format!("{path}.{key}")
    }
}

/// `v` as a number: an int or a float, not a boolean (Python's `True` is an int) and not a
/// string; `None` otherwise.
pub fn as_number(v: &Bound<'_, PyAny>) -> Option<f64> {
    if is_boolean(v) || v.is_instance_of::<PyString>() {
        return None;
    }
    v.extract::<f64>().ok()
}

/// True for a Python bool and for NumPy's (`numpy.bool_`, which is no `bool` subclass but
/// converts to a number): a truth value is never taken as a number.
fn is_boolean(v: &Bound<'_, PyAny>) -> bool {
    v.is_instance_of::<PyBool>()
        || v.get_type()
            .name()
            .is_ok_and(|name| name == "bool" || name == "bool_")
}

/// `v` as a list of numbers (see [`as_number`]); `None` if it is no sequence or an item is no
/// number.
pub fn as_numbers(v: &Bound<'_, PyAny>) -> Option<Vec<f64>> {
    if v.is_instance_of::<PyString>() {
        return None;
    }
    let items: Vec<Bound<'_, PyAny>> = v.extract().ok()?;
    items.iter().map(as_number).collect()
}

/// `v` as rows of numbers (see [`as_numbers`]).
pub(super) fn as_rows(v: &Bound<'_, PyAny>) -> Option<Vec<Vec<f64>>> {
    if v.is_instance_of::<PyString>() {
        return None;
    }
    let items: Vec<Bound<'_, PyAny>> = v.extract().ok()?;
    items.iter().map(as_numbers).collect()
}

/// `v` as a number ([`as_number`]), or `"<path>: must be a number"`.
pub fn number(v: &Bound<'_, PyAny>, path: &str) -> PyResult<f64> {
    as_number(v).ok_or_else(|| field_error(path, "must be a number"))
}

/// `v` as a non-negative integer (not a boolean), or `"<path>: must be a non-negative integer"`.
pub fn count(v: &Bound<'_, PyAny>, path: &str) -> PyResult<u64> {
    if is_boolean(v) {
        return Err(field_error(path, "must be a non-negative integer"));
    }
    v.extract()
        .map_err(|_| field_error(path, "must be a non-negative integer"))
}

/// `v` as exactly three numbers ([`as_number`]), or `"<path>: must be a list of 3 numbers"`.
pub fn triple(v: &Bound<'_, PyAny>, path: &str) -> PyResult<[f64; 3]> {
    // A float64 array of 3 (what a step-by-step loop passes) is read without making a Python
    // object per element.
    use numpy::PyArrayMethods as _;
    if let Ok(array) = v.cast::<numpy::PyArray1<f64>>()
        && let Ok(view) = array.try_readonly()
        && let Ok(&[a, b, c]) = view.as_slice()
    {
        return Ok([a, b, c]);
    }
    as_numbers(v)
        .and_then(|x| <[f64; 3]>::try_from(x).ok())
        .ok_or_else(|| field_error(path, "must be a list of 3 numbers"))
}

/// A 3-vector from a number (repeated) or a sequence of three numbers.
pub fn vector_from(v: &Bound<'_, PyAny>, path: &str) -> PyResult<Vector3<f64>> {
    let values: Vec<f64> = if let Some(x) = as_number(v) {
        vec![x; 3]
    } else {
        as_numbers(v).ok_or_else(|| field_error(path, "must be a number or a list of 3 numbers"))?
    };
    if values.len() != 3 {
        return Err(field_error(path, "must be a number or a list of 3 numbers"));
    }
    if values.iter().any(|x| !x.is_finite()) {
        return Err(field_error(path, "must be finite"));
    }
    Ok(Vector3::new(values[0], values[1], values[2]))
}

/// The scenario-file name of `value` among `choices`.
pub fn name_of<T: PartialEq + Copy>(choices: &[(&'static str, T)], value: T) -> &'static str {
    choices
        .iter()
        .find(|(_, v)| *v == value)
        .map_or("?", |(name, _)| name)
}

/// Maps a core validation error onto the configuration path it came from. A core name that
/// starts with the table's own name (`noise.angle_amplitude` from the noise table at
/// `loop.noise`) is not repeated.
pub fn core_error(path: &str, error: gc::Error) -> PyErr {
    match error {
        gc::Error::InvalidParameter { name, allowed } => {
            let last = path.rsplit('.').next().unwrap_or("");
            let name = name
                .strip_prefix(last)
                .and_then(|rest| rest.strip_prefix('.'))
                .filter(|_| !last.is_empty())
                .unwrap_or(name);
            field_error(&join(path, name), format!("must be {allowed}"))
        }
        other => field_error(path, other),
    }
}
