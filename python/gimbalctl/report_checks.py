"""The report's checks of its own footing: how much each open reading of the paper changes the
results (:func:`sensitivity`), and whether the plant step has converged (:func:`convergence`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core, baselines, paper
from .progress import Progress
from .scenario import Scenario
from .tune import ERROR_BOUND

#: Relative change of any IAE allowed between 10 and 20 plant sub-steps.
CONVERGENCE_TOLERANCE = 1e-3

#: Open readings of the paper, each as (name, what changes, tables merged into the scenario).
READINGS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    (
        "g32 = JYzz cos θR",
        "list under eq. (8) instead of eq. (5)",
        {"plant": {"platform": {"g32": "cos"}}},
    ),
    (
        "h11 as eq. (6)",
        "θ̇P (JRyy - JRzz) sin θP instead of the list's (JRzz - JRyy)",
        {"plant": {"platform": {"h11": "eq6"}}},
    ),
    (
        "h33 as printed",
        "(JYyy - JYxx)(θ̇P cos θR sin θP - θ̇R sin θR cos θP): only the inner minus restored",
        {"plant": {"platform": {"h33": "printed"}}},
    ),
    (
        "d_t as acceleration",
        "d_t added to ẋ2 (rad/s²) instead of as a torque",
        {"plant": {"platform": {"disturbance_input": "acceleration"}}},
    ),
    (
        "Karnopp stick band",
        "eq. (1) literally, no stuck state",
        {"plant": {"friction": {"model": "karnopp"}}},
    ),
    (
        "smooth friction",
        "tanh instead of sgn, no stick branch",
        {"plant": {"friction": {"model": "smooth"}}},
    ),
    (
        "Stribeck e^(-|θ̇|/α1), α1 = 0.01",
        "α1 read as a Stribeck velocity, 'exceedingly small' as the text says; at α1 = 1 the two"
        " forms coincide",
        {"plant": {"friction": {"form": "quotient", "stribeck": 0.01}}},
    ),
    (
        "Fc = 0.5 Fm",
        "Coulomb level 0.03 N·m instead of 0.045",
        {"plant": {"friction": {"coulomb": 0.03}}},
    ),
    (
        "α = 0.001 rad/s",
        "stick band ten times narrower",
        {"plant": {"friction": {"stick_band": 0.001}}},
    ),
    (
        "exact ẋd, ẍd",
        "analytic reference derivatives instead of the differentiator",
        {"loop": {"reference_derivatives": "exact"}},
    ),
    (
        "TD h0 = 5h",
        "filter factor 5 in both differentiator stages",
        {
            "controllers": {
                "differentiator": {"filter_factor_first": 5.0, "filter_factor_second": 5.0}
            }
        },
    ),
    (
        "e from xd1",
        "error formed with the differentiator's tracked angle",
        {"controllers": {"error_reference": "differentiator"}},
    ),
    (
        "Euler plant",
        "explicit Euler instead of RK4 for the plant",
        {"plant": {"integrator": "euler"}},
    ),
)


def _totals(scenario: Scenario, changes: dict[str, Any] | None = None) -> dict[str, float]:
    """Total Σ|e| (three axes) of every controller of ``scenario`` with ``changes`` merged in
    (their ``controllers`` part applies to the sliding-mode laws only: PID has no
    differentiator or error reference); infinite when a run diverged. One batch on all cores."""
    changes = changes or {}
    changed = scenario.with_changes(changes.get("plant"), changes.get("loop"))
    tables = []
    for label, table in scenario.controllers.items():
        if changes.get("controllers") and table["kind"] != "pid":
            table = changed.with_changes(controllers={label: changes["controllers"]}).controllers[
                label
            ]
        tables.append(baselines.resolve(table, changed.plant, changed.loop))
    raw = _core.batch_gains(tables, changed.loop, changed.plant, error_bound=ERROR_BOUND)
    return {
        label: float(raw["iae_sum"][i, 0].sum()) if raw["bounded"][i, 0] else float("inf")
        for i, label in enumerate(scenario.controllers)
    }


def sensitivity(scenarios: dict[str, Scenario], progress: Progress) -> list[dict[str, Any]]:
    """Change of each controller's total Σ|e| when one reading of :data:`READINGS` is switched."""
    rows = []
    base = {experiment: _totals(scenario) for experiment, scenario in scenarios.items()}
    for name, what, changes in READINGS:
        for experiment, scenario in scenarios.items():
            totals = _totals(scenario, changes)
            progress.advance(f"reading {name}", len(totals))
            change: dict[str, float | None] = {}
            for label, after in totals.items():
                before = base[experiment][label]
                if not (np.isfinite(after) and np.isfinite(before)):
                    change[label] = None
                elif before == 0.0:
                    change[label] = 0.0 if after == 0.0 else float("inf")
                else:
                    change[label] = 100.0 * (after - before) / before
            four = {c: totals[c] for c in paper.CONTROLLERS}
            best = min(four.values())
            tied = [c for c, v in four.items() if v == best]
            lowest = tied[0] if len(tied) == 1 else "tie: " + ", ".join(tied)
            rows.append(
                {
                    "reading": name,
                    "what": what,
                    "experiment": experiment,
                    "change_percent": change,
                    "lowest_of_paper_four": lowest,
                }
            )
    return rows


def convergence(scenarios: dict[str, Scenario], progress: Progress) -> dict[str, Any]:
    """Total Σ|e| as run (the scenario's stepping, n sub-steps where the friction needs them)
    against fixed stepping at 2n and 4n sub-steps per sample.

    The check is the run against the 4n reference; 2n against 4n tells whether the reference
    itself has converged (the change shrinks) or not."""
    out: dict[str, Any] = {"tolerance": CONVERGENCE_TOLERANCE, "cases": []}
    for experiment, scenario in scenarios.items():
        n = int(scenario.plant.get("substeps", _core.defaults()["plant"]["substeps"]))
        stepping = str(scenario.plant.get("stepping", _core.defaults()["plant"]["stepping"]))
        totals = [_totals(scenario)] + [
            _totals(scenario, {"plant": {"substeps": k, "stepping": "fixed"}})
            for k in (2 * n, 4 * n)
        ]
        progress.advance(f"{experiment} convergence", 3 * len(scenario.controllers))
        for label in scenario.controllers:
            iae = [t[label] for t in totals]
            out["cases"].append(
                {
                    "experiment": experiment,
                    "controller": label,
                    "stepping": stepping,
                    "substeps": [n, 2 * n, 4 * n],
                    "iae": iae,
                    "relative_to_reference": _relative(iae[0], iae[2]),
                    "relative_20_40": _relative(iae[1], iae[2]),
                }
            )
    out["worst"] = max(c["relative_to_reference"] for c in out["cases"])
    out["holds"] = out["worst"] <= CONVERGENCE_TOLERANCE
    return out


def _relative(a: float, b: float) -> float:
    if not (np.isfinite(a) and np.isfinite(b)):
        return float("inf")
    return abs(b - a) / max(abs(a), 1e-12)
