"""The tuning procedure: batches over gain sets, feasibility, the feedforward budget, the search
and its outputs."""

from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core, metrics, tune, tune_report
from gimbalctl.scenario import bundled_dir

SCENARIOS = bundled_dir()


@pytest.fixture(scope="module")
def short() -> gimbalctl.Scenario:
    scenario = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    return scenario.with_changes(loop={"duration": 0.5}, plant={"substeps": 2})


def _tables(scenario: gimbalctl.Scenario) -> list[dict[str, object]]:
    return [tune.check_label(scenario, label) for label in scenario.controllers]


def test_batch_over_gain_sets_equals_the_runs_one_by_one(short: gimbalctl.Scenario) -> None:
    """Every (gain set, variant) pair equals `batch(runs=1)` of that pair bit for bit, on any
    number of threads."""
    tables = _tables(short)
    variants = tune.tuning_variants(short)
    together = _core.batch_gains(
        tables, short.loop, short.plant, variants=[v.table() for v in variants], threads=2
    )
    alone = _core.batch_gains(
        tables, short.loop, short.plant, variants=[v.table() for v in variants], threads=1
    )
    assert together["iae_sum"].shape == (len(tables), len(variants), 3)
    for c, table in enumerate(tables):
        for v, variant in enumerate(variants):
            one = _core.batch(
                table, variant.loop, variant.plant, runs=1, perturbations={"noise_seed": False}
            )
            for name in metrics.DESCRIPTIONS:
                np.testing.assert_array_equal(together[name][c, v], one[name][0])
                np.testing.assert_array_equal(alone[name][c, v], one[name][0])
            assert together["bounded"][c, v] == one["bounded"][0]


def test_streaming_saturation_and_variation_match_the_recorded_run(
    short: gimbalctl.Scenario,
) -> None:
    """With a torque limit that clips, the core's saturated share and torque variation equal
    those counted on the recorded signals with NumPy."""
    table = {**tune.check_label(short, "PID"), "torque_limit": 0.5}
    streamed = _core.batch_gains([table], short.loop, short.plant)
    result = gimbalctl.simulate(short.with_changes(controllers={"PID": table}), "PID")
    share = result.saturated.mean(axis=1)
    assert 0.05 < share.max() < 1.0  # the limit does clip, not always
    np.testing.assert_allclose(streamed["saturated_share"][0, 0], share, rtol=0, atol=1e-15)
    variation = np.abs(np.diff(result.signals["torque"], axis=1)).sum(axis=1)
    np.testing.assert_allclose(streamed["chattering"][0, 0], variation, rtol=1e-12)
    assert np.all(streamed["peak_torque"][0, 0] <= 0.5)


def test_a_run_stops_where_its_variation_passes_the_limit(short: gimbalctl.Scenario) -> None:
    """With a variation limit the run ends at the first sample past it: its metrics equal
    those of the same run cut to that many samples, and the variation just exceeds the limit."""
    table = tune.check_label(short, "PID")
    full = _core.batch_gains([table], short.loop, short.plant)
    limit = 0.3 * float(full["chattering"][0, 0].max())
    cut = _core.batch_gains([table], short.loop, short.plant, variants=[{"variation_limit": limit}])
    samples = int(cut["samples"][0, 0])
    assert 1 < samples < int(full["samples"][0, 0])
    assert cut["chattering"][0, 0].max() > limit
    shorter = {**short.loop, "duration": samples * short.sample_time}
    again = _core.batch_gains([table], shorter, short.plant)
    assert int(again["samples"][0, 0]) == samples
    np.testing.assert_array_equal(again["iae_sum"][0, 0], cut["iae_sum"][0, 0])


def test_batch_gains_names_the_bad_table(short: gimbalctl.Scenario) -> None:
    bad = {**tune.check_label(short, "SMC"), "alpha": -1.0}
    with pytest.raises(ValueError, match=r"^controllers\[1\]\.alpha"):
        _core.batch_gains([tune.check_label(short, "SMC"), bad], short.loop, short.plant)
    with pytest.raises(ValueError, match=r"^variants\[0\]\.plant\.substeps"):
        _core.batch_gains(
            [tune.check_label(short, "SMC")],
            short.loop,
            short.plant,
            variants=[{"plant": {**short.plant, "substeps": "x"}}],
        )


def test_feedforward_torque_drives_the_open_loop_plant_along_the_reference() -> None:
    """The feedforward torque, applied open loop from the reference's initial state, keeps the
    plant on sin(πt) within 1e-3 rad over 1 s, while 5 % less torque does not (> 1e-2 rad)."""
    scenario = gimbalctl.load(SCENARIOS / "sine_tracking.toml").with_changes(
        loop={"duration": 1.0}, plant={"initial_rates": [np.pi] * 3}
    )
    torque = tune.feedforward_torque(scenario.plant, scenario.loop)
    # Held over [t_k, t_k+1): the mean of the two ends is second-order accurate.
    held = torque.copy()
    held[:, :-1] = 0.5 * (torque[:, :-1] + torque[:, 1:])

    def worst_error(scale: float) -> float:
        run = _core.simulate_open_loop(
            np.ascontiguousarray(scale * held.T),
            scenario.sample_time,
            plant=scenario.plant,
            disturbance=scenario.loop["disturbance"],
        )
        return float(np.abs(run["angles"] - np.sin(np.pi * run["time"])).max())

    assert worst_error(1.0) < 1e-3
    assert worst_error(0.95) > 1e-2


def test_infeasible_gain_sets_never_win(short: gimbalctl.Scenario) -> None:
    """A diverging set and an over-budget set score above a feasible one however small their
    error, and divergence ranks below a budget miss."""
    variants = tune.tuning_variants(short)[:1]
    problem = tune.Problem(tune.check_label(short, "SMC"), variants, np.full((1, 3), 10.0))
    evaluation = tune.Evaluation(
        metrics={
            "iae_sum": np.array([[[1e3] * 3], [[1e-3] * 3], [[1e-3] * 3]]),
            "chattering": np.array([[[5.0] * 3], [[5.0] * 3], [[10.5, 5.0, 5.0]]]),
        },
        bounded=np.array([[True], [False], [True]]),
        samples=np.array([[500], [100], [500]]),
    )
    scores, feasible = problem.score(evaluation)
    assert feasible.tolist() == [True, False, False]
    assert scores[0] == pytest.approx(3e3)
    assert scores[2] == pytest.approx(tune.PENALTY * 1.05)
    assert scores[1] > scores[2] > scores[0]
    # Every gain at its upper bound: under the 3 N·m limit the run stays bounded but its torque
    # chatters past the variation budget within the first 0.05 s.
    wild = problem.table_at(problem.upper.copy())
    real_scores, real_feasible, _ = problem.score_tables([wild])
    assert not real_feasible[0] and real_scores[0] >= tune.PENALTY


def test_search_space_covers_every_gain_of_each_law() -> None:
    counts = {kind: len(tune.gains_of(kind)) for kind in tune.SEARCH_SPACE}
    # PID kp, ki, kd per axis and the filter; SMC/FTSMC surface and switching per axis and
    # the layer; GFTSMC α, β, Ψ, Φ per axis; NNFTSMC also Γ per axis; LADRC both bandwidths
    # per axis; the *_eso kinds also the observer's bandwidth per axis; STSMC α, β, Ψ, k1, k2.
    assert counts == {
        "pid": 10,
        "smc": 7,
        "ftsmc": 7,
        "gftsmc": 12,
        "nnftsmc": 15,
        "gftsmc_eso": 15,
        "nnftsmc_eso": 18,
        "stsmc": 15,
        "ladrc": 6,
    }
    table: dict[str, object] = {"network": {"gain": 0.02}}
    gain = tune.Gain("network.gain", 1, 1e-4, 10.0)
    gain.write(table, 0.5)
    assert table == {"network": {"gain": [0.02, 0.5, 0.02]}}
    assert gain.read(table) == 0.5


def test_tuner_improves_a_bad_start_and_is_deterministic(short: gimbalctl.Scenario) -> None:
    """From a sluggish SMC (surface slope 0.2, small switching gain), 60 gain sets of
    exploration and 40 of polish find a feasible table at least 2× better over 0.5 s (no
    stability checks here: tests/test_stability.py has them); the same seed repeats it bit for
    bit, on any executor."""
    bad = short.with_changes(
        controllers={"SMC": {"kind": "smc", "alpha": 0.2, "switching": 0.5, "boundary_layer": 1.0}}
    )
    kwargs = {
        "evaluations": 60,
        "polish_evaluations": 40,
        "restarts": 1,
        "seed": 3,
        "held_out": [],
        "checks": [],
    }
    first = tune.tune(bad, "SMC", **kwargs)  # type: ignore[arg-type]
    assert first.best.feasible
    assert first.best.score < first.start_score / 2
    with ThreadPoolExecutor(max_workers=2) as pool:
        again = tune.tune(bad, "SMC", executor=pool, **kwargs)  # type: ignore[arg-type]
    assert again.table == first.table
    assert again.best.history == first.best.history
    # The polish spent its 40 sets after the 60 of the exploration.
    counts = [n for n, _ in first.best.history]
    assert counts[:3] == [20, 40, 60] and counts[-1] == 100
    # The tuned table reproduces its score when run on its own.
    nominal = gimbalctl.simulate(bad.with_changes(controllers={"SMC": first.table}), "SMC")
    iae = metrics.of_result(nominal)["iae_sum"].sum()
    assert iae < first.start_score / 2


def test_cli_tune_writes_a_drop_in_table(tmp_path: Path, short: gimbalctl.Scenario) -> None:
    """`gimbalctl tune` writes LABEL.toml that pastes into a scenario file unchanged, and a
    scenario with every tuned controller that loads and runs."""
    source = tmp_path / "short.toml"
    text = (SCENARIOS / "sine_tracking.toml").read_text(encoding="utf-8")
    source.write_text(
        text.replace("duration = 5.0", "duration = 0.3").replace("substeps = 10", "substeps = 2"),
        encoding="utf-8",
    )
    out = tmp_path / "tuned"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "tune",
            str(source),
            "--controller",
            "FTSMC",
            "--budget",
            "40",
            "--restarts",
            "2",
            "--polish-budget",
            "20",
            "--out",
            str(out),
            "--scenario-out",
            str(tmp_path / "all.toml"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode in (0, 1), done.stderr
    assert "FTSMC" in done.stdout
    for name in ("FTSMC.toml", "FTSMC.md", "FTSMC.json", "FTSMC_convergence.png"):
        assert (out / name).stat().st_size > 0
    pasted = tmp_path / "pasted.toml"
    head = text.split("[controllers.PID]")[0].replace("duration = 5.0", "duration = 0.3")
    pasted.write_text(head + (out / "FTSMC.toml").read_text(encoding="utf-8"), encoding="utf-8")
    scenario = gimbalctl.load(pasted)
    assert scenario.controllers["FTSMC"]["torque_limit"] == tune.TORQUE_LIMIT
    assert gimbalctl.simulate(scenario, "FTSMC").stopped is None
    combined = gimbalctl.load(tmp_path / "all.toml")
    assert combined.tuning["FTSMC"]["restarts"] == 2
    assert set(combined.controllers) == set(short.controllers)


def test_cli_tune_rejects_an_unknown_controller(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "tune",
            str(SCENARIOS / "sine_tracking.toml"),
            "--controller",
            "LQR",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert "controllers.LQR: no such controller" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--budget", "5"),
        ("--budget", "10000000000"),
        ("--polish-budget", "-1"),
        ("--restarts", "0"),
        ("--restarts", "10000000000"),
        ("--seed", "-3"),
        ("--threads", "-1"),
        ("--torque-limit", "-1"),
        ("--torque-limit", "nan"),
        ("--variation-factor", "inf"),
        ("--dask", "x"),
    ],
)
def test_cli_tune_rejects_bad_options_on_one_line(option: str, value: str, tmp_path: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "tune",
            "sine_tracking",
            "--controller",
            "SMC",
            option,
            value,
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.startswith(f"gimbalctl: error: {option}: ")
    assert done.stderr.count("\n") == 1


def test_summary_names_every_part(short: gimbalctl.Scenario) -> None:
    result = tune.tune(
        short, "NNFTSMC", evaluations=20, polish_evaluations=0, restarts=1, held_out=[], checks=[]
    )
    text = tune_report.summary(result)
    parts = ("Tuning of NNFTSMC", "worst restart", "on a bound", "Sensitivity", "Ablation")
    for part in (*parts, "not converged (one restart: nothing to agree with)"):
        assert part in text
    assert set(result.ablations) == {"network"}
    assert len(result.sensitivity) == 15


def test_settled_error_objective_needs_variants_longer_than_the_settling_time(
    short: gimbalctl.Scenario,
) -> None:
    """The settled error is taken after 1 s; on shorter variants it is undefined (NaN), so it is
    refused as an objective there instead of feeding NaN to the optimizer."""
    variants = tune.tuning_variants(short)[:1]
    table = tune.check_label(short, "SMC")
    budgets = np.full((1, 3), 10.0)
    assert float(variants[0].loop["duration"]) <= tune.SETTLING_TIME
    with pytest.raises(ValueError, match="max_error_settled is taken after 1 s"):
        tune.Problem(table, variants, budgets, metric="max_error_settled")
    tune.Problem(table, variants, budgets, metric="iae_sum")


def test_warm_start_joins_the_first_restart_and_noise_can_be_left_out(
    short: gimbalctl.Scenario,
) -> None:
    """A previous best (here the shipped SMC) is a member of restart 0's first population, so
    that restart is at least as good as it from its first generation; without noise the tuning
    runs the three noise-free variants only. A table of another kind is refused by name."""
    shipped = gimbalctl.load(SCENARIOS / "sine_tracking_tuned.toml").controllers["SMC"]
    options = {"evaluations": 20, "polish_evaluations": 0, "held_out": [], "checks": []}
    result = tune.tune(short, "SMC", restarts=1, warm_start=shipped, noise=False, **options)  # type: ignore[arg-type]
    assert result.variants == ["nominal", "inertia +20%", "inertia -20%"]
    problem = tune.Problem(
        tune.check_label(short, "SMC"),
        tune.tuning_variants(short, noise=None),
        result.budgets,
    )
    warm_score = problem.evaluate(problem.point(shipped)[None, :])[0][0]
    assert result.restarts[0].history[0][1] <= warm_score * (1 + 1e-12)
    with pytest.raises(ValueError, match="warm_start: a pid table cannot start a smc search"):
        tune.tune(short, "SMC", restarts=1, warm_start={"kind": "pid"}, **options)  # type: ignore[arg-type]


def test_the_result_names_the_stability_checks_it_ran(short: gimbalctl.Scenario) -> None:
    result = tune.tune(short, "SMC", evaluations=20, polish_evaluations=0, restarts=2, held_out=[])
    assert result.checks == ["step roll", "step pitch", "step yaw"]
    assert "stability checks: step roll, step pitch, step yaw must settle" in (
        tune_report.summary(result)
    )


@pytest.mark.parametrize(
    ("table", "says"),
    [
        ('[controllers.PID]\nkind = "pid"\n', "controllers.SMC: no such controller (PID)"),
        ('[controllers.SMC]\nkind = "pid"\n', "controllers.SMC: a pid table, not smc"),
    ],
)
def test_cli_tune_refuses_a_warm_start_without_the_controller(
    table: str, says: str, tmp_path: Path
) -> None:
    """Before any work: a warm-start scenario without the label, or with another kind."""
    warm = tmp_path / "warm.toml"
    warm.write_text(table, encoding="utf-8")
    command = [sys.executable, "-m", "gimbalctl.cli", "tune", "sine_tracking"]
    done = subprocess.run(
        [*command, "--controller", "SMC", "--warm-start", str(warm), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr == f"gimbalctl: error: {warm}: {says}\n"
