"""Monte Carlo sweeps: reproducible, independent of how they are split, and consistent with the
single-run metrics."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import metrics
from gimbalctl.montecarlo import METRICS, sweep
from gimbalctl.scenario import bundled_dir

SCENARIOS = bundled_dir()
WIDTHS = {
    "inertia": 0.2,
    "max_static": 0.5,
    "viscous": 0.2,
    "nominal_inertia": 0.1,
    "disturbance": 0.3,
}


@pytest.fixture(scope="module")
def short_scenario() -> gimbalctl.Scenario:
    scenario = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    return scenario.with_changes(loop={"duration": 0.5}, plant={"substeps": 2})


def _same(
    a: gimbalctl.montecarlo.MonteCarloResult, b: gimbalctl.montecarlo.MonteCarloResult
) -> None:
    for name in METRICS:
        np.testing.assert_array_equal(a.metrics[name], b.metrics[name])
    np.testing.assert_array_equal(a.factors, b.factors)
    np.testing.assert_array_equal(a.bounded, b.bounded)


def test_seeded_sweep_is_reproducible_bit_for_bit(short_scenario: gimbalctl.Scenario) -> None:
    first = sweep(short_scenario, "NNFTSMC", 12, seed=7, perturbations=WIDTHS)
    again = sweep(
        short_scenario, "NNFTSMC", 12, seed=7, perturbations=WIDTHS, chunk_size=5, threads=1
    )
    _same(first, again)
    other = sweep(short_scenario, "NNFTSMC", 12, seed=8, perturbations=WIDTHS)
    assert not np.array_equal(first.metrics["iae_sum"], other.metrics["iae_sum"])
    # The factors respect the half-widths.
    assert np.all(np.abs(first.factors[:, :9] - 1) <= 0.2)
    assert np.all(np.abs(first.factors[:, 9:12] - 1) <= 0.5)


def test_any_executor_gives_the_same_results(short_scenario: gimbalctl.Scenario) -> None:
    local = sweep(short_scenario, "PID", 9, seed=3, perturbations=WIDTHS)
    with ThreadPoolExecutor(max_workers=2) as pool:
        pooled = sweep(
            short_scenario, "PID", 9, seed=3, perturbations=WIDTHS, executor=pool, chunk_size=2
        )
    _same(local, pooled)


def test_unperturbed_batch_run_matches_single_run_metrics(
    short_scenario: gimbalctl.Scenario,
) -> None:
    """The streaming metrics of the batch equal the NumPy metrics of the same run (1e-12 rel)."""
    result = sweep(
        short_scenario, "NNFTSMC", 1, seed=0, perturbations={"noise_seed": False}, settling_time=0.2
    )
    single = metrics.of_result(gimbalctl.simulate(short_scenario, "NNFTSMC"), settling_time=0.2)
    for name in METRICS:
        np.testing.assert_allclose(result.metrics[name][0], single[name], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_dask_local_cluster_matches_local_batch(short_scenario: gimbalctl.Scenario) -> None:
    # `make test` sets GIMBALCTL_REQUIRE_DASK: there a missing dask is a failure, not a skip.
    if os.environ.get("GIMBALCTL_REQUIRE_DASK"):
        import distributed
    else:
        distributed = pytest.importorskip("distributed")
    local = sweep(short_scenario, "NNFTSMC", 8, seed=11, perturbations=WIDTHS)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = sweep(
            short_scenario,
            "NNFTSMC",
            8,
            seed=11,
            perturbations=WIDTHS,
            executor=client,
            chunk_size=3,
        )
    _same(local, remote)


def test_montecarlo_command_writes_results(tmp_path: Path) -> None:
    text = (SCENARIOS / "attitude_locking.toml").read_text(encoding="utf-8")
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 5.0", "duration = 0.3"), encoding="utf-8")
    out = tmp_path / "mc"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "montecarlo",
            str(short),
            "--runs",
            "4",
            "--seed",
            "2",
            "--perturb",
            "inertia=0.2",
            "--perturb",
            "max_static=0.5",
            "--controller",
            "PID",
            "--controller",
            "NNFTSMC",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "bounded" in proc.stdout
    rows = (out / "montecarlo_runs.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) == 1 + 2 * 4
    for name in ("montecarlo_summary.json", "montecarlo_iae.png", "montecarlo_ise.png"):
        assert (out / name).is_file()
    bad = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", "montecarlo", str(short), "--perturb", "inertia"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2 and "expected KEY=WIDTH" in bad.stderr


#: A constant roll disturbance of 3.5 N·m against a torque limit of 3 N·m, scaled per run by a
#: factor in [0.5, 1.5]: runs whose disturbance stays below the limit hold, the others are pushed
#: into gimbal lock (|cos(roll)| below the margin) and stop early.
STOPPING = {
    "name": "stopping",
    "loop": {"duration": 2.0, "disturbance": [{"offset": 3.5}, {}, {}]},
    "controllers": {
        "PID": {
            "kind": "pid",
            "kp": [50.0] * 3,
            "ki": [0.0] * 3,
            "kd": [5.0] * 3,
            "torque_limit": 3.0,
        }
    },
    "montecarlo": {"perturbations": {"disturbance": 0.5}},
}


def test_runs_that_stop_early_are_visible_and_not_flattering(tmp_path: Path) -> None:
    scenario = gimbalctl.from_dict(STOPPING)
    with pytest.warns(RuntimeWarning, match=r"PID: \d+ of 20 runs stopped early \(first: after "):
        result = sweep(scenario, "PID", 20, seed=1, perturbations={"disturbance": 0.5})
    early = np.array([s is not None for s in result.stopped])
    assert 0 < early.sum() < 20 and result.stopped_runs == early.sum()
    # Runs whose roll disturbance exceeds the 3 N·m limit by more than the friction and the 2 s
    # allow stop; runs below the limit hold.
    roll = 3.5 * result.factors[:, result.factor_names.index("disturbance")]
    assert early[roll > 3.3].all() and not early[roll < 3.0].any()
    for name in METRICS:
        assert np.isnan(result.metrics[name][early]).all(), name
        assert np.isfinite(result.metrics[name][~early]).all(), name
    assert not result.bounded[early].any() and result.bounded[~early].all()
    assert result.summary()["stopped_runs"] == early.sum()
    gimbalctl.montecarlo.write({"PID": result}, tmp_path)
    rows = (tmp_path / "montecarlo_runs.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0].split(",")[:4] == ["controller", "run", "bounded", "stopped"]
    reasons = [row.split(",")[3] for row in rows[1:]]
    assert [bool(r) for r in reasons] == early.tolist()


def test_montecarlo_command_says_why_it_failed_and_when_runs_are_identical(tmp_path: Path) -> None:
    import tomli_w

    path = tmp_path / "stopping.toml"
    path.write_bytes(tomli_w.dumps(STOPPING).encode())
    command = [sys.executable, "-m", "gimbalctl.cli", "montecarlo", str(path), "--quiet"]
    failed = subprocess.run(
        [*command, "--runs", "20", "--seed", "1", "--out", str(tmp_path / "a")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert failed.returncode == 1
    lines = failed.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in failed.stderr, failed.stderr
    assert lines[0].startswith("PID: ") and "of 20 runs bounded; " in lines[0]
    assert "stopped early (first: after " in lines[0] and "samples: gimbal lock" in lines[0]

    # No run bounded (the disturbance at its full 3.5 N·m on every run): the summary's
    # statistics are undefined, and strict JSON says so with null, not NaN.
    none = subprocess.run(
        [*command, "--runs", "2", "--perturb", "disturbance=0", "--out", str(tmp_path / "c")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert none.returncode == 1 and "PID: 0 of 2 runs bounded" in none.stderr

    def refuse(token: str) -> None:
        raise ValueError(token)

    text = (tmp_path / "c" / "montecarlo_summary.json").read_text(encoding="utf-8")
    summary = json.loads(text, parse_constant=refuse)
    assert summary["PID"]["iae"]["roll"]["median"] is None
    holding = tmp_path / "holding.toml"
    holding.write_bytes(
        tomli_w.dumps(STOPPING | {"loop": {"duration": 0.2}, "montecarlo": {}}).encode()
    )
    same = subprocess.run(
        [*command[:-2], str(holding), "--quiet", "--runs", "3", "--out", str(tmp_path / "b")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert same.returncode == 0, same.stderr
    assert "note: nothing is perturbed, so the runs differ in nothing: they are identical" in (
        same.stdout
    )
    helptext = subprocess.run(
        [*command[:-2], "montecarlo", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "replaces that key of the file's" in " ".join(helptext.split())


def test_base_motion_and_driver_perturbations_on_the_vehicle() -> None:
    from gimbalctl import vehicle

    scenario = gimbalctl.load(vehicle.SHIPPED_FILE.removesuffix(".toml"))
    scenario = scenario.with_changes(loop={"duration": 0.5})
    widths = {**WIDTHS, "base_motion": 0.5, "actuator_time_constant": 0.4}
    swept = sweep(scenario, "SMC", 6, seed=2, perturbations=widths)
    names = swept.factor_names
    base = swept.factors[:, names.index("base_motion")]
    lags = swept.factors[:, names.index("time_constant_roll") :][:, :3]
    assert np.all(np.abs(base - 1) <= 0.5) and np.ptp(base) > 0.1
    assert np.all(np.abs(lags - 1) <= 0.4) and np.ptp(lags) > 0.1
    # The new factors are drawn after the others: the others are what they were without them.
    before = sweep(scenario, "SMC", 6, seed=2, perturbations=WIDTHS)
    np.testing.assert_array_equal(swept.factors[:, :28], before.factors[:, :28])
    # A run with more base motion has a larger attitude error, other factors being equal.
    rms = swept.metrics["rms"].sum(axis=1)
    still = sweep(scenario, "SMC", 6, seed=2, perturbations={"base_motion": 0.9})
    order = np.argsort(still.factors[:, names.index("base_motion")])
    assert np.all(np.diff(still.metrics["rms"].sum(axis=1)[order]) > 0)
    assert np.all(np.isfinite(rms))
