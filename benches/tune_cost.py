"""Where the time of a tuning evaluation goes: per gain set, the tracking variants in
``batch_gains``, the step checks, the linearised PID check and what Python adds around them,
for a population near each shipped tuned controller (as CMA-ES draws one) and for a random one
(as differential evolution starts), whose runs mostly end early over their budget.

Usage: python benches/tune_cost.py [--repeats N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

import gimbalctl
from gimbalctl import stability, tune

POPULATION = 12


def _best_of(repeats: int, call: object) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return min(times)


def measure(label: str, near: bool, repeats: int) -> dict[str, float]:
    sine = gimbalctl.load("sine_tracking")
    tuned = gimbalctl.load("sine_tracking_tuned")
    variants = tune.tuning_variants(sine)
    budgets = np.array([tune.variation_budget(v) for v in variants])
    checks = stability.step_variants(sine)
    problem = tune.Problem(tune.check_label(tuned, label), variants, budgets, checks=checks)
    rng = np.random.default_rng(1)
    if near:
        points = problem.start() + rng.normal(0.0, 0.2, (POPULATION, len(problem.gains)))
        points = np.clip(points, problem.lower, problem.upper)
    else:
        unit = rng.random((POPULATION, len(problem.gains)))
        points = problem.lower + unit * (problem.upper - problem.lower)
    tables = [problem.table_at(x) for x in points]
    step_tables = [v.table() for v in checks]
    evaluation = problem.evaluate_tables(tables)
    total = _best_of(repeats, lambda: problem.evaluate(points))
    tracking = _best_of(repeats, lambda: problem.evaluate_tables(tables))
    steps = _best_of(repeats, lambda: problem._run(tables, step_tables, stability.STEP_SETTLE))
    linear = _best_of(repeats, lambda: stability.linear_violation(tables, sine.plant, 1e-3))
    _, tracks = problem.score(evaluation)
    return {
        "per_set_ms": 1e3 * total / POPULATION,
        "tracking_ms": 1e3 * tracking / POPULATION,
        "steps_all_ms": 1e3 * steps / POPULATION,
        "linear_ms": 1e3 * linear / POPULATION,
        "samples_run_share": float(evaluation.samples.sum() / (problem.samples.sum() * POPULATION)),
        "tracking_feasible_share": float(tracks.mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=Path("benches/results/tune_cost.json"))
    args = parser.parse_args()
    out: dict[str, object] = {"load_before": os.getloadavg()[0], "rows": {}}
    rows: dict[str, object] = {}
    columns = "ms per set | tracking | steps (all) | linear | samples run | tracks in budget"
    print(f"| controller | population | {columns} |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for label in ("PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC"):
        for near in (True, False):
            row = measure(label, near, args.repeats)
            rows[f"{label} {'near' if near else 'random'}"] = row
            print(
                f"| {label} | {'near the tuned' if near else 'random'} | {row['per_set_ms']:.1f} | "
                f"{row['tracking_ms']:.1f} | {row['steps_all_ms']:.1f} | {row['linear_ms']:.2f} | "
                f"{100 * row['samples_run_share']:.0f} % | "
                f"{100 * row['tracking_feasible_share']:.0f} % |",
                flush=True,
            )
    out["rows"] = rows
    out["load_after"] = os.getloadavg()[0]
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
