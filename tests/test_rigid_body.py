"""The rigid-body plant against Lagrange's equations written in NumPy: the core derives the
accelerations by Newton-Euler (Euler's equations frame by frame, inwards); here they come from
the kinetic energy alone, ``d/dt ∂T/∂q̇ - ∂T/∂q = τ``, with every derivative exact: T is
quadratic in q̇ (central differences of it are exact) and analytic in q (complex steps are exact
to rounding)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core

STEP = 1e-30  # complex step
INERTIA = {
    name: np.asarray(value)
    for name, value in _core.defaults()["plant"]["platform"].items()
    if name.endswith("_inertia")
}


def rx(a: Any) -> Any:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: Any) -> Any:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: Any) -> Any:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def kinetic_energy(q: Any, dq: Any, base_rate: Any) -> Any:
    """½ Σ ωᵀ I ω with each frame's rate in its own axes; q = [roll, pitch, yaw]."""
    yaw = rz(q[2]).T @ base_rate + np.array([0, 0, 1]) * dq[2]
    roll = rx(q[0]).T @ yaw + np.array([1, 0, 0]) * dq[0]
    pitch = ry(q[1]).T @ roll + np.array([0, 1, 0]) * dq[1]
    frames = ((yaw, "yaw_inertia"), (roll, "roll_inertia"), (pitch, "pitch_inertia"))
    return 0.5 * sum(w @ (INERTIA[name] * w) for w, name in frames)


def momentum(q: Any, dq: Any, base_rate: Any) -> Any:
    """∂T/∂q̇ by central differences, exact for a quadratic."""
    unit = np.eye(3)
    return np.array(
        [
            (kinetic_energy(q, dq + u, base_rate) - kinetic_energy(q, dq - u, base_rate)) / 2
            for u in unit
        ]
    )


def lagrange_acceleration(
    q: np.ndarray, dq: np.ndarray, torque: np.ndarray, base_rate: np.ndarray, base_acc: np.ndarray
) -> np.ndarray:
    zero = np.zeros(3)
    # M = ∂p/∂q̇, by differences of the linear p.
    mass = np.column_stack([momentum(q, u, zero) - momentum(q, zero, zero) for u in np.eye(3)])
    # d/dt p = M q̈ + (∂p/∂q) q̇ + (∂p/∂ω_B) ω̇_B, the last p(q, 0, ω̇_B) as p is linear in ω_B.
    along_q = momentum(q + 1j * STEP * dq, dq, base_rate).imag / STEP
    along_base = momentum(q, zero, base_acc)
    grad_q = np.array(
        [kinetic_energy(q + 1j * STEP * u, dq, base_rate).imag / STEP for u in np.eye(3)]
    )
    return np.asarray(np.linalg.solve(mass, torque - along_q - along_base + grad_q))


FRICTIONLESS = {"max_static": 0.0, "coulomb": 0.0, "viscous": 0.0, "model": "smooth"}


@pytest.mark.parametrize("seed", range(6))
def test_newton_euler_accelerations_are_lagranges(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.2, 1.2, 3)
    dq = rng.uniform(-3, 3, 3)
    torque = rng.uniform(-0.5, 0.5, 3)
    base_rate, base_acc = (rng.uniform(-2, 2, 3), rng.uniform(-20, 20, 3)) if seed else (0, 0)
    base_rate, base_acc = np.zeros(3) + base_rate, np.zeros(3) + base_acc
    plant = _core.Plant(
        {
            "model": "rigid_body",
            "friction": FRICTIONLESS,
            "initial_angles": list(q),
            "initial_rates": list(dq),
        }
    )
    rates, accelerations, friction = plant.derivative(
        list(torque), base_rate=list(base_rate), base_acceleration=list(base_acc)
    )
    np.testing.assert_array_equal(rates, dq)
    np.testing.assert_array_equal(friction, np.zeros(3))
    expected = lagrange_acceleration(q, dq, torque, base_rate, base_acc)
    np.testing.assert_allclose(accelerations, expected, rtol=1e-11, atol=1e-11)


def test_the_paper_model_is_the_default_and_its_motors_carry_less() -> None:
    assert _core.defaults()["plant"]["model"] == "paper"
    # At the zero pose, at rest, both mass matrices are diagonal: a torque accelerates its axis
    # by τ/G_ii = τ/(JRxx, JPyy, JYzz) in the paper's model and by
    # τ/M_ii = τ/(JRxx + JPxx, JPyy, JYzz + JRzz + JPzz) in the rigid chain.
    roll, pitch, yaw = (INERTIA[f"{name}_inertia"] for name in ("roll", "pitch", "yaw"))
    torque = np.array([0.1, -0.2, 0.3])
    at_rest = {"friction": FRICTIONLESS}
    paper = _core.Plant(at_rest).derivative(list(torque))[1]
    rigid = _core.Plant({**at_rest, "model": "rigid_body"}).derivative(list(torque))[1]
    g = np.array([roll[0], pitch[1], yaw[2]])
    m = np.array([roll[0] + pitch[0], pitch[1], yaw[2] + roll[2] + pitch[2]])
    np.testing.assert_allclose(paper, torque / g, rtol=1e-15)
    np.testing.assert_allclose(rigid, torque / m, rtol=1e-15)
    np.testing.assert_allclose(m, [0.03373, 0.01112, 0.08759], rtol=1e-3)


def test_base_motion_needs_the_rigid_body_model_and_is_named_in_errors() -> None:
    sway = {"terms": [[0.02, 2.0]]}
    with pytest.raises(
        gimbalctl.ScenarioError, match=r'^arguments: loop\.base_motion: needs plant\.model = "rigid'
    ):
        gimbalctl.simulate(controller={"kind": "pid"}, base_motion=sway, duration=0.1)
    with pytest.raises(gimbalctl.ScenarioError, match=r"plant.model: must be one of paper"):
        gimbalctl.simulate(controller={"kind": "pid"}, plant={"model": "rigid"}, duration=0.1)
    result = gimbalctl.simulate(
        controller={"kind": "pid"},
        plant={"model": "rigid_body"},
        base_motion=sway,
        duration=0.5,
        record=("angles", "joint_angles", "base_angles", "error"),
    )
    np.testing.assert_allclose(
        result.base_angles[0], 0.02 * np.sin(2 * np.pi * 2.0 * result.time), atol=1e-15
    )
    assert np.abs(result.angles - result.joint_angles).max() > 1e-3
