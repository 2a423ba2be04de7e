//! Building blocks of the laws, stepped one sample at a time from Python, for a user's own
//! controller: the tracking differentiator (eqs. 26-27), the extended state observer and the RBF
//! friction estimator (eqs. 30-33).

use crate::args::*;
use crate::config;
use crate::record::vector3;
use gimbalctl_core as gc;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

/// The two stages of Han's differentiator from their four parameters, each stage checked with
/// errors that name the argument (`speed_first`, ...).
pub(crate) fn two_stage(
    speed_first: f64,
    speed_second: f64,
    filter_factor_first: f64,
    filter_factor_second: f64,
) -> PyResult<gc::TwoStageParams<f64>> {
    let stage = |speed, filter_factor, suffix| {
        let params = gc::TdParams {
            speed,
            filter_factor,
        };
        params
            .validate()
            .map_err(|e| config::stage_error("", suffix, e))?;
        Ok::<_, PyErr>(params)
    };
    Ok(gc::TwoStageParams {
        first: stage(speed_first, filter_factor_first, "first")?,
        second: stage(speed_second, filter_factor_second, "second")?,
    })
}

/// Three arrays of 3 values each.
type Triple<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn array<'py>(py: Python<'py>, v: &gc::Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    v.as_slice().to_vec().into_pyarray(py)
}

/// The two-stage tracking differentiator of section 5.1 on three axes, one sample at a time.
#[pyclass(name = "TrackingDifferentiator")]
pub(crate) struct PyTrackingDifferentiator {
    inner: gc::TwoStageDifferentiator<f64>,
}

#[pymethods]
impl PyTrackingDifferentiator {
    #[new]
    #[pyo3(signature = (*, speed_first=40.0, speed_second=100.0, filter_factor_first=1.0, filter_factor_second=1.0))]
    fn new(
        #[pyo3(from_py_with = arg_speed_first)] speed_first: f64,
        #[pyo3(from_py_with = arg_speed_second)] speed_second: f64,
        #[pyo3(from_py_with = arg_filter_factor_first)] filter_factor_first: f64,
        #[pyo3(from_py_with = arg_filter_factor_second)] filter_factor_second: f64,
    ) -> PyResult<Self> {
        let params = two_stage(
            speed_first,
            speed_second,
            filter_factor_first,
            filter_factor_second,
        )?;
        let inner = gc::TwoStageDifferentiator::new(params).map_err(to_py_err)?;
        Ok(Self { inner })
    }

    /// One sample of the signal `reference` (3 values) at step `dt`: returns the tracked
    /// value, its rate and its acceleration (arrays of 3). On an error nothing changes.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg_reference)] reference: [f64; 3],
        #[pyo3(from_py_with = arg_dt)] dt: f64,
    ) -> PyResult<Triple<'py>> {
        let d = self
            .inner
            .update(&vector3(reference), dt)
            .map_err(to_py_err)?;
        Ok((
            array(py, &d.value),
            array(py, &d.rate),
            array(py, &d.acceleration),
        ))
    }

    /// Back to the state right after construction.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// The linear extended state observer of `crates/gimbalctl-core/src/eso.rs` on three axes:
/// `correct` with the sample's angles, then `predict` with the known acceleration.
#[pyclass(name = "ExtendedStateObserver")]
pub(crate) struct PyExtendedStateObserver {
    inner: gc::ExtendedStateObserver<f64>,
}

#[pymethods]
impl PyExtendedStateObserver {
    #[new]
    #[pyo3(signature = (bandwidth=None, *, form=None, band=None))]
    fn new(
        bandwidth: Option<&Bound<'_, PyAny>>,
        form: Option<&Bound<'_, PyAny>>,
        band: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let form: String = match form {
            None => "linear".to_owned(),
            Some(f) => f
                .extract()
                .map_err(|_| config::field_error("form", "must be one of linear, fal"))?,
        };
        let mut params = gc::EsoParams::<f64>::default();
        if let Some(value) = bandwidth {
            params.bandwidth = config::vector_from(value, "bandwidth")?;
        }
        let band = band.map(|b| config::number(b, "band")).transpose()?;
        params.form = match (form.as_str(), band) {
            ("linear", None) => gc::EsoForm::Linear,
            ("linear", Some(_)) => {
                return Err(config::field_error("band", "only with form=\"fal\""));
            }
            ("fal", band) => gc::EsoForm::fal(band.unwrap_or(gc::EsoForm::<f64>::DEFAULT_BAND)),
            _ => return Err(config::field_error("form", "must be one of linear, fal")),
        };
        // The core names the table's keys; the constructor's arguments drop their prefix.
        let inner = gc::ExtendedStateObserver::new(params).map_err(|e| match e {
            gc::Error::InvalidParameter { name, allowed } => config::field_error(
                name.strip_prefix("observer_").unwrap_or(name),
                format!("must be {allowed}"),
            ),
            other => to_py_err(other),
        })?;
        Ok(Self { inner })
    }

    /// Starts from measured angles and rates (the disturbance zero). Without it the first
    /// correction starts from its angles at rest.
    fn start(
        &mut self,
        #[pyo3(from_py_with = arg_angles)] angles: [f64; 3],
        #[pyo3(from_py_with = arg_rates)] rates: [f64; 3],
    ) -> PyResult<()> {
        self.inner
            .start(&vector3(angles), &vector3(rates))
            .map_err(to_py_err)
    }

    /// The correction with the sample's measured `angles` at step `dt`: returns the estimated
    /// angles, rates and total disturbance (rad/s²), arrays of 3. On an error nothing changes.
    fn correct<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg_angles)] angles: [f64; 3],
        #[pyo3(from_py_with = arg_dt)] dt: f64,
    ) -> PyResult<Triple<'py>> {
        let z = self
            .inner
            .correct(&vector3(angles), dt)
            .map_err(to_py_err)?;
        Ok((
            array(py, &z.angle),
            array(py, &z.rate),
            array(py, &z.disturbance),
        ))
    }

    /// The prediction over the sample under the known acceleration (rad/s², 3 values: the
    /// model's acceleration for the torque applied). On an error nothing changes.
    fn predict(
        &mut self,
        #[pyo3(from_py_with = arg_known_acceleration)] known_acceleration: [f64; 3],
        #[pyo3(from_py_with = arg_dt)] dt: f64,
    ) -> PyResult<()> {
        self.inner
            .predict(&vector3(known_acceleration), dt)
            .map_err(to_py_err)
    }

    /// Back to the state right after construction.
    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// `frozen` of [`PyRbfEstimator::adapt`]: any sequence of three booleans (NumPy's too).
fn flags(value: &Bound<'_, PyAny>) -> PyResult<[bool; 3]> {
    let message = "must be 3 booleans (the axes whose weights stay)";
    let read: Option<Vec<bool>> = value.try_iter().ok().and_then(|items| {
        items
            .map(|item| item.ok().and_then(|i| i.extract::<bool>().ok()))
            .collect()
    });
    read.and_then(|v| <[bool; 3]>::try_from(v).ok())
        .ok_or_else(|| config::field_error("frozen", message))
}

/// `values` as a vector, refused unless finite and within the core's input magnitude.
fn bounded(values: [f64; 3], name: &'static str) -> PyResult<gc::Vector3<f64>> {
    let v = vector3(values);
    gc::math::ensure_bounded(&v, name).map_err(to_py_err)?;
    Ok(v)
}

/// The RBF friction estimator of NNFTSMC (eqs. 30-33) on three axes: `estimate` the torque
/// `Ŵᵀ h(x)` at the rates `x`, then `adapt` the weights by one step of eq. (33).
#[pyclass(name = "RbfEstimator")]
pub(crate) struct PyRbfEstimator {
    inner: gc::RbfNetwork<f64, { config::NEURONS }>,
}

#[pymethods]
impl PyRbfEstimator {
    /// From a `network` table of a scenario file (`centres`, `widths`, `gain`, `leakage`,
    /// `weight_bound`, `initial_weights`; missing keys take the paper's values), or the paper's
    /// network without one.
    #[new]
    #[pyo3(signature = (network=None))]
    fn new(network: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let params = match network {
            None => gc::RbfParams::default(),
            Some(table) => config::network_table(table, "network")?,
        };
        let inner = gc::RbfNetwork::new(params).map_err(|e| config::core_error("network", e))?;
        Ok(Self { inner })
    }

    /// The estimated friction torque `Ŵᵀ h(rates)` (eqs. 31-32), N·m, an array of 3.
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = arg_rates)] rates: [f64; 3],
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let rates = bounded(rates, "rates")?;
        let basis = self.inner.basis(&rates);
        Ok(array(py, &self.inner.estimate(&basis)))
    }

    /// One forward-Euler step of the adaptive law (33) at `rates` over `dt`, driven by
    /// `surface_b` = `Bᵀ s` (3 values); axes whose `frozen` entry is true keep their weights.
    /// On an error nothing changes.
    #[pyo3(signature = (rates, surface_b, dt, frozen=None))]
    fn adapt(
        &mut self,
        #[pyo3(from_py_with = arg_rates)] rates: [f64; 3],
        #[pyo3(from_py_with = arg_surface_b)] surface_b: [f64; 3],
        #[pyo3(from_py_with = arg_dt)] dt: f64,
        frozen: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let frozen = frozen.map(flags).transpose()?.unwrap_or([false; 3]);
        gc::math::ensure_control_step(dt, "dt").map_err(to_py_err)?;
        let basis = self.inner.basis(&bounded(rates, "rates")?);
        self.inner
            .adapt(&basis, &bounded(surface_b, "surface_b")?, dt, frozen)
            .map_err(to_py_err)
    }

    /// The weights `Ŵ`, 7 rows (neurons) of 3 (axes).
    #[getter]
    fn weights(&self) -> Vec<Vec<f64>> {
        self.inner
            .weights()
            .row_iter()
            .map(|row| row.iter().copied().collect())
            .collect()
    }

    /// Back to the initial weights.
    fn reset(&mut self) {
        self.inner.reset();
    }
}
