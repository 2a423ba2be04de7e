//! The step-by-step classes: one controller or one plant driven sample by sample from Python
//! (hardware in the loop).

use crate::args::*;
use crate::config;
use crate::record::vector3;
use gc::Controller as _;
use gimbalctl_core as gc;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One controller for step-by-step use (hardware in the loop): built from a controller table.
#[pyclass(name = "Controller")]
pub(crate) struct PyController {
    inner: gc::AnyController<f64, { config::NEURONS }>,
}

#[pymethods]
impl PyController {
    #[new]
    fn new(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            inner: config::controller(config, "controller")?,
        })
    }

    /// One sample: returns the torque and its named terms (a [`PyControlOutput`]).
    #[allow(clippy::too_many_arguments)] // the Python signature: positional plus keyword-only
    #[pyo3(signature = (angles, rates, reference, dt, *, reference_rate=None, reference_acceleration=None))]
    fn update(
        &mut self,
        #[pyo3(from_py_with = arg_angles)] angles: [f64; 3],
        #[pyo3(from_py_with = arg_rates)] rates: [f64; 3],
        #[pyo3(from_py_with = arg_reference)] reference: [f64; 3],
        #[pyo3(from_py_with = arg_dt)] dt: f64,
        #[pyo3(from_py_with = arg_reference_rate)] reference_rate: Option<[f64; 3]>,
        #[pyo3(from_py_with = arg_reference_acceleration)] reference_acceleration: Option<[f64; 3]>,
    ) -> PyResult<PyControlOutput> {
        let measurement = gc::Measurement {
            angles: vector3(angles),
            rates: vector3(rates),
        };
        let reference = gc::Reference {
            angles: vector3(reference),
            rates: reference_rate.map(vector3),
            accelerations: reference_acceleration.map(vector3),
        };
        let inner = self
            .inner
            .update(&measurement, &reference, dt)
            .map_err(to_py_err)?;
        Ok(PyControlOutput { inner })
    }

    /// Back to the state right after construction.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The network weights Ŵ (eq. 34) now, shape `(3, neurons)`: row `i` holds axis `i`'s
    /// weights; `None` for a controller without a network.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.inner.network().map(|network| {
            let w = network.weights();
            numpy::ndarray::Array2::from_shape_fn((3, w.nrows()), |(i, j)| w[(j, i)])
                .into_pyarray(py)
        })
    }
}

/// What one `Controller.update` returns: the torque and its named terms, each an array of 3
/// made when it is read (`out.torque` or `out["torque"]`), and `saturated`, three booleans.
/// Reading only the torque costs one array, not ten.
#[pyclass(name = "ControlOutput", frozen)]
pub(crate) struct PyControlOutput {
    inner: gc::ControlOutput<f64>,
}

impl PyControlOutput {
    /// The core's output it holds.
    pub(crate) fn output(&self) -> gc::ControlOutput<f64> {
        self.inner
    }

    /// Term `index` of [`super::record::output_terms`] as an array.
    fn term<'py>(&self, py: Python<'py>, index: usize) -> Bound<'py, PyArray1<f64>> {
        let (_, value) = super::record::output_terms(&self.inner)[index];
        value.as_slice().to_vec().into_pyarray(py)
    }

    fn get<'py>(&self, py: Python<'py>, name: &str) -> Option<Bound<'py, PyAny>> {
        if name == "saturated" {
            return pyo3::types::PyTuple::new(py, self.inner.saturated)
                .ok()
                .map(Bound::into_any);
        }
        Self::keys()
            .iter()
            .position(|n| *n == name)
            .map(|index| self.term(py, index).into_any())
    }
}

#[pymethods]
impl PyControlOutput {
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, name)
            .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(name.to_owned()))
    }

    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 0)
    }

    #[getter]
    fn surface<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 1)
    }

    #[getter]
    fn equivalent<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 2)
    }

    #[getter]
    fn reaching<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 3)
    }

    #[getter]
    fn compensation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 4)
    }

    #[getter]
    fn proportional<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 5)
    }

    #[getter]
    fn integral<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 6)
    }

    #[getter]
    fn derivative<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 7)
    }

    #[getter]
    fn reference_rate_used<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 8)
    }

    #[getter]
    fn reference_acceleration_used<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.term(py, 9)
    }

    #[getter]
    fn saturated(&self) -> (bool, bool, bool) {
        let [roll, pitch, yaw] = self.inner.saturated;
        (roll, pitch, yaw)
    }

    fn __contains__(&self, name: &str) -> bool {
        Self::keys().contains(&name)
    }

    /// The names, as a dict iterates its keys.
    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pyo3::types::PyList::new(py, Self::keys())?
            .try_iter()
            .map(Bound::into_any)
    }

    fn __len__(&self) -> usize {
        Self::keys().len()
    }

    /// `(name, value)` pairs, as a dict's items.
    fn items<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.to_dict(py)?.call_method0("items")
    }

    /// The names of the terms, then `saturated`.
    #[staticmethod]
    fn keys() -> Vec<&'static str> {
        super::record::output_terms(&gc::ControlOutput::zero())
            .iter()
            .map(|(n, _)| *n)
            .chain(["saturated"])
            .collect()
    }

    /// Every term as a dict of arrays, and `saturated`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for name in Self::keys() {
            dict.set_item(name, self.get(py, name))?;
        }
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        let t = self.inner.torque;
        format!(
            "ControlOutput(torque=[{}, {}, {}], saturated={:?})",
            t.x, t.y, t.z, self.inner.saturated
        )
    }
}

/// One plant for step-by-step use: built from a plant table.
#[pyclass(name = "Plant")]
pub(crate) struct PyPlant {
    inner: gc::Plant<f64>,
}

#[pymethods]
impl PyPlant {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let c = config::plant(config, "plant")?;
        Ok(Self {
            inner: gc::Plant::new(c.params, c.initial).map_err(to_py_err)?,
        })
    }

    /// Advances one sample of `dt` s from time `t` with `torque` held and a constant
    /// `disturbance`; returns the friction at the start of the sample.
    #[pyo3(signature = (torque, dt, *, t=0.0, disturbance=[0.0; 3]))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg_torque)] torque: [f64; 3],
        #[pyo3(from_py_with = arg_dt)] dt: f64,
        #[pyo3(from_py_with = arg_t)] t: f64,
        #[pyo3(from_py_with = arg_disturbance)] disturbance: [f64; 3],
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let d = vector3(disturbance);
        let friction = self
            .inner
            .step(&vector3(torque), t, dt, |_| d)
            .map_err(to_py_err)?;
        Ok(friction.as_slice().to_vec().into_pyarray(py))
    }

    /// The state's time derivative now under `torque` held, a constant `disturbance`, and the
    /// base turning at `base_rate` with `base_acceleration` (rad/s, rad/s², base axes; only a
    /// `rigid_body` plant feels them): `(angle rates, accelerations, friction)`.
    #[pyo3(signature = (torque, *, disturbance=[0.0; 3], base_rate=[0.0; 3], base_acceleration=[0.0; 3]))]
    #[allow(clippy::type_complexity)]
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg_torque)] torque: [f64; 3],
        #[pyo3(from_py_with = arg_disturbance)] disturbance: [f64; 3],
        #[pyo3(from_py_with = arg_base_rate)] base_rate: [f64; 3],
        #[pyo3(from_py_with = arg_base_acceleration)] base_acceleration: [f64; 3],
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    )> {
        let inputs = gc::PlantInputs {
            disturbance: vector3(disturbance),
            base: gc::BaseMotion {
                rate: vector3(base_rate),
                acceleration: vector3(base_acceleration),
            },
        };
        let d = self
            .inner
            .params()
            .derivative_driven(self.inner.state(), &vector3(torque), &inputs)
            .map_err(to_py_err)?;
        let array = |v: gc::Vector3<f64>| v.as_slice().to_vec().into_pyarray(py);
        Ok((array(d.angles), array(d.rates), array(d.friction)))
    }

    /// Current angles, rad.
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner
            .state()
            .angles
            .as_slice()
            .to_vec()
            .into_pyarray(py)
    }

    /// Current rates, rad/s.
    #[getter]
    fn rates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner
            .state()
            .rates
            .as_slice()
            .to_vec()
            .into_pyarray(py)
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
