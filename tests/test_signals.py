"""Steps, ramps and chirps as references and disturbances, against their closed forms and
scipy's chirp."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import signal

import gimbalctl

PID = {"kind": "pid"}
SWEEP = {"start_frequency": 1.0, "end_frequency": 5.0, "duration": 1.0}


def reference_of(table: dict[str, Any], duration: float = 2.0) -> gimbalctl.SimulationResult:
    return gimbalctl.simulate(
        controller=PID,
        reference=table,
        duration=duration,
        record=("reference", "reference_rate", "disturbance"),
    )


def test_steps_and_ramps_are_their_closed_forms() -> None:
    table = {"offset": 0.05, "steps": [[0.5, 0.1], [1.2, -0.3]], "ramps": [[0.2, 0.8, 0.25]]}
    r = reference_of(table)
    t = r.time
    expected = 0.05 + 0.1 * (t >= 0.5) - 0.3 * (t >= 1.2) + 0.25 * (np.clip(t, 0.2, 0.8) - 0.2)
    np.testing.assert_allclose(r.reference[1], expected, rtol=0, atol=1e-15)
    # The exact rate is the ramp's slope between its corners, nothing at a step.
    np.testing.assert_array_equal(r.reference_rate[2], np.where((t >= 0.2) & (t < 0.8), 0.25, 0))


@pytest.mark.parametrize("sweep", ["linear", "logarithmic"])
def test_chirps_are_scipys(sweep: str) -> None:
    chirp = {
        "amplitude": 0.2,
        "start_frequency": 0.5,
        "end_frequency": 8.0,
        "start": 0.5,
        "duration": 3.0,
        "sweep": sweep,
    }
    r = reference_of({"chirp": chirp}, duration=4.0)
    t = r.time
    tau = t - 0.5
    inside = (tau >= 0) & (tau <= 3.0)
    # scipy's chirp is cos(phase + phi); phi = -90° makes it the sine that starts at zero.
    expected = 0.2 * signal.chirp(tau, 0.5, 3.0, 8.0, method=sweep, phi=-90) * inside
    np.testing.assert_allclose(r.reference[0], expected, rtol=0, atol=1e-12)
    # Its exact rate against central differences of the closed form (error ~ A w³ h²/6).
    h = 1e-6
    rate = (
        0.2
        * (
            signal.chirp(tau + h, 0.5, 3.0, 8.0, method=sweep, phi=-90)
            - signal.chirp(tau - h, 0.5, 3.0, 8.0, method=sweep, phi=-90)
        )
        / (2 * h)
    )
    interior = (tau > h) & (tau < 3.0 - h)
    np.testing.assert_allclose(r.reference_rate[0][interior], rate[interior], rtol=0, atol=1e-6)


def test_a_chirp_disturbance_per_axis_and_the_loop_reference_derivatives() -> None:
    chirp = {"amplitude": 0.3, "start_frequency": 1.0, "end_frequency": 40.0, "duration": 1.0}
    r = gimbalctl.simulate(
        controller={"kind": "nnftsmc"},
        disturbance=[{"chirp": chirp}, {}, {"steps": [[0.25, 0.2]]}],
        duration=1.0,
        record=("disturbance", "error"),
    )
    assert np.all(r.disturbance[1] == 0)
    assert np.all(np.isfinite(r.error))
    np.testing.assert_array_equal(r.disturbance[2], np.where(r.time >= 0.25, 0.2, 0.0))


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"steps": [[0.1, 0.2, 0.3]]}, "loop.reference.steps[0]: must be [time_s, height]"),
        ({"steps": [[0, 1]] * 9}, "loop.reference.steps: must be a list of [time_s, height], at"),
        ({"ramps": [[1.0, 0.5, 1.0]]}, "loop.reference.ramps[0]: must have end_s >= start_s"),
        ({"chirp": {"amplitude": 1.0}}, "loop.reference.chirp.start_frequency: is required"),
        (
            {"chirp": {**SWEEP, "duration": 0}},
            "loop.reference.chirp: must be a chirp with duration",
        ),
        (
            {"chirp": {**SWEEP, "start_frequency": 0, "sweep": "logarithmic"}},
            "loop.reference.chirp: must be a logarithmic chirp with both frequencies > 0",
        ),
        ({"chirp": {**SWEEP, "sweep": "square"}}, "loop.reference.chirp.sweep: must be one"),
        ({"chirp": {"length": 1}}, "loop.reference.chirp.length: unknown key"),
    ],
)
def test_bad_profiles_are_named(table: dict[str, Any], message: str) -> None:
    with pytest.raises(gimbalctl.ScenarioError) as error:
        reference_of(table)
    assert str(error.value).startswith(f"arguments: {message}"), error.value


def test_the_hardware_docs_toml_example_runs(tmp_path: Path) -> None:
    text = (Path(__file__).resolve().parents[1] / "docs" / "hardware.md").read_text("utf-8")
    block, series = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    path = tmp_path / "example.toml"
    path.write_text(block + '\n[controllers.PID]\nkind = "pid"\n[loop]\nduration = 3.0\n')
    result = gimbalctl.simulate(gimbalctl.load(path), "PID", record=("reference", "disturbance"))
    assert result.stopped is None
    np.testing.assert_array_equal(result.reference[0, [999, 1000, 2500]], [0.0, 0.1, 0.0])
    assert np.abs(result.disturbance[0]).max() > 0.4 and np.all(result.disturbance[1:] == 0)
    # The recorded base motion, from a log beside the scenario.
    t = np.linspace(0.0, 1.0, 101)
    log = np.column_stack([t, 0.01 * np.sin(5 * t), np.zeros_like(t), 0.02 * t])
    np.savetxt(tmp_path / "vehicle_log.csv", log, delimiter=",", header="t,roll,pitch,yaw")
    (tmp_path / "vehicle_log.csv").write_text(
        (tmp_path / "vehicle_log.csv").read_text().removeprefix("# ")
    )
    path.write_text(
        series + '[plant]\nmodel = "rigid_body"\n[loop]\nduration = 1.0\n'
        '[controllers.PID]\nkind = "pid"\n'
    )
    moved = gimbalctl.simulate(gimbalctl.load(path), "PID", record=("base_angles",))
    np.testing.assert_allclose(moved.base_angles[2], 0.02 * moved.time, atol=1e-15)
