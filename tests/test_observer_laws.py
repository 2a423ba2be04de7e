"""The laws beyond the paper that keep its surface: GFTSMC and NNFTSMC with an extended state
observer (``gftsmc_eso``, ``nnftsmc_eso``) and super-twisting (``stsmc``), in
crates/gimbalctl-core/src/sliding. Their steady states against closed forms, their tables, the
tuner, and the RBF estimator as a block. The laws themselves are checked against NumPy in
test_reference_laws.py."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from gimbalctl import _core, beyond, tune
from gimbalctl.scenario import bundled_dir, load

#: A still reference and a constant disturbance torque per axis on a frictionless plant whose
#: model the controller has exactly.
TORQUE = [0.2, -0.15, 0.1]
STILL = {"reference": {"offset": 0.0}, "disturbance": [{"offset": d} for d in TORQUE]}
FRICTIONLESS = {"friction": {"max_static": 0.0, "coulomb": 0.0, "viscous": 0.0}}


def constant_run(table: dict[str, Any], duration: float = 3.0) -> dict[str, Any]:
    run = _core.simulate(table, {**STILL, "duration": duration}, plant=FRICTIONLESS)
    assert run["stopped"] is None
    return run


def test_observer_compensation_settles_on_the_disturbance() -> None:
    """GFTSMC-ESO: the observer's total disturbance converges to a constant one exactly (eso.rs
    tests), so at the end the compensation -Ĝ z3 is -d and the error is zero: within 1e-9 N·m
    and 1e-9 rad after 3 s."""
    run = constant_run({"kind": "gftsmc_eso"})
    np.testing.assert_allclose(run["compensation"][:, -1], -np.array(TORQUE), rtol=0, atol=1e-9)
    assert np.abs(run["angles"][:, -1]).max() < 1e-9


def test_super_twisting_integral_settles_on_the_disturbance() -> None:
    """STSMC: at s = ṡ = 0 the integral v of -k2 sign(s) cancels the perturbation of ṡ, here
    G⁻¹ d, so the reaching torque Ĝ(v - k1 sig^(1/2)(s)) tends to -d. The discrete law chatters
    in an O(h²) band (Levant): the reaching torque's mean over the last second is -d within
    1 % and the error stays below 1e-5 rad."""
    run = constant_run({"kind": "stsmc"}, duration=4.0)
    late = run["time"] >= 3.0
    mean = run["reaching"][:, late].mean(axis=1)
    np.testing.assert_allclose(mean, -np.array(TORQUE), rtol=0.01)
    assert np.abs(run["angles"][:, late]).max() < 1e-5


def test_network_and_observer_share_the_compensation() -> None:
    """NNFTSMC-ESO: the network and the observer together compensate the disturbance once: at
    the end the compensation is -d within 1e-6 N·m, as without the network. (That the
    network's torque is part of the observer's known model, sample by sample, the NumPy
    reference checks: test_reference_laws.py.)"""
    run = constant_run({"kind": "nnftsmc_eso"})
    np.testing.assert_allclose(run["compensation"][:, -1], -np.array(TORQUE), rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"kind": "gftsmc_eso", "observer_band": 1e-3}, "observer_band: only with"),
        (
            {"kind": "gftsmc_eso", "observer_form": "fal", "observer_band": 0.0},
            "observer_band: must be finite and > 0",
        ),
        ({"kind": "nnftsmc_eso", "observer_form": "han"}, "observer_form: must be one of"),
        ({"kind": "nnftsmc_eso", "observer_bandwidth": -1.0}, "observer_bandwidth: must be"),
        ({"kind": "stsmc", "root_gain": 0.0}, "root_gain: must be finite and > 0"),
        ({"kind": "stsmc", "integral_gain": [1.0, -1.0, 1.0]}, "integral_gain: must be"),
        ({"kind": "gftsmc", "root_gain": 1.0}, "root_gain: unknown key"),
        ({"kind": "nnftsmc", "observer_bandwidth": 100.0}, "observer_bandwidth: unknown key"),
        ({"kind": "ladrc", "root_gain": 1.0}, "root_gain: unknown key"),
        ({"kind": "nnftsmc_esoo"}, "kind: must be one of"),
    ],
)
def test_bad_tables_name_the_field(table: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match="controller." + message.replace(".", r"\.")):
        _core.Controller(table)


def test_defaults_round_trip() -> None:
    """The defaults of every new kind (and LADRC's) read back as the same controller."""
    defaults = _core.defaults()["controllers"]
    assert defaults["stsmc"]["root_gain"] == [45.0] * 3
    assert defaults["stsmc"]["integral_gain"] == [950.0] * 3
    assert defaults["gftsmc_eso"]["observer_form"] == "linear"
    assert defaults["nnftsmc_eso"]["network"] is not None
    loop = {"reference": {"terms": [[1.0, 0.5]]}, "duration": 0.5}
    for kind in ("gftsmc_eso", "nnftsmc_eso", "stsmc", "ladrc"):
        given = _core.simulate(defaults[kind], loop)
        preset = _core.simulate({"kind": kind}, loop)
        np.testing.assert_array_equal(given["torque"], preset["torque"])


@pytest.mark.parametrize("kind", ["gftsmc_eso", "nnftsmc_eso", "stsmc"])
def test_monte_carlo_perturbs_the_new_laws_model(kind: str) -> None:
    """Monte Carlo's nominal_inertia reaches the new laws' model as it reaches the others'."""
    loop = {"reference": {"terms": [[1.0, 0.5]]}, "duration": 0.5}
    plain, mismatched = (
        np.asarray(_core.batch({"kind": kind}, loop, runs=4, seed=3, perturbations=p)["iae_sum"])
        for p in ({}, {"nominal_inertia": 0.3})
    )
    assert np.all(np.isfinite(plain)) and not np.allclose(plain, mismatched)


@pytest.mark.parametrize("kind", ["gftsmc_eso", "stsmc"])
def test_tuner_searches_the_new_gains(kind: str) -> None:
    """A short search (one restart of 20 gain sets, 10 polished; STSMC warm-started) finds a
    feasible gain set on the tuning variants of sine tracking under the shared 3 N·m limit."""
    scenario = load(bundled_dir() / "sine_tracking.toml").with_changes(
        controllers={"X": {"kind": kind}}
    )
    # STSMC's defaults chatter past the variation budget: start where gimbalctl.beyond does.
    warm = beyond.CONTROLLERS["STSMC"] if kind == "stsmc" else None
    result = tune.tune(
        scenario, "X", evaluations=20, polish_evaluations=10, restarts=1, warm_start=warm
    )
    assert result.best.feasible
    searched = {"gftsmc_eso": "observer_bandwidth", "stsmc": "integral_gain"}[kind]
    assert {g.key for g in result.gains} >= {searched, "alpha", "beta", "psi"}


def test_rbf_estimator_block_follows_eqs_31_to_33() -> None:
    """The block's estimate is Ŵᵀh(x) with h_j = exp(-‖x - c_j‖²/(2 b_j²)) (eq. 31), and one
    adaptation is Ŵ ← Ŵ - dt h (Bᵀs ∘ Γ)ᵀ (eq. 33, forward Euler), frozen axes kept."""
    network = {"initial_weights": 0.1, "widths": 3.0}
    block = _core.RbfEstimator(network)
    centres = np.array([-4.5, -3.0, -1.5, 0.0, 1.5, 3.0, 4.5])
    rates = np.array([0.3, -1.2, 2.0])
    h = np.exp(-((rates[None, :] - centres[:, None]) ** 2).sum(axis=1) / (2 * 3.0**2))
    weights = np.full((7, 3), 0.1)
    np.testing.assert_allclose(block.estimate(rates), weights.T @ h, rtol=1e-14)
    surface_b, gamma, dt = np.array([0.5, -2.0, 1.0]), np.array([0.02, 0.01, 0.02]), 1e-3
    block.adapt(rates, surface_b, dt, frozen=(False, True, False))
    expected = weights - dt * np.outer(h, surface_b * gamma)
    expected[:, 1] = 0.1
    np.testing.assert_allclose(block.weights, expected, rtol=1e-14)
    block.reset()
    np.testing.assert_array_equal(block.weights, weights)
    bad_calls = [
        (lambda: block.estimate([np.nan, 0, 0]), "rates"),
        (lambda: block.adapt(rates, [0, 0, np.inf], dt), "surface_b"),
        (lambda: block.adapt(rates, surface_b, -1.0), "dt"),
        (lambda: _core.RbfEstimator({"gain": -1.0}), "network.gain"),
        (lambda: _core.RbfEstimator({"centers": 1.0}), "network.centers"),
    ]
    for bad, name in bad_calls:
        with pytest.raises(ValueError, match=name):
            bad()
    np.testing.assert_array_equal(block.weights, weights)


def test_observer_block_takes_the_fal_form() -> None:
    """Inside the band the fal observer is the linear one; beyond it, it corrects less."""
    linear = _core.ExtendedStateObserver(80.0)
    fal = _core.ExtendedStateObserver(80.0, form="fal", band=1e-3)
    for o in (linear, fal):
        o.start([0.0] * 3, [0.0] * 3)
    small, large = [5e-4, 0.0, 0.0], [0.05, 0.0, 0.0]
    a, b = linear.correct(small, 1e-3), fal.correct(small, 1e-3)
    np.testing.assert_array_equal(a[2], b[2])
    a, b = linear.correct(large, 1e-3), fal.correct(large, 1e-3)
    assert abs(b[2][0]) < abs(a[2][0])
    with pytest.raises(ValueError, match="band: only with"):
        _core.ExtendedStateObserver(80.0, band=1e-3)
    with pytest.raises(ValueError, match="band: must be finite and > 0"):
        _core.ExtendedStateObserver(80.0, form="fal", band=-1.0)
    with pytest.raises(ValueError, match="form: must be one of"):
        _core.ExtendedStateObserver(80.0, form="han")
