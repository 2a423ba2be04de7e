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

from . import _core, baselines
from .errors import ScenarioError
from .montecarlo import _as_executor
from .scenario import Scenario

Array = npt.NDArray[np.float64]

#: Torque limit shared by every tuned controller, N·m. The paper states none; 3 N·m is just above
#: the largest torque of the paper's NNFTSMC on sine tracking (2.9 N·m, yaw), so the limit does
#: not touch the paper's controller.
TORQUE_LIMIT = 3.0
#: Allowed total variation of the torque per axis, as a multiple of the ideal feedforward
#: torque's (sine tracking: 26 N·m per axis, so 78 N·m; the paper's NNFTSMC uses 27-52).
VARIATION_FACTOR = 3.0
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
#: Relative change of every plant inertia in the inertia variants (the controllers' model stays).
INERTIA_SPREAD = 0.2
#: Sensor noise of the noise variant (uniform): 1e-4 rad on angles (a 16-bit encoder's step) and
#: 1e-3 rad/s on rates (a MEMS gyro's noise over a 1 kHz sample).
SENSOR_NOISE = {"angle_amplitude": 1e-4, "rate_amplitude": 1e-3}
#: Metrics a tuner may minimise.
OBJECTIVES = ("iae_sum", "ise_sum", "iae", "ise", "itae", "rms", "max_error_settled")
#: How the objective combines the variants.
AGGREGATES = ("mean", "worst")

#: Searched gains per kind: (table key, lower bound, upper bound, one per axis). Keys with a dot
#: are inside a sub-table (``network.gain`` is Γ). Units: PID kp N·m/rad, ki N·m/(rad·s), kd
#: N·m·s/rad, derivative_filter s; alpha, psi 1/s; beta rad^(1-q/p)/s; phi (rad/s)^(1-n/m)/s;
#: switching rad/s²; boundary_layer rad/s; Γ per axis of the adaptive law (33).
SEARCH_SPACE: dict[str, tuple[tuple[str, float, float, bool], ...]] = {
    "pid": (
        ("kp", 1e-2, 1e4, True),
        ("ki", 1e-3, 1e5, True),
        ("kd", 1e-4, 1e2, True),
        ("derivative_filter", 1e-4, 1e-1, False),
    ),
    "smc": (
        ("alpha", 1e-1, 1e3, True),
        ("switching", 1e-1, 1e5, True),
        ("boundary_layer", 1e-4, 1e1, False),
    ),
    "ftsmc": (
        ("beta", 1e-1, 1e3, True),
        ("switching", 1e-1, 1e5, True),
        ("boundary_layer", 1e-4, 1e1, False),
    ),
    "gftsmc": (
        ("alpha", 1e-2, 1e3, True),
        ("beta", 1e-2, 1e3, True),
        ("psi", 1e-1, 1e3, True),
        ("phi", 1e-2, 1e4, True),
    ),
    "nnftsmc": (
        ("alpha", 1e-2, 1e3, True),
        ("beta", 1e-2, 1e3, True),
        ("psi", 1e-1, 1e3, True),
        ("phi", 1e-2, 1e4, True),
        ("network.gain", 1e-4, 1e1, True),
    ),
}


@dataclass(frozen=True)
class Gain:
    """One searched gain: ``key`` of the table (dotted for a sub-table), axis or ``None``."""

    key: str
    axis: int | None
    low: float
    high: float

    @property
    def name(self) -> str:
        return self.key if self.axis is None else f"{self.key}[{self.axis}]"

    def read(self, table: Mapping[str, Any]) -> float | None:
        """The value in ``table``, or ``None`` if the table does not give it."""
        value: Any = table
        for part in self.key.split("."):
            if not isinstance(value, Mapping) or part not in value:
                return None
            value = value[part]
        if self.axis is not None and isinstance(value, (list, tuple)):
            value = value[self.axis]
        return float(value) if isinstance(value, (int, float)) else None

    def write(self, table: dict[str, Any], value: float) -> None:
        """Sets the value in ``table`` (a scalar or an entry of a 3-list)."""
        *parents, last = self.key.split(".")
        target = table
        for part in parents:
            target = target.setdefault(part, {})
        if self.axis is None:
            target[last] = value
            return
        current = target.get(last)
        axes = list(current) if isinstance(current, (list, tuple)) else [current] * 3
        axes[self.axis] = value
        target[last] = axes


def gains_of(kind: str) -> list[Gain]:
    """The searched gains of a controller kind, in search order."""
    if kind not in SEARCH_SPACE:
        raise ValueError(f"kind: must be one of {', '.join(SEARCH_SPACE)}")
    out = []
    for key, low, high, per_axis in SEARCH_SPACE[kind]:
        for axis in range(3) if per_axis else [None]:
            out.append(Gain(key, axis, low, high))
    return out


def _with_defaults(table: Mapping[str, Any], scenario: Scenario) -> dict[str, Any]:
    """The table with every gain written out: a ``bandwidth`` expanded by its rule, missing keys
    from the core's preset of the kind."""
    kind = str(table["kind"])
    resolved = baselines.resolve(table, scenario.plant, scenario.loop)
    if kind == "pid" and "bandwidth" in resolved:
        # PidParams::pole_placement on the axis inertias (see gimbalctl.baselines).
        omega = float(resolved.pop("bandwidth"))
        inertia = np.diag(_core.dynamics([0.0] * 3, [0.0] * 3)["G"])
        preset = {
            "kp": (inertia * (3.0 * omega * omega)).tolist(),
            "ki": (inertia * (omega * omega * omega)).tolist(),
            "kd": (inertia * (3.0 * omega)).tolist(),
            "derivative_filter": 1.0 / (10.0 * omega),
        }
        resolved = {**preset, **resolved}
    defaults: dict[str, Any] = copy.deepcopy(_core.defaults()["controllers"][kind])
    for key, value in resolved.items():
        if isinstance(value, Mapping) and isinstance(defaults.get(key), Mapping):
            defaults[key] = {**defaults[key], **value}
        else:
            defaults[key] = copy.deepcopy(value)
    return defaults


@dataclass(frozen=True)
class Variant:
    """One scenario variant: a name and the plant and loop tables it runs."""

    name: str
    plant: dict[str, Any]
    loop: dict[str, Any]

    def table(self) -> dict[str, Any]:
        """The variant as ``_core.batch_gains`` takes it."""
        return {"plant": self.plant, "loop": self.loop}


def scaled_inertia(plant: Mapping[str, Any], factor: float) -> dict[str, Any]:
    """The plant table with every frame inertia times ``factor`` (the controllers' own model,
    in their tables, stays as it is)."""
    defaults = _core.defaults()["plant"]["platform"]
    platform = dict(plant.get("platform", {}))
    for key in ("roll_inertia", "pitch_inertia", "yaw_inertia"):
        value = np.broadcast_to(np.asarray(platform.get(key, defaults[key]), dtype=float), (3,))
        platform[key] = (value * factor).tolist()
    return {**copy.deepcopy(dict(plant)), "platform": platform}


def tuning_variants(
    scenario: Scenario,
    spread: float = INERTIA_SPREAD,
    noise: Mapping[str, float] = SENSOR_NOISE,
) -> list[Variant]:
    """The default tuning set: nominal, plant inertia ×(1 ± ``spread``) with the controllers'
    model unchanged, and sensor ``noise`` on the measured angles and rates."""
    plant, loop = scenario.plant, scenario.loop
    noisy = copy.deepcopy(loop)
    noisy["noise"] = {**noisy.get("noise", {}), **noise}
    return [
        Variant("nominal", plant, loop),
        Variant(f"inertia +{spread:.0%}", scaled_inertia(plant, 1 + spread), loop),
        Variant(f"inertia -{spread:.0%}", scaled_inertia(plant, 1 - spread), loop),
        Variant("sensor noise", plant, noisy),
    ]


def feedforward_torque(plant: Mapping[str, Any], loop: Mapping[str, Any]) -> Array:
    """The torque that makes the plant follow the reference exactly, ``(3, n)``, N·m.

    The plant is affine in the torque while it slides, so with ``a0`` its acceleration on the
    reference state under zero motor torque (friction and disturbance included), the torque
    is ``G(xd) (ẍd - a0)`` (eq. 10). ``ẍd`` is the central difference of the exact ``ẋd``.
    Where static friction would hold an axis at zero torque, ``a0`` is zero there and the
    holding torque is left out (a few samples around each reversal of the reference)."""
    # Any controller yields the reference and disturbance signals; zero gains cost least.
    raw = _core.simulate({"kind": "pid", "kp": 0.0, "ki": 0.0, "kd": 0.0}, loop, plant)
    angles, rates, disturbance = raw["reference"], raw["reference_rate"], raw["disturbance"]
    dt = float(raw["time"][1] - raw["time"][0]) if raw["time"].size > 1 else 1.0
    accelerations = np.gradient(rates, dt, axis=1) if rates.shape[1] > 1 else np.zeros_like(rates)
    platform = plant.get("platform")
    torque = np.empty_like(angles)
    for k in range(angles.shape[1]):
        x, v = angles[:, k].tolist(), rates[:, k].tolist()
        free = _core.derivative(x, v, [0.0] * 3, disturbance[:, k].tolist(), plant=dict(plant))
        inertia = _core.dynamics(x, v, platform=platform)["G"]
        torque[:, k] = inertia @ (accelerations[:, k] - free["rates"])
    return np.asarray(torque)


def variation_budget(variant: Variant, factor: float = VARIATION_FACTOR) -> Array:
    """Allowed ``Σ|u_k - u_(k-1)|`` per axis on ``variant``: ``factor`` times that of its
    feedforward torque (at least 1e-3 N·m, for a reference and disturbance that stand still)."""
    torque = feedforward_torque(variant.plant, variant.loop)
    variation = np.abs(np.diff(torque, axis=1)).sum(axis=1)
    return np.asarray(np.maximum(factor * variation, 1e-3))


def _evaluate_chunk(payload: dict[str, Any]) -> dict[str, Any]:
    """One chunk of a population (module-level so that executors can pickle it)."""
    return _core.batch_gains(
        payload["tables"],
        payload["variants"][0]["loop"],
        payload["variants"][0]["plant"],
        variants=payload["variants"],
        threads=payload["threads"],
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


def check_label(scenario: Scenario, label: str) -> dict[str, Any]:
    """The table of controller ``label`` of ``scenario`` with every gain written out."""
    if label not in scenario.controllers:
        known = ", ".join(scenario.controllers) or "none"
        raise ScenarioError(scenario.source, f"controllers.{label}: no such controller ({known})")
    return _with_defaults(scenario.controllers[label], scenario)


def held_out_variants(
    scenario: Scenario, spread: float = INERTIA_SPREAD, locking: Scenario | None = None
) -> list[Variant]:
    """The default held-out set, none of it used in tuning: section 5.3's attitude locking
    (``locking``, default the bundled scenario), the tuning scenario with the reference
    ``0.5 sin(2πt)``, and attitude locking with every plant inertia ×(1 ± ``spread``), the
    model unchanged."""
    from .scenario import bundled_dir, load

    locking = locking or load(bundled_dir() / "attitude_locking.toml")
    faster = copy.deepcopy(scenario.loop)
    faster["reference"] = {"terms": [[0.5, 1.0]]}
    return [
        Variant("attitude locking", locking.plant, locking.loop),
        Variant("reference 0.5 sin(2πt)", scenario.plant, faster),
        Variant(
            f"attitude locking, inertia +{spread:.0%}",
            scaled_inertia(locking.plant, 1 + spread),
            locking.loop,
        ),
        Variant(
            f"attitude locking, inertia -{spread:.0%}",
            scaled_inertia(locking.plant, 1 - spread),
            locking.loop,
        ),
    ]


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
        evaluations=evaluations,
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
