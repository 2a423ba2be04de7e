"""The two comparisons of the report: ties by the restart spread, the controller sets, and the
shipped tuned scenario (consistent with its own record, and re-tuned deterministically)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

import gimbalctl
from gimbalctl import comparison, metrics, stability, tune
from gimbalctl.scenario import bundled_dir

SCENARIOS = bundled_dir()


@dataclass
class Fixed:
    """A run whose every metric on every axis is one number."""

    number: float

    def value(self, metric: str, axis: int) -> float:
        return self.number


def test_relation_reads_gaps_within_the_spread_as_ties() -> None:
    # 100 against 105: a 10 % spread of the worse one covers the 5 % gap (105 / 1.1 = 95.5),
    # a 1 % spread does not (104.0), and the better one's spread cannot undo its lead.
    assert comparison.relation(100.0, 105.0, 0.0, 0.1) == "tie"
    assert comparison.relation(105.0, 100.0, 0.1, 0.0) == "tie"
    assert comparison.relation(100.0, 105.0, 0.01, 0.01) == "<"
    assert comparison.relation(100.0, 105.0, 10.0, 0.0) == "<"
    assert comparison.relation(105.0, 100.0, 0.0, 0.0) == ">"
    # A diverged run loses to any finite one, two diverged runs tie.
    assert comparison.relation(float("inf"), 1e6, 0.0, 0.0) == ">"
    assert comparison.relation(float("inf"), float("inf"), 0.0, 0.0) == "tie"
    # A restart that found nothing feasible resolves no gap where that controller is worse.
    assert comparison.relation(1e3, 1.0, float("inf"), 0.0) == "tie"


def test_a_search_that_did_not_converge_gives_a_verdict_only_in_its_favour() -> None:
    """Its value is an upper bound of what its law can do: 50 (not converged) below 100 with a
    1 % spread stands; 150 above it says nothing, nor does any gap between two such values."""
    assert comparison.relation(50.0, 100.0, None, 0.01) == "<"
    assert comparison.relation(100.0, 50.0, 0.01, None) == ">"
    assert comparison.relation(150.0, 100.0, None, 0.01) == "n/a"
    assert comparison.relation(100.0, 150.0, 0.01, None) == "n/a"
    # Within the converged one's spread: 99.5 is not below 100 / 1.01 = 99.01.
    assert comparison.relation(99.5, 100.0, None, 0.01) == "n/a"
    assert comparison.relation(1.0, 2.0, None, None) == "n/a"


def _runs(values: dict[str, float]) -> dict[str, dict[str, Fixed]]:
    return {
        experiment: {c: Fixed(v) for c, v in values.items()}
        for experiment in ("sine_tracking", "attitude_locking")
    }


def test_claims_hold_tie_or_fail_cell_by_cell() -> None:
    ordered = {"NNFTSMC": 1.0, "FTSMC": 2.0, "SMC": 3.0, "PID": 4.0}
    rows = comparison.claims(_runs(ordered), {})
    assert len(rows) == 12
    assert {r["nnftsmc_lowest"] for r in rows} == {"yes"}
    assert {r["full_order"] for r in rows} == {"yes"}
    # FTSMC within its 60 % spread of NNFTSMC: NNFTSMC lowest becomes a tie, not a win.
    rows = comparison.claims(_runs({**ordered, "FTSMC": 1.5}), {"FTSMC": 0.6})
    assert {r["nnftsmc_lowest"] for r in rows} == {"tie"}
    # PID below NNFTSMC: the claim fails whatever the ties elsewhere.
    rows = comparison.claims(_runs({**ordered, "PID": 0.5}), {"FTSMC": 10.0})
    assert {r["nnftsmc_lowest"] for r in rows} == {"no"}
    # SMC not converged and behind NNFTSMC: no verdict on NNFTSMC lowest, none on the order.
    rows = comparison.claims(_runs(ordered), {"SMC": None})
    assert {r["nnftsmc_lowest"] for r in rows} == {"n/a"}
    assert {r["full_order"] for r in rows} == {"n/a"}
    # ... unless another gap already breaks the claim.
    rows = comparison.claims(_runs({**ordered, "PID": 0.5}), {"SMC": None})
    assert {r["nnftsmc_lowest"] for r in rows} == {"no"}
    assert all(r["paper_nnftsmc_lowest"] for r in rows)  # the paper's own tables


def test_spreads_come_from_the_tuning_record() -> None:
    tuned = gimbalctl.load(SCENARIOS / comparison.TUNED_FILE)
    record = {
        "SMC": {"best": 200.0, "worst": 201.0, "converged": True},  # (201 - 200) / 200
        "NNFTSMC": {"best": 40.0, "worst": 50.0, "converged": False},
        "PID": {"best": 100.0, "worst": 2e6, "converged": True},  # an infeasible restart
        "FTSMC": {"best": 100.0, "worst": 101.0},  # a record that does not say
    }
    tuned = dataclasses.replace(tuned, tuning=record)
    labels = dict.fromkeys(("SMC", "NNFTSMC", "PID", "FTSMC"))
    every = comparison.spreads(tuned, labels, "all tuned")
    assert every == {"SMC": 0.005, "NNFTSMC": None, "PID": float("inf"), "FTSMC": None}
    first = comparison.spreads(tuned, labels, "paper gains")
    assert first == {"SMC": 0.005, "NNFTSMC": 0.0, "PID": float("inf"), "FTSMC": None}


def test_a_tuned_scenario_without_records_is_refused() -> None:
    original = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    tuned = gimbalctl.load(SCENARIOS / comparison.TUNED_FILE)
    partial = dataclasses.replace(tuned, tuning={"FTSMC": tuned.tuning["FTSMC"]})
    with pytest.raises(gimbalctl.ScenarioError, match="no record for PID, SMC, GFTSMC, NNFTSMC"):
        comparison.controller_sets(original, partial)


def test_controller_sets_share_the_tuned_baselines_and_the_torque_limit() -> None:
    original = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    tuned = gimbalctl.load(SCENARIOS / comparison.TUNED_FILE)
    sets = comparison.controller_sets(original, tuned)
    assert sets["paper gains"]["SMC"] == sets["all tuned"]["SMC"] == tuned.controllers["SMC"]
    nn = sets["paper gains"]["NNFTSMC"]
    assert nn["psi"] == original.controllers["NNFTSMC"]["psi"]
    for tables in sets.values():
        assert {t["torque_limit"] for t in tables.values()} == {tune.TORQUE_LIMIT}


@pytest.mark.slow
def test_shipped_tuned_gains_reproduce_their_recorded_score() -> None:
    """Each shipped tuned table, run with `simulate` on the tuning variants (three noise seeds)
    and scored with the NumPy metrics, gives the best score its record states, stays within the
    torque limit and within every variation budget (the noise allowance included), and passes
    the step checks. Both run the scenario's own stepping, so the tolerance is 1e-9."""
    sine = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    tuned = gimbalctl.load(SCENARIOS / comparison.TUNED_FILE)
    variants = tune.tuning_variants(sine)
    budgets = [tune.variation_budget(v) for v in variants]
    for label, table in tuned.controllers.items():
        totals = []
        for variant, budget in zip(variants, budgets, strict=True):
            run = gimbalctl.Scenario("check", variant.plant, variant.loop, {label: table})
            result = gimbalctl.simulate(run, label)
            values = metrics.of_result(result)
            assert result.stopped is None
            assert np.all(np.abs(result.signals["torque"]) <= tune.TORQUE_LIMIT)
            assert np.all(values["chattering"] <= budget), (label, variant.name)
            totals.append(values["iae_sum"].sum())
        assert np.mean(totals) == pytest.approx(tuned.tuning[label]["best"], rel=1e-9)
        for step in stability.step_variants(sine):
            run = gimbalctl.Scenario("step", step.plant, step.loop, {label: table})
            result = gimbalctl.simulate(run, label)
            late = np.abs(result.signals["error"][:, result.time >= stability.STEP_SETTLE])
            assert late.max() <= stability.STEP_BAND * stability.STEP_AMPLITUDE, (label, step.name)
        if table["kind"] == "pid":
            assert stability.pid_growth_rate(table, sine.plant, 1e-3) < 0


def test_retuning_the_shipped_file_with_its_seed_is_deterministic() -> None:
    tuned = gimbalctl.load(SCENARIOS / comparison.TUNED_FILE)
    short = tuned.with_changes(loop={"duration": 0.3}, plant={"substeps": 2})
    seed = int(tuned.tuning["FTSMC"]["seed"])
    # 60 gain sets: the initial population and two generations of evolution per restart, then
    # the polish: one CMA-ES generation of 9 sets (its default for 7 gains) and 5 more.
    runs = [
        tune.tune(
            short,
            "FTSMC",
            evaluations=60,
            polish_evaluations=14,
            restarts=2,
            seed=seed,
            held_out=[],
            checks=[],
        )
        for _ in range(2)
    ]
    assert [n for n, _ in runs[0].restarts[0].history] == [20, 40, 60, 69, 74]
    assert runs[0].table == runs[1].table
    assert [r.history for r in runs[0].restarts] == [r.history for r in runs[1].restarts]
