"""The start of an identification and the checks before it (:mod:`gimbalctl.identification`):
the equation error per axis, and the refusal of logs whose scale or content cannot be fitted."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from .errors import ScenarioError
from .ident_data import PAPER_INERTIAS, RIGID_AXIS_INERTIAS, Experiment
from .paper import AXES

Array = npt.NDArray[np.float64]

#: Averaging window of the equation-error start, s.
START_WINDOW = 0.02
#: An axis counts as moving where its rate exceeds this, rad/s (five stick bands of the default
#: reading, docs/readings.md).
MOVING_RATE = 0.05
#: Fewest moving samples an axis needs for an equation-error start and the scale checks, in
#: each direction for the start.
MIN_MOVING = 50
#: Axis inertias a gimbal may have, kg·m² (a pocket gimbal's camera to a vehicle turret):
#: outside, the log's units are suspect and the fit is refused.
PLAUSIBLE_INERTIA = (1e-6, 1.0)
#: Range of the ratio between the logged rates and the derivative of the logged angles that
#: counts as consistent units.
RATE_RATIO = (0.5, 2.0)
#: Largest condition number of the equation error's design (columns scaled to unit norm) that
#: still gives a start; above it (an axis at nearly one speed) the axis starts from the scenario.
MAX_CONDITION = 1e4
#: Largest |roll angle| of a log, rad: at ±π/2 both models' inertia matrices are singular.
ROLL_LIMIT = 0.49 * math.pi


def check_runs(runs: Sequence[Experiment]) -> None:
    """Refuses, naming the log and the column: a log in which no axis moves, a roll angle at
    gimbal lock, rates that are not the derivative of the angles within :data:`RATE_RATIO`,
    and an axis whose equation error gives an inertia of the wrong sign or outside
    :data:`PLAUSIBLE_INERTIA` (torques in mN·m, a sign convention that differs)."""
    for run in runs:
        roll = np.abs(run.angles[0])
        if roll.max() >= ROLL_LIMIT:
            k = int(np.argmax(roll >= ROLL_LIMIT))
            raise ScenarioError(
                run.source,
                f"angles_roll: {run.angles[0, k]:.4g} rad at t = {run.time[k]:g} s, at or past "
                "the ±π/2 where the model's inertia matrix is singular (angles in degrees?)",
            )
        if not any(np.abs(run.rates[axis]).max() > MOVING_RATE for axis in range(3)):
            raise ScenarioError(
                run.source,
                f"no axis moves faster than {MOVING_RATE:g} rad/s: nothing to identify from",
            )
        for axis, name in enumerate(AXES):
            acc, rate, torque, slope = _averaged(run, axis)
            moving = np.abs(rate) > MOVING_RATE
            if moving.sum() < MIN_MOVING:
                continue
            ratio = float(
                rate[moving] @ slope[moving] / max(float(slope[moving] @ slope[moving]), 1e-300)
            )
            if not RATE_RATIO[0] <= ratio <= RATE_RATIO[1]:
                raise ScenarioError(
                    run.source,
                    f"rates_{name}: {ratio:.3g} times the derivative of angles_{name} (both must "
                    "be in radians, rad/s; degrees against radians give 57.3)",
                )
            fitted = _regression(acc[moving], rate[moving], torque[moving])
            if fitted is None:
                continue
            inertia = fitted[0]
            if inertia <= 0:
                raise ScenarioError(
                    run.source,
                    f"torque_{name}: the torque and the acceleration it causes have opposite "
                    "signs (the torque's sign convention differs from the rates')",
                )
            low, high = PLAUSIBLE_INERTIA
            if not low <= inertia <= high:
                raise ScenarioError(
                    run.source,
                    f"torque_{name}: the log gives an axis inertia of {inertia:.3g} kg·m², "
                    f"outside the plausible {low:g} to {high:g} (torques must be in N·m, rates "
                    "in rad/s)",
                )


def equation_error(
    runs: Sequence[Experiment],
    plant: Mapping[str, object],
    values: Mapping[str, float],
    free: Sequence[str],
) -> dict[str, float]:
    """``values`` with the free inertias, ``kv``, ``Fc`` and ``Fm`` of each axis that moves
    both ways from the equation error over all experiments: the axis inertia shared among its
    free frame inertias in their proportions, ``Fm`` in its old ratio to ``Fc`` but at most the
    largest logged torque. An axis whose design is degenerate (:data:`MAX_CONDITION`) keeps
    the values given."""
    out = dict(values)
    paper = plant.get("model", "paper") == "paper"
    for axis, name in enumerate(AXES):
        rows = [_averaged(r, axis) for r in runs]
        acc, rate, torque, _ = (np.concatenate([row[k] for row in rows]) for k in range(4))
        moving = np.abs(rate) > MOVING_RATE
        both_ways = min((rate[moving] > 0).sum(), (rate[moving] < 0).sum()) >= MIN_MOVING
        fitted = _regression(acc[moving], rate[moving], torque[moving]) if both_ways else None
        if fitted is None or fitted[0] <= 0:
            continue
        inertia, viscous, coulomb = fitted
        group = (PAPER_INERTIAS[axis],) if paper else RIGID_AXIS_INERTIAS[axis]
        held = sum(out[g] for g in group if g not in free)
        moved = sum(out[g] for g in group if g in free)
        if moved > 0 and inertia > held:
            for g in group:
                if g in free:
                    out[g] *= (inertia - held) / moved
        fm, fc = f"max_static.{name}", f"coulomb.{name}"
        ratio = out[fm] / out[fc] if out[fc] > 0 else 1.0
        largest = float(max(np.abs(r.torque[axis]).max() for r in runs))
        if f"viscous.{name}" in free:
            out[f"viscous.{name}"] = max(viscous, 0.0)
        if fc in free:
            out[fc] = min(max(coulomb, 0.0), largest, out[fm] if fm not in free else math.inf)
        if fm in free:
            out[fm] = max(min(out[fc] * ratio, largest), out[fc])
    return out


def _regression(acc: Array, rate: Array, torque: Array) -> tuple[float, float, float] | None:
    """``(J, kv, Fc)`` of ``τ = J θ̈ + kv θ̇ + Fc sgn θ̇`` by least squares, or ``None`` when
    the design's condition number (columns scaled to unit norm) exceeds :data:`MAX_CONDITION`."""
    design = np.column_stack([acc, rate, np.sign(rate)])
    norms = np.linalg.norm(design, axis=0)
    if np.any(norms == 0) or np.linalg.cond(design / norms) > MAX_CONDITION:
        return None
    solution = np.linalg.lstsq(design, torque, rcond=None)[0]
    return float(solution[0]), float(solution[1]), float(solution[2])


def _averaged(run: Experiment, axis: int) -> tuple[Array, Array, Array, Array]:
    """Over windows of :data:`START_WINDOW` starting at every sample: the mean acceleration
    (the rates' difference over the window), the mean rate and torque, and the mean slope of
    the unwrapped angles."""
    dt = run.sample_time
    w = max(round(START_WINDOW / dt), 1)
    rate, angle, torque = run.rates[axis], np.unwrap(run.angles[axis]), run.torque[axis]
    if rate.size <= w + 1:
        empty = np.zeros(0)
        return empty, empty, empty, empty
    acc = (rate[w:] - rate[:-w]) / (w * dt)
    slope = (angle[w:] - angle[:-w]) / (w * dt)

    def mean(x: Array) -> Array:
        c = np.concatenate([[0.0], np.cumsum(x)])
        return np.asarray((c[w:] - c[:-w]) / w)

    return acc, mean(rate)[: acc.size], mean(torque)[: acc.size], slope
