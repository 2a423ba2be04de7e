"""Frequency responses measured from logs (``gimbalctl.measured``) against the model they were
logged from: a linear loop (viscous friction only, small motion) whose discrete-time transfer
function python-control builds from the PID's recurrences (``pid.rs``) and the plant's
zero-order-hold discretization."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core, measured

control = pytest.importorskip("control")

DT = 1e-3
PERIOD = 2000  # samples of one multisine period (2 s: lines every 0.5 Hz)


def multisine(periods: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A periodic multisine of 33 log-spaced lines from 0.5 to 200 Hz, random phases."""
    t = np.arange(PERIOD * periods) * DT
    bins = np.unique(np.round(np.logspace(0, np.log10(400), 40)).astype(int))
    frequencies = bins / (PERIOD * DT)
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, bins.size)
    d = sum(np.cos(2 * np.pi * f * t + p) for f, p in zip(frequencies, phases, strict=True))
    return t, 0.02 * d / np.sqrt(bins.size), frequencies


def logged_loop() -> dict[str, Any]:
    t, d, _ = multisine(6)
    values = np.zeros((t.size, 3))
    values[:, 0] = d
    plant = {"friction": {"max_static": 0.0, "coulomb": 0.0, "viscous": 0.5, "model": "smooth"}}
    run = gimbalctl.simulate(
        controller={"kind": "pid"},
        plant=plant,
        duration=t[-1] + DT,
        series={"disturbance": {"time": t, "values": values, "interpolation": "hold"}},
        record=("torque", "disturbance", "angles"),
    )
    # The first period is the transient; the rest is periodic.
    keep = slice(PERIOD, None)
    return {
        "time": run.time[keep],
        "injected": run.disturbance[0, keep],
        "command": run.torque[0, keep],
        "angle": run.angles[0, keep],
    }


def model_loop() -> Any:
    """L(z) = C(z) P(z): the PID's discrete law on e = -x and the roll plant 1/(J s² + kv s)
    held over each sample."""
    pid = _core.defaults()["controllers"]["pid"]
    kp, ki, kd, tf = pid["kp"][0], pid["ki"][0], pid["kd"][0], pid["derivative_filter"]
    inertia = _core.defaults()["plant"]["platform"]["roll_inertia"][0]
    z = control.tf([1, 0], [1], DT)
    law = kp + ki * DT / (1 - z**-1) + kd * (1 - z**-1) / ((tf + DT) - tf * z**-1)
    return law * control.c2d(control.tf([1], [inertia, 0.5, 0]), DT, "zoh")


def test_the_measured_loop_gain_and_margins_are_the_models() -> None:
    log = logged_loop()
    loop = measured.loop_gain(
        log["time"], log["injected"], log["command"], segment=PERIOD, window="boxcar"
    )
    _, _, lines = multisine(1)
    np.testing.assert_allclose(loop.frequencies, lines)
    model = model_loop()
    expected = np.array([complex(model(np.exp(2j * np.pi * f * DT))) for f in lines])
    # Exact but for the plant's own small nonlinearity (G(θ) and H at 1e-3 rad): 3 %.
    assert np.abs(loop.response / expected - 1).max() < 0.03
    assert np.all(loop.coherence > 0.999)
    ours = measured.margins(loop)
    with pytest.warns(UserWarning, match="stability_margins"):
        gm, pm, _, phase_crossover, gain_crossover, _ = control.stability_margins(model)
    assert abs(ours["gain_margin_db"] - 20 * np.log10(gm)) < 0.5
    assert abs(ours["phase_margin_deg"] - pm) < 1.0
    assert abs(ours["gain_crossover_hz"] / (gain_crossover / 2 / np.pi) - 1) < 0.01
    # The phase crossover is read between lines 10 Hz apart there.
    assert abs(ours["phase_crossover_hz"] / (phase_crossover / 2 / np.pi) - 1) < 0.02
    frd = loop.to_control()
    assert isinstance(frd, control.FrequencyResponseData)
    np.testing.assert_allclose(frd.omega, 2 * np.pi * lines)


def test_the_plant_is_measured_through_the_loop() -> None:
    # Angle per motor torque, with the injected torque as the instrument: the controller's
    # feedback correlates the command with the angle, which the H1 estimate of angle per
    # command would be biased by.
    log = logged_loop()
    total = log["command"] + log["injected"]
    plant = measured.estimate(
        log["time"], log["injected"], log["angle"], total, segment=PERIOD, window="boxcar"
    )
    inertia = _core.defaults()["plant"]["platform"]["roll_inertia"][0]
    held = control.c2d(control.tf([1], [inertia, 0.5, 0]), DT, "zoh")
    expected = np.array([complex(held(np.exp(2j * np.pi * f * DT))) for f in plant.frequencies])
    assert np.abs(plant.response / expected - 1).max() < 0.03


def test_bad_logs_are_named() -> None:
    t = np.arange(100) * DT
    x = np.sin(t)
    uneven = t.copy()
    uneven[40] += 1e-4
    with pytest.raises(gimbalctl.ScenarioError, match=r"time: row 40: the step"):
        measured.estimate(uneven, x, x)
    broken = x.copy()
    broken[7] = np.nan
    with pytest.raises(gimbalctl.ScenarioError, match=r"output: row 7: nan is not finite"):
        measured.estimate(t, x, broken)
    with pytest.raises(gimbalctl.ScenarioError, match=r"input: must have shape \(100,\)"):
        measured.estimate(t, x, x, x[:50])
    with pytest.raises(gimbalctl.ScenarioError, match="segment: must be in"):
        measured.estimate(t, x, x, segment=1000)


def test_the_docs_example_runs_and_says_what_it_prints(capsys: pytest.CaptureFixture[str]) -> None:
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "responses.md").read_text("utf-8")
    (block,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    exec(compile(block, "docs/responses.md", "exec"), {})
    printed = capsys.readouterr().out
    values = {k: float(v) for k, v in re.findall(r"'(\w+)': ([-\d.e+]+)", printed)}
    assert abs(values["gain_margin_db"] - 30) < 1 and abs(values["phase_margin_deg"] - 81) < 1
    assert abs(values["gain_crossover_hz"] - 9) < 0.2


def test_bode_from_a_log_on_the_command_line(tmp_path: Any) -> None:
    import subprocess
    import sys

    t, d, _ = multisine(6)
    run = gimbalctl.simulate(
        controller={"kind": "pid"},
        plant={"friction": {"max_static": 0.0, "coulomb": 0.0, "model": "smooth"}},
        duration=t[-1] + DT,
        series={
            "disturbance": {
                "time": t,
                "values": np.column_stack([d, 0 * d, 0 * d]),
                "interpolation": "hold",
            }
        },
        record=("torque", "disturbance", "angles"),
    )
    log = tmp_path / "log.csv"
    run.to_csv(log)
    command = [sys.executable, "-m", "gimbalctl.cli", "bode", str(log), "--from-log"]
    loop = ["--excitation", "disturbance_roll", "--command", "torque_roll", "--segment", "2000"]
    done = subprocess.run(
        [*command, *loop, "--window", "boxcar", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "gain margin 30." in done.stdout and "phase margin 81." in done.stdout
    assert (tmp_path / "log_bode.png").is_file() and (tmp_path / "log_bode.csv").is_file()
    for extra, says in (
        (
            ["--excitation", "nope", "--output", "angles_roll"],
            "no column 'nope' in the log's header",
        ),
        (["--output", "angles_roll"], "--from-log: needs --excitation and --output"),
        ([*loop, "--window", "flat"], "--window: must be hann or boxcar"),
    ):
        failed = subprocess.run([*command, *extra], capture_output=True, text=True)
        assert failed.returncode == 2, failed.stderr
        assert says in failed.stderr and "Traceback" not in failed.stderr
        assert failed.stderr.strip().count("\n") == 0


def test_log_errors_name_the_column_and_line(tmp_path: Any) -> None:
    t = np.arange(100) * DT
    x = np.sin(2 * np.pi * 10 * t)
    rows = np.column_stack([t, x, x])
    rows[31, 2] = np.nan
    log = tmp_path / "log.csv"
    np.savetxt(log, rows, delimiter=",", header="time,d,c", comments="")
    with pytest.raises(gimbalctl.ScenarioError, match=r"column 'c' line 33: not a finite number"):
        measured.from_log(log, "d", command="c")
    rows[31, 2] = 0.0
    rows[60, 0] += 3e-4
    np.savetxt(log, rows, delimiter=",", header="time,d,c", comments="")
    with pytest.raises(gimbalctl.ScenarioError, match=r"column 'time' line 62: the step"):
        measured.from_log(log, "d", command="c")
    # One sine excites one frequency: no margins can be read from it.
    rows[60, 0] -= 3e-4
    np.savetxt(log, rows, delimiter=",", header="time,d,c", comments="")
    single = measured.from_log(log, "d", command="c", window="boxcar", segment=100)
    with pytest.raises(gimbalctl.ScenarioError, match="at least 2 are needed"):
        measured.margins(single)
