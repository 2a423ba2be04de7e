"""What it takes to get the paper's numbers: a grid search over the open readings.

Our Tables 2-5 are far from the published ones. This module asks which combination of the
readings the paper leaves open, and of the differentiator speed, comes closest to them:

- the viscous friction coefficient kv (Table 1 prints 0.5 N·m/(rad/s), implausibly large for a
  gimbal bearing),
- whether d_t enters as a torque or as an acceleration,
- the friction law (stick-slip or smooth; Karnopp is left out, see :data:`FRICTION_MODELS`),
- g32 = JYzz sin θR (eq. 5) or cos θR (the list under eq. 8),
- the speeds (r1, r2) of the two-stage differentiator of the sliding-mode controllers (PID has
  none).

Every combination runs sine tracking for the paper's four controllers (PID, SMC, FTSMC,
NNFTSMC; GFTSMC has no published numbers and is not run) with the controller tables of the
scenario given, so tuned tables can be passed in. The distance to the paper is the mean over the
cells of both tables of an experiment (4 controllers × 3 axes × 2 tables) of |log10(ours /
paper)|, a cell counting at most :data:`DIVERGED_DISTANCE` decades, which is also what a
diverged or stopped run counts. The :data:`LOCKING_CANDIDATES` combinations closest to Tables 2-3
then run attitude locking, for their distance to Tables 4-5. For every run the paper's ordering
claim is checked cell by cell: NNFTSMC lowest of the four (:data:`gimbalctl.paper.CLAIMED_ORDER`).

Only the true plant changes with a reading; the controllers keep the nominal model of their
tables. A ``bandwidth`` in a baseline table is resolved (:func:`gimbalctl.baselines.resolve`) for
each variant's own plant, as a run of that scenario would be: the switching gain covers the
friction and disturbance of the plant the controller meets. All runs of an experiment go to
:func:`gimbalctl._core.batch_gains`, one call per set of resolved controller tables (variants
that resolve alike share a call).
"""

from __future__ import annotations

import json
import math
import time as clock
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from itertools import product
from typing import Any

import numpy as np

from . import _core, baselines, paper
from .scenario import Scenario
from .tune import ERROR_BOUND

VISCOUS: tuple[float, ...] = (0.5, 0.05, 0.005)
"""Viscous friction kv, N·m/(rad/s): Table 1 as printed, and ten and a hundred times less. At
0.5 the viscous time constant J/kv of the axes is 22-86 ms and at π rad/s (the sine reference's
peak rate) the viscous torque is 26 times Fm; 0.005 is a plausible bearing friction."""

DISTURBANCE_INPUTS: tuple[str, ...] = ("torque", "acceleration")
"""How d_t enters the plant (``plant.platform.disturbance_input``): a torque in N·m beside the
motor torque, or an acceleration in rad/s² added to ẋ2; the paper gives no unit."""

FRICTION_MODELS: tuple[str, ...] = ("stick_slip", "smooth")
"""Friction law (``plant.friction.model``): eq. (1) with a stuck state, or eq. (2) with tanh
instead of sgn and no stick branch. The Karnopp reading (eq. 1 without a stuck state) is left
out: on the bundled sine tracking it moved no axis's IAE by more than 1 % from stick-slip, nor any
distance by more than 0.002 decades, and it would add half to the run time."""

G32_READINGS: tuple[str, ...] = ("sin", "cos")
"""``plant.platform.g32``: JYzz sin θR as eq. (5) derives it, or cos θR as printed under eq. (8)."""

DIFFERENTIATOR_SPEEDS: tuple[tuple[float, float], ...] = (
    (20.0, 50.0),
    (40.0, 100.0),
    (160.0, 400.0),
)
"""Speeds (r1, r2) of the two differentiator stages of every sliding-mode controller: the
paper's (40, 100), half as fast, and four times as fast (same ratio r2/r1). Slower lags the
reference's derivatives more and filters more. (10, 25) was tried: it multiplied the
sliding-mode controllers' IAE by up to 6 against (40, 100) and is not searched."""

DIVERGED_DISTANCE = 3.0
"""Distance of one cell, in decades, when the run diverged or stopped; also the most any cell
counts, so that one wild value cannot outweigh the rest."""

LOCKING_CANDIDATES = 8
"""How many combinations, closest to Tables 2-3 first, also run attitude locking."""

FIT_DISTANCE = math.log10(2.0)
"""A combination fits a pair of tables when its distance is at most this: on average within a
factor 2 per cell."""

SINE_TABLES = (2, 3)
"""Tables of sine tracking (IAE and ISE sums)."""

LOCKING_TABLES = (4, 5)
"""Tables of attitude locking (IAE and ISE sums)."""

Metrics = dict[str, list[float]]
"""One run's per-axis metrics: ``iae_sum`` and ``ise_sum`` (roll, pitch, yaw)."""

Speeds = tuple[float, float]
"""Differentiator speeds (r1, r2)."""


@dataclass(frozen=True)
class Reading:
    """One reading of the plant: the scenario's plant with these four fields replaced."""

    viscous: float
    disturbance_input: str
    friction_model: str
    g32: str

    def plant_changes(self) -> dict[str, Any]:
        """The tables to merge into a scenario's plant (:meth:`Scenario.with_changes`)."""
        return {
            "friction": {"viscous": self.viscous, "model": self.friction_model},
            "platform": {"g32": self.g32, "disturbance_input": self.disturbance_input},
        }


@dataclass(frozen=True)
class Combination:
    """One point of the grid: a plant reading and the differentiator speeds (r1, r2)."""

    reading: Reading
    differentiator: Speeds

    def controller_changes(self) -> dict[str, Any]:
        """The table to merge into every sliding-mode controller's table."""
        first, second = self.differentiator
        return {"differentiator": {"speed_first": first, "speed_second": second}}

    def label(self) -> str:
        """A short name: ``kv=0.05, d_t torque, smooth, g32 sin, TD (40, 100)``."""
        r = self.reading
        first, second = self.differentiator
        return (
            f"kv={r.viscous:g}, d_t {r.disturbance_input}, {r.friction_model}, g32 {r.g32}, "
            f"TD ({first:g}, {second:g})"
        )


@dataclass(frozen=True)
class Grid:
    """The values searched along each dimension (defaults: the full grid)."""

    viscous: tuple[float, ...] = VISCOUS
    disturbance_input: tuple[str, ...] = DISTURBANCE_INPUTS
    friction_model: tuple[str, ...] = FRICTION_MODELS
    g32: tuple[str, ...] = G32_READINGS
    differentiator: tuple[Speeds, ...] = DIFFERENTIATOR_SPEEDS

    def readings(self) -> list[Reading]:
        """Every plant reading of the grid (all dimensions but the differentiator)."""
        return [
            Reading(kv, d_t, model, g32)
            for kv, d_t, model, g32 in product(
                self.viscous, self.disturbance_input, self.friction_model, self.g32
            )
        ]


GRID = Grid()
"""The full grid: 3 kv × 2 d_t inputs × 2 friction laws × 2 g32 × 3 differentiator speeds = 72
combinations on 24 plant variants."""


@dataclass
class Fit:
    """One combination's runs and distances.

    ``sine`` and ``locking`` map controller → metrics (``None``: diverged or stopped);
    ``locking`` is empty and its distance and count ``None`` unless the combination was among
    the candidates of :func:`search`. ``*_lowest`` count the cells (of 6) where NNFTSMC is lowest.
    """

    combination: Combination
    sine_distance: float
    sine_lowest: int
    sine: dict[str, Metrics | None]
    locking_distance: float | None = None
    locking_lowest: int | None = None
    locking: dict[str, Metrics | None] = field(default_factory=dict)


@dataclass
class FitResult:
    """The search: the grid, every combination closest to Tables 2-3 first, and its cost."""

    grid: Grid
    fits: list[Fit]
    runs: int
    seconds: float

    @property
    def closest(self) -> Fit:
        """The combination closest to Tables 2-3."""
        return self.fits[0]

    @property
    def checked(self) -> list[Fit]:
        """The combinations that also ran attitude locking."""
        return [f for f in self.fits if f.locking_distance is not None]

    def to_json(self) -> dict[str, Any]:
        """Plain data for results.json (every number finite; diverged runs are ``None``)."""
        return {
            "grid": asdict(self.grid),
            "diverged_distance": DIVERGED_DISTANCE,
            "fit_distance": FIT_DISTANCE,
            "runs": self.runs,
            "seconds": self.seconds,
            "fits": [
                {
                    "combination": asdict(f.combination),
                    "label": f.combination.label(),
                    "sine_distance": f.sine_distance,
                    "sine_nnftsmc_lowest_cells": f.sine_lowest,
                    "locking_distance": f.locking_distance,
                    "locking_nnftsmc_lowest_cells": f.locking_lowest,
                    "sine": f.sine,
                    "locking": f.locking,
                }
                for f in self.fits
            ],
        }


def cell_distance(ours: float | None, published: float) -> float:
    """|log10(ours / published)| in decades, at most :data:`DIVERGED_DISTANCE`; a diverged run
    (``None``) or a value that is not positive (an axis that never moved) counts
    :data:`DIVERGED_DISTANCE`."""
    if ours is None or not ours > 0.0:
        return DIVERGED_DISTANCE
    return min(abs(math.log10(ours / published)), DIVERGED_DISTANCE)


def _value(run: Metrics | None, metric: str, axis: int) -> float | None:
    return None if run is None else run[metric][axis]


def distance(runs: Mapping[str, Metrics | None], tables: Sequence[int]) -> float:
    """Mean :func:`cell_distance` over every cell (controller × axis) of ``tables`` (numbers of
    :data:`gimbalctl.paper.TABLES`); ``runs`` maps each of the paper's controllers to its
    metrics, ``None`` if it diverged."""
    cells = []
    for number in tables:
        _, metric, published = paper.TABLES[number]
        for label, values in published.items():
            for axis, value in enumerate(values):
                cells.append(cell_distance(_value(runs[label], metric, axis), value))
    return float(np.mean(cells))


def nnftsmc_lowest(runs: Mapping[str, Metrics | None], tables: Sequence[int]) -> int:
    """The number of cells (table × axis) where NNFTSMC is strictly lower than each other
    controller of the paper; a diverged run counts as infinitely high."""
    count = 0
    for number in tables:
        metric = paper.TABLES[number][1]
        for axis in range(3):
            value = {}
            for label in paper.CLAIMED_ORDER:
                v = _value(runs[label], metric, axis)
                value[label] = math.inf if v is None else v
            count += all(value["NNFTSMC"] < value[c] for c in paper.CLAIMED_ORDER[1:])
    return count


_Key = tuple[str, Speeds | None]
"""A run within one variant: controller label and differentiator speeds (``None`` for PID)."""


def _key(scenario: Scenario, label: str, speeds: Speeds) -> _Key:
    sliding = scenario.controllers[label]["kind"] != "pid"
    return (label, speeds if sliding else None)


def _tables(
    scenario: Scenario, reading: Reading, speeds: Sequence[Speeds]
) -> dict[_Key, dict[str, Any]]:
    """The resolved controller tables of one variant: each controller of the paper once per
    speed pair (PID, which has no differentiator, once)."""
    changed = scenario.with_changes(plant=reading.plant_changes())
    tables = {}
    for label, pair in product(paper.CONTROLLERS, speeds):
        key = _key(scenario, label, pair)
        if key in tables:
            continue
        change = {} if key[1] is None else Combination(reading, pair).controller_changes()
        table = changed.with_changes(controllers={label: change}).controllers[label]
        tables[key] = baselines.resolve(table, changed.plant, changed.loop)
    return tables


def _metrics(raw: Mapping[str, Any], row: int, column: int) -> Metrics | None:
    """Run (row, column) of a :func:`_core.batch_gains` answer, ``None`` if it diverged."""
    values = {m: np.asarray(raw[m])[row, column] for m in ("iae_sum", "ise_sum")}
    finite = all(np.all(np.isfinite(v)) for v in values.values())
    if not (bool(raw["bounded"][row][column]) and raw["stopped"][row][column] is None and finite):
        return None
    return {m: [float(x) for x in v] for m, v in values.items()}


def _run(
    scenario: Scenario, requests: Mapping[Reading, Sequence[Speeds]], threads: int
) -> tuple[dict[tuple[Reading, _Key], Metrics | None], int]:
    """Runs each requested reading with its speed pairs; returns metrics by (reading, key) and
    the number of runs. Readings whose resolved tables coincide share one core call."""
    groups: dict[str, tuple[dict[_Key, dict[str, Any]], list[Reading]]] = {}
    for reading, speeds in requests.items():
        tables = _tables(scenario, reading, speeds)
        signature = json.dumps(list(tables.items()), sort_keys=True)
        groups.setdefault(signature, (tables, []))[1].append(reading)
    out: dict[tuple[Reading, _Key], Metrics | None] = {}
    runs = 0
    for tables, readings in groups.values():
        variants = [
            {"plant": scenario.with_changes(plant=r.plant_changes()).plant} for r in readings
        ]
        raw = _core.batch_gains(
            list(tables.values()),
            scenario.loop,
            variants=variants,
            threads=threads,
            error_bound=ERROR_BOUND,
        )
        runs += len(tables) * len(readings)
        for column, reading in enumerate(readings):
            for row, key in enumerate(tables):
                out[(reading, key)] = _metrics(raw, row, column)
    return out, runs


def _runs_of(
    results: Mapping[tuple[Reading, _Key], Metrics | None],
    scenario: Scenario,
    combination: Combination,
) -> dict[str, Metrics | None]:
    """The paper's controllers' metrics under ``combination``."""
    reading, speeds = combination.reading, combination.differentiator
    return {label: results[(reading, _key(scenario, label, speeds))] for label in paper.CONTROLLERS}


def search(
    sine: Scenario,
    locking: Scenario,
    *,
    grid: Grid = GRID,
    threads: int = 0,
    candidates: int = LOCKING_CANDIDATES,
) -> FitResult:
    """Every combination of ``grid`` on sine tracking (``sine``), ranked by distance to Tables
    2-3; the ``candidates`` closest (at least 1) also on attitude locking (``locking``), for
    Tables 4-5. Both scenarios need controllers labelled as in the paper (PID, SMC, FTSMC,
    NNFTSMC). ``threads``: worker threads of the core, 0 for every core."""
    if candidates < 1:
        raise ValueError("candidates: must be at least 1")
    started = clock.perf_counter()
    readings = grid.readings()
    results, runs = _run(sine, {r: grid.differentiator for r in readings}, threads)
    fits = []
    for reading, speeds in product(readings, grid.differentiator):
        combination = Combination(reading, speeds)
        ran = _runs_of(results, sine, combination)
        fits.append(
            Fit(combination, distance(ran, SINE_TABLES), nnftsmc_lowest(ran, SINE_TABLES), ran)
        )
    fits.sort(key=lambda f: f.sine_distance)
    best = fits[:candidates]
    wanted: dict[Reading, list[Speeds]] = {}
    for f in best:
        wanted.setdefault(f.combination.reading, []).append(f.combination.differentiator)
    results, more = _run(locking, wanted, threads)
    for f in best:
        f.locking = _runs_of(results, locking, f.combination)
        f.locking_distance = distance(f.locking, LOCKING_TABLES)
        f.locking_lowest = nnftsmc_lowest(f.locking, LOCKING_TABLES)
    return FitResult(grid, fits, runs + more, clock.perf_counter() - started)


def render(result: FitResult) -> str:
    """The report section: what was searched, the combinations that ran both experiments, and
    the closest combination's verdict."""
    g = result.grid
    checked = result.checked
    locking = [f.locking_distance for f in checked if f.locking_distance is not None]
    speeds = ", ".join(f"({a:g}, {b:g})" for a, b in g.differentiator)
    lines = [
        "## What it takes to get the paper's numbers",
        "",
        f"Searched: kv ∈ {{{', '.join(f'{v:g}' for v in g.viscous)}}} N·m·s/rad, d_t as "
        f"{' or '.join(g.disturbance_input)}, friction {' or '.join(g.friction_model)}, g32 = "
        f"JYzz {' or '.join(g.g32)} θR, and differentiator speeds (r1, r2) ∈ {{{speeds}}} in "
        f"every sliding-mode controller: {len(result.fits)} combinations, {result.runs} runs, "
        f"{result.seconds:.1f} s, with the controller tables of the report's scenarios, the "
        "baselines' bandwidths resolved for each plant. Distance to a pair of tables: the mean "
        "over its cells (PID, SMC, FTSMC, NNFTSMC × 3 axes × 2 tables) of |log10(ours / paper)| in "
        f"decades; a cell counts at most {DIVERGED_DISTANCE:g}, and so does a diverged run or "
        f"an axis that never moves. The {len(checked)} combinations closest to Tables 2-3 also "
        "ran attitude locking (Tables 4-5); the last column counts the cells (of 6 per "
        "experiment) where NNFTSMC is lowest, as the paper claims.",
        "",
        "| # | kv | d_t | friction | g32 | TD (r1, r2) | Tables 2-3 | Tables 4-5 "
        "| NNFTSMC lowest (sine / locking) |",
        "|---:|---:|---|---|---|---|---:|---:|---|",
    ]
    for rank, f in enumerate(checked, 1):
        r, (first, second) = f.combination.reading, f.combination.differentiator
        lines.append(
            f"| {rank} | {r.viscous:g} | {r.disturbance_input} | {r.friction_model} | {r.g32} "
            f"| ({first:g}, {second:g}) | {f.sine_distance:.2f} | {f.locking_distance:.2f} "
            f"| {f.sine_lowest}/6 / {f.locking_lowest}/6 |"
        )
    best, best_locking = result.closest, locking[0]
    nearest = int(np.argmin(locking))
    fits = "fits" if best_locking <= FIT_DISTANCE else "does not fit"
    also = (
        "and no other row comes closer to them"
        if nearest == 0
        else f"row {nearest + 1} comes closest to them ({locking[nearest]:.2f})"
    )
    lines += [
        "",
        f"Closest to Tables 2-3: {best.combination.label()}, at {best.sine_distance:.2f} decades "
        f"(a factor {10**best.sine_distance:.1f} per cell on average); on Tables 4-5 it is at "
        f"{best_locking:.2f} decades, so it {fits} them (within a factor 2 would be "
        f"{FIT_DISTANCE:.2f}), {also}.",
        "",
    ]
    return "\n".join(lines)
