//! The motor driver (`[plant.actuator]`) and the sensors (`[loop.sensors]`) of a scenario, both
//! off by default.

use gc::Vector3;
use gimbalctl_core as gc;
use pyo3::prelude::*;

use super::reader::{Section, core_error, field_error, join};

/// Names of [`gc::FilterOrder`] in scenario files.
pub const FILTER_ORDER: &[(&str, gc::FilterOrder)] = &[
    ("first", gc::FilterOrder::First),
    ("second", gc::FilterOrder::Second),
];

/// Keys of an actuator table.
pub const ACTUATOR_KEYS: &[&str] = &["time_constant", "slew_rate", "ripple"];
const RIPPLE_KEYS: &[&str] = &["amplitude", "periods", "phase"];

/// `[plant.actuator]` (`None`: no actuator, the command is the motor torque).
pub fn actuator(section: Option<Section<'_>>) -> PyResult<gc::ActuatorParams<f64>> {
    let d = gc::ActuatorParams::<f64>::default();
    let Some(s) = section else { return Ok(d) };
    let ripple = match s.section("ripple", RIPPLE_KEYS)? {
        None => d.ripple,
        Some(r) => gc::Ripple {
            amplitude: r.vector("amplitude", d.ripple.amplitude)?,
            periods: r.vector("periods", d.ripple.periods)?,
            phase: r.vector("phase", d.ripple.phase)?,
        },
    };
    let a = gc::ActuatorParams {
        time_constant: s.vector("time_constant", d.time_constant)?,
        slew_rate: s.vector("slew_rate", d.slew_rate)?,
        ripple,
    };
    // Paths relative to the plant table: the core names `actuator.<field>`.
    let plant_path = s.path().strip_suffix(".actuator").unwrap_or(s.path());
    a.validate().map_err(|e| core_error(plant_path, e))?;
    Ok(a)
}

/// Keys of a sensors table.
pub const SENSOR_KEYS: &[&str] = &["angle", "rate", "seed"];
/// Keys of one sensor channel; `counts_per_revolution` is an encoder's alternative to
/// `quantization`.
pub const CHANNEL_KEYS: &[&str] = &[
    "delay",
    "quantization",
    "counts_per_revolution",
    "bias",
    "bias_walk",
    "noise_density",
    "bandwidth",
    "filter_order",
    "damping",
];

fn channel(section: Option<Section<'_>>, angle: bool) -> PyResult<gc::ChannelParams<f64>> {
    let d = gc::ChannelParams::<f64>::default();
    let Some(s) = section else { return Ok(d) };
    let delay = s.uint("delay", 0)?;
    if delay > gc::sensor::MAX_DELAY as u64 {
        return Err(field_error(
            &join(s.path(), "delay"),
            format!(
                "must be at most {} samples (MAX_DELAY), got {delay}",
                gc::sensor::MAX_DELAY
            ),
        ));
    }
    let quantization = match (s.raw("quantization")?, s.raw("counts_per_revolution")?) {
        (Some(_), Some(_)) => {
            return Err(field_error(
                &join(s.path(), "counts_per_revolution"),
                "give quantization or counts_per_revolution, not both",
            ));
        }
        (None, Some(_)) if !angle => {
            return Err(field_error(
                &join(s.path(), "counts_per_revolution"),
                "is for the angle channel (an encoder); give a rate channel a quantization",
            ));
        }
        (None, Some(_)) => {
            let counts = s.vector("counts_per_revolution", Vector3::zeros())?;
            if counts.iter().any(|c| !(c.is_finite() && *c >= 1.0)) {
                return Err(field_error(
                    &join(s.path(), "counts_per_revolution"),
                    "must be finite and >= 1 on every axis",
                ));
            }
            counts.map(|c| core::f64::consts::TAU / c)
        }
        _ => s.vector("quantization", d.quantization)?,
    };
    Ok(gc::ChannelParams {
        delay: delay as u32,
        quantization,
        bias: s.vector("bias", d.bias)?,
        bias_walk: s.vector("bias_walk", d.bias_walk)?,
        noise_density: s.vector("noise_density", d.noise_density)?,
        bandwidth: s.float("bandwidth", d.bandwidth)?,
        filter_order: s.choice("filter_order", FILTER_ORDER, d.filter_order)?,
        damping: s.float("damping", d.damping)?,
    })
}

/// `[loop.sensors]` (`None`: perfect sensors). The filters are checked at the sample time
/// with the rest of the loop.
pub fn sensors(section: Option<Section<'_>>) -> PyResult<gc::SensorParams<f64>> {
    let d = gc::SensorParams::<f64>::default();
    let Some(s) = section else { return Ok(d) };
    let p = gc::SensorParams {
        angle: channel(s.section("angle", CHANNEL_KEYS)?, true)?,
        rate: channel(s.section("rate", CHANNEL_KEYS)?, false)?,
        seed: s.uint("seed", d.seed)?,
    };
    let loop_path = s.path().strip_suffix(".sensors").unwrap_or(s.path());
    p.validate().map_err(|e| core_error(loop_path, e))?;
    Ok(p)
}
