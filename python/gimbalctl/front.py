"""The trade-off between tracking and torque variation, as a front per controller.

One torque-variation budget cannot rank controllers: a law that tracks better at 3× the
feedforward's variation may do worse at 1× or 10×. :func:`trace` finds, for each controller,
the best tuning objective (mean over the tuning variants of the total Σ|e|, and of ∫|e|dt) at
each budget factor of :data:`FACTORS`, without and with the sensor-noise variants, under the
same stability checks and torque limit as :func:`gimbalctl.tune.tune`.

Each point is a CMA-ES polish (:func:`gimbalctl.tune_search.polish`, :data:`EVALUATIONS` gain
sets) from the best of the controller's tuned table and the points already found for tighter
budgets, the factors taken in increasing order. A gain set feasible under a budget stays
feasible under a looser one, so each front falls or stays level as the budget grows. The points
are one polish each, not converged searches of five restarts: a front shows the trade-off and
the ordering of the controllers; the converged value at the tuning budget is ``gimbalctl
tune``'s.

Controller A *dominates* B (without or with noise) when, at every factor, B found nothing
feasible or A found a feasible gain set with a lower Σ|e| (and A one somewhere):
:func:`dominance`. Otherwise the fronts cross.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from .scenario import Scenario
from .stability import step_variants
from .tune_problem import PENALTY, TORQUE_LIMIT, Problem
from .tune_search import Restart, polish
from .variants import (
    SENSOR_NOISE,
    budget_of,
    feedforward_variation,
    noise_variation,
    tuning_variants,
)

#: Budget factors of the front: the variation allowed per axis as a multiple of the ideal
#: feedforward torque's (plus the noise allowance under noise).
FACTORS = (1.0, 2.0, 3.0, 5.0, 10.0)
#: Without and with the sensor-noise variants.
NOISE_MODES = (False, True)
#: Gain sets per point (default).
EVALUATIONS = 240


@dataclass(frozen=True)
class FrontPoint:
    """The best gain set found for one controller, noise mode and budget factor."""

    label: str
    noise: bool
    factor: float
    feasible: bool
    iae_sum: float
    iae: float
    table: dict[str, Any]


def trace(
    scenario: Scenario,
    tables: Mapping[str, Mapping[str, Any]],
    *,
    factors: Iterable[float] = FACTORS,
    evaluations: int = EVALUATIONS,
    torque_limit: float | None = TORQUE_LIMIT,
    seed: int = 0,
    executor: Any = None,
    threads: int = 0,
    progress: Callable[[int], None] | None = None,
) -> list[FrontPoint]:
    """The fronts of the controller ``tables`` (by label, e.g. the tuned ones) on ``scenario``."""
    checks = step_variants(scenario)
    # The variants and the two parts of their budgets depend on the noise mode only, not on the
    # controller: computed once per mode.
    modes = {}
    for noise in NOISE_MODES:
        variants = tuning_variants(scenario, noise=SENSOR_NOISE if noise else None)
        parts = [(feedforward_variation(v), noise_variation(v)) for v in variants]
        modes[noise] = (variants, parts)
    out = []
    for label, table in tables.items():
        for noise in NOISE_MODES:
            variants, parts = modes[noise]
            found: list[dict[str, Any]] = [dict(table)]
            for factor in sorted(factors):
                budgets = np.array([budget_of(f, n, factor) for f, n in parts])
                problem = Problem(
                    table,
                    variants,
                    budgets,
                    torque_limit=torque_limit,
                    executor=executor,
                    threads=threads,
                    checks=checks,
                )
                point = _best_point(problem, found, evaluations, seed, progress)
                found.append(problem.table_at(point.best))
                out.append(_point(problem, label, noise, factor, point))
    return out


def _best_point(
    problem: Problem,
    found: list[dict[str, Any]],
    evaluations: int,
    seed: int,
    progress: Callable[[int], None] | None,
) -> Restart:
    starts = np.array([problem.point(t) for t in found])
    scores, feasible, _ = problem.evaluate(starts)
    first = int(np.argmin(scores))
    point = Restart(0, starts[first], float(scores[first]), bool(feasible[first]))
    polish(problem, point, evaluations, seed, progress)
    return point


def _point(problem: Problem, label: str, noise: bool, factor: float, point: Restart) -> FrontPoint:
    table = problem.table_at(point.best)
    _, _, evaluation = problem.score_tables([table])
    return FrontPoint(
        label=label,
        noise=noise,
        factor=factor,
        feasible=point.feasible,
        iae_sum=float(evaluation.metrics["iae_sum"][0].sum(axis=1).mean()),
        iae=float(evaluation.metrics["iae"][0].sum(axis=1).mean()),
        table=table,
    )


def dominance(points: Iterable[FrontPoint]) -> list[dict[str, Any]]:
    """For each noise mode and pair of controllers: which dominates, or ``None`` when the
    fronts cross (or neither is feasible everywhere)."""
    points = list(points)
    rows = []
    for noise in NOISE_MODES:
        fronts: dict[str, dict[float, FrontPoint]] = {}
        for p in points:
            if p.noise == noise:
                fronts.setdefault(p.label, {})[p.factor] = p
        for a, b in combinations(fronts, 2):
            winner = None
            if _below(fronts[a], fronts[b]):
                winner = a
            elif _below(fronts[b], fronts[a]):
                winner = b
            rows.append({"noise": noise, "pair": (a, b), "dominates": winner})
    return rows


def _below(a: Mapping[float, FrontPoint], b: Mapping[float, FrontPoint]) -> bool:
    """A feasible somewhere, and at every factor B is infeasible or A is feasible and lower."""
    if set(a) != set(b) or not any(p.feasible for p in a.values()):
        return False
    return all(not b[f].feasible or (a[f].feasible and a[f].iae_sum < b[f].iae_sum) for f in a)


def lowest(points: Iterable[FrontPoint]) -> dict[tuple[bool, float], str | None]:
    """The controller with the lowest feasible Σ|e| per (noise, factor) (``None``: none)."""
    best: dict[tuple[bool, float], FrontPoint] = {}
    keys: set[tuple[bool, float]] = set()
    for p in points:
        key = (p.noise, p.factor)
        keys.add(key)
        if p.feasible and (key not in best or p.iae_sum < best[key].iae_sum):
            best[key] = p
    return {k: best[k].label if k in best else None for k in sorted(keys)}


def dominance_text(points: Iterable[FrontPoint]) -> str:
    """One line per noise mode: which controller dominates which (or ``no pair dominated``)."""
    rows = dominance(points)
    lines = []
    for noise in NOISE_MODES:
        found = [r for r in rows if r["noise"] == noise and r["dominates"] is not None]
        pairs = [
            f"{r['dominates']} dominates {({*r['pair']} - {r['dominates']}).pop()}" for r in found
        ]
        mode = "with noise" if noise else "without noise"
        lines.append(f"{mode}: " + (", ".join(pairs) if pairs else "no pair dominated"))
    return "\n".join(lines)


def _value(point: FrontPoint, name: str) -> str:
    value = float(getattr(point, name))
    return f"{value:.6g}" if point.feasible and value < PENALTY else "infeasible"


def markdown(points: list[FrontPoint]) -> str:
    """The fronts as tables (Σ|e| per factor, without and with noise), the lowest controller at
    each factor and the dominance of each pair."""
    return "\n".join(["# Tracking against torque variation", "", *markdown_lines(points, 2)])


def markdown_lines(
    points: list[FrontPoint], level: int, pairs: Iterable[tuple[str, str]] | None = None
) -> list[str]:
    """The body of :func:`markdown`, its headings at ``level``; the dominance of ``pairs``
    (default: every pair)."""
    factors = sorted({p.factor for p in points})
    labels = list(dict.fromkeys(p.label for p in points))
    by_key = {(p.label, p.noise, p.factor): p for p in points}
    heading = "#" * level
    lines = []
    winners = lowest(points)
    for noise in NOISE_MODES:
        title = "with sensor noise" if noise else "without sensor noise"
        lines += [
            f"{heading} {title.capitalize()}",
            "",
            "Mean over the tuning variants of the total Σ|e| (rad; ∫|e|dt in s·rad is Σ|e| "
            "times the sample time), best gain set found per budget factor.",
            "",
            "| controller | " + " | ".join(f"{f:g}×" for f in factors) + " |",
            "|---|" + "---:|" * len(factors),
        ]
        for label in labels:
            cells = [_value(by_key[(label, noise, f)], "iae_sum") for f in factors]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lows = [winners.get((noise, f)) or "none feasible" for f in factors]
        lines += ["| **lowest** | " + " | ".join(lows) + " |", ""]
    lines += [f"{heading} Dominance", "", "| pair | without noise | with noise |", "|---|---|---|"]
    rows = dominance(points)
    for a, b in combinations(labels, 2) if pairs is None else pairs:
        cells = []
        for noise in NOISE_MODES:
            # Either order: `dominance` keys a pair in the order the labels first appear.
            found = [r for r in rows if r["noise"] == noise and r["pair"] in ((a, b), (b, a))]
            winner = found[0]["dominates"] if found else None
            cells.append(f"{winner} dominates" if winner else "fronts cross")
        lines.append(f"| {a} / {b} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def plot(points: list[FrontPoint], sample_time: float) -> tuple[Any, Any]:
    """Σ|e| against the budget factor, one curve per controller, a panel per noise mode (the
    right axis: ∫|e|dt). Infeasible points are left out; a budget where nothing was feasible is
    marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.8), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    labels = list(dict.fromkeys(p.label for p in points))
    factors = sorted({p.factor for p in points})
    styles = ("-", "--", "-.", ":")
    for ax, noise in zip(axes, NOISE_MODES, strict=True):
        for index, label in enumerate(labels):
            line = sorted(
                (p.factor, p.iae_sum)
                for p in points
                if p.label == label and p.noise == noise and p.feasible
            )
            if line:
                x, y = zip(*line, strict=True)
                ax.plot(x, y, marker="o", label=label, linestyle=styles[index % len(styles)])
        for factor in factors:
            if not any(p.feasible for p in points if p.noise == noise and p.factor == factor):
                ax.annotate(
                    "none\nfeasible",
                    (factor, 0.5),
                    xycoords=("data", "axes fraction"),
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="0.4",
                )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(factors)
        ax.set_xticklabels([f"{f:g}×" for f in factors])
        ax.set_xlabel("torque-variation budget per axis (× the feedforward torque's)")
        ax.set_title("with sensor noise (3 seeds)" if noise else "without sensor noise")
        ax.grid(True, which="both", alpha=0.3)
    right = axes[-1].secondary_yaxis(
        "right", functions=(lambda y: y * sample_time, lambda y: y / sample_time)
    )
    right.set_ylabel("∫|e|dt [s·rad]")
    axes[0].set_ylabel("best mean total Σ|e| [rad]")
    # Below the panels: inside, it hides curves and the "none feasible" marks.
    handles, names = axes[0].get_legend_handles_labels()
    if names:  # none when no point was feasible
        fig.legend(handles, names, loc="outside lower center", ncol=min(len(names), 5))
    return fig, axes


#: The fronts of the shipped tuned controllers, beside their scenario (written by ``make front``).
SHIPPED_FILE = "sine_tracking_front.csv"


def read(path: Path) -> list[FrontPoint]:
    """The points of a ``front.csv`` (without their gain tables)."""
    with path.open(newline="", encoding="utf-8") as handle:
        return [
            FrontPoint(
                label=row["controller"],
                noise=row["noise"] == "True",
                factor=float(row["factor"]),
                feasible=row["feasible"] == "True",
                iae_sum=float(row["iae_sum"]),
                iae=float(row["iae"]),
                table={},
            )
            for row in csv.DictReader(handle)
        ]


def write(points: list[FrontPoint], out: Path, sample_time: float = 1e-3) -> list[Path]:
    """``front.csv`` (one row per point), ``front.md`` and ``front.png`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "front.csv", out / "front.md", out / "front.png"]
    with paths[0].open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["controller", "noise", "factor", "feasible", "iae_sum", "iae"])
        for p in points:
            writer.writerow([p.label, p.noise, p.factor, p.feasible, p.iae_sum, p.iae])
    paths[1].write_text(markdown(points), encoding="utf-8")
    fig, _ = plot(points, sample_time)
    fig.savefig(paths[2], dpi=110)
    return paths
