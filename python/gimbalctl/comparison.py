"""The two comparisons of ``gimbalctl reproduce`` and how their verdicts are read.

- ``paper gains``: GFTSMC and NNFTSMC with the paper's gains of section 5, the baselines PID,
  SMC and FTSMC tuned by :mod:`gimbalctl.tune`.
- ``all tuned``: every controller tuned by the same procedure, with the same budget.

Both run every controller under the same torque limit (the tuned tables carry it; the paper's
tables get it here). The tuned tables come from the bundled ``sine_tracking_tuned.toml``
(written by ``make tune``), whose ``[tuning]`` table records each search's best and worst
polished restart and whether the search converged. A gap between two controllers that is
smaller than the restart spread of the worse one (relative, ``(worst - best) / best`` of its
tuning objective; see :func:`relation`) is a tie. A controller whose search did not converge
(or whose record does not say) gives no verdict at all: its value is not the best its law can
do, so a gap to it says nothing about the laws.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from itertools import pairwise
from typing import Any, Protocol

from . import _core, baselines, paper
from .errors import ScenarioError
from .scenario import Scenario
from .simulate import AXES
from .tune import ERROR_BOUND, PENALTY, TORQUE_LIMIT, Variant

#: The tuned scenario file, beside the paper's in the scenario folder.
TUNED_FILE = "sine_tracking_tuned.toml"
#: Controllers that keep the paper's gains in the first comparison.
PAPER_GAINS = ("GFTSMC", "NNFTSMC")
#: Names of the comparisons, in report order.
COMPARISONS = ("paper gains", "all tuned")
#: Outcomes of a claim in one cell.
HOLDS, TIE, FAILS, NO_VERDICT = "yes", "tie", "no", "n/a"


class Valued(Protocol):
    """A run that gives one metric on one axis (``inf`` when it diverged)."""

    def value(self, metric: str, axis: int) -> float: ...


def controller_sets(
    paper_scenario: Scenario, tuned: Scenario, torque_limit: float = TORQUE_LIMIT
) -> dict[str, dict[str, dict[str, Any]]]:
    """Controller tables of each comparison, by label, every one under ``torque_limit`` (the
    tuned ones as :func:`tuned_tables` gives them)."""
    shared = {label: copy.deepcopy(paper_scenario.controllers[label]) for label in PAPER_GAINS}
    for table in shared.values():
        table["torque_limit"] = torque_limit
    tables = tuned_tables(tuned, torque_limit)
    first = {label: copy.deepcopy(tables[label]) for label in ("PID", "SMC", "FTSMC")} | shared
    return {"paper gains": first, "all tuned": tables}


def tuned_tables(tuned: Scenario, torque_limit: float = TORQUE_LIMIT) -> dict[str, dict[str, Any]]:
    """The tuned controller tables of ``tuned``, by label, each under ``torque_limit``. Every
    one must have its ``[tuning]`` record: a controller that was not tuned cannot stand in a
    comparison of tuned controllers."""
    missing = [label for label in tuned.controllers if label not in tuned.tuning]
    if missing:
        raise ScenarioError(
            tuned.source, f"tuning: no record for {', '.join(missing)} (tune every controller)"
        )
    tables = {label: copy.deepcopy(t) for label, t in tuned.controllers.items()}
    for table in tables.values():
        table["torque_limit"] = torque_limit
    return tables


def with_controllers(scenario: Scenario, controllers: Mapping[str, Any]) -> Scenario:
    """``scenario`` with exactly these controller tables (none merged with the old ones)."""
    return dataclasses.replace(scenario, controllers=copy.deepcopy(dict(controllers)))


def spreads(tuned: Scenario, labels: Mapping[str, Any], comparison: str) -> dict[str, float | None]:
    """Relative restart spread of each controller of a comparison (0 for the paper's gains;
    ``None`` for a search that did not converge)."""
    out: dict[str, float | None] = {}
    for label in labels:
        record = tuned.tuning.get(label, {})
        keeps_paper = comparison == "paper gains" and label in PAPER_GAINS
        best, worst = record.get("best"), record.get("worst")
        if keeps_paper:
            out[label] = 0.0
        elif not record.get("converged", False):
            out[label] = None
        elif not best or worst is None:
            out[label] = 0.0
        elif float(worst) >= PENALTY:
            out[label] = float("inf")  # a restart found nothing feasible: no gap is resolved
        else:
            out[label] = (float(worst) - float(best)) / float(best)
    return out


def relation(a: float, b: float, spread_a: float | None, spread_b: float | None) -> str:
    """``"<"``, ``">"``, ``"tie"`` or ``"n/a"`` for ``a`` against ``b`` (lower is better), each
    the value of the best restart of a search whose restarts spread by ``spread`` (relative;
    ``None``: the search did not converge, so there is no verdict).

    Another restart might find a controller better by up to its spread, so a gap is resolved
    only when the worse value, divided by ``1 + its spread``, is still above the better one.
    The paper's gains have spread 0; a search with an infeasible restart has an infinite one.
    A value whose search did not converge is an upper bound: only a gap in its favour that is
    resolved by the other's spread gives a verdict."""
    # A search that did not converge found an upper bound of what its law can do: a gap in
    # its favour stands, one against it says nothing.
    if spread_b is None:
        if spread_a is None:
            return NO_VERDICT
        return ">" if b < a / (1.0 + spread_a) else NO_VERDICT
    if spread_a is None:
        return "<" if a < b / (1.0 + spread_b) else NO_VERDICT
    if a < b and a < b / (1.0 + spread_b):
        return "<"
    if b < a and b < a / (1.0 + spread_a):
        return ">"
    return "tie"


def _verdict(relations: list[str]) -> str:
    """A claim fails on any resolved gap the wrong way; otherwise a gap without a verdict
    leaves the claim without one, and a tie makes it a tie."""
    if any(r == ">" for r in relations):
        return FAILS
    if any(r == NO_VERDICT for r in relations):
        return NO_VERDICT
    return TIE if any(r == "tie" for r in relations) else HOLDS


def claims(
    runs: Mapping[str, Mapping[str, Valued]], spread: Mapping[str, float | None]
) -> list[dict[str, Any]]:
    """Per table cell (table, axis): our values and whether each claim holds, ties named."""
    rows = []
    order = paper.CLAIMED_ORDER
    for number, (experiment, metric, published) in paper.TABLES.items():
        for axis_index, axis in enumerate(AXES):
            ours = {c: runs[experiment][c].value(metric, axis_index) for c in paper.CONTROLLERS}
            theirs = {c: published[c][axis_index] for c in paper.CONTROLLERS}

            def rel(a: str, b: str, ours: dict[str, float] = ours) -> str:
                return relation(ours[a], ours[b], spread.get(a, 0.0), spread.get(b, 0.0))

            rows.append(
                {
                    "table": number,
                    "experiment": experiment,
                    "metric": metric,
                    "axis": axis,
                    "ours": ours,
                    "paper": theirs,
                    "nnftsmc_lowest": _verdict([rel("NNFTSMC", c) for c in order[1:]]),
                    "full_order": _verdict([rel(a, b) for a, b in pairwise(order)]),
                    "paper_nnftsmc_lowest": all(theirs["NNFTSMC"] < theirs[c] for c in order[1:]),
                    "paper_full_order": all(theirs[a] < theirs[b] for a, b in pairwise(order)),
                }
            )
    return rows


def held_out(
    controllers: Mapping[str, Mapping[str, Any]], sine: Scenario, variants: list[Variant]
) -> dict[str, dict[str, dict[str, float | None]]]:
    """Each controller on each held-out variant: total Σ|e| (three axes; ``None`` when the run
    diverged or stopped), the largest peak torque and saturated share over the axes."""
    labels = list(controllers)
    tables = [baselines.resolve(controllers[label], sine.plant, sine.loop) for label in labels]
    raw = _core.batch_gains(
        tables,
        sine.loop,
        sine.plant,
        variants=[v.table() for v in variants],
        error_bound=ERROR_BOUND,
    )
    out: dict[str, dict[str, dict[str, float | None]]] = {}
    for j, variant in enumerate(variants):
        out[variant.name] = {}
        for i, label in enumerate(labels):
            bounded = bool(raw["bounded"][i, j])
            out[variant.name][label] = {
                "iae_sum": float(raw["iae_sum"][i, j].sum()) if bounded else None,
                "peak_torque": float(raw["peak_torque"][i, j].max()),
                "saturated_share": float(raw["saturated_share"][i, j].max()),
            }
    return out


def ablation(
    sets: Mapping[str, Mapping[str, Mapping[str, Any]]], experiments: Mapping[str, Scenario]
) -> dict[str, dict[str, dict[str, float | None]]]:
    """Total Σ|e| (three axes) of each comparison's NNFTSMC with and without its network, per
    experiment (``None`` when a run diverged): what the network adds to the same gains."""
    out: dict[str, dict[str, dict[str, float | None]]] = {}
    for name, tables in sets.items():
        nn = dict(tables["NNFTSMC"])
        out[name] = {}
        for experiment, scenario in experiments.items():
            raw = _core.batch_gains(
                [nn, {**nn, "network": None}],
                scenario.loop,
                scenario.plant,
                error_bound=ERROR_BOUND,
            )
            totals = [
                float(raw["iae_sum"][i, 0].sum()) if raw["bounded"][i, 0] else None for i in (0, 1)
            ]
            out[name][experiment] = {"with": totals[0], "without": totals[1]}
    return out
