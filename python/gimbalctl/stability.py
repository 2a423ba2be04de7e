"""Stability checks of ``gimbalctl tune``: a gain set that tracks the sine well but does not
settle after a step, or whose linearised loop is unstable, is infeasible.

- **Step check** (every controller kind, on the nonlinear model): the reference of one axis
  steps by :data:`STEP_AMPLITUDE` at ``t = 0``, the others stay at 0, with no disturbance and no
  noise, for :data:`STEP_DURATION` s. The gain set passes when, on every axis, the largest
  ``|e|`` after :data:`STEP_SETTLE` s stays within :data:`STEP_BAND` times the step: it
  settled by then and did not leave the band again (a limit cycle or a slow divergence
  fails). One such variant per axis (:func:`step_variants`).
- **Linearised check** (PID, a linear law): the sampled closed loop of each axis around rest,
  the plant ``G0 ẍ = u - b ẋ`` (the inertia matrix of eq. (10) at the zero pose, the viscous
  friction of eq. (1); Coulomb and static friction have no slope there) held over each sample
  (zero-order hold, as the simulation holds the torque) and the PID of ``pid.rs`` exactly as it
  updates (backward-difference derivative through its first-order filter, on the measurement
  or on the error, the integral by forward Euler). A pole outside the unit circle makes the set
  infeasible; :func:`pid_growth_rate` gives ``max ln|z| / dt`` in 1/s (> 0: unstable).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .scenario import Scenario
from .variants import Variant

Array = npt.NDArray[np.float64]

#: Step of the step check, rad (the step response of ``gimbalctl step`` uses the same).
STEP_AMPLITUDE = 0.1
#: Length of a step-check run, s.
STEP_DURATION = 3.0
#: The error must have settled within the band after this time, s (the ``settling_time`` of the
#: tuner's runs, so the same ``max_error_settled`` metric gives it).
STEP_SETTLE = 1.0
#: Plant stepping of a step check: fixed, this many RK4 steps per sample. The adaptive stepping
#: of the tracking runs refines on nearly every sample of a plant at rest under a switching law
#: (4.6 times the cost on 40 SMC gain sets); there two fixed steps gave the settled error of ten
#: to 6e-12 rad, 3e-9 of the band.
STEP_SUBSTEPS = 2
#: The PID gains of a table, N·m/rad, N·m/(rad·s), N·m·s/rad.
GAIN_KEYS = ("kp", "ki", "kd")
#: Half-width of the band, relative to the step: python-control's 2 % settling threshold.
STEP_BAND = 0.02


def step_variants(
    scenario: Scenario, amplitude: float = STEP_AMPLITUDE, duration: float = STEP_DURATION
) -> list[Variant]:
    """One variant per axis: that axis's reference steps to ``amplitude`` rad at ``t = 0``, the
    others hold 0; no disturbance, no noise; the scenario's plant and sample time."""
    out = []
    for index, axis in enumerate(("roll", "pitch", "yaw")):
        loop = {
            key: value
            for key, value in scenario.loop.items()
            if key not in ("reference", "disturbance", "noise", "duration")
        }
        loop["duration"] = duration
        loop["reference"] = [{"offset": amplitude if i == index else 0.0} for i in range(3)]
        loop["disturbance"] = {}
        plant = {**scenario.plant, "stepping": "fixed", "substeps": STEP_SUBSTEPS}
        out.append(Variant(f"step {axis}", plant, loop))
    return out


def step_violation(
    max_error_settled: Array, bounded: npt.NDArray[np.bool_], amplitude: float = STEP_AMPLITUDE
) -> Array:
    """Per gain set, how far the step checks miss: the relative excess of the settled error over
    the band, summed over variants and axes, plus 1 for each run that diverged or stopped (0:
    every check passes). Arrays as ``batch_gains`` returns them, ``(sets, steps, 3)`` and
    ``(sets, steps)``."""
    band = STEP_BAND * amplitude
    settled = np.where(np.isfinite(max_error_settled), max_error_settled, np.inf)
    excess = np.minimum(np.maximum(settled / band - 1.0, 0.0), 1e3).sum(axis=(1, 2))
    return np.asarray(excess + (~bounded).sum(axis=1), dtype=float)


def _axis_plant(inertia: Array, viscous: Array, sample_time: float) -> tuple[Array, Array]:
    """Zero-order-hold discretisation of ``ẍ = G0⁻¹ (u - b ẋ)`` with state ``[x, ẋ]`` (six)."""
    from scipy.linalg import expm

    minv = np.linalg.inv(inertia)
    continuous = np.zeros((9, 9))
    continuous[0:3, 3:6] = np.eye(3)
    continuous[3:6, 3:6] = -minv @ np.diag(viscous)
    continuous[3:6, 6:9] = minv
    block = expm(continuous * sample_time)
    return block[0:6, 0:6], block[0:6, 6:9]


def pid_closed_loop(
    table: Mapping[str, Any], plant: Mapping[str, Any] | None, sample_time: float
) -> Array:
    """The state-transition matrix of the sampled PID loop around rest (15 states: angles,
    rates, integral, filtered derivative, last differentiated signal, three axes each), the
    reference held at 0. The torque limit does not bind near rest and is left out. Gains the
    table does not give are the core's PID defaults; a ``bandwidth`` must be expanded first
    (:func:`gimbalctl.tune.check_label` does)."""
    if "bandwidth" in table:
        raise ValueError("pid: the linearised check needs kp, ki and kd, not a bandwidth")
    table = {**_core.defaults()["controllers"]["pid"], **table}
    plant = dict(plant or {})
    inertia = _core.dynamics([0.0] * 3, [0.0] * 3, platform=plant.get("platform"))["G"]
    friction = {**_core.defaults()["plant"]["friction"], **plant.get("friction", {})}
    viscous = np.broadcast_to(np.asarray(friction["viscous"], dtype=float), (3,))
    phi, gamma = _axis_plant(np.asarray(inertia, dtype=float), viscous, sample_time)
    kp, ki, kd = (np.broadcast_to(np.asarray(table[k], dtype=float), (3,)) for k in GAIN_KEYS)
    tau = float(table.get("derivative_filter", 0.0))
    filter_keep = tau / (tau + sample_time)
    filter_gain = kd / (tau + sample_time)
    # The derivative acts on -x (measurement) or e = -x (error, reference 0): the same signal.
    eye, zero = np.eye(3), np.zeros((3, 3))
    # z = [x, v, I, D, s]; at a sample: e = -x, s' = -x, I' = I + ki e dt,
    # D' = keep D + c (s' - s), u = kp e + I' + D', then the plant moves over the sample.
    error = np.hstack([-eye, zero, zero, zero, zero])
    signal = error
    integral = np.hstack([zero, zero, eye, zero, zero]) + np.diag(ki * sample_time) @ error
    derivative = filter_keep * np.hstack([zero, zero, zero, eye, zero]) + np.diag(filter_gain) @ (
        signal - np.hstack([zero, zero, zero, zero, eye])
    )
    torque = np.diag(kp) @ error + integral + derivative
    plant_state = np.hstack([phi, np.zeros((6, 9))]) + gamma @ torque
    return np.vstack([plant_state, integral, derivative, signal])


def pid_growth_rate(
    table: Mapping[str, Any], plant: Mapping[str, Any] | None, sample_time: float
) -> float:
    """``max ln|z| / sample_time`` over the poles ``z`` of :func:`pid_closed_loop`, 1/s: the
    real part of the fastest-growing mode as a continuous rate (> 0: unstable)."""
    poles = np.linalg.eigvals(pid_closed_loop(table, plant, sample_time))
    magnitude = float(np.max(np.abs(poles)))
    return float(np.log(max(magnitude, np.finfo(float).tiny)) / sample_time)


def linear_violation(
    tables: Sequence[Mapping[str, Any]], plant: Mapping[str, Any] | None, sample_time: float
) -> Array:
    """Per table: the growth rate of its linearised loop where it is positive (PID only; 0 for
    a stable PID and for the nonlinear laws)."""
    return np.array(
        [
            max(pid_growth_rate(t, plant, sample_time), 0.0) if t.get("kind") == "pid" else 0.0
            for t in tables
        ],
        dtype=float,
    )
