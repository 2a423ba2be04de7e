"""The simulation API: shapes, unpacking, files, plots, and step-by-step use."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core

SINE = {"reference": {"terms": [[1.0, 0.5]]}, "disturbance": {"terms": [[1.0, 0.5], [0.1, 10.0]]}}


def test_result_shapes_unpacking_and_files(tmp_path: Path) -> None:
    result = gimbalctl.simulate(
        controller={"kind": "nnftsmc"},
        reference=SINE["reference"],
        disturbance=SINE["disturbance"],
        duration=0.2,
        substeps=4,
    )
    t, y = result
    assert t.shape == (200,) and y.shape == (3, 200)
    assert np.allclose(np.diff(t), 1e-3)
    assert result.states.shape == (6, 200)
    for name in (
        "torque",
        "surface",
        "equivalent",
        "reaching",
        "compensation",
        "friction",
        "error",
    ):
        assert result.signals[name].shape == (3, 200)
    np.testing.assert_array_equal(result.error, result.angles - result.reference)
    result.to_csv(tmp_path / "run.csv")
    result.to_npz(tmp_path / "run.npz")
    rows = (tmp_path / "run.csv").read_text().splitlines()
    assert len(rows) == 202 and rows[0].startswith("time,reference_roll")
    assert rows[0].endswith("saturated_roll,saturated_pitch,saturated_yaw")
    assert rows[1].startswith("s,rad,rad,rad,rad/s") and rows[1].endswith("bool,bool,bool")
    with np.load(tmp_path / "run.npz") as data:
        np.testing.assert_array_equal(data["angles"], result.angles)
    fig, axes = result.plot()
    assert axes.shape == (3, 3)
    assert fig.axes[0].get_xlabel() == "" and axes[-1, 0].get_xlabel() == "time [s]"


def test_open_loop_replay_of_a_closed_loop_run_is_bit_identical() -> None:
    """The torques of a disturbed closed-loop run, replayed open loop on the same plant with the
    same disturbance, give the same trajectory to the last bit: both read the disturbance at the
    integrator's stages the same way."""
    dt, n = 1e-3, 1500
    loop = {**SINE, "sample_time": dt, "duration": n * dt}
    whole = _core.simulate({"kind": "nnftsmc"}, loop)
    replay = _core.simulate_open_loop(whole["torque"].T, dt, disturbance=SINE["disturbance"])
    assert np.abs(whole["angles"]).max() > 0.5
    np.testing.assert_array_equal(replay["angles"][:, :n], whole["angles"])
    np.testing.assert_array_equal(replay["friction"], whole["friction"])


def test_step_by_step_equals_one_call() -> None:
    """Hardware-in-the-loop style stepping gives the same samples as the one-call run."""
    dt, n = 1e-3, 150
    loop = {"reference": SINE["reference"], "sample_time": dt, "duration": n * dt}
    whole = _core.simulate({"kind": "nnftsmc"}, loop)
    controller = _core.Controller({"kind": "nnftsmc"})
    plant = _core.Plant()
    for k in range(n):
        t = k * dt
        np.testing.assert_array_equal(plant.angles, whole["angles"][:, k])
        out = controller.update(plant.angles, plant.rates, [np.sin(np.pi * t)] * 3, dt)
        plant.step(out["torque"], dt, t=t)


def test_control_output_gives_every_term_of_the_recorded_run() -> None:
    """The object `Controller.update` returns: every term by attribute and by key, the same
    numbers as the one-call run records at that sample, `saturated` as three booleans."""
    dt = 1e-3
    loop = {"reference": SINE["reference"], "sample_time": dt, "duration": 2 * dt}
    table = {"kind": "nnftsmc", "torque_limit": 0.01}
    whole = _core.simulate(table, loop)
    controller = _core.Controller(table)
    plant = _core.Plant()
    controller.update(plant.angles, plant.rates, [0.0] * 3, dt)
    plant.step(whole["torque"][:, 0], dt, t=0.0)
    out = controller.update(plant.angles, plant.rates, [np.sin(np.pi * dt)] * 3, dt)
    names = [n for n in _core.ControlOutput.keys() if n != "saturated"]  # noqa: SIM118
    assert len(names) == 10 and set(out.to_dict()) == {*names, "saturated"}
    for name in names:
        np.testing.assert_array_equal(getattr(out, name), whole[name][:, 1], err_msg=name)
        np.testing.assert_array_equal(out[name], whole[name][:, 1], err_msg=name)
        assert name in out
    assert out.saturated == tuple(bool(v) for v in whole["saturated"][:, 1]) == (True,) * 3
    assert out["saturated"] == out.saturated and "ControlOutput(torque=[" in repr(out)
    with pytest.raises(KeyError):
        out["nope"]
    assert "nope" not in out
    # It reads as a mapping: names, length, items, dict().
    assert list(out) == _core.ControlOutput.keys() and len(out) == 11
    as_dict = dict(out.items())
    assert set(as_dict) == set(out) and as_dict["saturated"] == out.saturated
    np.testing.assert_array_equal(dict(out.to_dict())["torque"], out.torque)


def test_core_errors_become_python_exceptions() -> None:
    with pytest.raises(ValueError, match="gimbal lock"):
        _core.dynamics([np.pi / 2, 0.0, 0.0], [0.0, 0.0, 0.0])
    controller = _core.Controller({"kind": "pid"})
    with pytest.raises(ValueError, match=r"invalid step `dt`"):
        controller.update([0, 0, 0], [0, 0, 0], [0, 0, 0], 0.0)
    with pytest.raises(ValueError, match=r"non-finite value in `measurement\.angles`"):
        controller.update([float("nan"), 0, 0], [0, 0, 0], [0, 0, 0], 1e-3)


def test_run_that_hits_gimbal_lock_stops_with_a_message() -> None:
    # A huge constant roll reference drives roll through 90°: the run stops, it does not NaN.
    result = gimbalctl.simulate(
        controller={"kind": "pid", "bandwidth": 20.0}, reference={"offset": 3.0}, duration=2.0
    )
    assert result.stopped is not None and "gimbal lock" in result.stopped
    assert np.all(np.isfinite(result.angles))


def test_defaults_are_the_papers_and_round_trip() -> None:
    """``defaults()`` shows the core's parameters; feeding them back changes nothing."""
    d = _core.defaults()
    assert d["plant"]["platform"]["roll_inertia"] == [1.579e-2, 5.125e-2, 1.980e-2]
    assert d["plant"]["friction"]["max_static"] == [0.06] * 3
    nn = d["controllers"]["nnftsmc"]
    assert nn["psi"] == [45.65, 33.78, 11.81] and nn["p"] == 9 and nn["q"] == 5
    assert nn["network"]["centres"][0] == [-4.5, -3.0, -1.5, 0.0, 1.5, 3.0, 4.5]
    assert d["controllers"]["gftsmc"]["network"] is None
    loop = {**d["loop"], "reference": SINE["reference"], "duration": 0.2}
    for kind, table in d["controllers"].items():
        explicit = _core.simulate(table, loop, plant=d["plant"])
        implicit = _core.simulate({"kind": kind}, loop)
        np.testing.assert_array_equal(explicit["torque"], implicit["torque"])


def test_argument_mistakes_name_the_argument() -> None:
    """Which controller to run, and the plant table, are checked before anything runs; the
    result's friction views are the recorded signals, and an unknown attribute is an
    AttributeError (not a KeyError)."""
    two = gimbalctl.Scenario(
        name="two", plant={}, loop={}, controllers={"a": {"kind": "pid"}, "b": {"kind": "smc"}}
    )
    with pytest.raises(ValueError, match=r"^controller: pass the label of one of the scenario.s"):
        gimbalctl.simulate(two)
    with pytest.raises(ValueError, match=r"^controller: unknown label 'c'; known: a, b$"):
        gimbalctl.simulate(two, "c")
    with pytest.raises(gimbalctl.ScenarioError, match=r"^arguments: plant: must be a table$"):
        gimbalctl.simulate(two, "a", plant=[1, 2])  # type: ignore[arg-type]
    result = gimbalctl.simulate(two, "b", duration=0.01)
    assert result.true_friction is result.signals["friction"]
    assert result.estimated_friction is result.signals["compensation"]
    with pytest.raises(AttributeError, match=r"^no_such_signal$"):
        _ = result.no_such_signal


def test_import_leaves_matplotlib_until_a_figure_is_drawn() -> None:
    """``import gimbalctl`` does not import matplotlib (most of its import time); drawing a
    figure does."""
    import subprocess
    import sys

    code = (
        "import sys, gimbalctl; before = 'matplotlib' in sys.modules; "
        "gimbalctl.simulate(gimbalctl.load('sine_tracking'), 'PID', duration=0.01).plot(); "
        "print(before, 'matplotlib' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["False", "True"]
