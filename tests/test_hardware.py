"""Sensors and actuator through the Python API, each against an independent computation: the
delay and the quantization by their definitions, the filters and the current-loop lag by
scipy's discretizations of their continuous models."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import signal

import gimbalctl
from gimbalctl import _core

H = 1e-3
RUN: dict[str, Any] = {"duration": 0.5}


def run(**kwargs: Any) -> gimbalctl.SimulationResult:
    scenario = gimbalctl.load("sine_tracking")
    record = ("angles", "rates", "measured_angles", "measured_rates", "torque", "motor_torque")
    return gimbalctl.simulate(scenario, "PID", record=record, **RUN, **kwargs)


def test_explicit_defaults_are_the_ideal_loop_bit_for_bit() -> None:
    defaults = _core.defaults()
    ideal = run()
    explicit = run(sensors=defaults["loop"]["sensors"], actuator=defaults["plant"]["actuator"])
    for name, values in ideal.signals.items():
        np.testing.assert_array_equal(explicit.signals[name], values, err_msg=name)
    np.testing.assert_array_equal(ideal.signals["motor_torque"], ideal.signals["torque"])


def test_a_delay_is_the_reading_n_samples_late() -> None:
    r = run(sensors={"angle": {"delay": 2}, "rate": {"delay": 5}})
    for measured, true, delay in (("measured_angles", "angles", 2), ("measured_rates", "rates", 5)):
        late = np.maximum(np.arange(r.time.size) - delay, 0)
        np.testing.assert_array_equal(r.signals[measured], r.signals[true][:, late])


def test_an_encoder_reads_whole_counts() -> None:
    counts = 4096
    r = run(sensors={"angle": {"counts_per_revolution": counts}})
    step = 2 * np.pi / counts
    measured, true = r.signals["measured_angles"], r.signals["angles"]
    np.testing.assert_allclose(measured, np.round(true / step) * step, rtol=0, atol=1e-15)
    assert np.abs(measured - true).max() <= step / 2 * (1 + 1e-12)
    assert np.abs(measured - true).max() > 0.4 * step, "the rounding is visible"


@pytest.mark.parametrize(
    ("order", "damping"), [("first", None), ("second", 0.7071067811865476), ("second", 1.8)]
)
def test_gyro_bandwidth_is_scipys_first_order_hold_discretization(
    order: str, damping: float | None
) -> None:
    bandwidth = 80.0
    gyro: dict[str, Any] = {"bandwidth": bandwidth, "filter_order": order}
    w = 2 * np.pi * bandwidth
    if order == "first":
        system = (np.array([[-w]]), np.array([[w]]), np.array([[1.0]]), np.array([[0.0]]))
    else:
        gyro["damping"] = damping
        zeta = float(damping or 0.0)
        a = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
        system = (a, np.array([[0.0], [w * w]]), np.array([[1.0, 0.0]]), np.array([[0.0]]))
    r = run(sensors={"rate": gyro})
    discrete = signal.cont2discrete(system, H, method="foh")
    true, measured = r.signals["rates"], r.signals["measured_rates"]
    for axis in range(3):
        _, expected, _ = signal.dlsim((*discrete[:4], H), true[axis])
        # The filters start from different states (settled at the first rate here, at rest in
        # scipy); after 100 samples (50 time constants at 80 Hz) that is gone.
        np.testing.assert_allclose(measured[axis, 100:], expected[100:, 0], rtol=0, atol=1e-11)
    assert np.abs(measured - true)[:, 100:].max() > 1e-3, "the filter is not vacuous"


def test_the_current_loop_lag_delivers_the_exact_impulse_of_each_sample() -> None:
    # τ̇ = (u - τ)/T with u held per sample, augmented with its integral: scipy's zero-order-hold
    # discretization gives τ at each sample and ∫τ over it, whose mean is the held torque.
    tau = 2.5e-3
    r = run(actuator={"time_constant": tau})
    a = np.array([[-1 / tau, 0.0], [1.0, 0.0]])
    b = np.array([[1 / tau], [0.0]])
    ad, bd, *_ = signal.cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), H, method="zoh")
    command, held = r.signals["torque"], r.signals["motor_torque"]
    for axis in range(3):
        state = np.zeros(2)
        expected = []
        for u in command[axis]:
            state[1] = 0.0
            state = ad @ state + bd[:, 0] * u
            expected.append(state[1] / H)
        np.testing.assert_allclose(held[axis], expected, rtol=0, atol=1e-13)
    assert np.abs(held - command).max() > 1e-2


def test_the_slew_limit_bounds_each_samples_change() -> None:
    rate = 20.0
    r = run(actuator={"slew_rate": rate})
    held = r.signals["motor_torque"]
    steps = np.abs(np.diff(np.hstack([np.zeros((3, 1)), held]), axis=1))
    assert steps.max() <= rate * H * (1 + 1e-12)
    assert np.isclose(steps.max(), rate * H), "the limit is reached"


def test_sensors_and_actuator_are_reproducible_and_named_in_errors(tmp_path: Path) -> None:
    sensors = {"rate": {"noise_density": 1e-3, "bias_walk": 1e-3, "bias": 0.01}, "seed": 4}
    first, again = run(sensors=sensors), run(sensors=sensors)
    np.testing.assert_array_equal(first.signals["measured_rates"], again.signals["measured_rates"])
    other = run(sensors={**sensors, "seed": 5})
    assert not np.array_equal(other.signals["measured_rates"], first.signals["measured_rates"])
    cases = {
        "loop.sensors.rate.delay": {"sensors": {"rate": {"delay": 33}}},
        "loop.sensors.angle.damping": {"sensors": {"angle": {"damping": 0}}},
        "loop.sensors.rate.unknown": {"sensors": {"rate": {"unknown": 1}}},
        "plant.actuator.slew_rate": {"actuator": {"slew_rate": -1}},
        "plant.actuator.ripple.phase": {"actuator": {"ripple": {"phase": float("nan")}}},
    }
    for path, kwargs in cases.items():
        with pytest.raises(gimbalctl.ScenarioError, match=f"^arguments: {path}: "):
            run(**kwargs)
    scenario = tmp_path / "hardware.toml"
    scenario.write_text(
        '[loop]\nduration = 0.1\n[loop.sensors.angle]\ncounts_per_revolution = "many"\n'
        '[controllers.PID]\nkind = "pid"\n'
    )
    with pytest.raises(gimbalctl.ScenarioError) as error:
        gimbalctl.simulate(gimbalctl.load(scenario), "PID")
    assert str(error.value).startswith(f"{scenario}: loop.sensors.angle.counts_per_revolution")


def test_the_shipped_vehicle_scenario_is_made_from_the_tuned_controllers() -> None:
    from gimbalctl import vehicle
    from gimbalctl.scenario import bundled_dir

    shipped = gimbalctl.load(vehicle.SHIPPED_FILE.removesuffix(".toml"))
    made = vehicle.vehicle_scenario(gimbalctl.load("sine_tracking_tuned"))
    assert (shipped.plant, shipped.loop, shipped.controllers) == (
        made.plant,
        made.loop,
        made.controllers,
    ), f"run `make vehicle`: {bundled_dir() / vehicle.SHIPPED_FILE} is stale"
    assert shipped.plant["model"] == "rigid_body" and shipped.loop["sensors"] == vehicle.SENSORS


def test_the_vehicle_study_measures_every_tuned_controller() -> None:
    from gimbalctl import vehicle

    tuned = gimbalctl.load("sine_tracking_tuned")
    result = vehicle.study(tuned, duration=0.5)
    assert set(result["rigid_body"]) == set(result["isolation"]) == set(tuned.controllers)
    for label, held_out in result["base_motion"].items():
        for case in ("ideal", "shipped"):
            assert held_out[case]["stopped"] is None, label
            assert all(0 < v < 10 for v in held_out[case]["rms_deg"]), (label, held_out)
        gains = [g for axis in result["isolation"][label].values() for g in axis["gain_db"]]
        assert all(g is not None and -120 < g < 20 for g in gains), (label, gains)
    text = "\n".join(vehicle.markdown_lines(result))
    assert text.count("\n| NNFTSMC |") == 3 and "0.5 s" in text


def test_tuning_on_a_moving_base_is_refused_by_name() -> None:
    from gimbalctl import variants, vehicle

    scenario = gimbalctl.load(vehicle.SHIPPED_FILE.removesuffix(".toml"))
    variant = variants.Variant("vehicle", scenario.plant, scenario.loop)
    with pytest.raises(ValueError, match=r"a moving base \(loop\.base_motion"):
        variants.variation_budget(variant)
