//! Controller tables: PID, the sliding-mode kinds with their network, observer, super-twisting
//! term and differentiator, and LADRC.

use gc::Vector3;
use gimbalctl_core as gc;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::reader::{
    Section, as_number, as_numbers, as_rows, core_error, field_error, join, vector_from,
};
use super::{DERIVATIVE_ON, ERROR_REFERENCE, PLATFORM_KEYS, platform};

fn torque_limit(s: &Section<'_>) -> PyResult<gc::TorqueLimit<f64>> {
    torque_limit_at(
        s.raw("torque_limit")?.as_ref(),
        &join(s.path(), "torque_limit"),
    )
}

/// A torque limit read at `path`: absent or `None` for none, a number or 3 numbers (N·m; their
/// sign is checked where the limit is validated).
pub fn torque_limit_at(
    value: Option<&Bound<'_, PyAny>>,
    path: &str,
) -> PyResult<gc::TorqueLimit<f64>> {
    Ok(match value {
        None => gc::TorqueLimit::none(),
        Some(v) if v.is_none() => gc::TorqueLimit::none(),
        Some(v) => gc::TorqueLimit(Some(vector_from(v, path)?)),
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
/// The observer's keys, in the sliding-mode kinds with an observer and in LADRC.
const OBSERVER_KEYS: &[&str] = &["observer_bandwidth", "observer_form", "observer_band"];
/// The super-twisting term's keys (`stsmc`).
const TWISTING_KEYS: &[&str] = &["root_gain", "integral_gain"];
const LADRC_KEYS: &[&str] = &[
    "kind",
    "bandwidth",
    "nominal",
    "differentiator",
    "torque_limit",
];
/// Names of the observer's forms in a table.
const OBSERVER_FORM: &[(&str, ObserverForm)] =
    &[("linear", ObserverForm::Linear), ("fal", ObserverForm::Fal)];

/// The observer's form as a table names it (the `fal` band is a key of its own).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum ObserverForm {
    /// Linear corrections.
    Linear,
    /// Han's `fal` corrections.
    Fal,
}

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

/// The sliding-mode kinds and their presets: the paper's gains for gftsmc and nnftsmc, and the
/// same with an observer (`*_eso`) or a super-twisting reaching law (`stsmc`).
pub fn sliding_presets() -> [(&'static str, gc::SlidingModeParams<f64, NEURONS>); 7] {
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
        ("gftsmc_eso", gc::SlidingModeParams::gftsmc_eso()),
        ("nnftsmc_eso", gc::SlidingModeParams::nnftsmc_eso()),
        ("stsmc", gc::SlidingModeParams::stsmc()),
    ]
}

/// Every controller kind a table may name.
pub const CONTROLLER_KINDS: &str =
    "pid, smc, ftsmc, gftsmc, nnftsmc, gftsmc_eso, nnftsmc_eso, stsmc, ladrc";

/// The keys a sliding-mode table over `preset` takes: the common ones, and the observer's and the
/// super-twisting term's where the preset has them.
fn sliding_keys(preset: &gc::SlidingModeParams<f64, NEURONS>) -> Vec<&'static str> {
    let mut keys = SLIDING_KEYS.to_vec();
    if preset.observer.is_some() {
        keys.extend_from_slice(OBSERVER_KEYS);
    }
    if preset.reaching.super_twisting.is_some() {
        keys.extend_from_slice(TWISTING_KEYS);
    }
    keys
}

/// Reads a controller table. `kind` is one of [`CONTROLLER_KINDS`]; missing keys take the
/// core's preset for that kind (the paper's gains for gftsmc and nnftsmc).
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
            ("gftsmc_eso", "gftsmc_eso"),
            ("nnftsmc_eso", "nnftsmc_eso"),
            ("stsmc", "stsmc"),
            ("ladrc", "ladrc"),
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
        "ladrc" => {
            let keys = [LADRC_KEYS, OBSERVER_KEYS].concat();
            let s = Section::new(object, path, &keys)?;
            gc::Ladrc::new(ladrc(&s)?).map(gc::AnyController::Ladrc)
        }
        "" => {
            return Err(field_error(
                &join(path, "kind"),
                format!("missing; must be one of {CONTROLLER_KINDS}"),
            ));
        }
        _ => {
            let base = sliding_presets()
                .into_iter()
                .find_map(|(name, preset)| (name == kind).then_some(preset))
                .ok_or_else(|| field_error(&join(path, "kind"), "unknown sliding-mode kind"))?;
            let s = Section::new(object, path, &sliding_keys(&base))?;
            let sliding = sliding_mode(&s, base)?;
            gc::SlidingMode::new(sliding).map(gc::AnyController::SlidingMode)
        }
    };
    built.map_err(|e| core_error(path, e))
}

fn ladrc(s: &Section<'_>) -> PyResult<gc::LadrcParams<f64>> {
    let d = gc::LadrcParams::<f64>::default();
    Ok(gc::LadrcParams {
        bandwidth: s.vector("bandwidth", d.bandwidth)?,
        observer: observer(s, d.observer)?,
        nominal: platform(s.section("nominal", PLATFORM_KEYS)?)?,
        differentiator: differentiator(s, d.differentiator)?,
        torque_limit: torque_limit(s)?,
    })
}

/// The observer's keys of a table over `base`: `observer_bandwidth` (rad/s), `observer_form`
/// (`linear` or `fal`) and `observer_band` (δ of the `fal` form, rad; only with it).
fn observer(s: &Section<'_>, base: gc::EsoParams<f64>) -> PyResult<gc::EsoParams<f64>> {
    let (form, band) = match base.form {
        gc::EsoForm::Linear => (ObserverForm::Linear, gc::EsoForm::<f64>::DEFAULT_BAND),
        gc::EsoForm::Fal { band, .. } => (ObserverForm::Fal, band),
    };
    let form = match s.choice("observer_form", OBSERVER_FORM, form)? {
        ObserverForm::Linear => {
            if s.raw("observer_band")?.is_some() {
                return Err(field_error(
                    &join(s.path(), "observer_band"),
                    "only with observer_form = \"fal\"",
                ));
            }
            gc::EsoForm::Linear
        }
        ObserverForm::Fal => gc::EsoForm::fal(s.float("observer_band", band)?),
    };
    Ok(gc::EsoParams {
        bandwidth: s.vector("observer_bandwidth", base.bandwidth)?,
        form,
    })
}

/// The `differentiator` table of a controller, stage by stage over `td`.
fn differentiator(
    s: &Section<'_>,
    td: gc::TwoStageParams<f64>,
) -> PyResult<gc::TwoStageParams<f64>> {
    let Some(t) = s.section("differentiator", TD_KEYS)? else {
        return Ok(td);
    };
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
    Ok(gc::TwoStageParams {
        first: stage("first", td.first)?,
        second: stage("second", td.second)?,
    })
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
    let differentiator = differentiator(s, base.differentiator)?;
    let observer = base.observer.map(|o| observer(s, o)).transpose()?;
    let super_twisting = match rl.super_twisting {
        None => None,
        Some(st) => Some(gc::SuperTwistingParams {
            root: s.vector("root_gain", st.root)?,
            integral: s.vector("integral_gain", st.integral)?,
        }),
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
            super_twisting,
        },
        network,
        observer,
        nominal: platform(s.section("nominal", PLATFORM_KEYS)?)?,
        differentiator,
        error_reference: s.choice("error_reference", ERROR_REFERENCE, base.error_reference)?,
        torque_limit: torque_limit(s)?,
    })
}

/// A core error of one differentiator stage, named by the table's keys (`speed` of the first
/// stage is `speed_first`).
pub fn stage_error(path: &str, suffix: &str, error: gc::Error) -> PyErr {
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

/// A `network` table at `path` over the paper's network, validated.
pub fn network_table(
    object: &Bound<'_, PyAny>,
    path: &str,
) -> PyResult<gc::RbfParams<f64, NEURONS>> {
    let params = network(
        &Section::new(object, path, NETWORK_KEYS)?,
        gc::RbfParams::default(),
    )?;
    params.validate().map_err(|e| core_error(path, e))?;
    Ok(params)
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
