"""Identification of a gimbal's frame inertias and friction (eqs. 1-2, per axis) from logged
experiments, by output error through the core's own simulation.

An experiment is a log of the motor torque (held over each sample, as the loop holds it), the
joint angles and the joint rates per axis, uniformly sampled. The fit:

1. **Segments.** Each experiment is cut into segments of ``segment`` seconds. A segment is run
   open loop (``_core.simulate_open_loop``) from the angles and rates measured at its start under
   the logged torques; the residual is the simulated minus the measured rate after every sample.
   Rates, not angles: the plant's viscous friction makes a rate error die out, where an angle
   error from one bad sample would last the segment; the measured angles set each start.
2. **Start** (:func:`equation_error`): per axis, the least-squares solution of
   ``τ = J θ̈ + kv θ̇ + Fc sgn θ̇`` over the samples where the axis moves, every term averaged over
   :data:`START_WINDOW` seconds (the averaged difference of the rates is the acceleration); it sets
   the axis inertia, ``kv`` and ``Fc`` to start from, and reveals logs whose scale is implausible
   (:data:`PLAUSIBLE_INERTIA`: torques in mN·m, rates in degrees) or whose signs disagree; those are
   refused, not fitted.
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
   ``JᵀJ`` (scaled by the parameters) whose eigenvalue is below :data:`NEAR_SINGULAR` of the
   largest (the data cannot tell it from the parameters named beside it). Flagged parameters keep
   their starting value (the scenario's) and the others are fitted again without them, until no
   new flag appears.

Which parameters enter the model: the paper's G and H (eqs. 8-9) depend on the frame inertias only
through ``JRxx``, ``JPyy``, ``JYzz``, ``JRyy - JRzz`` and ``JYyy - JYxx``; with ``model = "paper"``
the default set fits ``JRxx, JPyy, JYzz`` and ``JRyy, JYyy`` with ``JRzz, JYxx`` held (so those two
fit the differences), and ``JPxx, JPzz`` never enter. The rigid-body model fits all nine. Every
axis fits ``max_static``, ``coulomb``, ``viscous`` and ``stribeck`` (``α1`` of eq. 2, in the unit
of ``friction.form``). Base motion is not part of the fit: an experiment on a moving base is refused
by :func:`identify` (log it on a still base).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import ScenarioError
from .ident_data import (
    FRICTION,
    INERTIAS,
    PAPER_INERTIAS,
    RIGID_AXIS_INERTIAS,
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
from .simulate import AXES

__all__ = [
    "FRICTION",
    "INERTIAS",
    "NEAR_SINGULAR",
    "Estimate",
    "Experiment",
    "Identification",
    "equation_error",
    "experiment",
    "from_log",
    "identify",
    "parameter_names",
    "plant_with",
    "values_of",
]

Array = npt.NDArray[np.float64]

#: Length of the segments each experiment is cut into, s.
SEGMENT = 2.0
#: Averaging window of the equation-error start, s.
START_WINDOW = 0.02
#: An axis counts as moving where its rate exceeds this, rad/s (five stick bands of the default
#: reading, docs/readings.md).
MOVING_RATE = 0.05
#: Fewest moving samples an axis needs for an equation-error start and the scale checks.
MIN_MOVING = 50
#: Axis inertias a gimbal may have, kg·m² (a pocket gimbal's camera to a vehicle turret):
#: outside, the log's units are suspect and the fit is refused.
PLAUSIBLE_INERTIA = (1e-6, 1.0)
#: Range of the ratio between the logged rates and the derivative of the logged angles that
#: counts as consistent units.
RATE_RATIO = (0.5, 2.0)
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
#: Function evaluations per ``least_squares`` pass.
MAX_EVALUATIONS = 60
#: Rounds of fitting again without the newly flagged parameters.
MAX_ROUNDS = 4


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
        Names to fit (default :func:`parameter_names` of the plant); ``fixed`` removes names.
    segment
        Seconds per simulated segment (module docs).
    threads
        Simulations in parallel (0: all cores).
    """
    runs = [experiments] if isinstance(experiments, Experiment) else list(experiments)
    if not runs:
        raise ScenarioError("arguments", "experiments: at least one")
    base = dict(plant or {})
    if base.get("model", "paper") not in ("paper", "rigid_body"):
        raise ScenarioError("arguments", "plant.model: must be paper or rigid_body")
    names = list(parameters) if parameters is not None else parameter_names(base)
    allowed = [*INERTIAS, *(f"{k}.{a}" for a in AXES for k in FRICTION)]
    for name in [*names, *fixed]:
        if name not in allowed:
            raise ScenarioError(
                "arguments", f"parameters: unknown {name!r}; allowed: {', '.join(allowed)}"
            )
    if not math.isfinite(segment) or segment <= 0:
        raise ScenarioError("arguments", "segment: must be a finite number of seconds > 0")
    if isinstance(max_evaluations, bool) or not 1 <= max_evaluations <= 10_000:
        raise ScenarioError("arguments", "max_evaluations: an integer from 1 to 10000")
    free = [n for n in dict.fromkeys(names) if n not in fixed]
    start = equation_error(runs, base, values_of(base))
    segments = segments_of(runs, segment)
    lags = max(round(CORRELATION_WINDOW / runs[0].sample_time), 0)
    flags: dict[str, str] = {}
    values, evaluations = dict(start), 0
    cov_phys = np.zeros((0, 0))
    errors_from = "none"
    weights: Array | None = None
    for _ in range(MAX_ROUNDS):
        if not free:
            break
        coordinates = _Coordinates(tuple(free), dict(values))
        problem = Problem(runs, base, coordinates, segments, threads)
        z0 = coordinates.start(values)
        problem.set_scale(z0)
        smooth = Problem(runs, _smooth(base), coordinates, segments, threads)
        smooth.scale = problem.scale
        if weights is None:
            x = _first_pass(problem, smooth, z0 / problem.scale, max_evaluations)
            weights = _residual_weights(problem, x)
        else:
            x = z0 / problem.scale
        problem.weights = smooth.weights = weights
        x = _least_squares(problem, x, max_evaluations, robust=True)
        values = coordinates.values(x * problem.scale)
        # The errors come from the continuous friction's Jacobian at the estimate where that
        # model fits about as well: the stick branch's cost is rugged at the scale of a
        # sub-step, and its own finite differences see the ruggedness as curvature (errors
        # several times too small over noise seeds, docs/identification.md).
        own, continuous = _squares(problem, x), _squares(smooth, x)
        errors_from = "continuous friction" if continuous <= SURROGATE_MATCH * own else "own"
        _, info, cov_x, _ = covariance(smooth if errors_from != "own" else problem, x, lags)
        evaluations += problem.evaluations + smooth.evaluations
        a = coordinates.to_physical() * problem.scale[None, :]
        cov_phys = a @ cov_x @ a.T
        new = _flags(free, values, info, cov_phys)
        if not new:
            break
        flags.update(new)
        for name in new:
            values[name] = start[name]
        free = [n for n in free if n not in new]
    estimates = []
    for name in dict.fromkeys([*names]):
        if name in free:
            se = float(math.sqrt(max(cov_phys[free.index(name), free.index(name)], 0.0)))
            estimates.append(Estimate(name, values[name], se, start[name], True))
        else:
            reason = flags.get(name, "held (fixed)")
            estimates.append(Estimate(name, values[name], math.nan, start[name], False, reason))
    identified = plant_with(base, values)
    simulated = simulate_segments(runs, identified, segment)
    fits, rms = fit_rms(runs, simulated)
    summary = {
        "fit": fits,
        "residual_rms": rms,
        "evaluations": evaluations,
        "segment": segment,
        "errors_from": errors_from,
    }
    return Identification(identified, estimates, runs, simulated, summary)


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
    (3, n; a segment's first sample is the measured one)."""
    coordinates = _Coordinates((), values_of(plant))
    problem = Problem(runs, plant, coordinates, segments_of(runs, segment))
    simulated = problem.simulate(np.zeros(0))
    if simulated is None:
        raise ScenarioError("plant", "the identified plant does not run the logged torques")
    out = [np.array(r.rates, copy=True) for r in runs]
    for s, rates in zip(problem.segments, simulated, strict=True):
        out[s.experiment][:, s.first + 1 : s.last + 1] = rates
    return out


def equation_error(
    runs: Sequence[Experiment], plant: Mapping[str, Any], values: Mapping[str, float]
) -> dict[str, float]:
    """``values`` with each moving axis's inertia, ``kv`` and ``Fc`` (and ``Fm`` in the same
    ratio to ``Fc`` as before) from the equation error (module docs). Refuses a log whose scale
    is implausible: an axis inertia outside :data:`PLAUSIBLE_INERTIA` or of the wrong sign, or
    rates that are not the derivative of the angles within :data:`RATE_RATIO`."""
    out = dict(values)
    paper = plant.get("model", "paper") == "paper"
    for axis, name in enumerate(AXES):
        rows = [_averaged(r, axis) for r in runs]
        acc, rate, torque, slope = (np.concatenate([row[k] for row in rows]) for k in range(4))
        moving = np.abs(rate) > MOVING_RATE
        if moving.sum() < MIN_MOVING:
            continue
        source = runs[0].source
        ratio = float(rate[moving] @ slope[moving] / max(slope[moving] @ slope[moving], 1e-300))
        if not RATE_RATIO[0] <= ratio <= RATE_RATIO[1]:
            raise ScenarioError(
                source,
                f"rates_{name}: {ratio:.3g} times the derivative of angles_{name} (both must be "
                "in radians, rad/s; degrees against radians give 57.3)",
            )
        design = np.column_stack([acc[moving], rate[moving], np.sign(rate[moving])])
        inertia, viscous, coulomb = np.linalg.lstsq(design, torque[moving], rcond=None)[0]
        if inertia <= 0:
            raise ScenarioError(
                source,
                f"torque_{name}: the torque and the acceleration it causes have opposite signs "
                "(the torque's sign convention differs from the rates')",
            )
        low, high = PLAUSIBLE_INERTIA
        if not low <= inertia <= high:
            raise ScenarioError(
                source,
                f"torque_{name}: the log gives an axis inertia of {inertia:.3g} kg·m², outside "
                f"the plausible {low:g} to {high:g} (torques must be in N·m, rates in rad/s)",
            )
        group = (PAPER_INERTIAS[axis],) if paper else RIGID_AXIS_INERTIAS[axis]
        factor = float(inertia) / sum(out[g] for g in group)
        for g in group:
            out[g] *= factor
        ratio_static = (
            out[f"max_static.{name}"] / out[f"coulomb.{name}"]
            if out[f"coulomb.{name}"] > 0
            else 1.0
        )
        out[f"viscous.{name}"] = max(float(viscous), 0.0)
        out[f"coulomb.{name}"] = max(float(coulomb), 0.0)
        out[f"max_static.{name}"] = out[f"coulomb.{name}"] * ratio_static
    return out


def _averaged(run: Experiment, axis: int) -> tuple[Array, Array, Array, Array]:
    """Over windows of :data:`START_WINDOW` starting at every sample: the mean acceleration
    (the rates' difference over the window), the mean rate and torque, and the angles' mean
    slope."""
    dt = run.sample_time
    w = max(round(START_WINDOW / dt), 1)
    rate, angle, torque = run.rates[axis], run.angles[axis], run.torque[axis]
    if rate.size <= w + 1:
        empty = np.zeros(0)
        return empty, empty, empty, empty
    acc = (rate[w:] - rate[:-w]) / (w * dt)
    slope = (angle[w:] - angle[:-w]) / (w * dt)

    def mean(x: Array) -> Array:
        c = np.concatenate([[0.0], np.cumsum(x)])
        return np.asarray((c[w:] - c[:-w]) / w)

    return acc, mean(rate)[: acc.size], mean(torque)[: acc.size], slope
