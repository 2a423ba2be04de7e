"""What a run records: a subset of signals, every k-th sample, metrics only, the network's
weight norms; and the streamed metrics against NumPy on the whole recording."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core
from gimbalctl.errors import ScenarioError

SCENARIO = gimbalctl.load("sine_tracking")


@pytest.fixture(scope="module")
def full() -> gimbalctl.SimulationResult:
    return gimbalctl.simulate(SCENARIO, "NNFTSMC", duration=1.5)


def test_default_record_is_every_signal_but_the_weight_norms(
    full: gimbalctl.SimulationResult,
) -> None:
    assert set(full.signals) == set(gimbalctl.DEFAULT_RECORD)
    assert "weight_norm" not in full.signals
    assert full.samples == 1500 and full.time.shape == (1500,)


def test_subset_and_decimation_keep_the_same_samples(full: gimbalctl.SimulationResult) -> None:
    part = gimbalctl.simulate(
        SCENARIO, "NNFTSMC", duration=1.5, record=("angles", "torque"), record_every=7
    )
    assert set(part.signals) == {"angles", "torque"}
    assert part.time.shape == (215,)  # ceil(1500 / 7)
    np.testing.assert_array_equal(part.time, full.time[::7])
    np.testing.assert_array_equal(part.angles, full.angles[:, ::7])
    np.testing.assert_array_equal(part.torque, full.torque[:, ::7])
    np.testing.assert_array_equal(part.saturated, full.saturated[:, ::7])
    assert part.samples == 1500


def test_streamed_metrics_match_numpy_on_the_whole_recording(
    full: gimbalctl.SimulationResult,
) -> None:
    # metrics.compute works on the recorded arrays with NumPy; the run's own metrics are summed
    # sample by sample in Rust while it runs. Sums of 1500 terms agree to rounding.
    numpy_values = gimbalctl.metrics.compute(
        full.time, full.error, full.torque, 1.0, full.saturated
    )
    assert set(full.metrics) == set(numpy_values)
    for name, value in numpy_values.items():
        np.testing.assert_allclose(full.metrics[name], value, rtol=1e-12, atol=0, err_msg=name)
    np.testing.assert_array_equal(full.error, full.angles - full.reference)


def test_metrics_only_records_nothing_and_keeps_the_metrics(
    full: gimbalctl.SimulationResult,
) -> None:
    bare = gimbalctl.simulate(SCENARIO, "NNFTSMC", duration=1.5, record=())
    assert bare.signals == {} and bare.time.shape == (0,) and bare.saturated.shape == (3, 0)
    assert bare.samples == 1500
    for name, value in full.metrics.items():
        np.testing.assert_array_equal(bare.metrics[name], value, err_msg=name)
    # The run was not recorded whole: metrics come from the run, at its own settling time.
    np.testing.assert_array_equal(gimbalctl.metrics.of_result(bare)["iae"], full.metrics["iae"])
    with pytest.raises(ValueError, match="settling_time"):
        gimbalctl.metrics.of_result(bare, settling_time=2.0)


def test_weight_norms_match_the_step_by_step_controller() -> None:
    # The same loop by hand: no noise, no disturbance, the plant advanced by the Plant class and
    # the NNFTSMC law by the Controller class; the norms taken with NumPy.
    table = {"kind": "nnftsmc"}
    loop = {"reference": {"terms": [[1.0, 0.5]]}, "sample_time": 1e-3, "duration": 0.3}
    run = gimbalctl.simulate(controller=table, **loop, record=("weight_norm",))
    controller = _core.Controller(table)
    plant = _core.Plant()
    assert controller.weights is not None
    np.testing.assert_array_equal(controller.weights, 0.0)
    norms = []
    for k in range(300):
        t = 1e-3 * k
        reference = [np.sin(np.pi * t)] * 3
        out = controller.update(plant.angles, plant.rates, reference, 1e-3)
        plant.step(out["torque"], 1e-3, t=t)
        norms.append(np.linalg.norm(controller.weights, axis=1))
    np.testing.assert_allclose(run.weight_norm, np.array(norms).T, rtol=1e-12, atol=1e-300)
    assert run.weight_norm[:, -1].min() > 0.0  # the weights did adapt
    assert controller.weights.shape == (3, 7)


def test_weight_norms_are_zero_without_a_network() -> None:
    run = gimbalctl.simulate(SCENARIO, "PID", duration=0.05, record=("weight_norm",))
    np.testing.assert_array_equal(run.weight_norm, 0.0)
    assert _core.Controller({"kind": "pid"}).weights is None


@pytest.mark.parametrize(
    ("arguments", "field"),
    [
        ({"record": "angles"}, "record: must be a list of signal names, not one string"),
        ({"record": ["angles", "nope"]}, 'record[1]: unknown signal "nope"'),
        ({"record": [3]}, "record[0]: must be a signal name"),
        ({"record": 5}, "record: must be a list of signal names"),
        ({"record_every": 0}, "record_every: must be an integer >= 1"),
        ({"record_every": True}, "record_every"),
        ({"record_every": 2.5}, "record_every"),
        ({"settling_time": float("nan")}, "settling_time: must be a finite number >= 0"),
    ],
)
def test_bad_recording_arguments_name_the_argument(
    arguments: dict[str, object], field: str
) -> None:
    with pytest.raises(ScenarioError) as caught:
        gimbalctl.simulate(SCENARIO, "PID", duration=0.01, **arguments)  # type: ignore[arg-type]
    message = str(caught.value)
    assert message.startswith("arguments: ") and field in message and "\n" not in message


def test_recording_too_large_is_refused_before_running_and_says_what_to_do() -> None:
    # 5·10⁶ samples of the 19 default signals: 467 bytes each, 2.2 GiB > MAX_RECORDING_BYTES.
    with pytest.raises(ScenarioError) as caught:
        gimbalctl.simulate(SCENARIO, "PID", duration=5000.0)
    message = str(caught.value)
    assert "loop.duration" in message and "2.2 GiB" in message and "467 bytes" in message
    assert "record_every" in message


def test_a_run_that_stops_keeps_the_decimated_prefix_of_the_whole_recording() -> None:
    # A huge constant roll reference drives roll into gimbal lock: the run stops early, and the
    # decimated buffers, compacted to the samples run, hold exactly the full run's samples.
    arguments = {
        "controller": {"kind": "pid", "bandwidth": 20.0},
        "reference": {"offset": 3.0},
        "duration": 2.0,
    }
    whole = gimbalctl.simulate(**arguments)  # type: ignore[arg-type]
    part = gimbalctl.simulate(**arguments, record=("angles", "rates"), record_every=3)  # type: ignore[arg-type]
    assert whole.stopped is not None and part.stopped == whole.stopped
    assert 0 < whole.samples < 2000 and part.samples == whole.samples
    np.testing.assert_array_equal(part.time, whole.time[::3])
    np.testing.assert_array_equal(part.angles, whole.angles[:, ::3])
    np.testing.assert_array_equal(part.rates, whole.rates[:, ::3])
    np.testing.assert_array_equal(part.saturated, whole.saturated[:, ::3])
