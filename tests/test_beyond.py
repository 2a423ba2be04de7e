"""The study beyond the paper (gimbalctl.beyond, report_beyond): the nine laws on every held-out
run with their ablations, and the verdict's arithmetic."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest

from gimbalctl import beyond, report_beyond
from gimbalctl.scenario import Scenario, bundled_dir, load

RECORD = {"best": 100.0, "worst": 101.0, "converged": True, "feasible": True}


def short(name: str, duration: float = 0.3) -> Scenario:
    return load(bundled_dir() / f"{name}.toml").with_changes(loop={"duration": duration})


def untuned_beyond(sine: Scenario) -> Scenario:
    """The four laws at their starting gains, with tuning records (controller_sets refuses a
    table without one)."""
    scenario = beyond.tuning_scenario(sine)
    return dataclasses.replace(scenario, tuning={label: RECORD for label in beyond.CONTROLLERS})


@pytest.fixture(scope="module")
def result() -> dict[str, Any]:
    sine, locking = short("sine_tracking"), short("attitude_locking")
    paper = load(bundled_dir() / "sine_tracking_tuned.toml")
    return beyond.study(paper, untuned_beyond(sine), sine, locking, duration=0.3)


def test_study_runs_nine_laws_on_every_held_out_run(result: dict[str, Any]) -> None:
    nine = ["PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC", *beyond.CONTROLLERS]
    assert result["labels"] == nine
    assert len(result["held_out"]) == 4
    for by_label in result["held_out"].values():
        assert list(by_label) == nine
    # Every part a law adds to the paper's surface, removed: NNFTSMC's network, the
    # observers of the *_eso laws and NNFTSMC-ESO's network.
    ablated = set(next(iter(result["ablations"].values())))
    assert ablated == {
        "NNFTSMC without the network",
        "GFTSMC-ESO without the observer",
        "NNFTSMC-ESO without the network",
        "NNFTSMC-ESO without the observer",
    }
    # The four's vehicle runs; the paper's five come from the report's own vehicle study.
    assert set(result["vehicle"]["base_motion"]) == set(beyond.CONTROLLERS)


def test_removing_the_observer_is_gftsmc_with_the_same_gains(result: dict[str, Any]) -> None:
    """GFTSMC-ESO at the paper's gains without its observer is the paper's GFTSMC run: the
    ablation runs the same table with the observer's keys dropped and the plain kind."""
    sine, locking = short("sine_tracking"), short("attitude_locking")
    from gimbalctl.comparison import held_out
    from gimbalctl.variants import held_out_variants

    plain = {"kind": "gftsmc", "torque_limit": 3.0}
    reference = held_out({"GFTSMC": plain}, sine, held_out_variants(sine, locking=locking))
    for run, by_name in result["ablations"].items():
        assert by_name["GFTSMC-ESO without the observer"] == reference[run]["GFTSMC"]


def test_verdict_ranks_and_judges_the_hypothesis() -> None:
    values = {
        "a": {"NNFTSMC": 10.0, "LADRC": 4.0, "STSMC": 3.0, "PID": None},
        "b": {"NNFTSMC": 1.0, "LADRC": 6.0, "NNFTSMC-ESO": 0.8},
        "c": {"NNFTSMC": None, "LADRC": 2.0},
    }
    rows = {r["run"]: r for r in beyond.verdict(values)}
    assert rows["a"]["best"] == "STSMC" and rows["a"]["runner_up"] == "LADRC"
    assert rows["a"]["margin"] == pytest.approx(4.0 / 3.0)
    assert rows["a"]["observer"] == "LADRC" and rows["a"]["factor"] == pytest.approx(2.5)
    assert rows["a"]["holds"] is True
    assert rows["b"]["observer"] == "NNFTSMC-ESO" and rows["b"]["holds"] is False
    # NNFTSMC diverged where LADRC did not: the hypothesis holds, with no factor.
    assert rows["c"]["holds"] is True and rows["c"]["factor"] is None
    rows["d"] = beyond.verdict({"d": {"NNFTSMC": 1.0, "LADRC": None}})[0]
    assert rows["d"]["holds"] is None  # no observer-based law to judge
    text = "\n".join(report_beyond.verdict_lines(list(rows.values())))
    assert "holds on 2 of 3 held-out runs" in text
    assert "c NNFTSMC diverged, LADRC did not" in text
    assert "STSMC is best, 1.33× better than the next, LADRC" in text


def test_section_renders_every_part(result: dict[str, Any]) -> None:
    from gimbalctl import vehicle

    paper_vehicle = vehicle.study(load(bundled_dir() / "sine_tracking_tuned.toml"), 0.3)
    text = "\n".join(report_beyond.section(result, paper_vehicle))
    for part in ("## Beyond the paper", "| held-out run |", "Ablations", "### Verdict"):
        assert part in text
    values = beyond.run_values(result, paper_vehicle)
    assert set(values) == {*result["held_out"], *beyond.VEHICLE_RUNS.values()}
    assert set(values["vehicle, shipped sensors"]) == set(result["labels"])
    assert report_beyond.section(None, paper_vehicle) == []
