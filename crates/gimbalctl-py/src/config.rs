//! Python dictionaries → core parameter structs, with errors that name the field and the
//! allowed values. Keys that are missing take the core's defaults; unknown keys are errors.

use gc::{Vector3, Waveform};
use gimbalctl_core as gc;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};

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
/// (see `record::BYTES_PER_SAMPLE`), `batch`'s trajectories. The numpy arrays handed to Python
/// take about as much again.
pub const MAX_RECORDING_BYTES: u64 = 2 << 30;
/// Most runs in one `batch` call, and controllers × variants in one `batch_gains` call: 10⁶.
/// Each run's outcome takes about 0.6 kB while the call lasts and as much again as numpy arrays,
/// so 10⁶ runs stay near 1 GiB; a Monte Carlo sweep splits its runs into calls.
pub const MAX_RUNS: u64 = 1_000_000;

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
    if v.is_instance_of::<PyBool>() || v.is_instance_of::<PyString>() {
        return None;
    }
    v.extract::<f64>().ok()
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
fn as_rows(v: &Bound<'_, PyAny>) -> Option<Vec<Vec<f64>>> {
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
    if v.is_instance_of::<PyBool>() {
        return Err(field_error(path, "must be a non-negative integer"));
    }
    v.extract()
        .map_err(|_| field_error(path, "must be a non-negative integer"))
}

/// `v` as exactly three numbers ([`as_number`]), or `"<path>: must be a list of 3 numbers"`.
pub fn triple(v: &Bound<'_, PyAny>, path: &str) -> PyResult<[f64; 3]> {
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
        stribeck: s.float("stribeck", d.stribeck)?,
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

/// Keys of the plant table.
pub const PLANT_KEYS: &[&str] = &[
    "platform",
    "friction",
    "integrator",
    "substeps",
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
        platform: platform(s.section("platform", PLATFORM_KEYS)?)?,
        friction: friction(s.section("friction", FRICTION_KEYS)?)?,
        integrator: s.choice("integrator", INTEGRATOR, d.integrator)?,
        substeps: u32::try_from(substeps)
            .map_err(|_| field_error(&join(path, "substeps"), "too large"))?,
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

fn torque_limit(s: &Section<'_>) -> PyResult<gc::TorqueLimit<f64>> {
    Ok(match s.raw("torque_limit")? {
        None => gc::TorqueLimit::none(),
        Some(v) if v.is_none() => gc::TorqueLimit::none(),
        Some(v) => gc::TorqueLimit(Some(vector_from(&v, &join(s.path(), "torque_limit"))?)),
    })
}

const PID_KEYS: &[&str] = &[
    "kind",
    "kp",
    "ki",
    "kd",
    "derivative_filter",
    "derivative_on",
    "torque_limit",
    "bandwidth",
];
const SLIDING_KEYS: &[&str] = &[
    "kind",
    "alpha",
    "beta",
    "q",
    "p",
    "singularity_band",
    "psi",
    "phi",
    "n",
    "m",
    "switching",
    "boundary_layer",
    "network",
    "nominal",
    "differentiator",
    "error_reference",
    "torque_limit",
];
const NETWORK_KEYS: &[&str] = &[
    "centres",
    "widths",
    "gain",
    "leakage",
    "weight_bound",
    "initial_weights",
];
const TD_KEYS: &[&str] = &[
    "speed_first",
    "speed_second",
    "filter_factor_first",
    "filter_factor_second",
];

/// Neurons of the network in the bindings (the paper's seven).
pub const NEURONS: usize = 7;

/// Sample time of a loop table without one, s (section 5: 1 kHz).
pub const DEFAULT_SAMPLE_TIME: f64 = 1e-3;
/// Duration of a loop table without one, s (section 5: 5 s).
pub const DEFAULT_DURATION: f64 = 5.0;

/// Surface slope (1/s), switching gain (rad/s²) and boundary layer (rad/s) of an `smc` or `ftsmc`
/// table that gives neither gains nor `bandwidth`: a starting point only; the section-5 scenarios
/// derive theirs from a bandwidth (`gimbalctl.baselines`).
const SWITCHING_PRESET: (f64, f64, f64) = (10.0, 10.0, 0.05);

/// The sliding-mode kinds and their presets: the paper's gains for gftsmc and nnftsmc.
pub fn sliding_presets() -> [(&'static str, gc::SlidingModeParams<f64, NEURONS>); 4] {
    let (slope, switching, layer) = SWITCHING_PRESET;
    [
        (
            "smc",
            gc::SlidingModeParams::smc(Vector3::repeat(slope), Vector3::repeat(switching), layer),
        ),
        (
            "ftsmc",
            gc::SlidingModeParams::ftsmc(Vector3::repeat(slope), Vector3::repeat(switching), layer),
        ),
        ("gftsmc", gc::SlidingModeParams::gftsmc()),
        ("nnftsmc", gc::SlidingModeParams::nnftsmc()),
    ]
}

/// Reads a controller table. `kind` is one of pid, smc, ftsmc, gftsmc, nnftsmc; missing keys take
/// the core's preset for that kind (the paper's gains for gftsmc and nnftsmc).
pub fn controller(
    object: &Bound<'_, PyAny>,
    path: &str,
) -> PyResult<gc::AnyController<f64, NEURONS>> {
    let kind_of = Section::any_keys(object, path)?;
    let kind: &str = kind_of.choice(
        "kind",
        &[
            ("pid", "pid"),
            ("smc", "smc"),
            ("ftsmc", "ftsmc"),
            ("gftsmc", "gftsmc"),
            ("nnftsmc", "nnftsmc"),
        ],
        "",
    )?;
    let built = match kind {
        "pid" => {
            let s = Section::new(object, path, PID_KEYS)?;
            let inertia = gc::PlatformParams::<f64>::default().axis_inertia();
            let bandwidth = s.float("bandwidth", gc::PidParams::<f64>::DEFAULT_BANDWIDTH)?;
            if bandwidth <= 0.0 {
                return Err(field_error(&join(path, "bandwidth"), "must be > 0 (rad/s)"));
            }
            let base = gc::PidParams::pole_placement(inertia, bandwidth);
            let finite = base
                .kp
                .iter()
                .chain(&base.ki)
                .chain(&base.kd)
                .all(|g| g.is_finite())
                && base.derivative_filter.is_finite()
                && base.derivative_filter > 0.0;
            if !finite {
                return Err(field_error(
                    &join(path, "bandwidth"),
                    "must be > 0 with finite pole-placement gains 3Jω², Jω³, 3Jω and filter \
                     1/(10ω) (rad/s)",
                ));
            }
            let p = gc::PidParams {
                kp: s.vector("kp", base.kp)?,
                ki: s.vector("ki", base.ki)?,
                kd: s.vector("kd", base.kd)?,
                derivative_filter: s.float("derivative_filter", base.derivative_filter)?,
                derivative_on: s.choice("derivative_on", DERIVATIVE_ON, base.derivative_on)?,
                torque_limit: torque_limit(&s)?,
            };
            gc::Pid::new(p).map(gc::AnyController::Pid)
        }
        "" => {
            return Err(field_error(
                &join(path, "kind"),
                "missing; must be one of pid, smc, ftsmc, gftsmc, nnftsmc",
            ));
        }
        _ => {
            let s = Section::new(object, path, SLIDING_KEYS)?;
            let base = sliding_presets()
                .into_iter()
                .find_map(|(name, preset)| (name == kind).then_some(preset))
                .ok_or_else(|| field_error(&join(path, "kind"), "unknown sliding-mode kind"))?;
            let sliding = sliding_mode(&s, base)?;
            gc::SlidingMode::new(sliding).map(gc::AnyController::SlidingMode)
        }
    };
    built.map_err(|e| core_error(path, e))
}

fn small_int(s: &Section<'_>, key: &str, default: u32) -> PyResult<u32> {
    u32::try_from(s.uint(key, u64::from(default))?)
        .map_err(|_| field_error(&join(s.path(), key), "too large"))
}

fn sliding_mode(
    s: &Section<'_>,
    base: gc::SlidingModeParams<f64, NEURONS>,
) -> PyResult<gc::SlidingModeParams<f64, NEURONS>> {
    let (sf, rl) = (base.surface, base.reaching);
    let network = match (s.raw("network")?, base.network) {
        (Some(v), _) if v.is_none() => None,
        (Some(v), defaults) => {
            let path = join(s.path(), "network");
            let params = network(
                &Section::new(&v, &path, NETWORK_KEYS)?,
                defaults.unwrap_or_default(),
            )?;
            params.validate().map_err(|e| core_error(&path, e))?;
            Some(params)
        }
        (None, defaults) => defaults,
    };
    let td = base.differentiator;
    let differentiator = match s.section("differentiator", TD_KEYS)? {
        None => td,
        Some(t) => {
            let stage = |suffix: &str, d: gc::TdParams<f64>| -> PyResult<gc::TdParams<f64>> {
                let params = gc::TdParams {
                    speed: t.float(&format!("speed_{suffix}"), d.speed)?,
                    filter_factor: t.float(&format!("filter_factor_{suffix}"), d.filter_factor)?,
                };
                params
                    .validate()
                    .map_err(|e| stage_error(t.path(), suffix, e))?;
                Ok(params)
            };
            gc::TwoStageParams {
                first: stage("first", td.first)?,
                second: stage("second", td.second)?,
            }
        }
    };
    Ok(gc::SlidingModeParams {
        surface: gc::SurfaceParams {
            linear: s.vector("alpha", sf.linear)?,
            terminal: s.vector("beta", sf.terminal)?,
            q: small_int(s, "q", sf.q)?,
            p: small_int(s, "p", sf.p)?,
            singularity_band: s.float("singularity_band", sf.singularity_band)?,
        },
        reaching: gc::ReachingParams {
            proportional: s.vector("psi", rl.proportional)?,
            power: s.vector("phi", rl.power)?,
            n: small_int(s, "n", rl.n)?,
            m: small_int(s, "m", rl.m)?,
            switching: s.vector("switching", rl.switching)?,
            boundary_layer: s.float("boundary_layer", rl.boundary_layer)?,
        },
        network,
        nominal: platform(s.section("nominal", PLATFORM_KEYS)?)?,
        differentiator,
        error_reference: s.choice("error_reference", ERROR_REFERENCE, base.error_reference)?,
        torque_limit: torque_limit(s)?,
    })
}

/// A core error of one differentiator stage, named by the table's keys (`speed` of the first
/// stage is `speed_first`).
fn stage_error(path: &str, suffix: &str, error: gc::Error) -> PyErr {
    match error {
        gc::Error::InvalidParameter { name, allowed } => {
            let names: Vec<String> = name
                .split(", ")
                .map(|n| join(path, &format!("{n}_{suffix}")))
                .collect();
            PyValueError::new_err(format!("{}: must be {allowed}", names.join(", ")))
        }
        other => field_error(path, other),
    }
}

fn network(
    s: &Section<'_>,
    d: gc::RbfParams<f64, NEURONS>,
) -> PyResult<gc::RbfParams<f64, NEURONS>> {
    let centres = match s.raw("centres")? {
        None => d.centres,
        Some(v) => {
            let row = as_numbers(&v);
            let shorthand = row.map(|r| vec![r; 3]);
            let message = "must be 7 numbers or 3 rows of 7";
            matrix_from(&v, &join(s.path(), "centres"), message, shorthand)?
        }
    };
    let widths = match s.raw("widths")? {
        None => d.widths,
        Some(v) => {
            let path = join(s.path(), "widths");
            let values: Vec<f64> = if let Some(x) = as_number(&v) {
                vec![x; NEURONS]
            } else {
                as_numbers(&v).ok_or_else(|| field_error(&path, "must be a number or 7 numbers"))?
            };
            if values.len() != NEURONS {
                return Err(field_error(&path, "must be a number or 7 numbers"));
            }
            gc::nalgebra::SVector::<f64, NEURONS>::from_fn(|j, _| values[j])
        }
    };
    let initial_weights = match s.raw("initial_weights")? {
        None => d.initial_weights,
        Some(v) => {
            let shorthand = as_number(&v).map(|x| vec![vec![x; 3]; NEURONS]);
            let message = "must be a number (every weight) or 7 rows of 3 numbers";
            matrix_from(&v, &join(s.path(), "initial_weights"), message, shorthand)?
        }
    };
    Ok(gc::RbfParams {
        centres,
        widths,
        gain: s.vector("gain", d.gain)?,
        leakage: s.float("leakage", d.leakage)?,
        weight_bound: s.float("weight_bound", d.weight_bound)?,
        initial_weights,
    })
}

/// An `R × C` matrix from `R` rows of `C` numbers, or from `shorthand` (the rows a shorter form
/// of the value stands for) when there is one.
fn matrix_from<const R: usize, const C: usize>(
    value: &Bound<'_, PyAny>,
    path: &str,
    message: &str,
    shorthand: Option<Vec<Vec<f64>>>,
) -> PyResult<gc::nalgebra::SMatrix<f64, R, C>> {
    let rows: Vec<Vec<f64>> = match shorthand {
        Some(rows) => rows,
        None => as_rows(value).ok_or_else(|| field_error(path, message))?,
    };
    if rows.len() != R || rows.iter().any(|r| r.len() != C) {
        return Err(field_error(path, message));
    }
    Ok(gc::nalgebra::SMatrix::from_fn(|i, j| rows[i][j]))
}

const AXIS_KEYS: &[&str] = &["offset", "terms", "window"];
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
    Ok(match s.section("window", WINDOW_KEYS)? {
        None => gc::AxisSignal::always(outside),
        Some(w) => {
            let start = w.float("start", 0.0)?;
            let end = w.float("end", 0.0)?;
            if end < start {
                return Err(field_error(&join(w.path(), "end"), "must be >= start"));
            }
            gc::AxisSignal::windowed(outside, waveform(&w)?, start, end)
        }
    })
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
    "noise",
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
        noise: noise(s.section("noise", NOISE_KEYS)?)?,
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

/// Checks that a run of `samples` samples of `substeps` plant steps each stays within
/// [`MAX_PLANT_STEPS`] (`loop_path`, `plant_path`: where the two came from).
pub fn check_plant_steps(
    samples: usize,
    substeps: u32,
    loop_path: &str,
    plant_path: &str,
) -> PyResult<()> {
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
    Ok(())
}

const PERTURBATION_KEYS: &[&str] = &[
    "inertia",
    "max_static",
    "coulomb",
    "viscous",
    "disturbance",
    "nominal_inertia",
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
    if let Some(v) = s.raw("noise_seed")? {
        p.vary_noise_seed = v
            .extract()
            .map_err(|_| field_error("perturbations.noise_seed", "must be true or false"))?;
    }
    Ok(p)
}
