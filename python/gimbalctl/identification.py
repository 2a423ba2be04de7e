"""Identification of a gimbal's frame inertias and friction (eqs. 1-2, per axis) from logged
experiments, by output error through the core's own simulation.

An experiment is a log of the motor torque (held over each sample, as the loop holds it), the
joint angles and the joint rates per axis, uniformly sampled. The fit:

1. **Segments.** Each experiment is cut into segments of ``segment`` seconds. A segment is run
   open loop (``_core.simulate_open_loop``) from the angles and rates measured at its start under
   the logged torques; the residual is the simulated minus the measured rate after every sample.
   Rates, not angles: the plant's viscous friction makes a rate error die out, where an angle
   error from one bad sample would last the segment; the measured angles set each start.
2. **Start** (:mod:`gimbalctl.ident_start`): per axis, the least-squares solution of
   ``τ = J θ̈ + kv θ̇ + Fc sgn θ̇`` over the samples where the axis moves, every term averaged over
   20 ms (the averaged difference of the rates is the acceleration); it sets the free axis
   inertia, ``kv`` and ``Fc`` to start from, and reveals logs whose scale is implausible (torques
   in mN·m, rates in degrees) or whose signs disagree; those are refused, not fitted.
3. **Fit.** ``scipy.optimize.least_squares`` (trust-region reflective, bounds: inertias and
   friction non-negative, ``Fm ≥ Fc`` by fitting ``Fm - Fc``) in two passes: the first weights each
   axis by the spread of its measured rate; the second by the robust spread (1.4826 × MAD) of the
   first pass's residual, with a ``soft_l1`` loss beyond :data:`ROBUST_SCALE` of it (outliers in a
   real log: a dropped sample, a glitch).
4. **Standard errors** from the Jacobian at the solution (central differences): the sandwich
   ``(JᵀJ)⁻¹ S (JᵀJ)⁻¹`` with ``S`` the Newey-West (Bartlett) estimate over
   :data:`CORRELATION_WINDOW` seconds of lags, so a residual correlated in time (a filtered
   sensor, a model error) does not make the errors look smaller than they are.
5. **Flags.** A parameter is not identifiable from the data when its relative standard error
   exceeds :data:`MAX_RELATIVE_ERROR`, or when it lies along a direction of the information matrix
   ``JᵀJ`` (scaled by the parameters) whose eigenvalue is below ``ident_fit.NEAR_SINGULAR`` of
   the largest (the data cannot tell it from the parameters named beside it). Flagged
   parameters take the scenario's value and the others are fitted again without them, until no
   new flag appears or :data:`MAX_ROUNDS` rounds have run (a flag of the last round then says
   so). Fixed parameters (``fixed``) keep the scenario's value throughout.

Which parameters enter the model: the paper's G and H (eqs. 8-9) depend on the frame inertias only
through ``JRxx``, ``JPyy``, ``JYzz``, ``JRyy - JRzz`` and ``JYyy - JYxx``; with ``model = "paper"``
the default set fits ``JRxx, JPyy, JYzz`` and ``JRyy, JYyy`` with ``JRzz, JYxx`` held (so those two
fit the differences), and ``JPxx, JPzz`` never enter. The rigid-body model fits all nine. Every
axis fits ``max_static``, ``coulomb``, ``viscous`` and ``stribeck`` (``α1`` of eq. 2, in the unit
of ``friction.form``). The fit assumes a still base and the logged torque the motor's own: the
plant's ``actuator`` is left out, and a log on a moving base is fitted as if the base stood still.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import ScenarioError
from .ident_data import (
    FRICTION,
    INERTIAS,
    Estimate,
    Experiment,
    Identification,
    _Coordinates,
    experiment,
    from_log,
    parameter_names,
    plant_with,
    values_of,
)
from .ident_fit import (
    NEAR_SINGULAR,
    Problem,
    covariance,
    fit_rms,
    null_directions,
    robust_spread,
    segments_of,
)
from .ident_start import check_runs, equation_error
from .limits import MAX_THREADS
from .paper import AXES

__all__ = [
    "FRICTION",
    "INERTIAS",
    "Estimate",
    "Experiment",
    "Identification",
    "check_names",
    "equation_error",
    "experiment",
    "from_log",
    "identify",
    "parameter_names",
    "plant_with",
    "values_of",
]

Array = npt.NDArray[np.float64]

#: Length of the segments each experiment is cut into, s (at least 10 samples, at most the log).
SEGMENT = 2.0
#: Residuals beyond this many robust spreads weigh less (``soft_l1``) in the second pass.
ROBUST_SCALE = 3.0
#: Lags of the Newey-West estimate of the residual's correlation, s.
CORRELATION_WINDOW = 0.02
#: Largest relative standard error of an identifiable parameter.
MAX_RELATIVE_ERROR = 0.25
#: A parameter is in the directions without information when more than this share of its unit
#: vector lies in them.
NULL_SHARE = 0.5
#: The continuous friction's Jacobian gives the errors where its residual's sum of squares at the
#: estimate is within this factor of the plant's own.
SURROGATE_MATCH = 1.5
#: The continuous friction's rate scale, as a fraction of the stick band.
SMOOTHING = 0.1
#: Function evaluations per ``least_squares`` pass, at most.
MAX_EVALUATIONS = 60
EVALUATIONS_LIMIT = 10_000
#: Rounds of fitting again without the newly flagged parameters.
MAX_ROUNDS = 4


def check_names(names: Sequence[str], field: str) -> list[str]:
    """``names`` if each is a parameter (:func:`parameter_names` of the rigid-body model, the
    largest set), else a :class:`ScenarioError` naming ``field``."""
    allowed = parameter_names({"model": "rigid_body"})
    for name in names:
        if name not in allowed:
            raise ScenarioError(
                "arguments" if not field.startswith("-") else field,
                f"{'' if field.startswith('-') else field + ': '}unknown parameter {name!r}; "
                f"allowed: {', '.join(allowed)}",
            )
    return list(names)


@dataclass
class _Round:
    """One round's result: the free parameters, all values, the weights, the information
    matrix and covariance of the free parameters, and where the errors came from."""

    free: list[str]
    values: dict[str, float]
    weights: Array
    info: Array
    cov: Array
    errors_from: str
    evaluations: int


def identify(
    experiments: Experiment | Sequence[Experiment],
    plant: Mapping[str, Any] | None = None,
    *,
    parameters: Sequence[str] | None = None,
    fixed: Sequence[str] = (),
    segment: float = SEGMENT,
    max_evaluations: int = MAX_EVALUATIONS,
    threads: int = 0,
) -> Identification:
    """Fits the plant's inertias and friction to ``experiments`` (module docs).

    plant
        The plant table to start from and to keep every value not fitted of (default: the
        core's defaults, the paper's plant); its ``model``, friction ``form`` and ``model``,
        integrator and stepping are those of the simulation fitted.
    parameters
        Names to fit (default :func:`parameter_names` of the plant); ``fixed`` names keep the
        plant's value.
    segment
        Seconds per simulated segment (module docs).
    threads
        Simulations in parallel (0: all cores).
    """
    runs = [experiments] if isinstance(experiments, Experiment) else list(experiments)
    if not runs or not all(isinstance(r, Experiment) for r in runs):
        raise ScenarioError("arguments", "experiments: one or more Experiment (identification)")
    base = {k: v for k, v in dict(plant or {}).items() if k != "actuator"}
    if base.get("model", "paper") not in ("paper", "rigid_body"):
        raise ScenarioError("arguments", "plant.model: must be paper or rigid_body")
    names = check_names(
        list(parameters) if parameters is not None else parameter_names(base), "parameters"
    )
    fixed = check_names(fixed, "fixed")
    _check_options(segment, max_evaluations, threads)
    check_runs(runs)
    prior = values_of(base)
    free = [n for n in dict.fromkeys(names) if n not in fixed]
    start = equation_error(runs, base, prior, free)
    segments = segments_of(runs, segment)
    flags: dict[str, str] = {}
    values = dict(start)
    result: _Round | None = None
    evaluations = 0
    for number in range(1, MAX_ROUNDS + 1):
        free, held = _feasible(free, values)
        flags.update(held)
        if not free:
            break
        result = _fit(runs, base, free, values, segments, result, max_evaluations, threads)
        evaluations += result.evaluations
        values = dict(result.values)
        new = _flags(free, values, result.info, result.cov)
        last = number == MAX_ROUNDS
        for name, reason in new.items():
            flags[name] = reason + (f" (after {MAX_ROUNDS} rounds of fits)" if last else "")
            values[name] = prior[name]
        for axis in AXES:
            # A static level put back under a fitted Coulomb level takes it down with it.
            fc = f"coulomb.{axis}"
            values[fc] = min(values[fc], values[f"max_static.{axis}"])
        if not new or last:
            break
        free = [n for n in free if n not in new]
    estimates = _estimates(names, values, start, prior, flags, result)
    identified = plant_with(base, values)
    simulated = simulate_segments(runs, identified, segment)
    fits, rms = fit_rms(runs, simulated)
    summary = {
        "fit": fits,
        "residual_rms": rms,
        "evaluations": evaluations,
        "segment": segment,
        "segment_starts": [
            [float(runs[s.experiment].time[s.first]) for s in segments if s.experiment == e]
            for e in range(len(runs))
        ],
        "errors_from": result.errors_from if result is not None else "none",
        "warnings": _warnings(fits),
    }
    return Identification(identified, estimates, runs, simulated, summary)


def _check_options(segment: float, max_evaluations: int, threads: int) -> None:
    number = isinstance(segment, (int, float)) and not isinstance(segment, bool)
    if not (number and math.isfinite(segment) and segment > 0):
        raise ScenarioError("arguments", "segment: must be a finite number of seconds > 0")
    for name, value, low, high in (
        ("max_evaluations", max_evaluations, 1, EVALUATIONS_LIMIT),
        ("threads", threads, 0, MAX_THREADS),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ScenarioError("arguments", f"{name}: must be an integer from {low} to {high}")


def _feasible(free: Sequence[str], values: Mapping[str, float]) -> tuple[list[str], dict[str, str]]:
    """The free parameters whose bounds leave room: a Coulomb level under a held static level
    of zero is zero, held."""
    held = {
        name: "held at 0: the static level over it is 0 and held"
        for name in free
        if name.startswith("coulomb.")
        and f"max_static.{name.split('.')[1]}" not in free
        and values[f"max_static.{name.split('.')[1]}"] <= 0
    }
    return [n for n in free if n not in held], held


def _fit(
    runs: Sequence[Experiment],
    base: Mapping[str, Any],
    free: Sequence[str],
    values: Mapping[str, float],
    segments: Sequence[Any],
    previous: _Round | None,
    max_evaluations: int,
    threads: int,
) -> _Round:
    """One round: the first pass on the first round (it sets the weights), the robust pass,
    the covariance."""
    coordinates = _Coordinates(tuple(free), dict(values))
    problem = Problem(runs, base, coordinates, segments, threads)
    z0 = coordinates.start(values)
    problem.set_scale(z0)
    smooth = Problem(runs, _smooth(base), coordinates, segments, threads)
    smooth.scale = problem.scale
    x = z0 / problem.scale
    if previous is None:
        x = _first_pass(problem, smooth, x, max_evaluations)
        weights = _residual_weights(problem, x)
    else:
        weights = previous.weights
    problem.weights = smooth.weights = weights
    x = _least_squares(problem, x, max_evaluations, robust=True)
    # The errors come from the continuous friction's Jacobian at the estimate where that
    # model fits about as well: the stick branch's cost is rugged at the scale of a sub-step,
    # and its own finite differences see the ruggedness as curvature (errors several times too
    # small over noise seeds, docs/identification.md).
    own, continuous = _squares(problem, x), _squares(smooth, x)
    errors_from = "continuous friction" if continuous <= SURROGATE_MATCH * own else "own"
    info, cov_x = covariance(smooth if errors_from != "own" else problem, x, CORRELATION_WINDOW)
    a = coordinates.to_physical() * problem.scale[None, :]
    return _Round(
        free=list(free),
        values=coordinates.values(x * problem.scale),
        weights=weights,
        info=info,
        cov=a @ cov_x @ a.T,
        errors_from=errors_from,
        evaluations=problem.evaluations + smooth.evaluations,
    )


def _estimates(
    names: Sequence[str],
    values: Mapping[str, float],
    start: Mapping[str, float],
    prior: Mapping[str, float],
    flags: Mapping[str, str],
    result: _Round | None,
) -> list[Estimate]:
    """One estimate per name: the last round's standard error for a parameter it fitted and
    did not flag; the scenario's value and the reason for the others."""
    out = []
    for name in dict.fromkeys(names):
        if result is not None and name in result.free and name not in flags:
            k = result.free.index(name)
            se = float(math.sqrt(max(result.cov[k, k], 0.0)))
            out.append(Estimate(name, values[name], se, start[name], True))
        else:
            reason = flags.get(name, "fixed")
            out.append(Estimate(name, prior[name], math.nan, start[name], False, reason))
    return out


def _warnings(fits: Sequence[float]) -> list[str]:
    """What the fit of the simulated rates says about the identified plant."""
    out = []
    for axis, fit in zip(AXES, fits, strict=True):
        if not math.isfinite(fit):
            out.append(f"{axis}: the axis does not move in the logs, its parameters are a guess")
        elif fit < 0:
            out.append(
                f"{axis}: the identified plant follows the logged rate worse than its mean does "
                f"(fit {fit:.0f} %): the logs may not excite the axis, or the model not fit it"
            )
    return out


def _first_pass(problem: Problem, smooth: Problem, x0: Array, max_evaluations: int) -> Array:
    """Plain least squares with each axis weighted by its rate's spread, with the plant's own
    friction from ``x0`` and from the continuous friction's fit; the better of the two. The
    continuous friction's cost is smooth, so it gets past the small pits of the stick branch's;
    it is no start at all where the log sticks often (its axes creep instead), which the
    direct start covers."""
    problem.weights = smooth.weights = _spread_weights(problem.experiments)
    direct = _least_squares(problem, x0, max_evaluations, robust=False)
    through = _least_squares(smooth, x0, max_evaluations, robust=False)
    through = _least_squares(problem, through, max_evaluations, robust=False)
    return min((direct, through), key=lambda x: _squares(problem, x))


def _squares(problem: Problem, x: Array) -> float:
    r = problem.residual(x)
    return float(r @ r)


def _least_squares(problem: Problem, x0: Array, max_evaluations: int, *, robust: bool) -> Array:
    from scipy.optimize import least_squares

    lower, upper = (b / problem.scale for b in problem.coordinates.bounds())
    x0 = np.clip(x0, lower, upper)
    result = least_squares(
        problem.residual,
        x0,
        jac=problem.jacobian_callable(),
        bounds=(lower, upper),
        method="trf",
        loss="soft_l1" if robust else "linear",
        f_scale=ROBUST_SCALE if robust else 1.0,
        max_nfev=max_evaluations,
        x_scale=1.0,
    )
    return np.asarray(result.x)


def _smooth(plant: Mapping[str, Any]) -> dict[str, Any]:
    """The plant with the continuous friction (``tanh`` over :data:`SMOOTHING` of the stick
    band)."""
    friction = dict(plant.get("friction") or {})
    band = friction.get("stick_band", _core.defaults()["plant"]["friction"]["stick_band"])
    # Fixed sub-steps: the narrow tanh is stiff, and RK4 over a whole coarse sample is not
    # stable on it.
    smooth = {"model": "smooth", "smoothing": band * SMOOTHING}
    return {**plant, "stepping": "fixed", "friction": {**friction, **smooth}}


def _spread_weights(runs: Sequence[Experiment]) -> Array:
    """Per experiment and axis, one over the spread of the measured rate (a still axis: one)."""
    spread = np.array([np.std(r.rates, axis=1) for r in runs])
    return np.asarray(1.0 / np.where(spread > 0, spread, 1.0))


def _residual_weights(problem: Problem, x: Array) -> Array:
    """Per experiment and axis, one over the robust spread of the unweighted residual at ``x``."""
    saved = problem.weights
    problem.weights = np.ones_like(saved)
    blocks = problem.residual_blocks(x * problem.scale)
    problem.weights = saved
    weights = np.ones_like(saved)
    for e in range(len(problem.experiments)):
        own = [b for b, s in zip(blocks, problem.segments, strict=True) if s.experiment == e]
        joined = np.concatenate(own, axis=1)
        for axis in range(3):
            spread = robust_spread(joined[axis])
            fallback = float(np.std(joined[axis]))
            weights[e, axis] = 1.0 / (spread if spread > 0 else fallback if fallback > 0 else 1.0)
    return weights


def _flags(
    free: Sequence[str], values: Mapping[str, float], info: Array, cov: Array
) -> dict[str, str]:
    """The parameters the data cannot identify, each with its reason (module docs)."""
    flags: dict[str, str] = {}
    null = null_directions(info)
    if null.size:
        # A parameter's share of the directions without information: its unit vector's
        # squared projection on them (any basis of a repeated eigenvalue gives the same).
        share = np.sum(null**2, axis=1)
        column = np.sqrt(np.maximum(np.diag(info), 0.0))
        for i in np.flatnonzero(share > NULL_SHARE):
            name = free[int(i)]
            if column[i] <= math.sqrt(NEAR_SINGULAR) * column.max():
                flags[name] = "the data do not depend on it"
                continue
            partners = [
                free[int(j)]
                for j in np.argsort(-np.abs(null @ null[i]))
                if j != i and abs(null[j] @ null[i]) > NULL_SHARE * share[i]
            ]
            flags[name] = "the data cannot tell it from " + (", ".join(partners[:3]) or "the rest")
    for k, name in enumerate(free):
        if name in flags:
            continue
        se = math.sqrt(max(cov[k, k], 0.0))
        relative = se / abs(values[name]) if values[name] else math.inf
        if not relative <= MAX_RELATIVE_ERROR:
            flags[name] = (
                f"relative standard error {relative:.0%} (over {MAX_RELATIVE_ERROR:.0%})"
                if math.isfinite(relative)
                else "its value is 0 within the standard error"
            )
    return flags


def simulate_segments(
    runs: Sequence[Experiment], plant: Mapping[str, Any], segment: float = SEGMENT
) -> list[Array]:
    """Per experiment, the rates simulated with ``plant``, each segment from its measured start
    (3, n; a segment's first sample is the measured one). A segment the plant cannot run is a
    :class:`ScenarioError` naming the log, the time and the core's reason."""
    coordinates = _Coordinates((), values_of(plant))
    problem = Problem(runs, plant, coordinates, segments_of(runs, segment))
    simulated = problem.simulate(np.zeros(0))
    out = [np.array(r.rates, copy=True) for r in runs]
    for s, rates in zip(problem.segments, simulated, strict=True):
        if isinstance(rates, str):
            run = runs[s.experiment]
            raise ScenarioError(
                run.source,
                f"the identified plant cannot run the logged torques from t = "
                f"{run.time[s.first]:g} s: {rates}",
            )
        out[s.experiment][:, s.first + 1 : s.last + 1] = rates
    return out
