"""One torque limit for every controller of a scenario: ``loop.torque_limit`` in the file,
``Scenario.with_torque_limit``, ``--torque-limit`` on the command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import cli, metrics

SCENARIO = {
    "loop": {"reference": {"terms": [[1.0, 0.5]]}, "duration": 0.3, "torque_limit": 0.4},
    "controllers": {
        "PID": {"kind": "pid"},
        "NNFTSMC": {"kind": "nnftsmc", "torque_limit": [0.2, 1.0, 1.0]},
    },
}


def test_the_loop_limit_applies_to_every_controller_and_the_smaller_stays() -> None:
    scenario = gimbalctl.from_dict(SCENARIO)
    assert "torque_limit" not in scenario.loop
    peaks = {}
    for label in scenario.controllers:
        result = gimbalctl.simulate(scenario, label)
        peaks[label] = metrics.of_result(result)["peak_torque"]
    np.testing.assert_allclose(peaks["PID"], [0.4, 0.4, 0.4])
    np.testing.assert_allclose(peaks["NNFTSMC"], [0.2, 0.4, 0.4])
    runs = gimbalctl.montecarlo.sweep(scenario, "PID", runs=2, seed=1)
    assert runs.metrics["peak_torque"].max() <= 0.4 + 1e-12


def test_changes_and_with_torque_limit_apply_it_too() -> None:
    base = gimbalctl.from_dict({**SCENARIO, "loop": {"duration": 0.1}})
    changed = base.with_changes(loop={"torque_limit": 0.3})
    assert changed.controllers["PID"]["torque_limit"] == [0.3, 0.3, 0.3]
    assert changed.controllers["NNFTSMC"]["torque_limit"] == [0.2, 0.3, 0.3]
    assert base.with_torque_limit(None) == base
    assert base.with_torque_limit(2.0).controllers["NNFTSMC"]["torque_limit"] == [0.2, 1.0, 1.0]


@pytest.mark.parametrize("value", [0.0, -1.0, [1.0, 2.0], "big", True, float("nan")])
def test_a_bad_loop_limit_names_the_file_and_field(value: object) -> None:
    with pytest.raises(gimbalctl.ScenarioError) as caught:
        gimbalctl.from_dict({**SCENARIO, "loop": {"torque_limit": value}}, source="my.toml")
    assert str(caught.value) == (
        "my.toml: loop.torque_limit: must be a number > 0 or 3 numbers > 0 (N·m)"
    )


def test_run_takes_one_limit_for_every_controller(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "short.toml"
    path.write_text(
        "[loop]\nduration = 0.3\nreference = { terms = [[1.0, 0.5]] }\n"
        '[controllers.PID]\nkind = "pid"\n[controllers.SMC]\nkind = "smc"\n',
        encoding="utf-8",
    )
    assert cli.main(["run", str(path), "--torque-limit", "0.25"]) == 0
    out = capsys.readouterr().out
    peak_rows = [line.split() for line in out.splitlines() if " peak_torque " in line]
    assert len(peak_rows) == 2
    for row in peak_rows:
        assert row[2] == "[N·m]" and [float(v) for v in row[3:]] == [0.25] * 3
    assert "chattering: Σ|u_k - u_(k-1)| over the run" in out
    assert cli.main(["run", str(path), "--torque-limit", "none"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "gimbalctl: error: --torque-limit: must be a finite number > 0 (N·m), got 'none'\n"
    )
