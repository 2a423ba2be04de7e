//! Reference, disturbance and base-motion signals: sine terms with a window, and a profile of
//! steps, ramps and a chirp.

use gc::Waveform;
use gimbalctl_core as gc;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::reader::{Section, as_rows, core_error, field_error, join};

/// Names of [`gc::Sweep`] in scenario files.
pub const SWEEP: &[(&str, gc::Sweep)] = &[
    ("linear", gc::Sweep::Linear),
    ("logarithmic", gc::Sweep::Logarithmic),
];

const CHIRP_KEYS: &[&str] = &[
    "amplitude",
    "start_frequency",
    "end_frequency",
    "start",
    "duration",
    "sweep",
];

/// Rows of `width` numbers at `key`, at most `most` of them (`None` when absent).
fn rows_of(
    s: &Section<'_>,
    key: &str,
    width: usize,
    most: usize,
    shape: &str,
) -> PyResult<Vec<Vec<f64>>> {
    let Some(raw) = s.raw(key)? else {
        return Ok(Vec::new());
    };
    let path = join(s.path(), key);
    let message = format!("must be a list of {shape}, at most {most}");
    let rows: Vec<Vec<f64>> = as_rows(&raw).ok_or_else(|| field_error(&path, &message))?;
    if rows.len() > most {
        return Err(field_error(&path, &message));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != width {
            return Err(field_error(
                &format!("{path}[{i}]"),
                format!("must be {shape}"),
            ));
        }
        if !row.iter().all(|x| x.is_finite()) {
            return Err(field_error(
                &format!("{path}[{i}]"),
                "must be finite numbers",
            ));
        }
    }
    Ok(rows)
}

/// The `steps`, `ramps` and `chirp` of an axis table.
fn profile(s: &Section<'_>) -> PyResult<gc::Profile<f64>> {
    let mut p = gc::Profile::empty();
    let steps = rows_of(s, "steps", 2, gc::signal::MAX_STEPS, "[time_s, height]")?;
    for (slot, row) in p.steps.iter_mut().zip(&steps) {
        *slot = gc::Step {
            time: row[0],
            height: row[1],
        };
    }
    let ramps = rows_of(
        s,
        "ramps",
        3,
        gc::signal::MAX_RAMPS,
        "[start_s, end_s, slope]",
    )?;
    for (i, (slot, row)) in p.ramps.iter_mut().zip(&ramps).enumerate() {
        if row[1] < row[0] {
            return Err(field_error(
                &format!("{}[{i}]", join(s.path(), "ramps")),
                "must have end_s >= start_s",
            ));
        }
        *slot = gc::Ramp {
            start: row[0],
            end: row[1],
            slope: row[2],
        };
    }
    if let Some(c) = s.section("chirp", CHIRP_KEYS)? {
        for key in ["start_frequency", "end_frequency", "duration"] {
            if c.raw(key)?.is_none() {
                return Err(field_error(
                    &join(c.path(), key),
                    "is required for a chirp (start_frequency and end_frequency in Hz, \
                     duration in s)",
                ));
            }
        }
        let d = gc::Chirp::none();
        p.chirp = gc::Chirp {
            amplitude: c.float("amplitude", 1.0)?,
            start_frequency: c.float("start_frequency", d.start_frequency)?,
            end_frequency: c.float("end_frequency", d.end_frequency)?,
            start: c.float("start", d.start)?,
            duration: c.float("duration", d.duration)?,
            sweep: c.choice("sweep", SWEEP, d.sweep)?,
        };
    }
    p.validate("chirp").map_err(|e| core_error(s.path(), e))?;
    Ok(p)
}

const AXIS_KEYS: &[&str] = &["offset", "terms", "window", "steps", "ramps", "chirp"];
const WINDOW_KEYS: &[&str] = &["start", "end", "offset", "terms"];

fn waveform(s: &Section<'_>) -> PyResult<Waveform<f64>> {
    let mut w = Waveform::constant(s.float("offset", 0.0)?);
    if let Some(terms) = s.raw("terms")? {
        let path = join(s.path(), "terms");
        let message =
            "must be a list of [amplitude, frequency_hz] or [amplitude, frequency_hz, phase_rad]";
        let rows: Vec<Vec<f64>> = as_rows(&terms).ok_or_else(|| field_error(&path, message))?;
        if rows.len() > gc::signal::MAX_TERMS {
            return Err(field_error(
                &path,
                format!("at most {} terms", gc::signal::MAX_TERMS),
            ));
        }
        for (i, row) in rows.iter().enumerate() {
            let term = match row.as_slice() {
                [a, f] => gc::SineTerm::new(*a, *f),
                [a, f, phase] => gc::SineTerm {
                    amplitude: *a,
                    frequency: *f,
                    phase: *phase,
                },
                _ => return Err(field_error(&path, message)),
            };
            w = w.with_term(i, term);
        }
    }
    Ok(w)
}

fn axis_signal(object: &Bound<'_, PyAny>, path: &str) -> PyResult<gc::AxisSignal<f64>> {
    let s = Section::new(object, path, AXIS_KEYS)?;
    let outside = waveform(&s)?;
    let axis = match s.section("window", WINDOW_KEYS)? {
        None => gc::AxisSignal::always(outside),
        Some(w) => {
            let start = w.float("start", 0.0)?;
            let end = w.float("end", 0.0)?;
            if end < start {
                return Err(field_error(&join(w.path(), "end"), "must be >= start"));
            }
            gc::AxisSignal::windowed(outside, waveform(&w)?, start, end)
        }
    };
    Ok(axis.with_profile(profile(&s)?))
}

/// A signal: one axis table used for all three axes, or a list of three.
pub fn signal(object: Option<&Bound<'_, PyAny>>, path: &str) -> PyResult<gc::Signal3<f64>> {
    let Some(object) = object else {
        return Ok(gc::Signal3::zero());
    };
    if object.cast::<PyDict>().is_ok() {
        return Ok(gc::Signal3::uniform(axis_signal(object, path)?));
    }
    let items: Vec<Bound<'_, PyAny>> = object
        .extract()
        .map_err(|_| field_error(path, "must be a table or a list of 3 tables"))?;
    if items.len() != 3 {
        return Err(field_error(path, "must be a table or a list of 3 tables"));
    }
    let mut axes = [gc::AxisSignal::always(Waveform::zero()); 3];
    for (i, item) in items.iter().enumerate() {
        axes[i] = axis_signal(item, &format!("{path}[{i}]"))?;
    }
    Ok(gc::Signal3 { axes })
}
