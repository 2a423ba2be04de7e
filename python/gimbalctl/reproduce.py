"""``gimbalctl reproduce``: section 5 of the paper, run, tabulated beside the published numbers,
and judged claim by claim.

Steps: the differentiator experiment (5.1), the search that tunes every baseline by one rule,
sine tracking (5.2) and attitude locking (5.3) for PID, SMC, FTSMC, GFTSMC and NNFTSMC, Tables
2-5, Figures 4-15, a sensitivity table over the open readings, and a convergence check of the
plant step. Writes ``REPORT.md``, ``results.json``, ``figures/*.png`` and every run's signals as
``<experiment>_<controller>.npz``.
"""

from __future__ import annotations

import json
import time as clock
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from . import _core, metrics, paper, plots
from .progress import Progress
from .scenario import Scenario, bundled_dir, load
from .simulate import AXES, SimulationResult, simulate

BASELINES = ("PID", "SMC", "FTSMC")
CONTROLLERS = ("PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC")
#: Bandwidths searched for every baseline, rad/s; the top is the fastest pole of the paper's
#: NNFTSMC (Ψ_roll = 45.65), so no baseline is given more bandwidth than the proposed controller.
BANDWIDTH_GRID = tuple(float(w) for w in np.round(np.geomspace(2.0, 45.65, 12), 3))
#: A run whose |e| ever reaches this (rad) counts as diverged (as in Monte Carlo sweeps).
ERROR_BOUND = 10.0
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


@dataclass
class Run:
    """One controller in one experiment: its result and metrics (``None`` if it diverged)."""

    label: str
    result: SimulationResult
    metrics: dict[str, list[float]] | None

    @property
    def diverged(self) -> bool:
        return self.metrics is None

    def value(self, metric: str, axis: int) -> float:
        """One metric on one axis; infinite when the run diverged."""
        return float("inf") if self.metrics is None else self.metrics[metric][axis]


def _run(scenario: Scenario, label: str, changes: dict[str, Any] | None = None) -> Run:
    """Controller ``label`` of ``scenario`` with ``changes`` merged in (their ``controllers``
    part applies to the sliding-mode laws only: PID has no differentiator or error reference)."""
    if changes:
        table = changes.get("controllers")
        sliding = scenario.controllers[label]["kind"] != "pid"
        controllers = {label: table} if table and sliding else None
        scenario = scenario.with_changes(changes.get("plant"), changes.get("loop"), controllers)
    result = simulate(scenario, label)
    error = result.signals["error"]
    bounded = result.stopped is None and bool(np.all(np.abs(error) < ERROR_BOUND))
    values = {k: v.tolist() for k, v in metrics.of_result(result).items()} if bounded else None
    return Run(label, result, values)


def _total(run: Run, metric: str = "iae_sum") -> float:
    return float("inf") if run.metrics is None else float(sum(run.metrics[metric]))


@dataclass
class Report:
    """Everything the report states, for REPORT.md and results.json."""

    scenarios: dict[str, str] = field(default_factory=dict)
    differentiator: dict[str, Any] = field(default_factory=dict)
    tuning: dict[str, Any] = field(default_factory=dict)
    runs: dict[str, dict[str, Run]] = field(default_factory=dict)
    sensitivity: list[dict[str, Any]] = field(default_factory=list)
    convergence: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0


def differentiator_experiment(scenario: Scenario) -> dict[str, Any]:
    """Section 5.1: TD and difference quotient against π cos(πt), without and with noise."""
    p = scenario.differentiator
    h = float(p["sample_time"])
    t = np.arange(0.0, float(p["duration"]), h)
    w = 2 * np.pi * float(p["frequency"])
    clean = np.sin(w * t)
    rng = np.random.default_rng(int(p["seed"]))
    noisy = clean + rng.uniform(-1.0, 1.0, t.size) * float(p["noise_amplitude"])
    truth = w * np.cos(w * t)
    settled = t >= float(p["settling_time"])
    cases: dict[str, Any] = {}
    for case, signal in (("noise_free", clean), ("noisy", noisy)):
        td = _core.differentiate(
            signal,
            h,
            speed_first=p["speed_first"],
            speed_second=p["speed_second"],
            filter_factor_first=p["filter_factor_first"],
            filter_factor_second=p["filter_factor_second"],
        )
        # The TD's state after the update at t_k estimates the signal at t_(k+1).
        td_rate = np.concatenate([[0.0], td["rate"][:-1]])
        quotient = np.concatenate([[0.0], np.diff(signal) / h])
        rows = {}
        for name, estimate in (("differentiator", td_rate), ("difference quotient", quotient)):
            err = (estimate - truth)[settled]
            rows[name] = {"rms": float(np.sqrt(np.mean(err**2))), "max": float(np.max(np.abs(err)))}
        cases[case] = {
            "time": t,
            "truth": truth,
            "td": td_rate,
            "quotient": quotient,
            "errors": rows,
        }
    return cases


def tune_baselines(scenario: Scenario, progress: Progress) -> dict[str, Any]:
    """The one procedure for every baseline: its bandwidth ω from :data:`BANDWIDTH_GRID` with
    the lowest total Σ|e| (three axes) on sine tracking."""
    table: dict[str, Any] = {
        "grid": list(BANDWIDTH_GRID),
        "criterion": "total iae_sum",
        "scores": {},
    }
    chosen: dict[str, float] = {}
    for label in BASELINES:
        kind = scenario.controllers[label]["kind"]
        scores = []
        for omega in BANDWIDTH_GRID:
            trial = scenario.with_changes(controllers={label: {"kind": kind, "bandwidth": omega}})
            scores.append(_total(_run(trial, label)))
            progress.advance(f"tuning {label} ω={omega:g}")
        table["scores"][label] = scores
        chosen[label] = BANDWIDTH_GRID[int(np.argmin(scores))]
    table["chosen"] = chosen
    return table


def _with_bandwidths(scenario: Scenario, chosen: dict[str, float]) -> Scenario:
    return scenario.with_changes(
        controllers={label: {"bandwidth": omega} for label, omega in chosen.items()}
    )


def run_all(
    scenario: Scenario, progress: Progress, changes: dict[str, Any] | None = None
) -> dict[str, Run]:
    runs = {}
    for label in CONTROLLERS:
        runs[label] = _run(scenario, label, changes)
        progress.advance(f"{scenario.name} {label}")
    return runs


def claims(report: Report) -> list[dict[str, Any]]:
    """Per table cell (table, axis): our values and whether each claim holds."""
    rows = []
    for number, (experiment, metric, published) in paper.TABLES.items():
        runs = report.runs[experiment]
        for axis_index, axis in enumerate(AXES):
            ours = {c: runs[c].value(metric, axis_index) for c in paper.CONTROLLERS}
            theirs = {c: published[c][axis_index] for c in paper.CONTROLLERS}
            order = paper.CLAIMED_ORDER
            rows.append(
                {
                    "table": number,
                    "experiment": experiment,
                    "metric": metric,
                    "axis": axis,
                    "ours": ours,
                    "paper": theirs,
                    "nnftsmc_lowest": all(ours["NNFTSMC"] < ours[c] for c in order[1:]),
                    "full_order": all(ours[a] < ours[b] for a, b in pairwise(order)),
                    "paper_nnftsmc_lowest": all(theirs["NNFTSMC"] < theirs[c] for c in order[1:]),
                    "paper_full_order": all(theirs[a] < theirs[b] for a, b in pairwise(order)),
                }
            )
    return rows


def sensitivity(
    scenarios: dict[str, Scenario], base: dict[str, dict[str, Run]], progress: Progress
) -> list[dict[str, Any]]:
    rows = []
    for name, what, changes in READINGS:
        for experiment, scenario in scenarios.items():
            runs = run_all(scenario, progress, changes)
            change: dict[str, float | None] = {}
            for label in CONTROLLERS:
                before, after = _total(base[experiment][label]), _total(runs[label])
                if not np.isfinite(after):
                    change[label] = None
                elif before == 0.0:
                    change[label] = 0.0 if after == 0.0 else float("inf")
                else:
                    change[label] = 100.0 * (after - before) / before
            totals = {c: _total(runs[c]) for c in paper.CONTROLLERS}
            best = min(totals.values())
            tied = [c for c, v in totals.items() if v == best]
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


def convergence(
    scenarios: dict[str, Scenario], base: dict[str, dict[str, Run]], progress: Progress
) -> dict[str, Any]:
    """Total Σ|e| at 10 (the scenarios'), 20 and 40 plant sub-steps per sample.

    The check is 10 against 20 sub-steps; 20 against 40 tells whether a case above the tolerance
    is still converging (the change shrinks) or not."""
    out: dict[str, Any] = {"tolerance": CONVERGENCE_TOLERANCE, "cases": []}
    for experiment, scenario in scenarios.items():
        refined = {n: run_all(scenario, progress, {"plant": {"substeps": n}}) for n in (20, 40)}
        for label in CONTROLLERS:
            iae = [_total(base[experiment][label])] + [_total(refined[n][label]) for n in (20, 40)]
            out["cases"].append(
                {
                    "experiment": experiment,
                    "controller": label,
                    "iae": iae,
                    "relative_10_20": _relative(iae[0], iae[1]),
                    "relative_20_40": _relative(iae[1], iae[2]),
                }
            )
    out["worst"] = max(c["relative_10_20"] for c in out["cases"])
    out["holds"] = out["worst"] <= CONVERGENCE_TOLERANCE
    return out


def _relative(a: float, b: float) -> float:
    if not (np.isfinite(a) and np.isfinite(b)):
        return float("inf")
    return abs(b - a) / max(abs(a), 1e-12)


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=110)


def _experiment_figures(
    runs: dict[str, Run], first: int, experiment: str
) -> list[tuple[int, str, tuple[Any, Any]]]:
    """Figures ``first`` to ``first + 4`` of one closed-loop experiment (6-10 or 11-15)."""
    results = [r.result for r in runs.values()]
    nn = runs["NNFTSMC"].result
    title = experiment.replace("_", " ")
    disturbance = [
        ("d_t", nn.signals["disturbance"], "N·m"),
        ("NNFTSMC rate", nn.signals["rates"], "rad/s"),
    ]
    angle = [
        ("reference", nn.signals["reference"], "rad"),
        ("NNFTSMC angle", nn.signals["angles"], "rad"),
    ]
    return [
        (
            first,
            "disturbance_and_rate",
            plots.signals_panel(
                nn.time, disturbance, f"Figure {first}: disturbance and platform rate ({title})"
            ),
        ),
        (
            first + 1,
            "angle",
            plots.signals_panel(
                nn.time, angle, f"Figure {first + 1}: platform angle under NNFTSMC ({title})"
            ),
        ),
        (
            first + 2,
            "error",
            plots.compare(results, "error", f"Figure {first + 2}: tracking error ({title})"),
        ),
        (
            first + 3,
            "attitude",
            plots.compare(
                results, "angles", f"Figure {first + 3}: attitude ({title})", reference=True
            ),
        ),
        (
            first + 4,
            "rate",
            plots.compare(results, "rates", f"Figure {first + 4}: angular velocity ({title})"),
        ),
    ]


def figures(report: Report, out: Path) -> dict[str, str]:
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    made: dict[str, str] = {}
    for number, case in ((4, "noise_free"), (5, "noisy")):
        c = report.differentiator[case]
        title = f"Figure {number}: rate of sin(πt) at 500 Hz, {case.replace('_', '-')}"
        fig, _ = plots.differentiator(c["time"], c["truth"], c["td"], c["quotient"], title)
        name = f"figure{number:02d}_differentiator_{case}.png"
        _save(fig, fig_dir / name)
        made[f"Figure {number}"] = f"figures/{name}"
    for first, experiment in ((6, "sine_tracking"), (11, "attitude_locking")):
        for number, suffix, (fig, _) in _experiment_figures(
            report.runs[experiment], first, experiment
        ):
            name = f"figure{number:02d}_{experiment}_{suffix}.png"
            _save(fig, fig_dir / name)
            made[f"Figure {number}"] = f"figures/{name}"
    for experiment, runs in report.runs.items():
        fig, _ = plots.compare(
            [r.result for r in runs.values()],
            "torque",
            f"Motor torque ({experiment.replace('_', ' ')})",
        )
        name = f"torque_{experiment}.png"
        _save(fig, fig_dir / name)
        made[f"torque {experiment}"] = f"figures/{name}"
    return made


def write_report(report: Report, out: Path) -> None:
    from .report_text import render

    (out / "REPORT.md").write_text(render(report, claims(report)), encoding="utf-8")


def results_json(report: Report) -> dict[str, Any]:
    diff = {case: {"errors": value["errors"]} for case, value in report.differentiator.items()}
    return {
        "paper": "Feng & Zhang, Energies 2021, 14(20), 6532",
        "scenarios": report.scenarios,
        "differentiator": diff,
        "tuning": report.tuning,
        "metrics": {
            exp: {label: run.metrics for label, run in runs.items()}
            for exp, runs in report.runs.items()
        },
        "claims": claims(report),
        "sensitivity": report.sensitivity,
        "convergence": report.convergence,
        "figures": report.figures,
        "seconds": report.seconds,
    }


def _json_default(value: Any) -> Any:
    if isinstance(value, float) and not np.isfinite(value):
        return None
    raise TypeError(type(value).__name__)


def _clean(value: Any) -> Any:
    """Non-finite floats become ``None`` (JSON has no inf)."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def reproduce(
    out: str | Path = "report",
    scenarios: str | Path | None = None,
    duration: float | None = None,
    show_progress: bool = True,
    write: Callable[[str], None] | None = None,
) -> Report:
    """Runs section 5 and writes the report to ``out``. ``duration`` shortens every run (tests)."""
    started = clock.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(scenarios) if scenarios else bundled_dir()
    td = load(folder / "differentiator.toml")
    closed = {name: load(folder / f"{name}.toml") for name in ("sine_tracking", "attitude_locking")}
    if duration is not None:
        closed = {k: v.with_changes(loop={"duration": duration}) for k, v in closed.items()}
        settle = min(float(td.differentiator["settling_time"]), duration / 2)
        short = {**td.differentiator, "duration": duration, "settling_time": settle}
        td = Scenario(td.name, {}, {}, {}, td.description, td.source, short)
    total = len(BASELINES) * len(BANDWIDTH_GRID) + len(CONTROLLERS) * 2 * (1 + len(READINGS) + 2)
    progress = Progress(total, show_progress)
    report = Report(
        scenarios={k: v.source for k, v in closed.items()} | {"differentiator": td.source}
    )
    report.differentiator = differentiator_experiment(td)
    report.tuning = tune_baselines(closed["sine_tracking"], progress)
    closed = {k: _with_bandwidths(v, report.tuning["chosen"]) for k, v in closed.items()}
    report.runs = {name: run_all(s, progress) for name, s in closed.items()}
    report.sensitivity = sensitivity(closed, report.runs, progress)
    report.convergence = convergence(closed, report.runs, progress)
    report.figures = figures(report, out)
    for experiment, runs in report.runs.items():
        for label, run in runs.items():
            run.result.to_npz(out / f"{experiment}_{label}.npz")
    report.seconds = clock.perf_counter() - started
    write_report(report, out)
    (out / "results.json").write_text(
        json.dumps(_clean(results_json(report)), indent=2, default=_json_default), encoding="utf-8"
    )
    if write is not None:
        write(f"report written to {out}/REPORT.md in {report.seconds:.1f} s")
    return report


def iter_claim_summary(rows: Iterable[dict[str, Any]]) -> Iterable[str]:
    """One line per table: how many cells hold each claim."""
    by_table: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        by_table.setdefault(row["table"], []).append(row)
    for number, cells in by_table.items():
        lowest = sum(c["nnftsmc_lowest"] for c in cells)
        order = sum(c["full_order"] for c in cells)
        yield f"Table {number}: NNFTSMC lowest in {lowest}/3 axes, full ordering in {order}/3"
