"""Metrics against values worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalctl import metrics


def test_metrics_hand_values() -> None:
    # Four samples at dt = 0.5 s; one axis carries e = [1, -2, 0, 3], u = [0, 2, -1, 1].
    time = np.array([0.0, 0.5, 1.0, 1.5])
    error = np.array([[1.0, -2.0, 0.0, 3.0], [0.0] * 4, [0.5] * 4])
    torque = np.array([[0.0, 2.0, -1.0, 1.0], [0.0] * 4, [1.0] * 4])
    m = metrics.compute(time, error, torque, settling_time=1.0)
    assert m["iae_sum"][0] == 6.0  # 1 + 2 + 0 + 3
    assert m["ise_sum"][0] == 14.0  # 1 + 4 + 0 + 9
    assert m["iae"][0] == 3.0  # 6 · 0.5
    assert m["ise"][0] == 7.0  # 14 · 0.5
    assert m["itae"][0] == pytest.approx(0.5 * (0 * 1 + 0.5 * 2 + 1.0 * 0 + 1.5 * 3))  # 2.75
    assert m["rms"][0] == pytest.approx(np.sqrt(14 / 4))
    assert m["max_error_settled"][0] == 3.0  # samples at t = 1.0 and 1.5: |0|, |3|
    assert m["effort"][0] == 2.0  # (0 + 2 + 1 + 1) · 0.5
    assert m["peak_torque"][0] == 2.0
    assert m["chattering"][0] == 7.0  # |2-0| + |-1-2| + |1-(-1)|
    assert m["iae_sum"][2] == 2.0 and m["chattering"][2] == 0.0
    assert m["max_error_settled"][1] == 0.0


def test_sine_error_gives_the_integrals_of_sin() -> None:
    """e = sin(πt) (and -sin, 0.5 sin on the other axes) on 0 ≤ t < 5 s at dt = 1 ms against the
    integrals worked out by hand: ∫|sin πt| = 10/π, ∫sin² πt = 5/2, ∫t|sin πt| = Σ_k (2k + 1)/π
    = 25/π, RMS 1/√2. The samples form a left Riemann sum; the integrands vanish at every whole
    second, on the grid, so it is the composite trapezoid rule, with error ≤ T·dt²·max|f''|/12:
    4e-6 for IAE (f'' ≤ π²), 2.3e-5 for ITAE (f'' ≤ 5π² + 2π); measured 2.6e-6 and 6.5e-6.
    Tolerance 1e-4; a metric missing dt, or with dt twice, is off by a factor of 1000."""
    dt = 1e-3
    time = np.arange(5000) * dt
    error = np.vstack([np.sin(np.pi * time), -np.sin(np.pi * time), 0.5 * np.sin(np.pi * time)])
    m = metrics.compute(time, error, np.zeros_like(error))
    scale = np.array([1.0, 1.0, 0.5])
    np.testing.assert_allclose(m["iae"], scale * 10 / np.pi, rtol=0, atol=1e-4)
    np.testing.assert_allclose(m["ise"], scale**2 * 2.5, rtol=0, atol=1e-4)
    np.testing.assert_allclose(m["itae"], scale * 25 / np.pi, rtol=0, atol=1e-4)
    np.testing.assert_allclose(m["rms"], scale / np.sqrt(2), rtol=0, atol=1e-4)
    # The paper's convention is the plain sum: the integral over dt.
    np.testing.assert_allclose(m["iae_sum"], scale * 10 / np.pi / dt, rtol=0, atol=0.1)


def test_settling_after_the_end_is_undefined_not_zero() -> None:
    m = metrics.compute(np.array([0.0, 1.0]), np.ones((3, 2)), np.ones((3, 2)), settling_time=5.0)
    assert np.all(np.isnan(m["max_error_settled"]))
    assert np.all(m["iae_sum"] == 2.0)
