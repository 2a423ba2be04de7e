"""LADRC beyond the paper (crates/gimbalctl-core/src/ladrc.rs, eso.rs): the observer's estimate
is the disturbance the plant really has, its tables are read and checked like the others', and
it joins Monte Carlo and the tuner. Its law is checked against NumPy in test_reference_laws.py."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalctl import _core, tune
from gimbalctl.scenario import bundled_dir, load

LOOP = {
    "reference": {"terms": [[1.0, 0.5]]},
    "disturbance": {"terms": [[1.0, 0.5], [0.1, 10.0]]},
    "duration": 3.0,
}
SMOOTH = {"friction": {"model": "smooth"}}


def test_compensation_is_the_plants_own_disturbance() -> None:
    """With the nominal model the plant's, the observer's total disturbance is the torque
    d - friction in acceleration, so the compensation -Ĝ z3 is friction - d. It lags by about
    3 ḟ/ω_o (the ramp lag of the observer, eso.rs tests): after the first second the RMS error
    is 12-33 % of the disturbance's RMS at ω_o = 100 rad/s, 1.2-2.2 % at 1000 (measured), and
    falls with 1/ω_o."""
    errors = {}
    for omega in (300.0, 1000.0):
        run = _core.simulate({"kind": "ladrc", "observer_bandwidth": omega}, LOOP, plant=SMOOTH)
        assert run["stopped"] is None
        late = run["time"] >= 1.0
        true = run["friction"] - run["disturbance"]
        error = run["compensation"] - true
        errors[omega] = np.sqrt(np.mean(error[:, late] ** 2, axis=1))
        scale = np.sqrt(np.mean(true[:, late] ** 2, axis=1))
        if omega == 1000.0:
            assert np.all(errors[omega] < 0.03 * scale), errors[omega] / scale
    ratio = errors[300.0] / errors[1000.0]
    assert np.all((ratio > 0.8 * 1000 / 300) & (ratio < 1.2 * 1000 / 300)), ratio


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"observer_bandwidth": 0.0}, "controller.observer_bandwidth: must be finite and > 0"),
        ({"bandwidth": [1.0, -1.0, 1.0]}, "controller.bandwidth: must be finite and > 0"),
        ({"gain": 1.0}, "controller.gain: unknown key"),
        ({"differentiator": {"speed_first": 0.0}}, "controller.differentiator.speed_first"),
        ({"nominal": {"roll_inertia": 0.0}}, "controller.nominal"),
    ],
)
def test_bad_tables_name_the_field(table: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        _core.Controller({"kind": "ladrc", **table})


def test_defaults_and_monte_carlo() -> None:
    defaults = _core.defaults()["controllers"]["ladrc"]
    assert defaults["bandwidth"] == [20.0] * 3 and defaults["observer_bandwidth"] == [100.0] * 3
    # The controllers' model mismatch reaches LADRC's nominal model as it reaches the others'.
    loop = {**LOOP, "duration": 1.0}
    runs = [
        _core.batch({"kind": "ladrc"}, loop, runs=4, seed=3, perturbations=perturbations)
        for perturbations in ({}, {"nominal_inertia": 0.3})
    ]
    plain, mismatched = (np.asarray(r["iae_sum"]) for r in runs)
    assert np.all(np.isfinite(plain)) and not np.allclose(plain, mismatched)


def test_tuner_searches_both_bandwidths() -> None:
    """A short search (one restart of 20 gain sets, 10 polished) finds a feasible gain set on
    the tuning variants of sine tracking under the shared 3 N·m limit."""
    scenario = load(bundled_dir() / "sine_tracking.toml").with_changes(
        controllers={"LADRC": {"kind": "ladrc"}}
    )
    result = tune.tune(scenario, "LADRC", evaluations=20, polish_evaluations=10, restarts=1)
    assert result.best.feasible
    assert set(result.table) >= {"bandwidth", "observer_bandwidth"}
    assert result.table["torque_limit"] == 3.0


class BlocksLadrc:
    """LADRC written by a user from the step-by-step blocks: the tracking differentiator, the
    observer, and G and H of the nominal model (``_core.dynamics``)."""

    def __init__(self, bandwidth: float = 20.0, observer: float = 100.0) -> None:
        self.w = bandwidth
        self.differentiator = _core.TrackingDifferentiator()
        self.observer = _core.ExtendedStateObserver(observer)
        self.started = False

    def update(self, angles, rates, reference, dt, **_: object) -> np.ndarray:
        _, rate_d, accel_d = self.differentiator.update(reference, dt)
        if not self.started:
            self.observer.start(angles, rates)
            self.started = True
        z1, z2, z3 = self.observer.correct(angles, dt)
        model = _core.dynamics(angles, rates)
        g, h_rates = model["G"], model["H"] @ np.asarray(rates)
        w = self.w
        v = accel_d + w * w * (np.asarray(reference) - z1) + 2 * w * (rate_d - z2) - z3
        torque = g @ v + h_rates
        self.observer.predict(np.linalg.solve(g, torque - h_rates), dt)
        return np.asarray(torque)


def test_blocks_make_the_built_in_law() -> None:
    """Run by the loop as a controller object, the blocks give the built-in ladrc's torques to
    1e-12 N·m over a second of sine tracking (the same operations, in another order)."""
    from gimbalctl.simulate import simulate

    loop = {**LOOP, "duration": 1.0}
    built_in = simulate(controller={"kind": "ladrc"}, plant=SMOOTH, **_signals(loop))
    own = simulate(controller=BlocksLadrc(), plant=SMOOTH, **_signals(loop))
    assert built_in.stopped is None and own.stopped is None
    np.testing.assert_allclose(own.torque, built_in.torque, rtol=0, atol=1e-12)


def _signals(loop: dict[str, object]) -> dict[str, object]:
    return {"reference": loop["reference"], "disturbance": loop["disturbance"], "duration": 1.0}


def test_blocks_refuse_bad_input_and_keep_their_state() -> None:
    observer = _core.ExtendedStateObserver([50.0, 60.0, 70.0])
    observer.correct([0.1, 0.2, 0.3], 1e-3)
    with pytest.raises(ValueError, match="angles"):
        observer.correct([np.nan, 0.0, 0.0], 1e-3)
    with pytest.raises(ValueError, match="known_acceleration"):
        observer.predict([0.0, 0.0], 1e-3)
    z1, _, _ = observer.correct([0.1, 0.2, 0.3], 1e-3)
    np.testing.assert_allclose(z1, [0.1, 0.2, 0.3], rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="bandwidth"):
        _core.ExtendedStateObserver(0.0)
    differentiator = _core.TrackingDifferentiator(speed_first=20.0)
    value, rate, accel = differentiator.update([1.0, 2.0, 3.0], 1e-3)
    assert value.shape == rate.shape == accel.shape == (3,)
    with pytest.raises(ValueError, match="speed_first"):
        _core.TrackingDifferentiator(speed_first=-1.0)
