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


def test_paper_convention_is_a_sum() -> None:
    """The NOTES bound: a time-integral IAE over 5 s never exceeds sqrt(5·ISE)."""
    time = np.arange(5000) * 1e-3
    error = np.vstack([np.sin(np.pi * time)] * 3)
    m = metrics.compute(time, error, np.zeros_like(error))
    assert np.all(m["iae"] <= np.sqrt(5.0 * m["ise"]) + 1e-12)
    assert np.allclose(m["iae_sum"], m["iae"] / 1e-3)


def test_settling_after_the_end_is_undefined_not_zero() -> None:
    m = metrics.compute(np.array([0.0, 1.0]), np.ones((3, 2)), np.ones((3, 2)), settling_time=5.0)
    assert np.all(np.isnan(m["max_error_settled"]))
    assert np.all(m["iae_sum"] == 2.0)
