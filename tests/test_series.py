"""Recorded signals (``loop.series``): read from CSV and NPZ files or arrays, interpolated as
NumPy does, and refused with one line naming the file, the column and the line or row."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import gimbalctl

TIME = np.linspace(0.0, 2.0, 201)
VALUES = np.column_stack([0.1 * np.sin(np.pi * TIME), 0.02 * TIME, np.cos(3 * TIME) - 1])


def run(series: dict[str, Any], **kwargs: Any) -> gimbalctl.SimulationResult:
    record = ("reference", "reference_rate", "disturbance", "angles")
    options = {"controller": {"kind": "pid"}, "duration": 1.5, "record": record, **kwargs}
    return gimbalctl.simulate(series=series, **options)


def write_csv(path: Path, rows: np.ndarray, header: str = "time,roll,pitch,yaw") -> Path:
    np.savetxt(path, rows, delimiter=",", header=header, comments="")
    return path


def test_linear_and_hold_interpolate_as_numpy_does(tmp_path: Path) -> None:
    linear = run({"reference": {"time": TIME, "values": VALUES}})
    hold = run({"reference": {"time": TIME, "values": VALUES, "interpolation": "hold"}})
    t = linear.time
    previous = np.searchsorted(TIME, t, side="right") - 1
    for axis in range(3):
        expected = np.interp(t, TIME, VALUES[:, axis])
        np.testing.assert_allclose(linear.reference[axis], expected, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(hold.reference[axis], VALUES[previous, axis])
    # The exact rate is the slope of the segment (the later one at a sample), none for hold.
    slope = np.diff(VALUES[:, 1]) / np.diff(TIME)
    np.testing.assert_allclose(linear.reference_rate[1], slope[previous], rtol=1e-12)
    assert np.all(hold.reference_rate == 0)
    # A CSV file and an NPZ file give the same run.
    csv_path = write_csv(tmp_path / "log.csv", np.column_stack([TIME, VALUES]))
    npz_path = tmp_path / "log.npz"
    np.savez(npz_path, t=TIME, r=VALUES[:, 0], p=VALUES[:, 1], y=VALUES[:, 2])
    from_csv = run({"reference": {"path": str(csv_path), "columns": ["roll", "pitch", "yaw"]}})
    from_npz = run({"reference": {"path": str(npz_path), "time": "t", "columns": ["r", "p", "y"]}})
    for other in (from_csv, from_npz):
        np.testing.assert_array_equal(other.reference, linear.reference)


def test_a_recorded_disturbance_is_the_sine_it_samples() -> None:
    # The paper's disturbance sampled at 10 kHz and read linearly: the run is the parametric
    # one to the interpolation error (A ω² h²/8 = 1.2e-5 N·m for the 10 Hz term).
    t = np.arange(0.0, 1.6, 1e-4)
    d = np.sin(np.pi * t) + 0.1 * np.sin(20 * np.pi * t)
    sine = {"terms": [[1.0, 0.5], [0.1, 10.0]]}
    reference = {"terms": [[1.0, 0.5]]}
    parametric = run({}, disturbance=sine, reference=reference)
    recorded = run({"disturbance": {"time": t, "values": d}}, reference=reference)
    np.testing.assert_allclose(recorded.disturbance, parametric.disturbance, atol=2e-5)
    np.testing.assert_allclose(recorded.angles, parametric.angles, atol=1e-5)
    assert np.abs(parametric.angles).max() > 0.5, "the platform moves"


def test_scenario_files_read_series_beside_them_and_run_from_the_command_line(
    tmp_path: Path,
) -> None:
    write_csv(tmp_path / "sway.csv", np.column_stack([TIME, 0.02 * np.sin(7 * TIME)]), "t,roll")
    scenario = tmp_path / "sway.toml"
    scenario.write_text(
        '[plant]\nmodel = "rigid_body"\n[loop]\nduration = 1.0\n'
        '[loop.series.base_motion]\npath = "sway.csv"\ntime = "t"\ncolumns = "roll"\n'
        '[controllers.PID]\nkind = "pid"\n'
    )
    loaded = gimbalctl.load(scenario)
    result = gimbalctl.simulate(loaded, "PID", record=("base_angles",))
    np.testing.assert_allclose(
        result.base_angles[2], np.interp(result.time, TIME, 0.02 * np.sin(7 * TIME)), atol=1e-15
    )
    done = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", "run", str(scenario)],
        capture_output=True,
        text=True,
        cwd=tmp_path.parent,
    )
    assert done.returncode == 0, done.stderr
    monte_carlo = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", "montecarlo", str(scenario), "--runs", "2"],
        capture_output=True,
        text=True,
    )
    assert monte_carlo.returncode != 0
    assert "loop.series: recorded signals run in simulate only" in monte_carlo.stderr
    assert "Traceback" not in monte_carlo.stderr


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (
            [[0, 1], [1, 2], [1, 3]],
            "column 'time' line 4: 1.0 does not come after 1.0 (times must increase strictly)",
        ),
        ([[0, 1], [1, np.nan]], "column 'roll' line 3: nan is not finite"),
        ([[0, 1]], "1 samples; at least 2"),
    ],
)
def test_bad_files_name_the_file_column_and_line(
    tmp_path: Path, rows: list[list[float]], message: str
) -> None:
    path = write_csv(tmp_path / "bad.csv", np.array(rows, dtype=float), "time,roll")
    with pytest.raises(gimbalctl.ScenarioError) as error:
        run({"reference": {"path": str(path), "columns": "roll"}})
    assert str(error.value) == f"{path}: loop.series.reference: {message}"


def test_other_mistakes_are_one_line_errors(tmp_path: Path) -> None:
    text = tmp_path / "text.csv"
    text.write_text("time,roll\n0,0\n1,abc\n")
    cases = {
        f"{text}: loop.series.reference: text.csv column 'roll' line 3: 'abc' is not a number": {
            "path": str(text),
            "columns": "roll",
        },
        "arguments: loop.series.reference.columns: must be one or three column names": {
            "path": str(text),
            "columns": ["a", "b"],
        },
        "arguments: loop.series.reference: needs path (a CSV or NPZ file) or values": {},
        "arguments: loop.series.reference.interpolation: must be one of linear, hold": {
            "values": VALUES,
            "time": TIME,
            "interpolation": "cubic",
        },
        "arguments: loop.series.reference.time: must have shape (n,), has (201, 1)": {
            "values": VALUES,
            "time": TIME[:, None],
        },
    }
    for message, table in cases.items():
        with pytest.raises(gimbalctl.ScenarioError) as error:
            run({"reference": table})
        assert str(error.value) == message
    with pytest.raises(gimbalctl.ScenarioError, match=r"loop\.series\.speed: unknown key"):
        run({"speed": {"time": TIME, "values": VALUES}})


def test_csv_and_npz_edge_cases_are_read_or_named(tmp_path: Path) -> None:
    rows = "time,roll\n0,0\n\n1,0.1\n2,0.4\n"
    bom = tmp_path / "bom.csv"
    bom.write_text("\ufeff" + rows, encoding="utf-8")
    read = run({"reference": {"path": str(bom), "columns": "roll"}}, duration=2.0)
    np.testing.assert_allclose(read.reference[0, [0, 1000, 1500]], [0.0, 0.1, 0.25])
    cases = {
        "twice.csv": ("time,roll,roll\n0,0,0\n1,1,1\n", "names column 'roll' twice"),
        "huge.csv": ("time,roll\n0," + "9" * 200_000 + "\n", "line 2: not CSV"),
        "late.csv": ("time,roll\n0,0\n1,1\n2,x\n", "column 'roll' line 4: 'x' is not a number"),
    }
    for name, (text, says) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(gimbalctl.ScenarioError, match=says):
            run({"reference": {"path": str(path), "columns": "roll"}})
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04 not really a zip")
    bare = tmp_path / "bare.npz"
    with bare.open("wb") as handle:
        np.save(handle, np.arange(4.0))
    for path in (broken, bare):
        with pytest.raises(gimbalctl.ScenarioError, match="is not an NPZ file"):
            run({"reference": {"path": str(path), "columns": "roll"}})


def test_a_logged_run_plays_back_as_a_series(tmp_path: Path) -> None:
    logged = run({"reference": {"time": TIME, "values": VALUES}})
    logged.to_csv(tmp_path / "run.csv")
    columns = ["reference_roll", "reference_pitch", "reference_yaw"]
    again = run({"reference": {"path": str(tmp_path / "run.csv"), "columns": columns}})
    np.testing.assert_allclose(again.reference, logged.reference, atol=1e-12)
