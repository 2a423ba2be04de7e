"""Step and frequency responses against closed forms: the pitch axis without friction under a
PD is exactly the sampled double integrator ``J θ̈ = u`` (H's pitch row is zero, G's pitch
entry constant, and RK4 integrates a held torque on it exactly), whose discrete closed loop
scipy gives; step characteristics against python-control's ``step_info`` and a continuous
second-order response."""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np
import pytest
from scipy import signal

import gimbalctl
from gimbalctl import responses

PITCH_INERTIA = 1.112e-2  # JPyy, kg·m² (Table 1)
NO_FRICTION = {"friction": {"max_static": 0.0, "coulomb": 0.0, "viscous": 0.0}}
DT = 1e-3


class Pd:
    """``u = kp (xd - x) - kd ẋ`` on every axis: poles at ωn = 20 rad/s, ζ = 0.7 on pitch."""

    kp = PITCH_INERTIA * 20.0**2
    kd = 2 * 0.7 * 20.0 * PITCH_INERTIA

    def update(self, angles: Any, rates: Any, reference: Any, dt: float, **kw: Any) -> Any:
        return self.kp * (reference - angles) - self.kd * rates


def _closed_loop() -> tuple[Any, Any, Any]:
    """The sampled pitch loop ``x_{k+1} = A x_k + B r_k``, ``θ_k = C x_k`` (ZOH plant)."""
    plant = (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1 / PITCH_INERTIA]]))
    ad, bd, *_ = signal.cont2discrete((*plant, np.eye(2), np.zeros((2, 1))), DT, method="zoh")
    gain = np.array([[Pd.kp, Pd.kd]])
    return ad - bd @ gain, bd * Pd.kp, np.array([[1.0, 0.0]])


def test_step_response_is_the_sampled_closed_loop() -> None:
    a, b, c = _closed_loop()
    step = responses.step_response(
        controller=Pd(), plant=NO_FRICTION, axis="pitch", amplitude=0.2, duration=1.0
    )
    _, expected, _ = signal.dlsim((a, b, c, np.zeros((1, 1)), DT), np.full(1000, 0.2))
    np.testing.assert_allclose(step.output, expected[:, 0], rtol=0, atol=1e-12)
    assert step.label == "Pd" and step.axis == 1
    np.testing.assert_array_equal(step.result.angles[[0, 2]], 0.0)


def test_step_info_agrees_with_python_control() -> None:
    """The same data through both, with the same final value: every characteristic equal."""
    for controller, plant in ((Pd(), NO_FRICTION), ({"kind": "pid", "bandwidth": 30.0}, None)):
        step = responses.step_response(controller=controller, plant=plant, amplitude=0.1)
        final = step.info["SteadyStateValue"]
        theirs = control.step_info(step.output, step.time, yfinal=final)
        for name, value in theirs.items():
            assert step.info[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
        assert step.info["SteadyStateError"] == pytest.approx(0.1 - final, abs=1e-15)


def test_step_info_of_a_continuous_second_order_response() -> None:
    """ζ = 0.3, ωn = 10 rad/s: overshoot 100 exp(-πζ/√(1-ζ²)) %, peak at π/ωd, the 10-90 %
    rise time and the 2 % settling time found by a root finder on the closed form."""
    from scipy.optimize import brentq

    zeta, wn = 0.3, 10.0
    wd = wn * math.sqrt(1 - zeta**2)

    def y(t: Any) -> Any:
        return 1 - np.exp(-zeta * wn * t) * (
            np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
        )

    t = np.arange(0, 5, 1e-5)
    info = responses.step_info(t, y(t), final_value=1.0, reference=1.0)
    assert info["Overshoot"] == pytest.approx(
        100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-6
    )
    assert info["PeakTime"] == pytest.approx(math.pi / wd, abs=1e-5)
    rise = brentq(lambda s: y(s) - 0.9, 0.01, math.pi / wd) - brentq(lambda s: y(s) - 0.1, 0, 0.2)
    assert info["RiseTime"] == pytest.approx(rise, abs=2e-5)
    # The last time |y - 1| = 0.02: the envelope's last crossing lies between two extrema.
    extrema = [k * math.pi / wd for k in range(1, 40)]
    last = max(e for e in extrema if abs(y(e) - 1) >= 0.02)
    settle = brentq(lambda s: abs(y(s) - 1) - 0.02, last, last + math.pi / wd)
    assert info["SettlingTime"] == pytest.approx(settle, abs=2e-5)
    assert info["SteadyStateError"] == 0.0 and info["Undershoot"] == 0.0


def test_step_info_without_a_final_value_has_none() -> None:
    info = responses.step_info([0.0, 1.0, 2.0], [0.0, 0.0, 0.0])
    assert info["RiseTime"] is None and info["SettlingTime"] is None and info["Peak"] == 0.0


def test_fit_sine_recovers_a_known_sine() -> None:
    t = np.arange(0, 2.0, 1e-3)
    y = 0.3 * np.sin(2 * np.pi * 1.5 * t - 0.7) + 0.05
    fit = responses.fit_sine(t, y, 1.5)
    assert fit["amplitude"] == pytest.approx(0.3, rel=1e-12)
    assert fit["phase"] == pytest.approx(-0.7, abs=1e-12)
    assert fit["offset"] == pytest.approx(0.05, abs=1e-12) and fit["residual"] < 1e-12


def test_frequency_response_is_the_sampled_closed_loop() -> None:
    """Gain and phase at three frequencies against ``C (zI - A)⁻¹ B`` at ``z = e^{jωT}``."""
    a, b, c = _closed_loop()
    frequencies = [0.5, 2.0, 8.0]
    measured = responses.frequency_response(
        controller=Pd(),
        plant=NO_FRICTION,
        axis="pitch",
        amplitude=0.05,
        frequencies=frequencies,
        settle_time=2.0,
    )
    for f, gain, phase in zip(frequencies, measured.gain, measured.phase, strict=True):
        z = np.exp(2j * np.pi * f * DT)
        h = (c @ np.linalg.solve(z * np.eye(2) - a, b))[0, 0]
        assert gain == pytest.approx(abs(h), rel=1e-9)
        assert phase == pytest.approx(np.angle(h), abs=1e-9)
    assert measured.residual.max() < 1e-9 and measured.unit == "rad/rad"


def test_disturbance_response_at_low_frequency_is_the_static_compliance() -> None:
    """A slow torque d on pitch under the PD: e = d / kp (rad/(N·m)) with the continuous
    phase of 1/(J s² + kd s + kp)."""
    f = 0.05
    measured = responses.frequency_response(
        controller=Pd(), plant=NO_FRICTION, axis="pitch", frequencies=[f], excitation="disturbance"
    )
    s = 2j * np.pi * f
    h = 1 / (PITCH_INERTIA * s**2 + Pd.kd * s + Pd.kp)
    assert measured.gain[0] == pytest.approx(abs(h), rel=1e-3)
    assert measured.phase[0] == pytest.approx(np.angle(h), abs=1e-3)
    assert measured.unit == "rad/(N·m)"


def test_friction_makes_the_gain_depend_on_the_amplitude() -> None:
    """Stick-slip friction: a small sine is followed worse than a large one at 0.5 Hz."""
    pid = {"kind": "pid", "bandwidth": 20.0}
    small, large = (
        responses.frequency_response(controller=pid, amplitude=a, frequencies=[0.5])
        for a in (0.002, 0.2)
    )
    assert abs(small.gain[0] - 1) > 2 * abs(large.gain[0] - 1)


def test_plots_label_their_axes() -> None:
    step = responses.step_response(controller=Pd(), plant=NO_FRICTION, duration=0.5)
    _, ax = responses.plot_steps([step])
    assert ax.get_ylabel() == "angle [rad]" and ax.get_xlabel() == "time [s]"
    bode = responses.frequency_response(controller=Pd(), plant=NO_FRICTION, frequencies=[1.0])
    _, (gain_ax, phase_ax) = responses.plot_bode([bode])
    assert gain_ax.get_ylabel() == "gain [dB of rad/rad]" and phase_ax.get_ylabel() == "phase [deg]"


@pytest.mark.parametrize(
    ("kwargs", "says"),
    [
        ({"axis": "tilt"}, "axis: must be one of roll, pitch, yaw"),
        ({"axis": True}, "axis: must be one of"),
        ({"amplitude": -1.0}, "amplitude: must be a finite number > 0"),
        ({"amplitude": math.nan}, "amplitude: must be a finite number > 0"),
        ({"duration": 0.0}, "duration: must be a finite number > 0"),
        ({"final_window": 5.0}, "final_window: must be > 0 and < duration"),
    ],
)
def test_bad_step_arguments_are_one_line_errors(kwargs: dict[str, Any], says: str) -> None:
    with pytest.raises(gimbalctl.ScenarioError, match=r"^arguments: ") as caught:
        responses.step_response(controller=Pd(), **kwargs)
    assert says in str(caught.value)


@pytest.mark.parametrize(
    ("kwargs", "says"),
    [
        ({"frequencies": [600.0]}, "frequencies: must be below half the sample rate, 500 Hz"),
        ({"frequencies": []}, "frequencies: must hold at least one frequency"),
        ({"frequencies": [0.0]}, "frequencies[]: must be a finite number > 0"),
        ({"excitation": "noise"}, "excitation: must be reference, disturbance or base"),
        ({"measure_periods": 0}, "measure_periods: must be an integer >= 1"),
        ({"settle_time": -1.0}, "settle_time: must be a finite number >= 0"),
    ],
)
def test_bad_frequency_arguments_are_one_line_errors(kwargs: dict[str, Any], says: str) -> None:
    with pytest.raises(gimbalctl.ScenarioError, match=r"^arguments: ") as caught:
        responses.frequency_response(controller=Pd(), **kwargs)
    assert says in str(caught.value)


def test_a_run_that_stops_is_an_error_saying_why() -> None:
    with pytest.raises(ValueError, match="gimbal lock"):
        responses.step_response(controller={"kind": "pid", "bandwidth": 20.0}, amplitude=3.0)


def test_an_axis_held_by_static_friction_shows_the_gain_floor() -> None:
    """0.01 N·m against 0.06 N·m of static friction: the axis never moves."""
    held = responses.frequency_response(
        controller={"kind": "pid", "bandwidth": 20.0},
        excitation="disturbance",
        amplitude=0.01,
        frequencies=[1.0],
    )
    assert held.gain[0] == 0.0 and held.residual[0] == 0.0
    assert held.gain_db[0] == responses.GAIN_FLOOR_DB


def test_the_step_table_in_the_docs_is_what_the_code_gives() -> None:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "responses.md").read_text()
    tuned = gimbalctl.load("sine_tracking_tuned")

    def cell(value: float | None, spec: str) -> str:
        return "not settled" if value is None else format(value, spec)

    for axis in ("roll", "pitch", "yaw"):
        for label in tuned.controllers:
            i = responses.step_response(tuned, label, axis=axis, amplitude=0.1).info
            cells = [
                cell(i["RiseTime"], ".3f"),
                cell(i["SettlingTime"], ".3f"),
                cell(i["Overshoot"], ".1f"),
                cell(i["Peak"], ".4f"),
                cell(i["SteadyStateError"], ".1e"),
            ]
            row = f"| {axis} | {label} | " + " | ".join(cells) + " |"
            assert row in text, row
