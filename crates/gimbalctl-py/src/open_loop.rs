//! `simulate_open_loop`: the plant alone under a sequence of torques (identification replays
//! logs through it).

use crate::args::{arg_sample_time, to_py_err};
use crate::config::{self, field_error};
use crate::record::{INTERRUPT_PERIOD, columns, python_signals};
use gc::Vector3;
use gimbalctl_core as gc;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Open-loop run: the torque rows `torques[k]` (shape `(n, 3)`, N·m) are held over samples of
/// `sample_time` s. Returns `time` (n + 1), `angles`, `rates` (3, n + 1) and `friction` (3, n).
/// The whole loop runs in Rust with the GIL released.
#[pyfunction]
#[pyo3(signature = (torques, sample_time, *, plant=None, disturbance=None))]
pub(crate) fn simulate_open_loop<'py>(
    py: Python<'py>,
    torques: PyReadonlyArray2<'py, f64>,
    #[pyo3(from_py_with = arg_sample_time)] sample_time: f64,
    plant: Option<&Bound<'py, PyAny>>,
    disturbance: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let config = config::plant(plant, "plant")?;
    let signal = config::signal(disturbance, "disturbance")?;
    let torques = torques.as_array();
    if torques.ncols() != 3 {
        return Err(field_error("torques", "must have shape (n, 3)"));
    }
    let rows: Vec<Vector3<f64>> = torques
        .rows()
        .into_iter()
        .map(|r| Vector3::new(r[0], r[1], r[2]))
        .collect();
    let mut model = gc::Plant::new(config.params, config.initial).map_err(to_py_err)?;
    let slow = config
        .params
        .coarse_steps_resolve(signal.highest_frequency());
    let prepared = gc::PreparedSignal::new(signal);
    let mut pending = None;
    let result = py.detach(|| {
        let mut angles = vec![model.state().angles];
        let mut rates = vec![model.state().rates];
        let mut friction = Vec::with_capacity(rows.len());
        for (k, torque) in rows.iter().enumerate() {
            if k % INTERRUPT_PERIOD == INTERRUPT_PERIOD - 1 && python_signals(&mut pending) {
                break;
            }
            let t = sample_time * k as f64;
            // Coarse plant steps only where the disturbance is smooth (see `Stepping`).
            let smooth = slow && !signal.has_edge_in(t, t + sample_time);
            // Anchored at each sample as the closed loop anchors it, so a closed-loop run's
            // torques replayed here give its trajectory bit for bit.
            let anchored = prepared.anchored(t);
            let disturbance = |time| anchored.value_at(time);
            friction.push(model.step_with(torque, t, sample_time, disturbance, smooth)?);
            angles.push(model.state().angles);
            rates.push(model.state().rates);
        }
        Ok::<_, gc::Error>((angles, rates, friction))
    });
    if let Some(error) = pending {
        return Err(error);
    }
    let (angles, rates, friction) = result.map_err(to_py_err)?;
    let out = PyDict::new(py);
    let time: Vec<f64> = (0..angles.len()).map(|k| sample_time * k as f64).collect();
    out.set_item("time", time.into_pyarray(py))?;
    out.set_item("angles", columns(py, &angles))?;
    out.set_item("rates", columns(py, &rates))?;
    out.set_item("friction", columns(py, &friction))?;
    Ok(out)
}
