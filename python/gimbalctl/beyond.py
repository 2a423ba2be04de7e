"""Beyond the paper: the observer-based and super-twisting laws tuned like the paper's five and
judged beside them on the held-out runs.

The four laws (:data:`CONTROLLERS`) are GFTSMC and NNFTSMC with an extended state observer
(``gftsmc_eso``, ``nnftsmc_eso``), super-twisting on the paper's surface (``stsmc``) and linear
ADRC (``ladrc``). :func:`tuning_scenario` puts them in sine tracking (section 5.2), which
``make beyond`` writes to ``target/`` and tunes with ``gimbalctl tune`` and the budgets of
``make tune`` (the shipped result: :data:`TUNED_FILE`), then measures their fronts
(:data:`FRONT_FILE`). :func:`study` runs the tuned nine on every held-out run and the
ablations; :mod:`gimbalctl.report_beyond` writes the report's section and its verdict.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .scenario import Scenario

if TYPE_CHECKING:
    from .front import FrontPoint

#: The shipped tuned scenario of the four, beside the paper's tuned one.
TUNED_FILE = "beyond_paper_tuned.toml"
#: Their fronts (``gimbalctl front`` of :data:`TUNED_FILE`), beside it.
FRONT_FILE = "beyond_paper_front.csv"
#: The laws beyond the paper by label, with the gains their search starts from: the defaults,
#: but for STSMC, whose default integral gain (Levant's rule for the disturbance, 950 rad/s³)
#: chatters past the variation budget on every tuning variant; k2 = 10, k1 = 20 with
#: α = 14.3 1/s on every axis (ten times the paper's α on roll) does not.
CONTROLLERS: dict[str, dict[str, Any]] = {
    "GFTSMC-ESO": {"kind": "gftsmc_eso"},
    "NNFTSMC-ESO": {"kind": "nnftsmc_eso"},
    "STSMC": {"kind": "stsmc", "root_gain": 20.0, "integral_gain": 10.0, "alpha": 14.3},
    "LADRC": {"kind": "ladrc"},
}


def tuning_scenario(sine_tracking: Scenario) -> Scenario:
    """Sine tracking with the four laws of :data:`CONTROLLERS` in place of the paper's five."""
    return dataclasses.replace(sine_tracking, controllers=copy.deepcopy(CONTROLLERS))


def write_tuning_scenario(sine_tracking: Scenario, path: str | Path) -> None:
    """Writes :func:`tuning_scenario` as TOML to ``path``."""
    import tomli_w

    scenario = tuning_scenario(sine_tracking)
    data = {
        "name": "beyond_paper",
        "description": (
            "Sine tracking (section 5.2) with the laws beyond the paper: GFTSMC and NNFTSMC "
            "with an extended state observer, super-twisting, linear ADRC (gimbalctl.beyond)"
        ),
        "plant": scenario.plant,
        "loop": scenario.loop,
        "controllers": scenario.controllers,
    }
    source = Path(sine_tracking.source).name
    header = f"# Made by gimbalctl.beyond.write_tuning_scenario from {source} (make beyond).\n"
    Path(path).write_text(header + tomli_w.dumps(data), encoding="utf-8")


#: The laws whose compensation is an observer's estimate (the hypothesis of the study).
OBSERVER_BASED = ("GFTSMC-ESO", "NNFTSMC-ESO", "LADRC")
#: The hypothesis to test: an observer-based law beats tuned NNFTSMC by this factor or more.
HYPOTHESIS_FACTOR = 2.0


def tuned_scenario(folder: Path | None = None) -> Scenario | None:
    """The tuned laws beyond the paper: :data:`TUNED_FILE` in ``folder``, else the bundled one,
    else ``None`` (not tuned yet)."""
    from .scenario import load, shipped

    path = shipped(TUNED_FILE, folder)
    return None if path is None else load(path)


def fronts(folder: Path | None = None) -> list[FrontPoint]:
    """The fronts of the paper's tuned five and of the four beyond (both shipped CSVs, those
    that exist), one list of :class:`gimbalctl.front.FrontPoint`."""
    from . import front
    from .scenario import shipped

    paths = [shipped(name, folder) for name in (front.SHIPPED_FILE, FRONT_FILE)]
    return [point for path in paths if path is not None for point in front.read(path)]


def study(
    paper_tuned: Scenario,
    beyond_tuned: Scenario,
    sine: Scenario,
    locking: Scenario,
    duration: float | None = None,
) -> dict[str, Any]:
    """The nine tuned laws (the paper's five from ``paper_tuned``, the four from
    ``beyond_tuned``) under the shared torque limit: their tuning records, every held-out run
    of the report (:func:`gimbalctl.variants.held_out_variants` of ``sine`` and ``locking``),
    the ablations of the parts they add to the paper's surface on the same runs, and the four's
    vehicle study (:func:`gimbalctl.vehicle.study`; the report has the five's). ``duration``
    shortens the vehicle runs (tests; shorten ``sine`` and ``locking`` for the rest)."""
    from . import vehicle
    from .comparison import held_out, tuned_tables
    from .tune import ablated
    from .variants import held_out_variants

    tables = tuned_tables(paper_tuned)
    four = tuned_tables(beyond_tuned)
    tables |= four
    variants = held_out_variants(sine, locking=locking)
    parts = {
        f"{label} without the {part}": table
        for label, full in tables.items()
        for part, table in ablated(full).items()
    }
    records = {**paper_tuned.tuning, **beyond_tuned.tuning}
    return {
        "labels": list(tables),
        "tuning": {
            label: {k: records[label].get(k) for k in ("best", "worst", "converged", "feasible")}
            for label in tables
        },
        "held_out": held_out(tables, sine, variants),
        "ablations": held_out(parts, sine, variants),
        "vehicle": vehicle.study(beyond_tuned.with_changes(controllers=four), duration),
    }


#: The two vehicle runs of the study, by the key of :func:`gimbalctl.vehicle.study`.
VEHICLE_RUNS = {"ideal": "vehicle, ideal sensors", "shipped": "vehicle, shipped sensors"}


def run_values(
    result: Mapping[str, Any], paper_vehicle: Mapping[str, Any]
) -> dict[str, dict[str, float | None]]:
    """Per held-out run, each law's value (lower is better; ``None``: diverged or stopped):
    total Σ|e| over the axes for the report's held-out runs, the sum over the axes of the RMS
    attitude error (degrees) for the vehicle, the paper's five from ``paper_vehicle`` (the
    report's vehicle study)."""
    out: dict[str, dict[str, float | None]] = {
        run: {label: cells["iae_sum"] for label, cells in by_label.items()}
        for run, by_label in result["held_out"].items()
    }
    base_motion = {**paper_vehicle.get("base_motion", {}), **result["vehicle"]["base_motion"]}
    for key, run in VEHICLE_RUNS.items():
        out[run] = {}
        for label in result["labels"]:
            cell = base_motion.get(label, {}).get(key)
            bad = cell is None or cell["stopped"] or None in cell["rms_deg"]
            out[run][label] = None if bad else float(sum(cell["rms_deg"]))
    return out


def verdict(values: Mapping[str, Mapping[str, float | None]]) -> list[dict[str, Any]]:
    """Per run: the best law and its value, the runner-up's factor over it, and the hypothesis
    (an observer-based law beats NNFTSMC by :data:`HYPOTHESIS_FACTOR` or more): the best
    observer-based law, NNFTSMC's value over its value, and whether that reaches the factor
    (it holds where NNFTSMC diverged and an observer-based law did not, with no factor; ``None``
    where every observer-based law diverged)."""
    rows = []
    for run, by_label in values.items():
        ranked = sorted(
            ((v, label) for label, v in by_label.items() if v is not None), key=lambda p: p[0]
        )
        observers = [(v, label) for v, label in ranked if label in OBSERVER_BASED]
        nnftsmc = by_label.get("NNFTSMC")
        factor = None
        holds = None
        if observers and nnftsmc is None:
            holds = True  # NNFTSMC diverged where an observer-based law did not
        elif observers and nnftsmc is not None and observers[0][0] > 0:
            factor = nnftsmc / observers[0][0]
            holds = factor >= HYPOTHESIS_FACTOR
        rows.append(
            {
                "run": run,
                "best": ranked[0][1] if ranked else None,
                "best_value": ranked[0][0] if ranked else None,
                "margin": ranked[1][0] / ranked[0][0]
                if len(ranked) > 1 and ranked[0][0] > 0
                else None,
                "runner_up": ranked[1][1] if len(ranked) > 1 else None,
                "observer": observers[0][1] if observers else None,
                "factor": factor,
                "holds": holds,
            }
        )
    return rows
