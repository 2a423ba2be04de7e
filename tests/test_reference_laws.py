"""PID, SMC, FTSMC, GFTSMC, LADRC, GFTSMC-ESO, NNFTSMC-ESO and STSMC in the Rust core against the
NumPy laws of ``reference_laws.py``.

Whole closed-loop runs of sine tracking (section 5.2: xd = sin(πt), d_t = sin(πt) + 0.1
sin(20πt) as a torque) on the RK4 plant of ``reference.py`` with smooth friction and four fixed
sub-steps per 1 ms sample, so that core and reference integrate the same equations the same way
and only rounding differs. Tolerances: angles 1e-9 rad, sliding variables 1e-9 rad/s, torques
1e-7 N·m; measured at most 2e-14 rad and 1.4e-12 N·m over these runs.

The presets of SMC and FTSMC and the paper's gains without the network track this experiment
poorly (RMS error 0.4-1.1 rad after the first second, against 1.7-1.8 rad with no torque: the
viscous friction goes uncompensated); the runs check the laws, not their tuning.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from gimbalctl import _core
from reference import rk4_sample
from reference_laws import LadrcLaw, Observer, PidLaw, SlidingModeLaw

SMOOTH_PLANT = {"friction": {"model": "smooth"}, "substeps": 4, "stepping": "fixed"}
DT = 1e-3


def sine_loop(duration: float) -> dict[str, Any]:
    return {
        "reference": {"terms": [[1.0, 0.5]]},
        "disturbance": {"terms": [[1.0, 0.5], [0.1, 10.0]]},
        "sample_time": DT,
        "duration": duration,
    }


def reference_run(law: Any, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angles at the sample starts, the torques held over the samples and the law's surface (s,
    or e for PID), each 3 × steps."""

    def disturbance(t: float) -> np.ndarray:
        return np.full(3, np.sin(np.pi * t) + 0.1 * np.sin(20 * np.pi * t))

    x = np.zeros(6)
    angles, torques, surfaces = [], [], []
    for k in range(steps):
        t = k * DT
        angles.append(x[:3].copy())
        torque, surface = law.update(x[:3], x[3:], np.full(3, np.sin(np.pi * t)), DT)
        torques.append(torque)
        surfaces.append(surface)
        x = rk4_sample(x, torque, t, DT, 4, disturbance)
    return np.array(angles).T, np.array(torques).T, np.array(surfaces).T


def compare(table: dict[str, Any], law: Any, duration: float) -> dict[str, Any]:
    steps = round(duration / DT)
    rust = _core.simulate(table, sine_loop(duration), plant=SMOOTH_PLANT)
    assert rust["stopped"] is None
    angles, torques, surfaces = reference_run(law, steps)
    np.testing.assert_allclose(rust["angles"], angles, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rust["surface"], surfaces, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rust["torque"], torques, rtol=0, atol=1e-7)
    return rust


def tracking_rms(rust: dict[str, Any], after: float) -> np.ndarray:
    """RMS of x1 - xd on t ≥ after, per axis."""
    time = np.arange(rust["angles"].shape[1]) * DT
    error = rust["angles"] - np.sin(np.pi * time)
    return np.sqrt(np.mean(error[:, time >= after] ** 2, axis=1))


@pytest.mark.parametrize("derivative_on", ["measurement", "error"])
def test_pid_matches_numpy_reference(derivative_on: str) -> None:
    """The pole-placement PID (ω = 20 rad/s) for 2 s, with the derivative of -x1 and of e; it
    tracks (RMS 0.01-0.1 rad after the first second, 1.7 rad with no torque)."""
    table = {"kind": "pid", "derivative_on": derivative_on}
    rust = compare(table, PidLaw(derivative_on=derivative_on), 2.0)
    assert np.all(tracking_rms(rust, 1.0) < 0.15)


def test_pid_with_torque_limit_matches_numpy_reference() -> None:
    """A 2 N·m limit, below the 2.9 N·m the unlimited run peaks at: the loop saturates on 8 %
    of the samples and the conditional integration decides the integral there."""
    table = {"kind": "pid", "torque_limit": 2.0}
    rust = compare(table, PidLaw(torque_limit=2.0), 3.0)
    saturated = np.abs(rust["torque"]) == 2.0
    assert 0.02 < saturated.mean() < 0.5, f"saturated share {saturated.mean():.3f}"


def test_smc_matches_numpy_reference() -> None:
    """The smc preset: s = ė + 10 e, ṡ = -10 sat(s/0.05), 2 s."""
    compare({"kind": "smc"}, SlidingModeLaw.smc(), 2.0)


def test_ftsmc_matches_numpy_reference() -> None:
    """The ftsmc preset: s = ė + 10 sig^(5/9)(e) (eq. 11), ṡ = -10 sat(s/0.05), 2 s; the error
    passes through the regularised band |e| < 1e-3 rad on every axis."""
    rust = compare({"kind": "ftsmc"}, SlidingModeLaw.ftsmc(), 2.0)
    time = np.arange(2000) * DT
    inside = np.abs(rust["angles"] - np.sin(np.pi * time)) < 1e-3
    assert np.all(inside.sum(axis=1) >= 2)


def test_smc_without_boundary_layer_matches_numpy_reference() -> None:
    """sign(s) (φ = 0), K = 50: s chatters across zero (60-800 sign changes per axis in 2 s).
    The torque jumps there, so a rounding difference at a sign change could part the runs; they
    agree to 5e-15 rad."""
    table = {"kind": "smc", "boundary_layer": 0.0, "alpha": 10.0, "switching": 50.0}
    law = SlidingModeLaw(alpha=(10.0,) * 3, beta=(0.0,) * 3, switching=(50.0,) * 3, layer=0.0)
    rust = compare(table, law, 2.0)
    changes = (np.diff(np.sign(rust["surface"]), axis=1) != 0).sum(axis=1)
    assert np.all(changes > 30), changes


@pytest.mark.parametrize("limit", [None, 1.0])
def test_gftsmc_matches_numpy_reference(limit: float | None) -> None:
    """The paper's surface and reaching law with the section-5 gains, no network, 5 s; with a
    1 N·m limit as well (saturated on 57 % of the samples)."""
    table: dict[str, Any] = {"kind": "gftsmc"}
    if limit is not None:
        table["torque_limit"] = limit
    rust = compare(table, SlidingModeLaw.gftsmc(torque_limit=limit), 5.0)
    if limit is not None:
        saturated = np.abs(rust["torque"]) == limit
        assert 0.1 < saturated.mean() < 0.9, f"saturated share {saturated.mean():.3f}"


def test_gftsmc_with_error_from_the_differentiator_matches_numpy_reference() -> None:
    """The reading e = x1 - xd1 (``error_reference = "differentiator"``), 2 s. Started at rest,
    xd1 lags the sine by up to 0.12 rad while it catches up, and the run departs from the
    default reading's by up to 0.15 rad."""
    table = {"kind": "gftsmc", "error_reference": "differentiator"}
    rust = compare(table, SlidingModeLaw.gftsmc(error_from_differentiator=True), 2.0)
    default = _core.simulate({"kind": "gftsmc"}, sine_loop(2.0), plant=SMOOTH_PLANT)
    assert np.abs(rust["angles"] - default["angles"]).max() > 0.05


def test_gftsmc_with_a_nominal_model_unlike_the_plant_matches_numpy_reference() -> None:
    """The controller's model (eq. 10's G and H) with every inertia that enters them changed
    (JPxx and JPzz enter neither), and the differences JRyy - JRzz and JYyy - JYxx that scale H
    changed by other factors than G's entries, 5 s: errors that G and H share no longer cancel
    between the model and the plant.
    Measured: 2.4e-15 rad and 4.3e-13 N·m from the reference, and up to 2.8 N·m (0.11 rad) from
    the run whose model is the plant."""
    nominal = {
        "JRxx": 0.020, "JRyy": 0.060, "JRzz": 0.018,
        "JPxx": 0.018, "JPyy": 0.009, "JPzz": 0.025,
        "JYxx": 0.050, "JYyy": 0.055, "JYzz": 0.040,
    }  # fmt: skip
    vectors = {
        f"{frame}_inertia": [nominal[f"J{frame[0].upper()}{axis}"] for axis in ("xx", "yy", "zz")]
        for frame in ("roll", "pitch", "yaw")
    }
    table = {"kind": "gftsmc", "nominal": vectors}
    rust = compare(table, SlidingModeLaw.gftsmc(nominal=nominal), 5.0)
    exact = _core.simulate({"kind": "gftsmc"}, sine_loop(5.0), plant=SMOOTH_PLANT)
    assert np.abs(rust["torque"] - exact["torque"]).max() > 0.05


@pytest.mark.parametrize("limit", [None, 1.0])
def test_ladrc_matches_numpy_reference(limit: float | None) -> None:
    """LADRC at ω_c = 20, ω_o = 100 rad/s (the defaults), 3 s; with a 1 N·m limit as well. It
    tracks (RMS 0.04-0.09 rad after the first second, measured; 1.7 rad with no torque)."""
    table: dict[str, Any] = {"kind": "ladrc"}
    if limit is not None:
        table["torque_limit"] = limit
    rust = compare(table, LadrcLaw(torque_limit=limit), 3.0)
    if limit is None:
        assert np.all(tracking_rms(rust, 1.0) < 0.1), tracking_rms(rust, 1.0)
    else:
        saturated = np.abs(rust["torque"]) == limit
        assert 0.01 < saturated.mean() < 0.9, f"saturated share {saturated.mean():.3f}"


@pytest.mark.parametrize(
    ("limit", "band", "bandwidth"), [(None, None, 150.0), (1.0, None, 150.0), (None, 1e-4, 300.0)]
)
def test_gftsmc_eso_matches_numpy_reference(
    limit: float | None, band: float | None, bandwidth: float
) -> None:
    """The paper's GFTSMC with the observer's estimate as compensation (ω_o = 150 rad/s), 3 s;
    with a 1 N·m limit; and with Han's fal form at δ = 1e-4 rad and ω_o = 300 rad/s, where
    the innovations leave the band on 1-99 % of the corrections (so both branches of fal run).
    The observer's compensation makes the paper's gains track at least eight times closer
    after the first second than GFTSMC alone (measured: RMS 0.040-0.051 rad against
    0.39-0.50 rad per axis, 8.3-12×; the slow surface, α = 1.4-5.5 1/s, sets what remains)."""
    table: dict[str, Any] = {"kind": "gftsmc_eso", "observer_bandwidth": bandwidth}
    if limit is not None:
        table["torque_limit"] = limit
    if band is not None:
        table |= {"observer_form": "fal", "observer_band": band}
    observer = Observer(bandwidth, fal_band=band)
    rust = compare(table, SlidingModeLaw.gftsmc(torque_limit=limit, observer=observer), 3.0)
    if band is not None:
        share = observer.beyond_band / observer.corrections
        assert 0.01 < share < 0.99, share
    if limit is None and band is None:
        alone = _core.simulate({"kind": "gftsmc"}, sine_loop(3.0), plant=SMOOTH_PLANT)
        ratio = tracking_rms(alone, 1.0) / tracking_rms(rust, 1.0)
        assert np.all(ratio > 8.0), ratio


def test_nnftsmc_eso_matches_numpy_reference() -> None:
    """NNFTSMC with the network and the observer together (ω_o = 100 rad/s), 3 s, with a
    1 N·m limit: the observer's known model includes the network's torque."""
    table = {"kind": "nnftsmc_eso", "torque_limit": 1.0}
    law = SlidingModeLaw.gftsmc(torque_limit=1.0, observer=Observer(100.0), network=True)
    compare(table, law, 3.0)


@pytest.mark.parametrize("limit", [None, 1.0])
def test_stsmc_matches_numpy_reference(limit: float | None) -> None:
    """Super-twisting on GFTSMC's surface and Ψ with the default k1 = 45, k2 = 950, 3 s; with a
    1 N·m limit as well (the integral held where the torque is at the limit)."""
    table: dict[str, Any] = {"kind": "stsmc"}
    if limit is not None:
        table["torque_limit"] = limit
    rust = compare(table, SlidingModeLaw.stsmc(torque_limit=limit), 3.0)
    if limit is not None:
        saturated = np.abs(rust["torque"]) == limit
        assert 0.01 < saturated.mean() < 0.9, f"saturated share {saturated.mean():.3f}"
