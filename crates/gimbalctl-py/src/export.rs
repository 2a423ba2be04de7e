//! Core parameter structs → Python dictionaries in the scenario-file layout, so Python sees the
//! core's defaults (the paper's values) without a second copy of them.

use gc::Vector3;
use gimbalctl_core as gc;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::config::{self, NEURONS, name_of};

fn vec3(v: &Vector3<f64>) -> Vec<f64> {
    v.as_slice().to_vec()
}

/// A matrix as a list of its rows.
fn rows<const R: usize, const C: usize>(m: &gc::nalgebra::SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    m.row_iter()
        .map(|row| row.iter().copied().collect())
        .collect()
}

fn platform<'py>(py: Python<'py>, p: &gc::PlatformParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("roll_inertia", vec3(&p.roll_inertia))?;
    d.set_item("pitch_inertia", vec3(&p.pitch_inertia))?;
    d.set_item("yaw_inertia", vec3(&p.yaw_inertia))?;
    d.set_item("g32", name_of(config::G32, p.g32))?;
    d.set_item("h11", name_of(config::H11, p.h11))?;
    d.set_item("h33", name_of(config::H33, p.h33))?;
    d.set_item(
        "disturbance_input",
        name_of(config::DISTURBANCE_INPUT, p.disturbance_input),
    )?;
    d.set_item("gimbal_lock_margin", p.gimbal_lock_margin)?;
    Ok(d)
}

fn plant<'py>(py: Python<'py>, p: &gc::PlantParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let f = &p.friction;
    let friction = PyDict::new(py);
    friction.set_item("max_static", vec3(&f.max_static))?;
    friction.set_item("coulomb", vec3(&f.coulomb))?;
    friction.set_item("viscous", vec3(&f.viscous))?;
    friction.set_item("stick_band", f.stick_band)?;
    friction.set_item("stribeck", vec3(&f.stribeck))?;
    friction.set_item("form", name_of(config::STRIBECK_FORM, f.form))?;
    friction.set_item("model", name_of(config::FRICTION_MODEL, f.model))?;
    friction.set_item("smoothing", f.smoothing)?;
    let d = PyDict::new(py);
    d.set_item("model", name_of(config::PLANT_MODEL, p.model))?;
    d.set_item("platform", platform(py, &p.platform)?)?;
    d.set_item("friction", friction)?;
    d.set_item("integrator", name_of(config::INTEGRATOR, p.integrator))?;
    d.set_item("substeps", p.substeps)?;
    d.set_item("stepping", name_of(config::STEPPING, p.stepping))?;
    d.set_item("max_step", p.max_step)?;
    d.set_item("actuator", actuator(py, &p.actuator)?)?;
    d.set_item("initial_angles", vec![0.0; 3])?;
    d.set_item("initial_rates", vec![0.0; 3])?;
    Ok(d)
}

fn actuator<'py>(py: Python<'py>, a: &gc::ActuatorParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let ripple = PyDict::new(py);
    ripple.set_item("amplitude", vec3(&a.ripple.amplitude))?;
    ripple.set_item("periods", vec3(&a.ripple.periods))?;
    ripple.set_item("phase", vec3(&a.ripple.phase))?;
    let d = PyDict::new(py);
    d.set_item("time_constant", vec3(&a.time_constant))?;
    d.set_item("slew_rate", vec3(&a.slew_rate))?;
    d.set_item("ripple", ripple)?;
    Ok(d)
}

fn sensors<'py>(py: Python<'py>, s: &gc::SensorParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let channel = |c: &gc::ChannelParams<f64>| -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("delay", c.delay)?;
        d.set_item("quantization", vec3(&c.quantization))?;
        d.set_item("bias", vec3(&c.bias))?;
        d.set_item("bias_walk", vec3(&c.bias_walk))?;
        d.set_item("noise_density", vec3(&c.noise_density))?;
        d.set_item("bandwidth", c.bandwidth)?;
        d.set_item(
            "filter_order",
            name_of(config::FILTER_ORDER, c.filter_order),
        )?;
        d.set_item("damping", c.damping)?;
        Ok(d)
    };
    let d = PyDict::new(py);
    d.set_item("angle", channel(&s.angle)?)?;
    d.set_item("rate", channel(&s.rate)?)?;
    d.set_item("seed", s.seed)?;
    Ok(d)
}

fn limit(l: &gc::TorqueLimit<f64>) -> Option<Vec<f64>> {
    l.0.as_ref().map(vec3)
}

fn pid<'py>(py: Python<'py>, p: &gc::PidParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", "pid")?;
    d.set_item("kp", vec3(&p.kp))?;
    d.set_item("ki", vec3(&p.ki))?;
    d.set_item("kd", vec3(&p.kd))?;
    d.set_item("derivative_filter", p.derivative_filter)?;
    d.set_item(
        "derivative_on",
        name_of(config::DERIVATIVE_ON, p.derivative_on),
    )?;
    d.set_item("torque_limit", limit(&p.torque_limit))?;
    Ok(d)
}

fn sliding<'py>(
    py: Python<'py>,
    kind: &str,
    p: &gc::SlidingModeParams<f64, NEURONS>,
) -> PyResult<Bound<'py, PyDict>> {
    let (s, r) = (&p.surface, &p.reaching);
    let d = PyDict::new(py);
    d.set_item("kind", kind)?;
    d.set_item("alpha", vec3(&s.linear))?;
    d.set_item("beta", vec3(&s.terminal))?;
    d.set_item("q", s.q)?;
    d.set_item("p", s.p)?;
    d.set_item("singularity_band", s.singularity_band)?;
    d.set_item("psi", vec3(&r.proportional))?;
    d.set_item("phi", vec3(&r.power))?;
    d.set_item("n", r.n)?;
    d.set_item("m", r.m)?;
    d.set_item("switching", vec3(&r.switching))?;
    d.set_item("boundary_layer", r.boundary_layer)?;
    let network = match &p.network {
        None => None,
        Some(n) => {
            let t = PyDict::new(py);
            t.set_item("centres", rows(&n.centres))?;
            t.set_item("widths", n.widths.as_slice().to_vec())?;
            t.set_item("gain", vec3(&n.gain))?;
            t.set_item("leakage", n.leakage)?;
            t.set_item("weight_bound", n.weight_bound)?;
            t.set_item("initial_weights", rows(&n.initial_weights))?;
            Some(t)
        }
    };
    d.set_item("network", network)?;
    if let Some(o) = &p.observer {
        observer(&d, o)?;
    }
    if let Some(st) = &r.super_twisting {
        d.set_item("root_gain", vec3(&st.root))?;
        d.set_item("integral_gain", vec3(&st.integral))?;
    }
    d.set_item("nominal", platform(py, &p.nominal)?)?;
    d.set_item("differentiator", differentiator(py, &p.differentiator)?)?;
    d.set_item(
        "error_reference",
        name_of(config::ERROR_REFERENCE, p.error_reference),
    )?;
    d.set_item("torque_limit", limit(&p.torque_limit))?;
    Ok(d)
}

fn differentiator<'py>(
    py: Python<'py>,
    p: &gc::TwoStageParams<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let td = PyDict::new(py);
    td.set_item("speed_first", p.first.speed)?;
    td.set_item("speed_second", p.second.speed)?;
    td.set_item("filter_factor_first", p.first.filter_factor)?;
    td.set_item("filter_factor_second", p.second.filter_factor)?;
    Ok(td)
}

/// The observer's keys of a controller table (`observer_band` only in the `fal` form).
fn observer(d: &Bound<'_, PyDict>, p: &gc::EsoParams<f64>) -> PyResult<()> {
    d.set_item("observer_bandwidth", vec3(&p.bandwidth))?;
    match p.form {
        gc::EsoForm::Linear => d.set_item("observer_form", "linear"),
        gc::EsoForm::Fal { band, .. } => {
            d.set_item("observer_form", "fal")?;
            d.set_item("observer_band", band)
        }
    }
}

fn ladrc<'py>(py: Python<'py>, p: &gc::LadrcParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", "ladrc")?;
    d.set_item("bandwidth", vec3(&p.bandwidth))?;
    observer(&d, &p.observer)?;
    d.set_item("nominal", platform(py, &p.nominal)?)?;
    d.set_item("differentiator", differentiator(py, &p.differentiator)?)?;
    d.set_item("torque_limit", limit(&p.torque_limit))?;
    Ok(d)
}

/// Every default table: `plant`, `loop` and `controllers` (one per kind).
pub fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let controllers = PyDict::new(py);
    controllers.set_item("pid", pid(py, &gc::PidParams::default())?)?;
    for (kind, table) in config::sliding_presets() {
        controllers.set_item(kind, sliding(py, kind, &table)?)?;
    }
    controllers.set_item("ladrc", ladrc(py, &gc::LadrcParams::default())?)?;
    let noise = gc::NoiseParams::<f64>::default();
    let noise_table = PyDict::new(py);
    noise_table.set_item("angle_amplitude", noise.angle_amplitude)?;
    noise_table.set_item("rate_amplitude", noise.rate_amplitude)?;
    noise_table.set_item("kind", name_of(config::NOISE_KIND, noise.kind))?;
    noise_table.set_item("seed", noise.seed)?;
    let loop_table = PyDict::new(py);
    loop_table.set_item("sample_time", config::DEFAULT_SAMPLE_TIME)?;
    loop_table.set_item("duration", config::DEFAULT_DURATION)?;
    loop_table.set_item(
        "reference_derivatives",
        name_of(
            config::REFERENCE_DERIVATIVES,
            gc::ReferenceDerivatives::default(),
        ),
    )?;
    loop_table.set_item("noise", noise_table)?;
    loop_table.set_item("sensors", sensors(py, &gc::SensorParams::default())?)?;
    let out = PyDict::new(py);
    out.set_item("plant", plant(py, &gc::PlantParams::default())?)?;
    out.set_item("loop", loop_table)?;
    out.set_item("controllers", controllers)?;
    Ok(out)
}
