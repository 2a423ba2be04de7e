"""``gimbalctl tune``: one tuning procedure for every controller kind, so that a comparison of
controllers is decided by the controllers and not by how they were tuned.

The procedure, the same for PID, SMC, FTSMC, GFTSMC and NNFTSMC:

- Every gain of the law is searched in log10 space within the bounds of :data:`SEARCH_SPACE`
  (per axis where the law has one gain per axis); the other keys of the table stay as given.
- The search (:mod:`gimbalctl.tune_search`): :data:`RESTARTS` restarts, each scipy's
  ``differential_evolution`` from its own Latin hypercube (the table's own gains one member;
  restart 0 also holds a previous best, ``warm_start``), then polished by CMA-ES. The same
  population, the same numbers of gain sets and restarts for every controller. The search is
  *converged* when the polished restarts agree within 2 % of the best; otherwise the result says
  "not converged" and a comparison draws no verdict from it.
- Objective: a metric (default ``iae_sum``, the paper's Σ|e| of Tables 2 and 4) summed over the
  axes, then averaged (``mean``) or maximised (``worst``) over the tuning variants of the
  scenario (:func:`tuning_variants`: nominal, plant inertia ±20 % with the controller's model
  unchanged, sensor noise with each of three seeds; ``noise=False`` leaves the noise out).
- Shared constraints: every controller gets the same torque limit (:data:`TORQUE_LIMIT`), and the
  torque's total variation ``Σ|u_k - u_(k-1)|`` on each axis and variant must stay within
  :data:`VARIATION_FACTOR` times that of the ideal feedforward torque of the variant
  (:func:`feedforward_torque`), plus on a noise variant the variation its noise forces through
  a reference design (:func:`variation_budget`). Every gain set must pass the stability checks
  of :mod:`gimbalctl.stability` (a step on each axis settles and stays settled; a PID's
  linearised loop is stable). A gain set that diverges, stops (gimbal lock), exceeds the
  variation budget or fails a stability check is infeasible: it scores above every feasible
  gain set, in tiers (:meth:`Problem.score_tables`), ranked within its tier by how far it
  misses.

Population evaluations go through ``_core.batch_gains`` (all cores, GIL released), or chunk by
chunk through any ``concurrent.futures.Executor`` (a process pool, a ``dask.distributed``
client). A seed gives the same result bit for bit. The problem and its evaluation are in
:mod:`gimbalctl.tune_problem`; :mod:`gimbalctl.tune_report` adds the checks
(held-out scenarios, gain sensitivity, the network and observer ablations) and writes the
outputs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .gains import SEARCH_SPACE, Gain, check_label, gains_of, written_out
from .scenario import Scenario
from .stability import step_variants
from .tune_problem import (
    AGGREGATES,
    ERROR_BOUND,
    OBJECTIVES,
    PENALTY,
    SETTLING_TIME,
    TORQUE_LIMIT,
    Evaluation,
    Problem,
)
from .tune_search import (
    CONVERGENCE_TOLERANCE,
    EVALUATIONS,
    POLISH_EVALUATIONS,
    POPULATION,
    RESTARTS,
    Restart,
    converged,
    search,
    spread,
)
from .variants import (
    INERTIA_SPREAD,
    NOISE_SEEDS,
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
    "CONVERGENCE_TOLERANCE",
    "ERROR_BOUND",
    "EVALUATIONS",
    "INERTIA_SPREAD",
    "NOISE_SEEDS",
    "OBJECTIVES",
    "PENALTY",
    "POLISH_EVALUATIONS",
    "POPULATION",
    "RESTARTS",
    "SEARCH_SPACE",
    "SENSOR_NOISE",
    "SETTLING_TIME",
    "TORQUE_LIMIT",
    "VARIATION_FACTOR",
    "Evaluation",
    "Gain",
    "Problem",
    "Restart",
    "TuneResult",
    "Variant",
    "check_label",
    "converged",
    "feedforward_torque",
    "gains_of",
    "held_out_variants",
    "scaled_inertia",
    "search",
    "spread",
    "step_variants",
    "tune",
    "tuning_variants",
    "variation_budget",
]

Array = npt.NDArray[np.float64]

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
    polish_evaluations: int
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
    ablations: dict[str, dict[str, Any]]
    seconds: float = 0.0
    checks: list[str] = field(default_factory=list)

    @property
    def best(self) -> Restart:
        """The restart with the lowest score (the first of equals)."""
        return min(self.restarts, key=lambda r: r.score)

    @property
    def spread(self) -> tuple[float, float]:
        """Best and worst score over the restarts."""
        scores = [r.score for r in self.restarts]
        return min(scores), max(scores)

    @property
    def relative_spread(self) -> float:
        """``(worst - best) / best`` over the polished restarts (``inf``: one is infeasible)."""
        return spread(self.restarts)

    @property
    def converged(self) -> bool:
        """Whether the polished restarts agree within :data:`CONVERGENCE_TOLERANCE`."""
        return converged(self.restarts)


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


#: The observer's keys of a sliding-mode table (dropped with the observer).
OBSERVER_KEYS = ("observer_bandwidth", "observer_form", "observer_band")


def ablated(table: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The tuned ``table`` without each part it adds to the paper's surface, by the part's
    name: the network (NNFTSMC, NNFTSMC-ESO) and the observer (GFTSMC-ESO, NNFTSMC-ESO), every
    other gain as tuned."""
    kind = table["kind"]
    parts: dict[str, dict[str, Any]] = {}
    if kind in ("nnftsmc", "nnftsmc_eso"):
        parts["network"] = {**table, "network": None}
    if kind in ("gftsmc_eso", "nnftsmc_eso"):
        plain = {k: v for k, v in table.items() if k not in OBSERVER_KEYS}
        parts["observer"] = {**plain, "kind": kind.removesuffix("_eso")}
    return parts


def tune(
    scenario: Scenario,
    label: str,
    *,
    evaluations: int = EVALUATIONS,
    polish_evaluations: int = POLISH_EVALUATIONS,
    restarts: int = RESTARTS,
    seed: int = 0,
    metric: str = "iae_sum",
    aggregate: str = "mean",
    torque_limit: float | None = TORQUE_LIMIT,
    variation_factor: float = VARIATION_FACTOR,
    noise: bool = True,
    variants: Sequence[Variant] | None = None,
    checks: Sequence[Variant] | None = None,
    held_out: Sequence[Variant] | None = None,
    warm_start: Mapping[str, Any] | None = None,
    executor: Any = None,
    threads: int = 0,
    progress: Callable[[int], None] | None = None,
) -> TuneResult:
    """Tunes every gain of controller ``label`` of ``scenario`` by the procedure of this module.

    ``variants`` default to :func:`tuning_variants` (without its noise variants if ``noise`` is
    off), ``checks`` to :func:`step_variants` (``[]``: no stability checks), ``held_out`` to
    :func:`held_out_variants`. ``warm_start``, a controller table of the same kind (a previous
    best, every gain written out as :func:`check_label` gives them), joins the first restart's
    population. The result holds the tuned table (a drop-in
    ``[controllers.<label>]``), every restart, the gains that ended within 1 % (in log space) of
    a bound, the held-out metrics, the ±10 % sensitivity of the score to each gain and, for
    the laws with a network or an observer, the same gains without each (:func:`ablated`).
    """
    import time as clock

    started = clock.perf_counter()
    table = check_label(scenario, label)
    if not (variation_factor > 0 and np.isfinite(variation_factor)):
        raise ValueError("variation_factor: must be a finite number > 0")
    if torque_limit is not None and not (torque_limit > 0 and np.isfinite(torque_limit)):
        raise ValueError("torque_limit: must be a finite number > 0")
    if variants is None:
        variants = tuning_variants(scenario, noise=SENSOR_NOISE if noise else None)
    variants = list(variants)
    checks = list(checks) if checks is not None else step_variants(scenario)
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
        checks=checks,
    )
    start_score = float(problem.evaluate(problem.start()[None, :])[0][0])
    warm = None
    if warm_start is not None:
        if warm_start.get("kind") != table["kind"]:
            kinds = f"a {warm_start.get('kind')} table cannot start a {table['kind']} search"
            raise ValueError(f"warm_start: {kinds}")
        warm = problem.point(written_out(warm_start, scenario))
    runs = search(
        problem,
        evaluations=evaluations,
        polish_evaluations=polish_evaluations,
        restarts=restarts,
        seed=seed,
        warm_start=warm,
        progress=progress,
    )
    best = min(runs, key=lambda r: r.score)
    tuned = problem.table_at(best.best)
    margin = 0.01 * (problem.upper - problem.lower)
    near = (best.best <= problem.lower + margin) | (best.best >= problem.upper - margin)
    on_bound = [g.name for g, flag in zip(problem.gains, near, strict=True) if flag]
    held = list(held_out) if held_out is not None else held_out_variants(scenario)
    ablations = {}
    for part, without in ablated(tuned).items():
        scores, feasible, _ = problem.score_tables([without])
        ablations[part] = {
            "score": float(scores[0]),
            "feasible": bool(feasible[0]),
            "held_out": _held_out(problem, without, held),
        }
    return TuneResult(
        label=label,
        kind=str(table["kind"]),
        source=scenario.source,
        metric=metric,
        aggregate=aggregate,
        evaluations=(evaluations // POPULATION) * POPULATION,
        polish_evaluations=polish_evaluations,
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
        held_out=_held_out(problem, tuned, held),
        sensitivity=_sensitivity(problem, best.best, best.score),
        ablations=ablations,
        seconds=clock.perf_counter() - started,
        checks=[v.name for v in checks],
    )
