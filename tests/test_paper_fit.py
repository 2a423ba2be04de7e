"""The search for the readings closest to the paper's tables (gimbalctl.paper_fit)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from gimbalctl import metrics, paper, paper_fit
from gimbalctl.scenario import Scenario, bundled_dir, load
from gimbalctl.simulate import simulate

#: A small grid, two values in every dimension: variants resolve to different baseline gains (kv
#: and the d_t input enter the switching gain), so some share a core call and some do not.
SMALL = paper_fit.Grid(
    viscous=(0.5, 0.005),
    disturbance_input=("torque", "acceleration"),
    friction_model=("stick_slip", "smooth"),
    g32=("sin", "cos"),
    differentiator=((40.0, 100.0), (160.0, 400.0)),
)
CANDIDATES = 3


def _short(name: str) -> Scenario:
    return load(bundled_dir() / f"{name}.toml").with_changes(loop={"duration": 0.5})


@pytest.fixture(scope="module")
def scenarios() -> tuple[Scenario, Scenario]:
    return _short("sine_tracking"), _short("attitude_locking")


@pytest.fixture(scope="module")
def result(scenarios: tuple[Scenario, Scenario]) -> paper_fit.FitResult:
    sine, locking = scenarios
    return paper_fit.search(sine, locking, grid=SMALL, candidates=CANDIDATES)


def _scaled(factor: float) -> dict[str, paper_fit.Metrics | None]:
    """The paper's own numbers of Tables 2-3 times ``factor``."""
    runs: dict[str, paper_fit.Metrics | None] = {}
    for label in paper.CONTROLLERS:
        runs[label] = {
            "iae_sum": [factor * v for v in paper.TABLES[2][2][label]],
            "ise_sum": [factor * v for v in paper.TABLES[3][2][label]],
        }
    return runs


def test_distance_is_one_decade_when_every_cell_is_ten_times_the_paper() -> None:
    assert paper_fit.distance(_scaled(10.0), (2, 3)) == pytest.approx(1.0, abs=1e-12)
    assert paper_fit.distance(_scaled(0.01), (2, 3)) == pytest.approx(2.0, abs=1e-12)
    assert paper_fit.distance(_scaled(1.0), (2, 3)) == 0.0


def test_a_diverged_run_counts_the_named_distance_in_each_of_its_cells() -> None:
    runs = _scaled(1.0)
    runs["SMC"] = None
    # 24 cells (4 controllers × 3 axes × 2 tables), 6 of them SMC's.
    assert paper_fit.distance(runs, (2, 3)) == pytest.approx(6 * paper_fit.DIVERGED_DISTANCE / 24)
    assert paper_fit.cell_distance(None, 1.0) == paper_fit.DIVERGED_DISTANCE


def test_a_cell_counts_at_most_the_diverged_distance() -> None:
    assert paper_fit.cell_distance(1e6, 1.0) == paper_fit.DIVERGED_DISTANCE
    assert paper_fit.cell_distance(0.0, 1.0) == paper_fit.DIVERGED_DISTANCE
    assert paper_fit.cell_distance(0.5, 5.0) == pytest.approx(1.0)


def test_nnftsmc_is_lowest_in_every_cell_of_the_paper_and_in_none_once_it_diverges() -> None:
    runs = _scaled(1.0)
    assert paper_fit.nnftsmc_lowest(runs, (2, 3)) == 6
    runs["NNFTSMC"] = None
    assert paper_fit.nnftsmc_lowest(runs, (2, 3)) == 0


def test_the_default_grid_is_the_full_grid_and_holds_the_printed_reading() -> None:
    grid = paper_fit.GRID
    assert len(grid.readings()) * len(grid.differentiator) == 72
    printed = paper_fit.Reading(0.5, "torque", "stick_slip", "sin")
    assert printed in grid.readings()
    assert (40.0, 100.0) in grid.differentiator


def test_search_ranks_every_combination_and_checks_the_closest_on_locking(
    result: paper_fit.FitResult,
) -> None:
    assert len(result.fits) == 32
    distances = [f.sine_distance for f in result.fits]
    assert distances == sorted(distances)
    assert result.closest is result.fits[0]
    assert result.checked == result.fits[:CANDIDATES]
    assert all(f.locking_distance is None for f in result.fits[CANDIDATES:])
    # Sine: 16 readings × (PID + 3 sliding-mode controllers × 2 speeds); locking: PID once per
    # distinct reading among the candidates plus 3 per candidate.
    readings = {f.combination.reading for f in result.checked}
    assert result.runs == 16 * 7 + len(readings) + 3 * CANDIDATES


@pytest.mark.parametrize(
    ("kv", "d_t", "model", "g32", "speeds"),
    [
        (0.005, "acceleration", "smooth", "cos", (160.0, 400.0)),
        (0.5, "torque", "stick_slip", "sin", (40.0, 100.0)),
    ],
)
def test_search_metrics_equal_a_direct_run_of_the_changed_scenario(
    result: paper_fit.FitResult,
    scenarios: tuple[Scenario, Scenario],
    kv: float,
    d_t: str,
    model: str,
    g32: str,
    speeds: tuple[float, float],
) -> None:
    sine = scenarios[0]
    reading = paper_fit.Reading(kv, d_t, model, g32)
    fit = next(f for f in result.fits if f.combination == paper_fit.Combination(reading, speeds))
    plant = {
        "friction": {"viscous": kv, "model": model},
        "platform": {"g32": g32, "disturbance_input": d_t},
    }
    td = {"differentiator": {"speed_first": speeds[0], "speed_second": speeds[1]}}
    for label in paper.CONTROLLERS:
        sliding = sine.controllers[label]["kind"] != "pid"
        direct = sine.with_changes(plant=plant, controllers={label: td} if sliding else None)
        run = simulate(direct, label)
        ours = fit.sine[label]
        if run.stopped is not None or np.max(np.abs(run.signals["error"])) >= 10.0:
            assert ours is None, label
            continue
        assert ours is not None, label
        expected = metrics.of_result(run)
        for name in ("iae_sum", "ise_sum"):
            np.testing.assert_allclose(ours[name], expected[name], rtol=1e-9, err_msg=label)


def test_locking_metrics_equal_a_direct_run(
    result: paper_fit.FitResult, scenarios: tuple[Scenario, Scenario]
) -> None:
    locking = scenarios[1]
    moved = 0
    for fit in result.checked:
        td = fit.combination.controller_changes()
        for label in paper.CONTROLLERS:
            sliding = locking.controllers[label]["kind"] != "pid"
            direct = locking.with_changes(
                plant=fit.combination.reading.plant_changes(),
                controllers={label: td} if sliding else None,
            )
            ours = fit.locking[label]
            assert ours is not None, label
            expected = metrics.of_result(simulate(direct, label))["iae_sum"]
            np.testing.assert_allclose(ours["iae_sum"], expected, rtol=1e-9, err_msg=label)
            moved += int(np.all(expected > 0.0))
    # Not only runs that never leave the stick band (all zero, as with d_t an acceleration).
    assert moved > 0


def test_render_has_the_heading_and_one_row_per_checked_combination(
    result: paper_fit.FitResult,
) -> None:
    text = paper_fit.render(result)
    assert text.startswith("## What it takes to get the paper's numbers\n")
    rows = [line for line in text.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(rows) == CANDIDATES
    for row, fit in zip(rows, result.checked, strict=True):
        assert f"| {fit.sine_distance:.2f} | {fit.locking_distance:.2f} |" in row
    assert result.closest.combination.label() in text


def test_to_json_is_strict_json(result: paper_fit.FitResult) -> None:
    data = json.loads(json.dumps(result.to_json(), allow_nan=False))
    assert len(data["fits"]) == len(result.fits)
    assert data["fits"][0]["sine_distance"] == result.closest.sine_distance


def test_search_needs_at_least_one_locking_candidate(
    scenarios: tuple[Scenario, Scenario],
) -> None:
    with pytest.raises(ValueError, match="candidates"):
        paper_fit.search(*scenarios, grid=SMALL, candidates=0)
