"""Monte Carlo sweeps: many perturbed runs of one scenario, in Rust, on threads or on any
``concurrent.futures.Executor`` (a ``dask.distributed`` client included).

Run ``i`` of a sweep draws its perturbations from a generator seeded by ``(seed, i)``, so a sweep
gives the same numbers bit for bit however it is split into chunks, threads or machines.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core, baselines, metrics
from .errors import ScenarioError
from .scenario import Scenario
from .simulate import AXES

Array = npt.NDArray[np.float64]

#: Metrics returned per run and axis: those of :mod:`gimbalctl.metrics`, which the core's
#: streaming accumulator computes under the same names.
METRICS = tuple(metrics.DESCRIPTIONS)


@dataclass
class MonteCarloResult:
    """Per-run metrics of one controller: ``metrics[name]`` has shape ``(runs, 3)``.

    A run that stopped early (``stopped[i]`` says why) has NaN metrics: what it covered is not
    comparable with a whole run. ``bounded`` is true for runs that completed with every |e|
    within the error bound.
    """

    label: str
    metrics: dict[str, Array]
    bounded: npt.NDArray[np.bool_]
    stopped: list[str | None]
    factors: Array
    factor_names: list[str]
    seed: int
    perturbations: dict[str, Any] = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return int(self.bounded.size)

    @property
    def stopped_runs(self) -> int:
        """Runs that ended before their last sample."""
        return sum(s is not None for s in self.stopped)

    @property
    def bounded_share(self) -> float:
        """Share of runs that completed with every |e| within the error bound."""
        return float(self.bounded.mean()) if self.bounded.size else 0.0

    def to_pandas(self) -> Any:
        """One row per run: metrics per axis, factors, ``bounded``, ``stopped``
        (:func:`gimbalctl.interop.montecarlo_frame`; needs pandas)."""
        from .interop import montecarlo_frame

        return montecarlo_frame(self)

    def summary(self) -> dict[str, Any]:
        """Median, 5th and 95th percentiles of every metric per axis, over the bounded runs."""
        keep = self.bounded
        out: dict[str, Any] = {
            "runs": self.runs,
            "bounded_share": self.bounded_share,
            "stopped_runs": self.stopped_runs,
        }
        for name, values in self.metrics.items():
            data = values[keep] if keep.any() else np.full((1, 3), np.nan)
            out[name] = {
                axis: {
                    "median": float(np.median(data[:, i])),
                    "p5": float(np.percentile(data[:, i], 5)),
                    "p95": float(np.percentile(data[:, i], 95)),
                }
                for i, axis in enumerate(AXES)
            }
        return out


def _chunk(payload: dict[str, Any]) -> dict[str, Any]:
    """One chunk of a sweep (module-level so executors can pickle it)."""
    return _core.batch(
        payload["controller"],
        payload["loop"],
        payload["plant"],
        runs=payload["runs"],
        first_run=payload["first_run"],
        seed=payload["seed"],
        perturbations=payload["perturbations"],
        threads=payload["threads"],
        settling_time=payload["settling_time"],
        error_bound=payload["error_bound"],
    )


def _as_executor(executor: Any) -> Executor | None:
    """A ``concurrent.futures.Executor``; a ``dask.distributed.Client`` gives its executor."""
    if executor is None or isinstance(executor, Executor):
        return executor
    if hasattr(executor, "get_executor"):
        return executor.get_executor()  # type: ignore[no-any-return]
    raise TypeError("executor must be a concurrent.futures.Executor or a dask.distributed.Client")


def sweep(
    scenario: Scenario,
    label: str,
    runs: int,
    seed: int = 0,
    perturbations: Mapping[str, Any] | None = None,
    *,
    executor: Any = None,
    chunk_size: int | None = None,
    threads: int = 0,
    settling_time: float = 1.0,
    error_bound: float = 10.0,
    progress: Callable[[int, int], None] | None = None,
) -> MonteCarloResult:
    """``runs`` perturbed runs of controller ``label`` of ``scenario``.

    Without ``executor`` the chunks run here, each spread over ``threads`` threads (0: all
    cores). With an executor (or a ``dask.distributed.Client``) every chunk is submitted to it
    and the results are gathered in order. ``progress(done, runs)`` is called after each chunk.
    ``perturbations`` holds relative half-widths of uniform factors ``1 + U(-w, w)``: ``inertia``,
    ``max_static``, ``coulomb``, ``viscous``, ``disturbance``, ``nominal_inertia``,
    ``base_motion`` (one scale on the base's motion), ``actuator_time_constant`` (per joint), and
    ``noise_seed`` (bool: every run its own noise and sensor seeds, default true).

    Runs that stop early (gimbal lock, a rejected value) get NaN metrics and a
    ``RuntimeWarning`` names how many stopped and why the first did.
    """
    if not isinstance(label, str):
        raise ScenarioError(
            "arguments",
            "label: must be the label of one of the scenario's controller tables (the sweep "
            "runs them in Rust; a controller object runs with gimbalctl.simulate)",
        )
    if label not in scenario.controllers:
        raise ScenarioError(scenario.source, f"controllers.{label}: no such controller")
    if runs < 1:
        raise ValueError("runs: must be >= 1")
    perturbations = dict(perturbations or {})
    table = baselines.resolve(scenario.controllers[label], scenario.plant, scenario.loop)
    size = chunk_size or max(1, min(runs, -(-runs // 20)))
    payloads: list[dict[str, Any]] = [
        {
            "controller": table,
            "loop": scenario.loop,
            "plant": scenario.plant,
            "runs": min(size, runs - start),
            "first_run": start,
            "seed": seed,
            "perturbations": perturbations,
            "threads": threads,
            "settling_time": settling_time,
            "error_bound": error_bound,
        }
        for start in range(0, runs, size)
    ]
    pool = _as_executor(executor)
    parts: list[dict[str, Any]] = []
    done = 0
    try:
        if pool is None:
            for payload in payloads:
                parts.append(_chunk(payload))
                done += payload["runs"]
                if progress:
                    progress(done, runs)
        else:
            futures = [pool.submit(_chunk, payload) for payload in payloads]
            for future, payload in zip(futures, payloads, strict=True):
                parts.append(future.result())
                done += payload["runs"]
                if progress:
                    progress(done, runs)
    except ValueError as error:
        raise ScenarioError(scenario.source, str(error)) from None
    stopped: list[str | None] = [s for p in parts for s in p["stopped"]]
    early = np.array([s is not None for s in stopped])
    values = {m: np.concatenate([p[m] for p in parts]) for m in METRICS}
    for value in values.values():
        value[early] = np.nan
    if early.any():
        first = next(s for s in stopped if s is not None)
        warnings.warn(
            f"{label}: {int(early.sum())} of {runs} runs stopped early (first: {first}); "
            "their metrics are NaN",
            RuntimeWarning,
            stacklevel=2,
        )
    return MonteCarloResult(
        label=label,
        metrics=values,
        bounded=np.concatenate([p["bounded"] for p in parts]),
        stopped=stopped,
        factors=np.concatenate([p["factors"] for p in parts]),
        factor_names=list(parts[0]["factor_names"]),
        seed=seed,
        perturbations=perturbations,
    )


def _finite(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by ``None`` (strict JSON: an
    undefined statistic, such as that of no bounded run, is ``null``)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write(results: Mapping[str, MonteCarloResult], out: Path) -> list[Path]:
    """CSV (one row per run and controller), JSON summary and box plots in ``out``."""
    from .plots import boxplot

    out.mkdir(parents=True, exist_ok=True)
    written = []
    csv_path = out / "montecarlo_runs.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        first = next(iter(results.values()))
        metric_columns = [f"{m}_{a}" for m in METRICS for a in AXES]
        writer.writerow(
            ["controller", "run", "bounded", "stopped", *metric_columns, *first.factor_names]
        )
        for label, result in results.items():
            for run in range(result.runs):
                values = [result.metrics[m][run, i] for m in METRICS for i in range(3)]
                why = result.stopped[run] or ""
                row = [label, run, bool(result.bounded[run]), why, *values]
                writer.writerow(row + result.factors[run].tolist())
    written.append(csv_path)
    summary_path = out / "montecarlo_summary.json"
    summary = {
        label: r.summary() | {"seed": r.seed, "perturbations": r.perturbations}
        for label, r in results.items()
    }
    summary_path.write_text(json.dumps(_finite(summary), indent=2), encoding="utf-8")
    written.append(summary_path)
    for metric in ("iae", "ise"):
        totals = {label: r.metrics[metric][r.bounded].sum(axis=1) for label, r in results.items()}
        fig, _ = boxplot(
            totals,
            f"total {metric} over 3 axes [{metrics.DESCRIPTIONS[metric][1]}] (bounded runs)",
            f"Monte Carlo: {metric}, {metrics.DESCRIPTIONS[metric][0]}, per controller",
        )
        path = out / f"montecarlo_{metric}.png"
        fig.savefig(path, dpi=100)
        written.append(path)
    return written
