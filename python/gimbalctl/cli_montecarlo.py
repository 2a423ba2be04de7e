"""The ``gimbalctl montecarlo`` verb: sweeps, their table, and why a sweep failed."""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

from . import _core
from .cli_common import EXIT_OK, EXIT_RUN_FAILED, dask_executor
from .cli_responses import load_limited
from .errors import ScenarioError
from .limits import MAX_SEED, MAX_THREADS
from .montecarlo import MonteCarloResult, sweep, write
from .progress import Progress

#: The loop's noise table keys that make runs differ without any perturbation.
NOISE_AMPLITUDES = ("angle_amplitude", "rate_amplitude")


def perturbations_of(
    scenario_table: dict[str, object], options: list[str], source: str
) -> dict[str, object]:
    table = dict(scenario_table)
    for option in options:
        key, sep, value = option.partition("=")
        try:
            if not sep:
                raise ValueError
            table[key.strip()] = float(value)
        except ValueError:
            raise ScenarioError(
                source, f"--perturb {option}: expected KEY=WIDTH, e.g. inertia=0.2"
            ) from None
    return table


def montecarlo(args: argparse.Namespace) -> int:
    """The ``montecarlo`` verb."""

    scenario = load_limited(args)
    source = str(args.scenario)
    settings = scenario.montecarlo
    runs = args.runs if args.runs is not None else int(settings.get("runs", 100))
    seed = args.seed if args.seed is not None else int(settings.get("seed", 0))
    if not 1 <= runs <= _core.MAX_RUNS:
        raise ScenarioError(
            source, f"--runs: must be an integer in [1, {_core.MAX_RUNS}] (MAX_RUNS)"
        )
    if not 0 <= args.threads <= MAX_THREADS:
        raise ScenarioError("--threads", f"must be an integer from 0 (all cores) to {MAX_THREADS}")
    if not 0 <= seed <= MAX_SEED:
        raise ScenarioError("--seed", f"must be an integer from 0 to {MAX_SEED}")
    perturbations = perturbations_of(dict(settings.get("perturbations", {})), args.perturb, source)
    error_bound = float(settings.get("error_bound", 10.0))
    labels = args.controller or list(scenario.controllers)
    executor, closer = dask_executor(args.dask)
    progress = Progress(runs * len(labels), enabled=not args.quiet)
    results = {}
    try:
        for label in labels:
            before = progress.done

            def report(done: int, _total: int, before: int = before, label: str = label) -> None:
                while progress.done < before + done:
                    progress.advance(f"{label}")

            # Runs that stop early are reported below, once, in the failure lines.
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    results[label] = sweep(
                        scenario,
                        label,
                        runs,
                        seed,
                        perturbations,
                        executor=executor,
                        threads=args.threads,
                        progress=report,
                        settling_time=float(settings.get("settling_time", 1.0)),
                        error_bound=error_bound,
                    )
            except ValueError as error:
                raise ScenarioError(source, str(error)) from None
    finally:
        closer()
    print(f"scenario {scenario.name}: {runs} runs per controller, seed {seed}")
    print(f"perturbations (relative half-widths): {perturbations}")
    if not any(v for k, v in perturbations.items() if k != "noise_seed"):
        noisy = any(scenario.loop.get("noise", {}).get(k, 0) for k in NOISE_AMPLITUDES)
        differ = "only in their sensor noise" if noisy else "in nothing: they are identical"
        print(f"note: nothing is perturbed, so the runs differ {differ}")
    # The time integrals, which do not change with the sample time, summed over the axes.
    columns = ("total iae [rad·s] median [p5, p95]", "total ise [rad²·s] median")
    print(f"{'controller':<10} {'bounded':>8} {columns[0]:>38} {columns[1]:>26}")
    for label, result in results.items():
        keep = result.bounded
        iae = result.metrics["iae"][keep].sum(axis=1)
        ise = result.metrics["ise"][keep].sum(axis=1)
        if iae.size:
            low, high = np.percentile(iae, [5, 95])
            spread = f"{np.median(iae):10.4g} [{low:.4g}, {high:.4g}]"
            print(f"{label:<10} {result.bounded_share:8.1%} {spread:>38} {np.median(ise):26.4g}")
        else:
            print(f"{label:<10} {result.bounded_share:8.1%} {'no bounded run':>38}")
    for path in write(results, args.out):
        print(f"wrote {path}")
    failures = [_failures(label, r, error_bound) for label, r in results.items()]
    failures = [f for f in failures if f]
    for line in failures:
        print(line, file=sys.stderr)
    return EXIT_RUN_FAILED if failures else EXIT_OK


def _failures(label: str, result: MonteCarloResult, error_bound: float) -> str:
    """One line on the runs of ``label`` that did not stay bounded (empty if all did)."""
    stopped = [s for s in result.stopped if s is not None]
    left = int((~result.bounded).sum()) - len(stopped)
    if not stopped and not left:
        return ""
    parts = []
    if stopped:
        parts.append(f"{len(stopped)} stopped early (first: {stopped[0]})")
    if left:
        parts.append(f"{left} left the error bound of {error_bound:g} rad")
    return f"{label}: {result.runs - len(stopped) - left} of {result.runs} runs bounded; " + (
        ", ".join(parts)
    )
