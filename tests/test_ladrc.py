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
