"""Controllers written in Python in the Rust loop: same runs as the built-ins, an independent
NumPy loop, the torque limit, reset, and one-line errors naming the object."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core, baselines
from gimbalctl.custom import ControllerError
from reference import rk4_sample

SINE_LOOP = {
    "reference": {"terms": [[1.0, 0.5]]},
    "disturbance": {"terms": [[1.0, 0.5], [0.1, 10.0]]},
    "duration": 0.3,
}


class Pd:
    """A plain PD on the angle error, counting its calls and resets."""

    label = "my PD"

    def __init__(self, kp: float = 2.0, kd: float = 0.2) -> None:
        self.kp, self.kd = kp, kd
        self.calls = self.resets = 0
        self.rates_seen: list[Any] = []

    def reset(self) -> None:
        self.resets += 1
        self.calls = 0

    def update(
        self,
        angles: Any,
        rates: Any,
        reference: Any,
        dt: float,
        *,
        reference_rate: Any = None,
        reference_acceleration: Any = None,
    ) -> Any:
        self.calls += 1
        self.rates_seen.append(reference_rate)
        return self.kp * (reference - angles) - self.kd * rates


@pytest.mark.parametrize("kind", ["pid", "nnftsmc"])
def test_a_built_in_controller_object_runs_exactly_as_its_table(kind: str) -> None:
    """``_core.Controller`` has the protocol's signature: through the callback, with noise,
    sub-steps and a torque limit, every recorded signal equals the table's run bit for bit."""
    loop = {**SINE_LOOP, "noise": {"angle_amplitude": 1e-3, "rate_amplitude": 1e-2, "seed": 3}}
    plant = {"substeps": 3}
    table = baselines.resolve({"kind": kind, "torque_limit": 0.4}, plant, loop)
    built_in = gimbalctl.simulate(controller=table, plant=plant, **_loop_args(loop))
    through_python = gimbalctl.simulate(
        controller=_core.Controller(table), plant=plant, **_loop_args(loop)
    )
    assert built_in.saturated.any(), "the limit must bind for the test to mean something"
    assert set(through_python.signals) == set(built_in.signals)
    for name in built_in.metrics:
        np.testing.assert_array_equal(through_python.metrics[name], built_in.metrics[name])
    for name, values in built_in.signals.items():
        np.testing.assert_array_equal(through_python.signals[name], values, err_msg=name)
    np.testing.assert_array_equal(through_python.saturated, built_in.saturated)


def _loop_args(loop: dict[str, Any]) -> dict[str, Any]:
    return {k: loop[k] for k in ("reference", "disturbance", "noise", "duration") if k in loop}


def test_python_pd_matches_an_independent_numpy_loop() -> None:
    """The loop around a Python PD against a NumPy closed loop on the reference plant
    (tests/reference.py, smooth friction, RK4 with 4 sub-steps): 1e-9 rad."""
    dt, n = 1e-3, 300
    pd = Pd()
    result = gimbalctl.simulate(
        controller=pd,
        plant={"friction": {"model": "smooth"}, "substeps": 4},
        **_loop_args(SINE_LOOP),
    )
    assert pd.calls == n and result.label == "my PD" and result.stopped is None

    def disturbance(t: float) -> Any:
        return np.full(3, np.sin(np.pi * t) + 0.1 * np.sin(20 * np.pi * t))

    x, angles, torques = np.zeros(6), [], []
    for k in range(n):
        t = k * dt
        reference = np.full(3, np.sin(np.pi * t))
        torque = 2.0 * (reference - x[:3]) - 0.2 * x[3:]
        angles.append(x[:3])
        torques.append(torque)
        x = rk4_sample(x, torque, t, dt, 4, disturbance)
    np.testing.assert_allclose(result.angles, np.array(angles).T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.torque, np.array(torques).T, rtol=0, atol=1e-8)


def test_constant_torque_object_equals_the_open_loop_run() -> None:
    """A controller returning a fixed torque gives the open-loop run of that torque."""
    torque = np.array([0.05, -0.02, 0.01])
    result = gimbalctl.simulate(controller=_Constant(torque), duration=0.2)
    open_loop = _core.simulate_open_loop(np.tile(torque, (200, 1)), 1e-3)
    np.testing.assert_array_equal(result.angles, open_loop["angles"][:, :-1])
    np.testing.assert_array_equal(result.friction, open_loop["friction"])


class _Constant:
    def __init__(self, torque: Any) -> None:
        self.torque = torque

    def update(self, *args: Any, **kwargs: Any) -> Any:
        return self.torque


def test_torque_limit_clips_the_object_and_is_the_smaller_for_tables() -> None:
    result = gimbalctl.simulate(
        controller=_Constant([5.0, -5.0, 0.1]), duration=0.01, torque_limit=1.0
    )
    np.testing.assert_array_equal(result.torque[:, 0], [1.0, -1.0, 0.1])
    np.testing.assert_array_equal(result.saturated[:, 0], [True, True, False])
    limited = gimbalctl.simulate(
        controller={"kind": "pid", "kp": 50.0, "torque_limit": [0.2, 2.0, 2.0]},
        reference={"offset": 0.5},
        duration=0.01,
        torque_limit=[1.0, 0.3, 1.0],
    )
    np.testing.assert_allclose(np.abs(limited.torque).max(axis=1), [0.2, 0.3, 1.0])


def test_recording_options_work_as_for_the_built_ins(tmp_path: Path) -> None:
    """A signal subset, decimation and metrics only, with the metrics over every sample."""
    full = gimbalctl.simulate(controller=Pd(), **_loop_args(SINE_LOOP))
    some = gimbalctl.simulate(
        controller=Pd(), record=("angles", "torque"), record_every=10, **_loop_args(SINE_LOOP)
    )
    assert set(some.signals) == {"angles", "torque"} and some.angles.shape == (3, 30)
    np.testing.assert_array_equal(some.angles, full.angles[:, ::10])
    only = gimbalctl.simulate(controller=Pd(), record=(), **_loop_args(SINE_LOOP))
    assert only.samples == 300 and only.time.size == 0
    np.testing.assert_array_equal(only.metrics["iae"], full.metrics["iae"])
    full.to_csv(tmp_path / "run.csv")
    assert (tmp_path / "run.csv").read_text().count("\n") == 302


def test_dict_outputs_are_logged_and_reset_runs_before_every_run() -> None:
    class Terms(Pd):
        def update(self, angles: Any, rates: Any, reference: Any, dt: float, **kw: Any) -> Any:
            torque = super().update(angles, rates, reference, dt, **kw)
            return {"torque": torque, "proportional": 2.0 * (reference - angles)}

    terms = Terms()
    for _ in range(2):
        result = gimbalctl.simulate(controller=terms, **_loop_args(SINE_LOOP))
        assert terms.calls == 300
    assert terms.resets == 2
    np.testing.assert_array_equal(result.proportional, 2.0 * (result.reference - result.angles))
    assert not result.integral.any()
    assert set(gimbalctl.metrics.of_result(result)) == set(gimbalctl.metrics.DESCRIPTIONS)


def test_reference_derivatives_are_given_when_the_loop_says_exact() -> None:
    pd = Pd()
    gimbalctl.simulate(controller=pd, duration=0.01, reference=SINE_LOOP["reference"])
    assert all(r is None for r in pd.rates_seen)
    pd = Pd()
    scenario = gimbalctl.from_dict(
        {
            "loop": {**SINE_LOOP, "reference_derivatives": "exact"},
            "controllers": {"PID": {"kind": "pid"}},
        }
    )
    gimbalctl.simulate(scenario, pd, duration=0.01)
    np.testing.assert_allclose(pd.rates_seen[4], [np.pi * np.cos(np.pi * 4e-3)] * 3, rtol=1e-12)


def _raising(exception: BaseException, after: int = 5) -> Any:
    class Raising(Pd):
        def update(self, *args: Any, **kwargs: Any) -> Any:
            if self.calls == after:
                raise exception
            return super().update(*args, **kwargs)

    return Raising()


def test_an_exception_ends_the_run_in_one_line_naming_the_object() -> None:
    with pytest.raises(ControllerError) as caught:
        gimbalctl.simulate(controller=_raising(ZeroDivisionError("division\nby zero")))
    assert str(caught.value) == (
        "controller my PD: t = 0.005000 s: update raised ZeroDivisionError: division by zero"
    )
    assert isinstance(caught.value.__cause__, ZeroDivisionError)
    with pytest.raises(KeyboardInterrupt):
        gimbalctl.simulate(controller=_raising(KeyboardInterrupt()))

    class BadReset(Pd):
        def reset(self) -> None:
            raise ValueError("no state")

    with pytest.raises(ControllerError, match=r"t = 0\.000000 s: reset raised ValueError"):
        gimbalctl.simulate(controller=BadReset())


@pytest.mark.parametrize(
    "returned",
    [
        np.array([0.1, -0.2, 0.3]),
        np.array([0.1, -0.2, 0.3], dtype=np.float32),
        np.array([0.1, -0.2, 0.3, 9.0, 9.0, 9.0])[:3],
        np.array([0.1, 9.0, -0.2, 9.0, 0.3, 9.0])[::2],
        [0.1, -0.2, 0.3],
        (0.1, -0.2, 0.3),
    ],
)
def test_every_form_of_three_numbers_is_a_torque(returned: Any) -> None:
    result = gimbalctl.simulate(controller=_Constant(returned), duration=0.002)
    np.testing.assert_allclose(result.torque[:, 0], [0.1, -0.2, 0.3], rtol=1e-7)


@pytest.mark.parametrize(
    ("returned", "says"),
    [
        (np.zeros(2), "update returned torque as ndarray of shape (2,)"),
        ([np.nan, 0.0, 0.0], "update returned a non-finite torque [NaN, 0.0, 0.0]"),
        ([1.0, np.inf, 0.0], "update returned a non-finite torque [1.0, inf, 0.0]"),
        (np.array([0.0, 0.0, -np.inf]), "update returned a non-finite torque [0.0, 0.0, -inf]"),
        (None, "update returned torque as NoneType"),
        ("abc", "update returned torque as str"),
        ([True, False, True], "update returned torque as list"),
        ({"torq": [0, 0, 0]}, 'update returned an unknown key "torq"; allowed: saturated'),
        ({"surface": [0, 0, 0]}, 'update returned a dict without "torque"'),
        ({"torque": [0, 0, 0], "saturated": 1}, 'returned "saturated" that is not 3 booleans'),
    ],
)
def test_a_bad_torque_is_an_error_naming_the_object(returned: Any, says: str) -> None:
    with pytest.raises(ControllerError) as caught:
        gimbalctl.simulate(controller=_Constant(returned), duration=0.01)
    message = str(caught.value)
    assert message.startswith("controller _Constant: t = 0.000000 s: ") and says in message
    assert "\n" not in message


@pytest.mark.parametrize(
    ("call", "says"),
    [
        (lambda: gimbalctl.simulate(controller=object()), "controller: must be a label"),
        (lambda: gimbalctl.simulate(controller=lambda *a: 0), "controller: must be a label"),
        (lambda: gimbalctl.simulate(controller=Pd(), torque_limit=0.0), "torque_limit: must be"),
        (lambda: gimbalctl.simulate(controller=Pd(), torque_limit=[1, 2]), "torque_limit: must"),
        (lambda: gimbalctl.simulate(controller=Pd(), torque_limit=True), "torque_limit: must"),
        (lambda: gimbalctl.simulate(controller=Pd(), duration=-1.0), "loop.duration: must be"),
    ],
)
def test_bad_arguments_are_one_line_errors(call: Callable[[], Any], says: str) -> None:
    with pytest.raises(gimbalctl.ScenarioError, match=r"^arguments: ") as caught:
        call()
    assert says in str(caught.value)


def test_monte_carlo_says_it_takes_tables_not_objects() -> None:
    scenario = gimbalctl.from_dict({"controllers": {"PID": {"kind": "pid"}}})
    with pytest.raises(gimbalctl.ScenarioError, match=r"^arguments: label: must be the label"):
        gimbalctl.montecarlo.sweep(scenario, Pd(), runs=2)  # type: ignore[arg-type]
