"""The search of :mod:`gimbalctl.tune`: restarts of differential evolution, each polished by
CMA-ES, and the test of whether the polished restarts agree.

- **Exploration**: scipy's ``differential_evolution`` (seeded, ``vectorized=True``, deferred
  updating, no polish of its own) from a Latin hypercube of :data:`POPULATION` points that holds
  the table's own gains (restart 0 also the ``warm_start`` point, a previous best).
- **Polish**: CMA-ES (the ``cma`` package) from the restart's best point with step size
  :data:`POLISH_SIGMA` decades, CMA's default population for the dimension and the bounds of
  the search space; when a run settles, another from the best point with twice the population,
  until the budget is spent. CMA-ES is chosen over scipy's bounded Nelder-Mead or Powell
  because it asks for a whole population per generation, which ``batch_gains`` runs on every
  core at once, and because it ranks points instead of using their values, so the penalty of
  an infeasible point (a jump by orders of magnitude) does not throw it.
- **Convergence**: the search is converged when the polished restarts are all feasible and the
  worst lies within :data:`CONVERGENCE_TOLERANCE` (relative) of the best.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .tune_problem import PENALTY, Problem

Array = npt.NDArray[np.float64]

#: Population of every exploration, whatever the number of gains, so that the budgets are equal.
POPULATION = 20
#: Gain sets evaluated per restart by the exploration (default): the population times the
#: generations plus one.
EVALUATIONS = 400
#: Gain sets evaluated per restart by the polish (default).
POLISH_EVALUATIONS = 400
#: Restarts (default), each an independent search from its own seed.
RESTARTS = 5
#: Initial CMA-ES step size of the polish, decades of every gain (a factor of about 1.6).
POLISH_SIGMA = 0.2
#: A CMA-ES run of the polish ends when its best score improved by less than this (relative)
#: over the last :data:`POLISH_STALL_GENERATIONS` generations: it has settled, and the next run
#: (twice the population) gets the rest of the budget.
POLISH_STALL = 1e-3
POLISH_STALL_GENERATIONS = 15
#: The polished restarts agree when the worst is within this of the best, relative.
CONVERGENCE_TOLERANCE = 0.02


@dataclass
class Restart:
    """One search: its seed, best point and score, the best score after each generation as
    ``(gain sets evaluated, best score)``, and the score the exploration alone reached."""

    seed: int
    best: Array
    score: float
    feasible: bool
    history: list[tuple[int, float]] = field(default_factory=list)
    explored: float = float("inf")

    def offer(self, points: Array, scores: Array, feasible: npt.NDArray[np.bool_]) -> None:
        """Keeps the best of ``points`` if it beats the best so far, and records the history."""
        done = self.history[-1][0] if self.history else 0
        best = int(np.argmin(scores))
        if scores[best] < self.score:
            self.score = float(scores[best])
            self.best = np.array(points[best], dtype=float)
            self.feasible = bool(feasible[best])
        self.history.append((done + int(scores.size), self.score))


def spread(restarts: Sequence[Restart]) -> float:
    """``(worst - best) / best`` of the restarts' scores (``inf`` if one is infeasible)."""
    scores = [r.score for r in restarts]
    best, worst = min(scores), max(scores)
    if worst >= PENALTY or not all(r.feasible for r in restarts) or best <= 0:
        return float("inf")
    return (worst - best) / best


def converged(restarts: Sequence[Restart], tolerance: float = CONVERGENCE_TOLERANCE) -> bool:
    """Whether the restarts agree within ``tolerance`` (see the module's description); one
    restart alone has nothing to agree with, so it never counts as converged."""
    return len(restarts) >= 2 and spread(restarts) <= tolerance


def _explore(
    problem: Problem,
    restart: Restart,
    init: Array,
    generations: int,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None,
) -> None:
    from scipy.optimize import differential_evolution

    def objective(x: Array) -> Array:
        points = np.asarray(x).T
        scores, feasible, _ = problem.evaluate(points)
        restart.offer(points, scores, feasible)
        if progress is not None:
            progress(scores.size)
        return scores

    differential_evolution(
        objective,
        list(zip(problem.lower, problem.upper, strict=True)),
        maxiter=generations,
        init=init,
        rng=rng,
        # Never converged: scipy would stop once every score of the population is equal (one
        # penalty for all), and the budgets of the controllers would no longer be equal.
        tol=-1.0,
        atol=0.0,
        polish=False,
        vectorized=True,
        updating="deferred",
    )


def polish(
    problem: Problem,
    restart: Restart,
    evaluations: int,
    seed: int,
    progress: Callable[[int], None] | None = None,
) -> None:
    """CMA-ES from ``restart.best`` within the bounds until ``evaluations`` gain sets are spent;
    ``restart`` keeps the best point seen. A run that stalls (:data:`POLISH_STALL`) or meets
    CMA's own stopping rules is followed by another from the best point so far with twice the
    population (IPOP, Auger and Hansen 2005): a larger population sees past the local minimum
    the smaller one settled in."""
    spent, run, population = 0, 0, None
    while spent < evaluations:
        used, population = _cma_run(
            problem, restart, evaluations - spent, seed + run, population, progress
        )
        spent += used
        run += 1
        if used == 0:
            break
        population *= 2


def _cma_run(
    problem: Problem,
    restart: Restart,
    evaluations: int,
    seed: int,
    population: int | None,
    progress: Callable[[int], None] | None,
) -> tuple[int, int]:
    """One CMA-ES run of :func:`polish`: the gain sets it spent and its population."""
    import cma

    options: dict[str, object] = {
        "bounds": [problem.lower.tolist(), problem.upper.tolist()],
        "maxfevals": evaluations,
        "seed": seed % (2**31 - 1) + 1,  # within cma's range; it takes 0 as "draw a seed"
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
    }
    if population is not None:
        options["popsize"] = population
    strategy = cma.CMAEvolutionStrategy(restart.best.tolist(), POLISH_SIGMA, options)
    spent = 0
    bests: list[float] = []
    while not strategy.stop() and spent < evaluations and not _stalled(bests):
        points = np.asarray(strategy.ask(), dtype=float)[: evaluations - spent]
        scores, feasible, _ = problem.evaluate(points)
        spent += len(points)
        restart.offer(points, scores, feasible)
        bests.append(restart.score)
        if progress is not None:
            progress(len(points))
        if len(points) < strategy.popsize:
            break
        strategy.tell(list(points), scores.tolist())
    return spent, int(strategy.popsize)


def _stalled(bests: list[float]) -> bool:
    """Whether the feasible best of the last generations moved by less than the stall."""
    if len(bests) <= POLISH_STALL_GENERATIONS or bests[-1] >= PENALTY:
        return False
    before = bests[-1 - POLISH_STALL_GENERATIONS]
    return before - bests[-1] <= POLISH_STALL * bests[-1]


def search(
    problem: Problem,
    *,
    evaluations: int = EVALUATIONS,
    polish_evaluations: int = POLISH_EVALUATIONS,
    restarts: int = RESTARTS,
    seed: int = 0,
    warm_start: Array | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[Restart]:
    """``restarts`` explorations of ``evaluations`` gain sets, each polished with
    ``polish_evaluations`` more; restart ``r`` draws from the ``r``-th child of
    ``numpy.random.SeedSequence(seed)``. ``warm_start`` (a search point) joins restart 0's
    first population. ``progress(n)`` is called after every generation with the gain sets it
    evaluated."""
    from scipy.stats import qmc

    if evaluations < POPULATION:
        raise ValueError(f"evaluations: must be >= {POPULATION} (one population)")
    if restarts < 1:
        raise ValueError("restarts: must be >= 1")
    if polish_evaluations < 0:
        raise ValueError("polish_evaluations: must be >= 0")
    generations = evaluations // POPULATION - 1
    out = []
    for index, child in enumerate(np.random.SeedSequence(seed).spawn(restarts)):
        rng = np.random.default_rng(child)
        unit = qmc.LatinHypercube(d=len(problem.gains), rng=rng).random(POPULATION)
        init = problem.lower + unit * (problem.upper - problem.lower)
        init[0] = problem.start()
        if index == 0 and warm_start is not None:
            init[1] = np.clip(warm_start, problem.lower, problem.upper)
        restart = Restart(seed=index, best=init[0], score=float("inf"), feasible=False)
        _explore(problem, restart, init, generations, rng, progress)
        restart.explored = restart.score
        polish(problem, restart, polish_evaluations, int(rng.integers(2**31 - 1)), progress)
        out.append(restart)
    return out
