"""The search itself on objectives with known minima: the CMA-ES polish, the stall, the
warm start and what counts as converged."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from gimbalctl import tune_search
from gimbalctl.tune_problem import PENALTY
from gimbalctl.tune_search import Restart


class Bowl:
    """A shifted quadratic in [-3, 3]^n, minimum ``floor`` at ``centre``; points with x0 > 2
    are infeasible (scored as the tuner scores them). Counts the points it scores."""

    def __init__(self, centre: list[float], floor: float = 10.0) -> None:
        self.centre = np.asarray(centre)
        self.floor = floor
        self.lower = np.full(len(centre), -3.0)
        self.upper = np.full(len(centre), 3.0)
        self.gains = list(range(len(centre)))
        self.scored = 0

    def start(self) -> Any:
        return np.zeros(len(self.centre))

    def evaluate(self, points: Any) -> tuple[Any, Any, None]:
        points = np.atleast_2d(points)
        assert np.all(points >= self.lower) and np.all(points <= self.upper)
        self.scored += len(points)
        values = self.floor * (1.0 + ((points - self.centre) ** 2).sum(axis=1))
        feasible = points[:, 0] <= 2.0
        return np.where(feasible, values, 2 * PENALTY), feasible, None


def test_polish_finds_the_minimum_within_its_budget_and_the_bounds() -> None:
    bowl = Bowl([1.0, -2.0, 0.5, 2.5])
    restart = Restart(0, np.zeros(4), float("inf"), False)
    tune_search.polish(bowl, restart, 600, seed=4)  # type: ignore[arg-type]
    assert bowl.scored <= 600
    assert restart.feasible
    assert restart.score == pytest.approx(10.0, rel=1e-4)
    np.testing.assert_allclose(restart.best, bowl.centre, atol=1e-2)
    # The history counts every set and never gets worse.
    counts, scores = zip(*restart.history, strict=True)
    assert counts[-1] == bowl.scored
    assert list(scores) == sorted(scores, reverse=True)


def test_a_stalled_run_is_followed_by_one_with_twice_the_population() -> None:
    """At the minimum from the start the best cannot improve: the first run (CMA's default
    population of 6 for two gains) ends after the stall window, the next draws 12 per
    generation, and the whole budget is spent."""
    bowl = Bowl([0.0, 0.0])
    restart = Restart(0, np.zeros(2), 10.0, True)
    tune_search.polish(bowl, restart, 600, seed=1)  # type: ignore[arg-type]
    counts = [n for n, _ in restart.history]
    steps = np.diff([0, *counts]).tolist()
    window = tune_search.POLISH_STALL_GENERATIONS + 1
    assert steps[:window] == [6] * window
    assert steps[window : 2 * window] == [12] * window
    assert counts[-1] == bowl.scored == 600


def test_search_explores_then_polishes_and_the_restarts_agree() -> None:
    bowl = Bowl([1.5, -1.0, 0.0])
    done: list[int] = []
    restarts = tune_search.search(
        bowl,  # type: ignore[arg-type]
        evaluations=100,
        polish_evaluations=400,
        restarts=3,
        seed=7,
        warm_start=np.array([1.5, -1.0, 0.0]),
        progress=done.append,
    )
    assert sum(done) == 3 * (100 + 400)
    # 100 sets of exploration do not hit the minimum; every polish gets closer.
    assert all(r.score < r.explored for r in restarts[1:])
    # The warm start is the minimum itself: restart 0 holds it from its first generation.
    assert restarts[0].history[0][1] == pytest.approx(10.0)
    assert tune_search.spread(restarts) < 1e-3
    assert tune_search.converged(restarts)


def test_convergence_needs_two_feasible_restarts_within_the_tolerance() -> None:
    def made(*scores: float) -> list[Restart]:
        return [Restart(i, np.zeros(1), s, s < PENALTY) for i, s in enumerate(scores)]

    assert tune_search.converged(made(100.0, 101.9))
    assert not tune_search.converged(made(100.0, 102.1))
    assert tune_search.spread(made(100.0, 102.1)) == pytest.approx(0.021)
    assert not tune_search.converged(made(100.0))
    assert tune_search.spread(made(100.0, 2 * PENALTY)) == float("inf")
    with pytest.raises(ValueError, match="restarts"):
        tune_search.search(Bowl([0.0]), restarts=0)  # type: ignore[arg-type]
