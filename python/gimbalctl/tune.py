"""``gimbalctl tune``: one tuning procedure for every controller kind, so that a comparison of
controllers is decided by the controllers and not by how they were tuned.

The procedure, the same for PID, SMC, FTSMC, GFTSMC and NNFTSMC:

- Every gain of the law is searched in log10 space within the bounds of :data:`SEARCH_SPACE`
  (per axis where the law has one gain per axis); the other keys of the table stay as given.
- The optimizer is scipy's ``differential_evolution`` (seeded, ``vectorized=True``, no polish),
  with the same population (:data:`POPULATION`), the same number of gain sets evaluated per
  restart and the same number of restarts for every controller. Each restart starts from its
  own Latin hypercube with the table's own gains as one member.
- Objective: a metric (default ``iae_sum``, the paper's Σ|e| of Tables 2 and 4) summed over the
  axes, then averaged (``mean``) or maximised (``worst``) over the tuning variants of the
  scenario (:func:`tuning_variants`: nominal, plant inertia ±20 % with the controller's model
  unchanged, sensor noise).
- Shared constraints: every controller gets the same torque limit (:data:`TORQUE_LIMIT`), and the
  torque's total variation ``Σ|u_k - u_(k-1)|`` on each axis and variant must stay within
  :data:`VARIATION_FACTOR` times that of the ideal feedforward torque of the variant
  (:func:`feedforward_torque`). A gain set that diverges, stops (gimbal lock) or exceeds the
  variation budget is infeasible: it scores above every feasible gain set
  (``PENALTY · (1 + violation)``), ranked among the infeasible by how far it misses.

Population evaluations go through ``_core.batch_gains`` (all cores, GIL released), or chunk by
chunk through any ``concurrent.futures.Executor`` (a process pool, a ``dask.distributed``
client). A seed gives the same result bit for bit. :mod:`gimbalctl.tune_report` adds the checks
(held-out scenarios, gain sensitivity, the network ablation) and writes the outputs.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .gains import SEARCH_SPACE, Gain, check_label, gains_of
from .montecarlo import _as_executor
from .scenario import Scenario
from .variants import (
    INERTIA_SPREAD,
    SENSOR_NOISE,
    VARIATION_FACTOR,
    Variant,
    feedforward_torque,
    held_out_variants,
    scaled_inertia,
    tuning_variants,
    variation_budget,
)

__all__ = [
    "AGGREGATES",
    "EVALUATIONS",
    "INERTIA_SPREAD",
    "OBJECTIVES",
    "PENALTY",
    "POPULATION",
    "RESTARTS",
    "SEARCH_SPACE",
    "SENSOR_NOISE",
    "TORQUE_LIMIT",
    "VARIATION_FACTOR",
    "Evaluation",
    "Gain",
    "Problem",
    "Restart",
    "TuneResult",
    "Variant",
    "check_label",
    "feedforward_torque",
    "gains_of",
    "held_out_variants",
    "scaled_inertia",
    "search",
    "tune",
    "tuning_variants",
    "variation_budget",
]

Array = npt.NDArray[np.float64]

#: Torque limit shared by every tuned controller, N·m. The paper states none; 3 N·m is about the
#: largest torque of the paper's NNFTSMC on sine tracking (3.05 N·m nominal, yaw), so the limit
#: clips the paper's controller on at most 0.04 % of the samples (Σ|e| changes by ≤ 0.05).
TORQUE_LIMIT = 3.0
#: Gain sets evaluated per restart (default): the population times the generations plus one.
EVALUATIONS = 400
#: Restarts (default), each an independent search from its own seed.
RESTARTS = 2
#: Population of every search, whatever the number of gains, so that the budgets are equal.
POPULATION = 20
#: Score of an infeasible gain set is ``PENALTY · (1 + violation)``: above any feasible score
#: (a bounded 5 s run at 1 kHz has Σ|e| < 3 · 5000 · ERROR_BOUND = 1.5e5).
PENALTY = 1e6
#: A run whose |e| reaches this (rad) diverged (as in the report and Monte Carlo sweeps).
ERROR_BOUND = 10.0
#: The objective ``max_error_settled`` is taken after this time, s.
SETTLING_TIME = 1.0
#: Metrics a tuner may minimise.
OBJECTIVES = ("iae_sum", "ise_sum", "iae", "ise", "itae", "rms", "max_error_settled")
#: How the objective combines the variants.
AGGREGATES = ("mean", "worst")


def _evaluate_chunk(payload: dict[str, Any]) -> dict[str, Any]:
    """One chunk of a population (module-level so that executors can pickle it)."""
    return _core.batch_gains(
        payload["tables"],
        payload["variants"][0]["loop"],
        payload["variants"][0]["plant"],
        variants=payload["variants"],
        threads=payload["threads"],
        settling_time=SETTLING_TIME,
        error_bound=ERROR_BOUND,
    )


@dataclass
class Evaluation:
    """Metrics of gain sets on variants: per-axis arrays ``(sets, variants, 3)``."""

    metrics: dict[str, Array]
    bounded: npt.NDArray[np.bool_]
    samples: npt.NDArray[np.int64]


class Problem:
    """A controller table, the gains searched in it, the variants and the constraints."""

    def __init__(
        self,
        table: Mapping[str, Any],
        variants: Sequence[Variant],
        budgets: Array,
        *,
        metric: str = "iae_sum",
        aggregate: str = "mean",
        torque_limit: float | None = TORQUE_LIMIT,
        executor: Any = None,
        threads: int = 0,
        stop_over_budget: bool = True,
    ) -> None:
        if metric not in OBJECTIVES:
            raise ValueError(f"metric: must be one of {', '.join(OBJECTIVES)}")
        if aggregate not in AGGREGATES:
            raise ValueError(f"aggregate: must be one of {', '.join(AGGREGATES)}")
        self.table = dict(table)
        if torque_limit is not None:
            self.table["torque_limit"] = float(torque_limit)
        self.gains = gains_of(str(self.table["kind"]))
        self.variants = list(variants)
        if metric == "max_error_settled":
            default = float(_core.defaults()["loop"]["duration"])
            durations = [float(v.loop.get("duration", default)) for v in self.variants]
            if min(durations) <= SETTLING_TIME:
                raise ValueError(
                    f"metric: max_error_settled is taken after {SETTLING_TIME:g} s and a tuning "
                    f"variant lasts {min(durations):g} s: it would be undefined (NaN)"
                )
        self.budgets = np.asarray(budgets, dtype=float).reshape(len(self.variants), 3)
        self.metric = metric
        self.aggregate = aggregate
        self.executor = _as_executor(executor)
        self.threads = threads
        self.stop_over_budget = stop_over_budget
        self.lower = np.log10([g.low for g in self.gains])
        self.upper = np.log10([g.high for g in self.gains])
        # As the core counts them: t_k = k·dt for t_k < duration.
        defaults = _core.defaults()["loop"]
        self.samples = np.array(
            [
                math.ceil(
                    float(v.loop.get("duration", defaults["duration"]))
                    / float(v.loop.get("sample_time", defaults["sample_time"]))
                    - 1e-9
                )
                for v in self.variants
            ]
        )

    def start(self) -> Array:
        """The table's own gains in search space (clipped into the bounds)."""
        values = [g.read(self.table) for g in self.gains]
        logs = [
            np.log10(v) if v is not None and v > 0 else (lo + hi) / 2
            for v, lo, hi in zip(values, self.lower, self.upper, strict=True)
        ]
        return np.asarray(np.clip(np.asarray(logs, dtype=float), self.lower, self.upper))

    def table_at(self, x: Array) -> dict[str, Any]:
        """The controller table with the gains at search point ``x`` (log10 values)."""
        table = copy.deepcopy(self.table)
        for gain, value in zip(self.gains, x, strict=True):
            gain.write(table, float(10.0**value))
        return table

    def evaluate_tables(self, tables: Sequence[Mapping[str, Any]]) -> Evaluation:
        """Every table on every variant, here or chunk by chunk on the executor. A run over its
        variation budget stops there (it is infeasible already) unless ``stop_over_budget`` is
        off."""
        variants = [v.table() for v in self.variants]
        if self.stop_over_budget:
            for table, budget in zip(variants, self.budgets, strict=True):
                table["variation_limit"] = budget.tolist()
        payloads = [{"tables": list(tables), "variants": variants, "threads": self.threads}]
        if self.executor is not None:
            size = max(1, -(-len(tables) // 8))
            payloads = [
                {"tables": list(tables[i : i + size]), "variants": variants, "threads": 1}
                for i in range(0, len(tables), size)
            ]
            parts = [
                f.result() for f in [self.executor.submit(_evaluate_chunk, p) for p in payloads]
            ]
        else:
            parts = [_evaluate_chunk(payloads[0])]
        names = [k for k, v in parts[0].items() if isinstance(v, np.ndarray) and v.ndim == 3]
        return Evaluation(
            metrics={n: np.concatenate([p[n] for p in parts]) for n in names},
            bounded=np.concatenate([p["bounded"] for p in parts]),
            samples=np.concatenate([p["samples"] for p in parts]),
        )

    def score(self, evaluation: Evaluation) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Scores (lower is better) and feasibility of each gain set. The violation of an
        infeasible set adds, over the variants, the relative excess of the variation over its
        budget, the share of the run not reached (a budget blown early is worse) and 1 for a
        diverged or stopped run."""
        totals = evaluation.metrics[self.metric].sum(axis=2)
        variation = evaluation.metrics["chattering"]
        excess = np.maximum(variation / self.budgets[None, :, :] - 1.0, 0.0).sum(axis=2)
        unfinished = 1.0 - evaluation.samples / np.maximum(self.samples[None, :], 1)
        diverged = ~evaluation.bounded
        violation = excess + unfinished + diverged
        feasible = ~diverged.any(axis=1) & (excess.sum(axis=1) == 0.0)
        objective = totals.mean(axis=1) if self.aggregate == "mean" else totals.max(axis=1)
        scores = np.where(feasible, objective, PENALTY * (1.0 + violation.sum(axis=1)))
        return np.asarray(scores, dtype=float), feasible

    def score_tables(
        self, tables: Sequence[Mapping[str, Any]]
    ) -> tuple[Array, npt.NDArray[np.bool_], Evaluation]:
        """Scores, feasibility and metrics of controller tables."""
        evaluation = self.evaluate_tables(tables)
        scores, feasible = self.score(evaluation)
        return scores, feasible, evaluation

    def evaluate(self, points: Array) -> tuple[Array, npt.NDArray[np.bool_], Evaluation]:
        """:meth:`score_tables` of the search points ``points`` (shape ``(sets, gains)``)."""
        return self.score_tables([self.table_at(x) for x in points])


@dataclass
class Restart:
    """One search: its seed, best point and score, and the best score after each generation as
    ``(gain sets evaluated, best score)``."""

    seed: int
    best: Array
    score: float
    feasible: bool
    history: list[tuple[int, float]] = field(default_factory=list)


def search(
    problem: Problem,
    *,
    evaluations: int = EVALUATIONS,
    restarts: int = RESTARTS,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
) -> list[Restart]:
    """``restarts`` differential-evolution searches of ``evaluations`` gain sets each; restart
    ``r`` draws from the ``r``-th child of ``numpy.random.SeedSequence(seed)``.
    ``progress(n)`` is called after every generation with the gain sets it evaluated."""
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    if evaluations < POPULATION:
        raise ValueError(f"evaluations: must be >= {POPULATION} (one population)")
    if restarts < 1:
        raise ValueError("restarts: must be >= 1")
    generations = evaluations // POPULATION - 1
    bounds = list(zip(problem.lower, problem.upper, strict=True))
    out = []
    for index, child in enumerate(np.random.SeedSequence(seed).spawn(restarts)):
        rng = np.random.default_rng(child)
        unit = qmc.LatinHypercube(d=len(problem.gains), rng=rng).random(POPULATION)
        init = problem.lower + unit * (problem.upper - problem.lower)
        init[0] = problem.start()
        restart = Restart(seed=index, best=init[0], score=float("inf"), feasible=False)
        done = 0

        def objective(x: Array, restart: Restart = restart) -> Array:
            nonlocal done
            scores, feasible, _ = problem.evaluate(np.asarray(x).T)
            done += scores.size
            best = int(np.argmin(scores))
            if scores[best] < restart.score:
                restart.score = float(scores[best])
                restart.best = np.asarray(x).T[best].copy()
                restart.feasible = bool(feasible[best])
            restart.history.append((done, restart.score))
            if progress is not None:
                progress(scores.size)
            return scores

        differential_evolution(
            objective,
            bounds,
            maxiter=generations,
            init=init,
            rng=rng,
            tol=0.0,
            atol=0.0,
            polish=False,
            vectorized=True,
            updating="deferred",
        )
        out.append(restart)
    return out


#: Per-axis metrics of the held-out table.
HELD_OUT_METRICS = ("iae_sum", "iae", "peak_torque", "saturated_share", "chattering")
#: Relative change of each gain in the sensitivity table.
SENSITIVITY_STEP = 0.1


@dataclass
class TuneResult:
    """Everything ``gimbalctl tune`` reports (see :mod:`gimbalctl.tune_report` for the files)."""

    label: str
    kind: str
    source: str
    metric: str
    aggregate: str
    evaluations: int
    seed: int
    torque_limit: float | None
    variation_factor: float
    variants: list[str]
    budgets: Array
    gains: list[Gain]
    restarts: list[Restart]
    table: dict[str, Any]
    start_score: float
    on_bound: list[str]
    held_out: dict[str, dict[str, Any]]
    sensitivity: list[dict[str, Any]]
    ablation: dict[str, Any] | None
    seconds: float = 0.0

    @property
    def best(self) -> Restart:
        """The restart with the lowest score (the first of equals)."""
        return min(self.restarts, key=lambda r: r.score)

    @property
    def spread(self) -> tuple[float, float]:
        """Best and worst score over the restarts."""
        scores = [r.score for r in self.restarts]
        return min(scores), max(scores)


def _held_out(problem: Problem, table: Mapping[str, Any], variants: Sequence[Variant]) -> Any:
    if not variants:
        return {}
    checks = Problem(
        table,
        variants,
        np.ones((len(variants), 3)),
        metric=problem.metric,
        torque_limit=None,
        executor=problem.executor,
        threads=problem.threads,
        stop_over_budget=False,
    )
    evaluation = checks.evaluate_tables([table])
    return {
        v.name: {
            "bounded": bool(evaluation.bounded[0, i]),
            **{m: evaluation.metrics[m][0, i].tolist() for m in HELD_OUT_METRICS},
        }
        for i, v in enumerate(variants)
    }


def _sensitivity(problem: Problem, best: Array, best_score: float) -> list[dict[str, Any]]:
    """Each gain ×(1 ± :data:`SENSITIVITY_STEP`) alone: the change of the score, in %."""
    shift = np.log10([1 - SENSITIVITY_STEP, 1 + SENSITIVITY_STEP])
    points = np.array([best + np.eye(best.size)[j] * s for j in range(best.size) for s in shift])
    scores, feasible, _ = problem.evaluate(points)
    rows = []
    for j, gain in enumerate(problem.gains):
        change = []
        for k in (2 * j, 2 * j + 1):
            relative = float(100.0 * (scores[k] - best_score) / best_score)
            change.append(relative if feasible[k] else None)
        rows.append(
            {
                "gain": gain.name,
                "value": float(10.0 ** best[j]),
                "minus": change[0],
                "plus": change[1],
            }
        )
    return rows


def tune(
    scenario: Scenario,
    label: str,
    *,
    evaluations: int = EVALUATIONS,
    restarts: int = RESTARTS,
    seed: int = 0,
    metric: str = "iae_sum",
    aggregate: str = "mean",
    torque_limit: float | None = TORQUE_LIMIT,
    variation_factor: float = VARIATION_FACTOR,
    variants: Sequence[Variant] | None = None,
    held_out: Sequence[Variant] | None = None,
    executor: Any = None,
    threads: int = 0,
    progress: Callable[[int], None] | None = None,
) -> TuneResult:
    """Tunes every gain of controller ``label`` of ``scenario`` by the procedure of this module.

    ``variants`` default to :func:`tuning_variants`, ``held_out`` to :func:`held_out_variants`.
    The result holds the tuned table (a drop-in ``[controllers.<label>]``), every restart, the
    gains that ended within 1 % (in log space) of a bound, the held-out metrics, the ±10 %
    sensitivity of the score to each gain and, for NNFTSMC, the same gains without the network.
    """
    import time as clock

    started = clock.perf_counter()
    table = check_label(scenario, label)
    if not (variation_factor > 0 and np.isfinite(variation_factor)):
        raise ValueError("variation_factor: must be a finite number > 0")
    if torque_limit is not None and not (torque_limit > 0 and np.isfinite(torque_limit)):
        raise ValueError("torque_limit: must be a finite number > 0")
    variants = list(variants) if variants is not None else tuning_variants(scenario)
    if not variants:
        raise ValueError("variants: at least one scenario variant is needed to tune on")
    budgets = np.array([variation_budget(v, variation_factor) for v in variants])
    problem = Problem(
        table,
        variants,
        budgets,
        metric=metric,
        aggregate=aggregate,
        torque_limit=torque_limit,
        executor=executor,
        threads=threads,
    )
    start_score = float(problem.evaluate(problem.start()[None, :])[0][0])
    runs = search(problem, evaluations=evaluations, restarts=restarts, seed=seed, progress=progress)
    best = min(runs, key=lambda r: r.score)
    tuned = problem.table_at(best.best)
    margin = 0.01 * (problem.upper - problem.lower)
    near = (best.best <= problem.lower + margin) | (best.best >= problem.upper - margin)
    on_bound = [g.name for g, flag in zip(problem.gains, near, strict=True) if flag]
    checks = list(held_out) if held_out is not None else held_out_variants(scenario)
    ablation = None
    if table["kind"] == "nnftsmc":
        without = {**tuned, "network": None}
        scores, feasible, _ = problem.score_tables([without])
        ablation = {
            "score": float(scores[0]),
            "feasible": bool(feasible[0]),
            "held_out": _held_out(problem, without, checks),
        }
    return TuneResult(
        label=label,
        kind=str(table["kind"]),
        source=scenario.source,
        metric=metric,
        aggregate=aggregate,
        evaluations=(evaluations // POPULATION) * POPULATION,
        seed=seed,
        torque_limit=torque_limit,
        variation_factor=variation_factor,
        variants=[v.name for v in variants],
        budgets=budgets,
        gains=problem.gains,
        restarts=runs,
        table=tuned,
        start_score=start_score,
        on_bound=on_bound,
        held_out=_held_out(problem, tuned, checks),
        sensitivity=_sensitivity(problem, best.best, best.score),
        ablation=ablation,
        seconds=clock.perf_counter() - started,
    )
