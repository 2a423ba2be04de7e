"""``gimbalctl reproduce``: section 5 of the paper, run, tabulated beside the published numbers,
and judged claim by claim.

Steps: the differentiator experiment (5.1); sine tracking (5.2) and attitude locking (5.3) for
PID, SMC, FTSMC, GFTSMC and NNFTSMC in two comparisons (:mod:`gimbalctl.comparison`: the
paper's GFTSMC/NNFTSMC gains beside baselines tuned by :mod:`gimbalctl.tune`, and every
controller tuned by that procedure), Tables 2-5 for both with verdicts, held-out runs, the
network ablation, Figures 4-15, a sensitivity table over the open readings, the search for what
it takes to get the paper's numbers (:mod:`gimbalctl.paper_fit`), a convergence check of the
plant step (:mod:`gimbalctl.report_checks`), the former single-bandwidth rule as a documented
row, and the laws beyond the paper judged beside the tuned five (:mod:`gimbalctl.beyond`).
Writes ``REPORT.md``, ``results.json``, ``figures/*.png`` and every run's signals as
``<experiment>_<controller>.npz`` (``..._tuned.npz`` for the tuned GFTSMC and NNFTSMC).
"""

from __future__ import annotations

import json
import time as clock
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _core, beyond, metrics, paper_fit, vehicle
from .comparison import (
    HOLDS,
    PAPER_GAINS,
    TIE,
    TUNED_FILE,
    ablation,
    controller_sets,
    held_out,
    spreads,
    with_controllers,
)
from .comparison import claims as comparison_claims
from .progress import Progress
from .report_checks import READINGS, convergence, sensitivity
from .report_figures import figures
from .scenario import Scenario, bundled_dir, load, shipped
from .simulate import SimulationResult, simulate
from .tune import ERROR_BOUND, held_out_variants

BASELINES = ("PID", "SMC", "FTSMC")
CONTROLLERS = ("PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC")
#: Bandwidths searched for every baseline, rad/s; the top is the fastest pole of the paper's
#: NNFTSMC (Ψ_roll = 45.65), so no baseline is given more bandwidth than the proposed controller.
BANDWIDTH_GRID = tuple(float(w) for w in np.round(np.geomspace(2.0, 45.65, 12), 3))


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


def _run(scenario: Scenario, label: str) -> Run:
    """Controller ``label`` of ``scenario``, recorded, with the NumPy metrics."""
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
    bandwidth_rule: dict[str, Any] = field(default_factory=dict)
    comparisons: dict[str, dict[str, dict[str, Run]]] = field(default_factory=dict)
    spreads: dict[str, dict[str, float | None]] = field(default_factory=dict)
    tuned_record: dict[str, Any] = field(default_factory=dict)
    held_out: dict[str, Any] = field(default_factory=dict)
    ablation: dict[str, Any] = field(default_factory=dict)
    paper_fit: paper_fit.FitResult | None = None
    sensitivity: list[dict[str, Any]] = field(default_factory=list)
    convergence: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, str] = field(default_factory=dict)
    vehicle: dict[str, Any] = field(default_factory=dict)
    beyond: dict[str, Any] | None = None
    seconds: float = 0.0

    @property
    def runs(self) -> dict[str, dict[str, Run]]:
        """The runs of the first comparison (the paper's gains), which the figures show."""
        return self.comparisons["paper gains"]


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


def bandwidth_rule(scenario: Scenario, progress: Progress) -> dict[str, Any]:
    """The former single-bandwidth rule, kept as a documented row: every baseline's total Σ|e|
    (three axes) on sine tracking for each bandwidth ω of :data:`BANDWIDTH_GRID`, and the best."""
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
            progress.advance(f"rule {label} ω={omega:g}")
        table["scores"][label] = scores
        chosen[label] = BANDWIDTH_GRID[int(np.argmin(scores))]
    table["chosen"] = chosen
    return table


def run_all(scenario: Scenario, progress: Progress) -> dict[str, Run]:
    """Every controller of :data:`CONTROLLERS` in ``scenario``."""
    runs = {}
    for label in CONTROLLERS:
        runs[label] = _run(scenario, label)
        progress.advance(f"{scenario.name} {label}")
    return runs


def claims(report: Report, comparison: str = "paper gains") -> list[dict[str, Any]]:
    """Per table cell of one comparison: our values and whether each claim holds (ties by the
    restart spread, see :mod:`gimbalctl.comparison`)."""
    return comparison_claims(report.comparisons[comparison], report.spreads[comparison])


def write_report(report: Report, out: Path) -> None:
    from .report_text import render

    (out / "REPORT.md").write_text(render(report), encoding="utf-8")


def results_json(report: Report) -> dict[str, Any]:
    diff = {case: {"errors": value["errors"]} for case, value in report.differentiator.items()}
    return {
        "paper": "Feng & Zhang, Energies 2021, 14(20), 6532",
        "scenarios": report.scenarios,
        "differentiator": diff,
        "single_bandwidth_rule": report.bandwidth_rule,
        "tuned": report.tuned_record,
        "comparisons": {
            name: {
                "metrics": {
                    exp: {label: run.metrics for label, run in runs.items()}
                    for exp, runs in comparison.items()
                },
                "restart_spread": report.spreads[name],
                "claims": claims(report, name),
                "held_out": report.held_out[name],
                "network_ablation": report.ablation[name],
            }
            for name, comparison in report.comparisons.items()
        },
        "sensitivity": report.sensitivity,
        "convergence": report.convergence,
        "paper_fit": report.paper_fit.to_json() if report.paper_fit else None,
        "figures": report.figures,
        "vehicle": report.vehicle,
        "beyond_the_paper": report.beyond,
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


def _tuned_scenario(folder: Path) -> Scenario:
    """The tuned controllers: ``sine_tracking_tuned.toml`` in ``folder``, else the bundled one."""
    return load(shipped(TUNED_FILE, folder) or bundled_dir() / TUNED_FILE)


def run_comparisons(
    closed: dict[str, Scenario], tuned: Scenario, progress: Progress
) -> tuple[dict[str, dict[str, dict[str, Run]]], dict[str, dict[str, float | None]]]:
    """Every controller of both comparisons in both experiments, and their restart spreads."""
    sets = controller_sets(closed["sine_tracking"], tuned)
    runs = {}
    for name, tables in sets.items():
        runs[name] = {
            experiment: run_all(with_controllers(scenario, tables), progress)
            for experiment, scenario in closed.items()
        }
    return runs, {name: spreads(tuned, tables, name) for name, tables in sets.items()}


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
    tuned = _tuned_scenario(folder)
    if duration is not None:
        closed = {k: v.with_changes(loop={"duration": duration}) for k, v in closed.items()}
        settle = min(float(td.differentiator["settling_time"]), duration / 2)
        short = {**td.differentiator, "duration": duration, "settling_time": settle}
        td = Scenario(td.name, {}, {}, {}, td.description, td.source, short)
    labels = len(CONTROLLERS) + len(PAPER_GAINS)
    total = (
        len(BASELINES) * len(BANDWIDTH_GRID)
        + 2 * 2 * len(CONTROLLERS)
        + 2 * len(READINGS) * len(CONTROLLERS)
        + 2 * 3 * labels
    )
    progress = Progress(total, show_progress)
    report = Report(
        scenarios={k: v.source for k, v in closed.items()}
        | {"differentiator": td.source, "tuned": tuned.source}
    )
    report.differentiator = differentiator_experiment(td)
    report.bandwidth_rule = bandwidth_rule(closed["sine_tracking"], progress)
    report.tuned_record = tuned.tuning
    report.comparisons, report.spreads = run_comparisons(closed, tuned, progress)
    sets = controller_sets(closed["sine_tracking"], tuned)
    first = {name: with_controllers(s, sets["paper gains"]) for name, s in closed.items()}
    variants = held_out_variants(closed["sine_tracking"], locking=closed["attitude_locking"])
    report.held_out = {
        name: held_out(tables, closed["sine_tracking"], variants) for name, tables in sets.items()
    }
    report.ablation = ablation(sets, closed)
    report.sensitivity = sensitivity(first, progress)
    every = sets["paper gains"] | {f"{c} tuned": sets["all tuned"][c] for c in PAPER_GAINS}
    report.convergence = convergence(
        {name: with_controllers(s, every) for name, s in closed.items()}, progress
    )
    report.paper_fit = paper_fit.search(first["sine_tracking"], first["attitude_locking"])
    report.vehicle = vehicle.study(tuned, duration)
    beyond_tuned = beyond.tuned_scenario(folder)
    if beyond_tuned is not None:
        report.scenarios["beyond the paper"] = beyond_tuned.source
        report.beyond = beyond.study(
            tuned, beyond_tuned, closed["sine_tracking"], closed["attitude_locking"], duration
        )
    report.figures = figures(report, out)
    for name, suffix in (("paper gains", ""), ("all tuned", "_tuned")):
        for experiment, runs in report.comparisons[name].items():
            for label, run in runs.items():
                if suffix and label not in PAPER_GAINS:
                    continue  # the tuned baselines are the same runs in both comparisons
                run.result.to_npz(out / f"{experiment}_{label}{suffix}.npz")
    report.seconds = clock.perf_counter() - started
    write_report(report, out)
    (out / "results.json").write_text(
        json.dumps(_clean(results_json(report)), indent=2, default=_json_default), encoding="utf-8"
    )
    if write is not None:
        write(f"report written to {out}/REPORT.md in {report.seconds:.1f} s")
    return report


def iter_claim_summary(rows: Iterable[dict[str, Any]]) -> Iterable[str]:
    """One line per table: in how many cells each claim holds (ties counted apart)."""
    by_table: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        by_table.setdefault(row["table"], []).append(row)
    for number, cells in by_table.items():
        lowest = sum(c["nnftsmc_lowest"] == HOLDS for c in cells)
        ties = sum(c["nnftsmc_lowest"] == TIE for c in cells)
        order = sum(c["full_order"] == HOLDS for c in cells)
        yield (
            f"Table {number}: NNFTSMC lowest in {lowest}/3 axes ({ties} tied), full ordering in "
            f"{order}/3"
        )
