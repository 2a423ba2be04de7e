"""The tuning problem of :mod:`gimbalctl.tune`: a controller table, the gains searched in it,
the variants it is scored on and the shared constraints, and the evaluation of gain sets
through ``_core.batch_gains``."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core, stability
from .gains import gains_of
from .montecarlo import _as_executor
from .variants import Variant

Array = npt.NDArray[np.float64]

#: Torque limit shared by every tuned controller, N·m. The paper states none; 3 N·m is about the
#: largest torque of the paper's NNFTSMC on sine tracking (3.05 N·m nominal, yaw), so the limit
#: clips the paper's controller on at most 0.04 % of the samples (Σ|e| changes by ≤ 0.05).
TORQUE_LIMIT = 3.0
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
        settling_time=payload["settling_time"],
        error_bound=ERROR_BOUND,
    )


@dataclass
class Evaluation:
    """Metrics of gain sets on variants: per-axis arrays ``(sets, variants, 3)``."""

    metrics: dict[str, Array]
    bounded: npt.NDArray[np.bool_]
    samples: npt.NDArray[np.int64]


class Problem:
    """A controller table, the gains searched in it, the variants and the constraints.

    ``checks`` are the step variants of :func:`gimbalctl.stability.step_variants` (none: no
    stability constraint, as for the held-out runs); the linearised check of a PID takes the
    plant and sample time of the first of them."""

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
        checks: Sequence[Variant] = (),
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
        self.checks = list(checks)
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
        return self.point(self.table)

    def point(self, table: Mapping[str, Any]) -> Array:
        """The gains of ``table`` in search space (clipped into the bounds); a gain it does not
        give is taken from the problem's own table."""
        values = [
            own if (own := g.read(table)) is not None else g.read(self.table) for g in self.gains
        ]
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

    def _run(
        self, tables: Sequence[Mapping[str, Any]], variants: list[dict[str, Any]], settling: float
    ) -> Evaluation:
        """Every table on every variant table, here or chunk by chunk on the executor."""
        common = {"variants": variants, "settling_time": settling}
        payloads = [{"tables": list(tables), "threads": self.threads, **common}]
        if self.executor is not None:
            size = max(1, -(-len(tables) // 8))
            payloads = [
                {"tables": list(tables[i : i + size]), "threads": 1, **common}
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

    def evaluate_tables(self, tables: Sequence[Mapping[str, Any]]) -> Evaluation:
        """Every table on every variant. A run over its variation budget stops there (it is
        infeasible already) unless ``stop_over_budget`` is off."""
        variants = [v.table() for v in self.variants]
        if self.stop_over_budget:
            for table, budget in zip(variants, self.budgets, strict=True):
                table["variation_limit"] = budget.tolist()
        return self._run(tables, variants, SETTLING_TIME)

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

    def stability(self, tables: Sequence[Mapping[str, Any]], run: npt.NDArray[np.bool_]) -> Array:
        """Per table, how far the stability checks miss (0: passed, or not run where ``run`` is
        off): the step checks of :mod:`gimbalctl.stability` on :attr:`checks`."""
        violation = np.zeros(len(tables))
        if not self.checks or not run.any():
            return violation
        chosen = [t for t, flag in zip(tables, run, strict=True) if flag]
        steps = self._run(chosen, [v.table() for v in self.checks], stability.STEP_SETTLE)
        violation[run] = stability.step_violation(steps.metrics["max_error_settled"], steps.bounded)
        return violation

    def score_tables(
        self, tables: Sequence[Mapping[str, Any]]
    ) -> tuple[Array, npt.NDArray[np.bool_], Evaluation]:
        """Scores, feasibility and metrics of controller tables (metrics of the tracking
        variants; NaN, unbounded and 0 samples for a table that was not run).

        With :attr:`checks`, a PID whose linearised loop is unstable is not run at all, and a
        table feasible on the tracking variants must also pass the step checks. Infeasible
        tables rank in tiers, each above the one before, so the search is led from the worst
        towards feasibility: failing a step check only, ``PENALTY·(1 + s/(1 + s))`` with ``s``
        how far it misses (:func:`gimbalctl.stability.step_violation`); missing a budget or
        diverging, ``PENALTY·(2 + v/(1 + v))`` with ``v`` the violation of :meth:`score`; an
        unstable linearised loop, ``PENALTY·(3 + g/(1 + g))`` with ``g`` its growth rate in
        1/s."""
        unstable = np.zeros(len(tables))
        if self.checks:
            nominal = self.checks[0]
            dt = float(nominal.loop.get("sample_time", _core.defaults()["loop"]["sample_time"]))
            unstable = stability.linear_violation(tables, nominal.plant, dt)
        run = unstable == 0.0
        chosen = [t for t, r in zip(tables, run, strict=True) if r]
        evaluation = self._fill(self.evaluate_tables(chosen) if chosen else None, run)
        objective, tracks = self.score(evaluation)
        steps = self.stability(tables, run & tracks)
        feasible = tracks & run & (steps == 0.0)
        missed = np.maximum(objective / PENALTY - 1.0, 0.0)  # v of PENALTY·(1 + v)
        tiers = np.where(tracks, 1.0 + steps / (1.0 + steps), 2.0 + missed / (1.0 + missed))
        tiers = np.where(run, tiers, 3.0 + unstable / (1.0 + unstable))
        scores = np.where(feasible, objective, PENALTY * tiers)
        return np.asarray(scores, dtype=float), feasible, evaluation

    def _fill(self, evaluation: Evaluation | None, run: npt.NDArray[np.bool_]) -> Evaluation:
        """``evaluation`` of the tables where ``run`` is on (``None``: none), spread over every
        table."""
        if evaluation is not None and run.all():
            return evaluation
        shape = (run.size, len(self.variants))
        names = (
            evaluation.metrics
            if evaluation is not None
            else {self.metric: None, "chattering": None}
        )
        metrics = {}
        for name in names:
            full = np.full((*shape, 3), np.nan)
            if evaluation is not None:
                full[run] = evaluation.metrics[name]
            metrics[name] = full
        bounded = np.zeros(shape, dtype=bool)
        samples = np.zeros(shape, dtype=np.int64)
        if evaluation is not None:
            bounded[run] = evaluation.bounded
            samples[run] = evaluation.samples
        return Evaluation(metrics, bounded, samples)

    def evaluate(self, points: Array) -> tuple[Array, npt.NDArray[np.bool_], Evaluation]:
        """:meth:`score_tables` of the search points ``points`` (shape ``(sets, gains)``)."""
        return self.score_tables([self.table_at(x) for x in points])
