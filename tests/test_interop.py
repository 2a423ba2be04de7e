"""python-control and pandas: the plant as a NonlinearIOSystem against the core's own runs, its
linearization against the closed form, a PID on the linearized axis (simulated by
python-control) against gimbalctl's run, and the DataFrame and CSV exports."""

from __future__ import annotations

import builtins
from pathlib import Path
from typing import Any

import control
import numpy as np
import pandas as pd
import pytest

import gimbalctl
from gimbalctl import _core, interop

TABLE1_DIAGONAL = np.array([1.579e-2, 1.112e-2, 4.297e-2])  # G(0): JRxx, JPyy, JYzz, kg·m²
# The smooth model without Coulomb and static friction is viscous friction alone, kv·ẋ2 (the
# stick-slip model holds an axis within its stick band, whatever kv).
VISCOUS_ONLY = {"friction": {"model": "smooth", "max_static": 0.0, "coulomb": 0.0, "viscous": 0.5}}
DT = 1e-3


def test_the_nonlinear_system_is_the_plant_the_runs_integrate() -> None:
    """A held torque from a moving state: python-control's adaptive integration of the system
    against the core's RK4 run (100 sub-steps) on the smooth friction, 1e-7 rad."""
    plant = {"friction": {"model": "smooth"}, "substeps": 100, "initial_rates": [0.5, -0.3, 0.2]}
    system = interop.nonlinear_system(plant)
    assert system.state_labels == interop.STATES and system.input_labels == interop.INPUTS
    torques = np.tile([0.2, -0.1, 0.05], (300, 1))
    rust = _core.simulate_open_loop(torques, DT, plant=plant)
    t = np.arange(301) * DT
    theirs = control.input_output_response(
        system,
        t,
        np.tile([[0.2], [-0.1], [0.05]], 301),
        initial_state=[0, 0, 0, 0.5, -0.3, 0.2],
        solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12},
    )
    np.testing.assert_allclose(theirs.outputs, rust["angles"], rtol=0, atol=1e-7)


def test_linearization_at_rest_is_the_closed_form() -> None:
    """At rest with viscous friction only: ẋ2 = G(0)⁻¹ (u - kv x2), G(0) diagonal."""
    linear = interop.linearize(VISCOUS_ONLY)
    a, b = np.asarray(linear.A), np.asarray(linear.B)
    np.testing.assert_allclose(a[:3], np.hstack([np.zeros((3, 3)), np.eye(3)]), atol=1e-9)
    np.testing.assert_allclose(a[3:, 3:], np.diag(-0.5 / TABLE1_DIAGONAL), rtol=1e-6)
    np.testing.assert_allclose(a[3:, :3], 0.0, atol=1e-6)
    np.testing.assert_allclose(b[3:], np.diag(1 / TABLE1_DIAGONAL), rtol=1e-6)
    assert linear.output_labels == interop.OUTPUTS


def test_linearizing_where_static_friction_holds_is_an_error() -> None:
    with pytest.raises(ValueError, match="static friction holds roll, pitch, yaw"):
        interop.linearize()
    smooth = interop.linearize({"friction": {"model": "smooth"}})
    assert np.all(np.isfinite(smooth.A))


def test_pid_on_the_linearized_axis_matches_gimbalctl() -> None:
    """The built-in PID (derivative on the measurement, filtered; Euler integral) written as
    discrete transfer functions, around the ZOH discretization of the linearized pitch axis:
    python-control's response to a sine reference equals gimbalctl's nonlinear run with
    viscous friction, where the pitch axis is linear, to 1e-9 rad."""
    kp, ki, kd, tf = 4.0, 20.0, 0.2, 2e-3
    plant = control.c2d(interop.linearize(VISCOUS_ONLY)[1, 1], DT, method="zoh")
    z = control.tf([1, 0], [1], DT)
    integral = ki * DT * z / (z - 1)
    on_error = kp + integral
    on_measurement = on_error + kd * (z - 1) / ((tf + DT) * z - tf)
    closed = control.feedback(plant, on_measurement) * on_error
    t = np.arange(2000) * DT
    reference = 0.3 * np.sin(2 * np.pi * 1.5 * t)
    theirs = control.forced_response(closed, t, reference)
    pid = {"kind": "pid", "kp": kp, "ki": ki, "kd": kd, "derivative_filter": tf}
    ours = gimbalctl.simulate(
        controller=pid,
        plant=VISCOUS_ONLY,
        reference=[{}, {"terms": [[0.3, 1.5]]}, {}],
        duration=2.0,
    )
    np.testing.assert_allclose(ours.angles[1], np.squeeze(theirs.outputs), rtol=0, atol=1e-9)


def test_to_pandas_has_every_signal_with_units() -> None:
    result = gimbalctl.simulate(controller={"kind": "pid", "torque_limit": 0.05}, duration=0.1,
                                reference={"terms": [[1.0, 0.5]]})  # fmt: skip
    frame = result.to_pandas()
    assert frame.index.name == "time" and len(frame) == 100
    np.testing.assert_array_equal(frame["angles_pitch"], result.angles[1])
    np.testing.assert_array_equal(frame["saturated_roll"], result.saturated[0])
    assert frame.attrs["units"]["torque_yaw"] == "N·m" and frame.attrs["units"]["time"] == "s"
    assert frame.attrs["label"] == "pid" and result.saturated.any()


def test_montecarlo_to_pandas_has_a_row_per_run() -> None:
    scenario = gimbalctl.from_dict(
        {"loop": {"reference": {"terms": [[1.0, 0.5]]}, "duration": 0.2},
         "controllers": {"PID": {"kind": "pid"}}}
    )  # fmt: skip
    runs = gimbalctl.montecarlo.sweep(
        scenario, "PID", runs=3, seed=2, perturbations={"inertia": 0.2}
    )
    frame = runs.to_pandas()
    assert frame.index.name == "run" and len(frame) == 3
    np.testing.assert_array_equal(frame["iae_yaw"], runs.metrics["iae"][:, 2])
    np.testing.assert_array_equal(frame["JRxx"], runs.factors[:, 0])
    assert frame["JPyy"].min() >= 0.8 and frame["JPyy"].max() <= 1.2
    assert frame.attrs["units"]["iae_roll"] == "rad·s" and frame["bounded"].all()
    assert list(frame["stopped"]) == ["", "", ""]


def test_the_csv_reads_back_with_its_units(tmp_path: Path) -> None:
    result = gimbalctl.simulate(controller={"kind": "pid", "torque_limit": 0.05}, duration=0.05,
                                reference={"terms": [[1.0, 0.5]]})  # fmt: skip
    result.to_csv(tmp_path / "run.csv")
    frame = pd.read_csv(tmp_path / "run.csv", header=[0, 1], index_col=0)
    assert frame.columns[0] == ("reference_roll", "rad")
    np.testing.assert_array_equal(frame.index, result.time)
    np.testing.assert_allclose(frame[("rates_roll", "rad/s")], result.rates[0], rtol=1e-15)
    np.testing.assert_array_equal(frame[("saturated_roll", "bool")], result.saturated[0])


def test_a_missing_extra_is_one_line_saying_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real_import = builtins.__import__

    def without(name: str, *args: Any, **kwargs: Any) -> Any:
        if name in ("pandas", "control"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without)
    result = gimbalctl.simulate(controller={"kind": "pid"}, duration=0.01)
    with pytest.raises(interop.MissingExtraError) as caught:
        result.to_pandas()
    assert str(caught.value) == (
        "to_pandas needs pandas, which is not installed: pip install pandas "
        "(or the gimbalctl[pandas] extra)"
    )
    with pytest.raises(interop.MissingExtraError, match=r"gimbalctl\[control\]"):
        interop.linearize()
