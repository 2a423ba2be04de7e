//! Python dictionaries → core parameter structs, with errors that name the field and the
//! allowed values. Keys that are missing take the core's defaults; unknown keys are errors.

mod controllers;
mod hardware;
mod reader;
mod series;
mod signals;

pub use controllers::{
    DEFAULT_DURATION, DEFAULT_SAMPLE_TIME, NEURONS, controller, network_table, sliding_presets,
    stage_error, torque_limit_at,
};
pub use hardware::FILTER_ORDER;
pub use reader::{
    Section, core_error, count, field_error, join, name_of, number, triple, vector_from,
};
pub use series::{recorded, refuse_recorded};
pub use signals::signal;

use gc::Vector3;
use gimbalctl_core as gc;
use pyo3::prelude::*;

/// Most plant integration steps per control sample. The plant's fastest dynamics (friction
/// sticking within `stick_band`, the 1 kHz control of section 5) are resolved with the default
/// 10 steps per sample; 1000 are never needed, and more only make a run take ever longer.
pub const MAX_SUBSTEPS: u64 = 1000;
/// Most samples in one run: 10⁷, 2.8 hours at 1 kHz (the paper's runs have 5000). A
/// metrics-only batch run keeps no samples; a recorded one is further bounded by
/// [`MAX_RECORDING_BYTES`].
pub const MAX_SAMPLES: u64 = 10_000_000;
/// Most plant integration steps (samples × substeps) in one run: 10⁸, a minute or two on one
/// core (the paper's runs take 5·10⁴; [`MAX_SAMPLES`] at the default 10 substeps is 10⁸).
pub const MAX_PLANT_STEPS: u64 = 100_000_000;
/// Most memory the logged signals of one call may take, bytes (2 GiB): `simulate`'s recording
/// (see `record::RecordOptions::bytes_per_sample`; its buffers move into numpy without a copy),
/// `batch`'s trajectories (copied into numpy arrays, so about as much again).
pub const MAX_RECORDING_BYTES: u64 = 2 << 30;
/// Most runs in one `batch` call, and controllers × variants in one `batch_gains` call: 10⁶.
/// Each run's outcome takes about 0.6 kB while the call lasts and as much again as numpy arrays,
/// so 10⁶ runs stay near 1 GiB; a Monte Carlo sweep splits its runs into calls.
pub const MAX_RUNS: u64 = 1_000_000;

/// Names of [`G32Reading`] in scenario files.
pub const G32: &[(&str, gc::G32Reading)] = &[
    ("sin", gc::G32Reading::SinRoll),
    ("cos", gc::G32Reading::CosRoll),
];
/// Names of [`H11Reading`] in scenario files: the list under eq. (8) or eq. (6).
pub const H11: &[(&str, gc::H11Reading)] =
    &[("list", gc::H11Reading::List), ("eq6", gc::H11Reading::Eq6)];
/// Names of [`H33Reading`] in scenario files: the derivative reading of the list or the list
/// with only its operator lost.
pub const H33: &[(&str, gc::H33Reading)] = &[
    ("derivative", gc::H33Reading::Derivative),
    ("printed", gc::H33Reading::Printed),
];
/// Names of [`DisturbanceInput`] in scenario files.
pub const DISTURBANCE_INPUT: &[(&str, gc::DisturbanceInput)] = &[
    ("torque", gc::DisturbanceInput::Torque),
    ("acceleration", gc::DisturbanceInput::Acceleration),
];
/// Names of [`StribeckForm`] in scenario files.
pub const STRIBECK_FORM: &[(&str, gc::StribeckForm)] = &[
    ("product", gc::StribeckForm::Product),
    ("quotient", gc::StribeckForm::Quotient),
];
/// Names of [`FrictionModel`] in scenario files.
pub const FRICTION_MODEL: &[(&str, gc::FrictionModel)] = &[
    ("stick_slip", gc::FrictionModel::StickSlip),
    ("karnopp", gc::FrictionModel::Karnopp),
    ("smooth", gc::FrictionModel::Smooth),
];
/// Names of [`Integrator`] in scenario files.
pub const INTEGRATOR: &[(&str, gc::Integrator)] = &[
    ("rk4", gc::Integrator::Rk4),
    ("euler", gc::Integrator::Euler),
];

/// Names of [`Stepping`] in scenario files.
pub const STEPPING: &[(&str, gc::Stepping)] = &[
    ("adaptive", gc::Stepping::Adaptive),
    ("fixed", gc::Stepping::Fixed),
];

/// Names of [`DerivativeOn`] in scenario files.
pub const DERIVATIVE_ON: &[(&str, gc::DerivativeOn)] = &[
    ("measurement", gc::DerivativeOn::Measurement),
    ("error", gc::DerivativeOn::Error),
];
/// Names of [`ErrorReference`] in scenario files.
pub const ERROR_REFERENCE: &[(&str, gc::ErrorReference)] = &[
    ("signal", gc::ErrorReference::Signal),
    ("differentiator", gc::ErrorReference::Differentiator),
];
/// Names of [`NoiseKind`] in scenario files.
pub const NOISE_KIND: &[(&str, gc::NoiseKind)] = &[
    ("uniform", gc::NoiseKind::Uniform),
    ("gaussian", gc::NoiseKind::Gaussian),
];
/// Names of [`ReferenceDerivatives`] in scenario files.
pub const REFERENCE_DERIVATIVES: &[(&str, gc::ReferenceDerivatives)] = &[
    ("controller", gc::ReferenceDerivatives::Controller),
    ("exact", gc::ReferenceDerivatives::Exact),
];

/// Keys of a platform table.
pub const PLATFORM_KEYS: &[&str] = &[
    "roll_inertia",
    "pitch_inertia",
    "yaw_inertia",
    "g32",
    "h11",
    "h33",
    "disturbance_input",
    "gimbal_lock_margin",
];

/// `[plant.platform]` or a controller's `nominal` table.
pub fn platform(section: Option<Section<'_>>) -> PyResult<gc::PlatformParams<f64>> {
    let d = gc::PlatformParams::<f64>::default();
    let Some(s) = section else { return Ok(d) };
    let p = gc::PlatformParams {
        roll_inertia: s.vector("roll_inertia", d.roll_inertia)?,
        pitch_inertia: s.vector("pitch_inertia", d.pitch_inertia)?,
        yaw_inertia: s.vector("yaw_inertia", d.yaw_inertia)?,
        g32: s.choice("g32", G32, d.g32)?,
        h11: s.choice("h11", H11, d.h11)?,
        h33: s.choice("h33", H33, d.h33)?,
        disturbance_input: s.choice("disturbance_input", DISTURBANCE_INPUT, d.disturbance_input)?,
        gimbal_lock_margin: s.float("gimbal_lock_margin", d.gimbal_lock_margin)?,
    };
    p.validate().map_err(|e| core_error(s.path(), e))?;
    Ok(p)
}

const FRICTION_KEYS: &[&str] = &[
    "max_static",
    "coulomb",
    "viscous",
    "stick_band",
    "stribeck",
    "form",
    "model",
    "smoothing",
];

fn friction(section: Option<Section<'_>>) -> PyResult<gc::FrictionParams<f64>> {
    let d = gc::FrictionParams::<f64>::default();
    let Some(s) = section else { return Ok(d) };
    let f = gc::FrictionParams {
        max_static: s.vector("max_static", d.max_static)?,
        coulomb: s.vector("coulomb", d.coulomb)?,
        viscous: s.vector("viscous", d.viscous)?,
        stick_band: s.float("stick_band", d.stick_band)?,
        stribeck: s.vector("stribeck", d.stribeck)?,
        form: s.choice("form", STRIBECK_FORM, d.form)?,
        model: s.choice("model", FRICTION_MODEL, d.model)?,
        smoothing: s.float("smoothing", d.smoothing)?,
    };
    f.validate().map_err(|e| core_error(s.path(), e))?;
    Ok(f)
}

/// The plant table: platform, friction, integrator, sub-steps and the initial state.
pub struct PlantConfig {
    /// Plant parameters.
    pub params: gc::PlantParams<f64>,
    /// Initial state.
    pub initial: gc::PlantState<f64>,
}

/// Names of [`gc::PlantModel`] in scenario files.
pub const PLANT_MODEL: &[(&str, gc::PlantModel)] = &[
    ("paper", gc::PlantModel::Paper),
    ("rigid_body", gc::PlantModel::RigidBody),
];

/// Keys of the plant table.
pub const PLANT_KEYS: &[&str] = &[
    "model",
    "platform",
    "friction",
    "integrator",
    "substeps",
    "stepping",
    "max_step",
    "actuator",
    "initial_angles",
    "initial_rates",
];

/// Reads a plant table (`None`: every default).
pub fn plant(object: Option<&Bound<'_, PyAny>>, path: &str) -> PyResult<PlantConfig> {
    let d = gc::PlantParams::<f64>::default();
    let Some(object) = object else {
        return Ok(PlantConfig {
            params: d,
            initial: gc::PlantState::default(),
        });
    };
    let s = Section::new(object, path, PLANT_KEYS)?;
    let substeps = s.uint("substeps", u64::from(d.substeps))?;
    if substeps > MAX_SUBSTEPS {
        return Err(field_error(
            &join(path, "substeps"),
            format!(
                "must be at most {MAX_SUBSTEPS} (MAX_SUBSTEPS: more plant steps per control \
                 sample are never needed), got {substeps}"
            ),
        ));
    }
    let params = gc::PlantParams {
        model: s.choice("model", PLANT_MODEL, d.model)?,
        platform: platform(s.section("platform", PLATFORM_KEYS)?)?,
        friction: friction(s.section("friction", FRICTION_KEYS)?)?,
        integrator: s.choice("integrator", INTEGRATOR, d.integrator)?,
        substeps: u32::try_from(substeps)
            .map_err(|_| field_error(&join(path, "substeps"), "too large"))?,
        stepping: s.choice("stepping", STEPPING, d.stepping)?,
        max_step: s.float("max_step", d.max_step)?,
        actuator: hardware::actuator(s.section("actuator", hardware::ACTUATOR_KEYS)?)?,
    };
    params.validate().map_err(|e| core_error(path, e))?;
    let initial = gc::PlantState {
        angles: s.vector("initial_angles", Vector3::zeros())?,
        rates: s.vector("initial_rates", Vector3::zeros())?,
    };
    // The plant checks the initial state too (G(θ) must be invertible there).
    gc::Plant::new(params, initial).map_err(|e| match e {
        gc::Error::GimbalLock => field_error(
            &join(path, "initial_angles"),
            "the roll angle is at gimbal lock (|cos roll| below \
             platform.gimbal_lock_margin): G(θ) is singular",
        ),
        other => field_error(
            &format!(
                "{}, {}",
                join(path, "initial_angles"),
                join(path, "initial_rates")
            ),
            other,
        ),
    })?;
    Ok(PlantConfig { params, initial })
}

const NOISE_KEYS: &[&str] = &["angle_amplitude", "rate_amplitude", "kind", "seed"];

/// The noise table.
pub fn noise(section: Option<Section<'_>>) -> PyResult<gc::NoiseParams<f64>> {
    let d = gc::NoiseParams::<f64>::default();
    let Some(s) = section else { return Ok(d) };
    let n = gc::NoiseParams {
        angle_amplitude: s.float("angle_amplitude", d.angle_amplitude)?,
        rate_amplitude: s.float("rate_amplitude", d.rate_amplitude)?,
        kind: s.choice("kind", NOISE_KIND, d.kind)?,
        seed: s.uint("seed", d.seed)?,
    };
    n.validate().map_err(|e| core_error(s.path(), e))?;
    Ok(n)
}

/// Keys of the loop table.
pub const LOOP_KEYS: &[&str] = &[
    "reference",
    "disturbance",
    "base_motion",
    "noise",
    "sensors",
    "series",
    "sample_time",
    "duration",
    "reference_derivatives",
];

/// The loop table and the number of samples it asks for.
pub fn loop_params(
    object: &Bound<'_, PyAny>,
    path: &str,
) -> PyResult<(gc::LoopParams<f64>, usize)> {
    let s = Section::new(object, path, LOOP_KEYS)?;
    let sample_time = s.float("sample_time", DEFAULT_SAMPLE_TIME)?;
    let duration = s.float("duration", DEFAULT_DURATION)?;
    if sample_time <= 0.0 {
        return Err(field_error(&join(path, "sample_time"), "must be > 0"));
    }
    if duration <= 0.0 {
        return Err(field_error(&join(path, "duration"), "must be > 0"));
    }
    let params = gc::LoopParams {
        reference: signal(s.raw("reference")?.as_ref(), &join(path, "reference"))?,
        disturbance: signal(s.raw("disturbance")?.as_ref(), &join(path, "disturbance"))?,
        base_motion: signal(s.raw("base_motion")?.as_ref(), &join(path, "base_motion"))?,
        noise: noise(s.section("noise", NOISE_KEYS)?)?,
        sensors: hardware::sensors(s.section("sensors", hardware::SENSOR_KEYS)?)?,
        sample_time,
        reference_derivatives: s.choice(
            "reference_derivatives",
            REFERENCE_DERIVATIVES,
            gc::ReferenceDerivatives::Controller,
        )?,
    };
    params.validate().map_err(|e| core_error(path, e))?;
    // Samples t_k = k·dt for t_k < duration (5 s at 1 kHz: the paper's 5000 samples), counted
    // in floating point and checked before anything is sized by them.
    let samples = (duration / sample_time - 1e-9).ceil();
    if samples > MAX_SAMPLES as f64 {
        return Err(field_error(
            &join(path, "duration"),
            format!(
                "{} s at {} = {} s is {samples:.3e} samples; at most \
                 {MAX_SAMPLES} per run (MAX_SAMPLES): shorten the duration or raise the sample time",
                short(duration),
                join(path, "sample_time"),
                short(sample_time)
            ),
        ));
    }
    // A duration under one sample time would still give the sample at t = 0, whose error and
    // integrals are zero by construction: no run to speak of.
    if samples < 1.0 || duration < sample_time {
        return Err(field_error(
            &join(path, "duration"),
            format!(
                "{} s is shorter than one sample ({} = {} s): a run needs at least one",
                short(duration),
                join(path, "sample_time"),
                short(sample_time)
            ),
        ));
    }
    Ok((params, samples as usize))
}

/// `x` for a message: plain for moderate magnitudes, in exponent form otherwise.
fn short(x: f64) -> String {
    if x == 0.0 || (1e-3..1e7).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Checks what the loop and the plant ask of each other before a run (`loop_path`,
/// `plant_path`: where the two came from): `samples` samples of the plant's substeps stay
/// within [`MAX_PLANT_STEPS`], and a moving base has a plant that feels it.
pub fn check_run(
    samples: usize,
    loop_params: &gc::LoopParams<f64>,
    plant: &gc::PlantParams<f64>,
    loop_path: &str,
    plant_path: &str,
) -> PyResult<()> {
    let substeps = plant.substeps;
    let steps = samples as u64 * u64::from(substeps);
    if steps > MAX_PLANT_STEPS {
        return Err(field_error(
            &join(loop_path, "duration"),
            format!(
                "{samples} samples × {} = {substeps} is {steps} plant steps; at most \
                 {MAX_PLANT_STEPS} per run (MAX_PLANT_STEPS): shorten the duration, raise the \
                 sample time or lower the substeps",
                join(plant_path, "substeps")
            ),
        ));
    }
    if !loop_params.base_motion.is_zero() && plant.model != gc::PlantModel::RigidBody {
        return Err(field_error(
            &join(loop_path, "base_motion"),
            format!(
                "needs {} = \"rigid_body\": the paper's model has no base",
                join(plant_path, "model")
            ),
        ));
    }
    Ok(())
}

const PERTURBATION_KEYS: &[&str] = &[
    "inertia",
    "max_static",
    "coulomb",
    "viscous",
    "disturbance",
    "nominal_inertia",
    "base_motion",
    "actuator_time_constant",
    "noise_seed",
];

/// The perturbations table of a batch: relative half-widths in `[0, 1)`.
pub fn perturbations(object: Option<&Bound<'_, PyAny>>) -> PyResult<crate::batch::Perturbations> {
    let mut p = crate::batch::Perturbations {
        vary_noise_seed: true,
        ..Default::default()
    };
    let Some(object) = object else { return Ok(p) };
    let s = Section::new(object, "perturbations", PERTURBATION_KEYS)?;
    let width = |key: &str| -> PyResult<f64> {
        let w = s.float(key, 0.0)?;
        if (0.0..1.0).contains(&w) {
            Ok(w)
        } else {
            Err(field_error(
                &join("perturbations", key),
                "must be in [0, 1) (a relative half-width)",
            ))
        }
    };
    p.inertia = width("inertia")?;
    p.max_static = width("max_static")?;
    p.coulomb = width("coulomb")?;
    p.viscous = width("viscous")?;
    p.disturbance = width("disturbance")?;
    p.nominal_inertia = width("nominal_inertia")?;
    p.base_motion = width("base_motion")?;
    p.actuator_time_constant = width("actuator_time_constant")?;
    if let Some(v) = s.raw("noise_seed")? {
        p.vary_noise_seed = v
            .extract()
            .map_err(|_| field_error("perturbations.noise_seed", "must be true or false"))?;
    }
    Ok(p)
}
