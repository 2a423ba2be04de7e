"""``gimbalctl step`` and ``gimbalctl bode``: tables, files, and one-line errors."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from gimbalctl import cli, load, responses


def test_step_prints_the_characteristics_and_writes_the_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(
        ["step", "sine_tracking_tuned", "--controller", "PID", "--controller", "SMC",
         "--axis", "pitch", "--amplitude", "0.05", "--duration", "1", "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    assert "rise [s]" in out and "settling [s]" in out and "overshoot [%]" in out
    # Named after the argument: sine_tracking_tuned's internal name is sine_tracking.
    stem = tmp_path / "sine_tracking_tuned_step_pitch"
    assert not (tmp_path / "sine_tracking_step_pitch.csv").exists()
    with stem.with_suffix(".csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["controller"] for r in rows] == ["PID", "SMC"]
    expected = responses.step_response(
        load("sine_tracking_tuned"), "PID", axis="pitch", amplitude=0.05, duration=1.0
    )
    assert float(rows[0]["RiseTime [s]"]) == expected.info["RiseTime"]
    assert float(rows[0]["SteadyStateError [rad]"]) == expected.info["SteadyStateError"]
    lines = stem.with_name(stem.name + "_response.csv").read_text().splitlines()
    assert lines[0] == "time [s],PID angle [rad],SMC angle [rad]" and len(lines) == 1001
    assert stem.with_suffix(".png").stat().st_size > 0


def test_bode_prints_gain_and_phase_and_writes_the_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(
        ["bode", "sine_tracking", "--controller", "PID", "--input", "disturbance",
         "--frequencies", "1,4", "--torque-limit", "3", "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 0
    assert "gain [dB]" in capsys.readouterr().out
    with (tmp_path / "sine_tracking_bode_roll.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["frequency [Hz]"]) for r in rows] == [1.0, 4.0]
    assert "gain [rad/(N·m)]" in rows[0]
    assert (tmp_path / "sine_tracking_bode_roll.png").stat().st_size > 0


def test_a_stopped_run_is_reported_and_the_exit_code_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(
        ["step", "sine_tracking", "--controller", "PID", "--amplitude", "3",
         "--out", str(tmp_path)]
    )  # fmt: skip
    assert code == 1
    assert "gimbal lock" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["step", "sine_tracking", "--amplitude", "big"], "--amplitude: must be a finite number"),
        (["step", "sine_tracking", "--duration", "-2"], "--duration: must be a finite number"),
        (["step", "sine_tracking", "--axis", "tilt"], "--axis: must be one of roll, pitch, yaw"),
        (["step", "sine_tracking", "--torque-limit", "0"], "--torque-limit: must be a finite"),
        (["step", "sine_tracking", "--controller", "LQR"], "controllers.LQR: no such controller"),
        (["bode", "sine_tracking", "--frequencies", "1,,2"], "--frequencies: must be a finite"),
        (["bode", "sine_tracking", "--frequencies", "800"], "--frequencies: must be below half"),
        (["bode", "sine_tracking", "--input", "noise"], "--input: must be one of reference"),
    ],
)
def test_bad_options_are_one_line_errors(
    args: list[str], says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main([*args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err and err.startswith("gimbalctl: error: ")
