"""The one tuning rule of the baselines (PID, SMC, FTSMC).

The paper gives no gains for its baselines. Here each baseline family has a single free
parameter, a bandwidth ``ω`` (rad/s), and the same rule maps it onto every family:

- PID: the three closed-loop poles of each axis ``J_i θ̈ = u`` at ``-ω`` (``Kp = 3Jω²``,
  ``Ki = Jω³``, ``Kd = 3Jω``; done in the core, ``PidParams::pole_placement``).
- SMC: surface ``s = ė + ω e``; switching gain ``K_i = ρ_i``, the bound of the unmodelled
  acceleration on axis ``i`` (static friction plus viscous friction at the largest reference
  rate plus the largest disturbance, over the axis inertia at θ = 0); one boundary layer
  ``φ = min_i ρ_i / ω``, so that inside it the reaching dynamics ``ṡ = -(K_i/φ) s`` are at least
  as fast as ``ω`` on every axis.
- FTSMC: surface ``s = ė + ω sig^(q/p)(e)`` (eq. 11, the paper's q/p = 5/9), same reaching rule.

A controller table of kind ``pid``, ``smc`` or ``ftsmc`` may give ``bandwidth`` instead of
gains; :func:`resolve` expands it for the scenario it runs in. ``gimbalctl reproduce`` picks ``ω``
for each family by the same search (see :mod:`gimbalctl.reproduce`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from . import _core


def _axis_values(value: Any) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()


def _signal_bound(signal: Any, order: int) -> float:
    """Bound on |value| (order 0) or |rate| (order 1) of a signal table: the sum of its term
    amplitudes (times (2πf)^order), plus the offset for order 0; the largest over axes and
    window."""
    if signal is None:
        return 0.0
    axes = signal if isinstance(signal, list) else [signal] * 3
    bound = 0.0
    for axis in axes:
        for table in (axis, axis.get("window", {})):
            total = abs(float(table.get("offset", 0.0))) if order == 0 else 0.0
            for term in table.get("terms", []):
                total += abs(float(term[0])) * (2 * np.pi * float(term[1])) ** order
            bound = max(bound, total)
    return bound


def uncertainty_bound(plant: Mapping[str, Any], loop: Mapping[str, Any]) -> np.ndarray:
    """``ρ_i`` (rad/s²): the bound of the acceleration the sliding-mode baselines do not model.

    Raises ``ValueError`` naming the field (as the core does) if ``plant`` or ``loop`` is
    malformed: they are checked by the core before anything here reads them.
    """
    # Zero runs of a batch check every plant and loop field, so the reads below cannot fail.
    _core.batch({"kind": "pid"}, loop, plant=plant, runs=0)
    defaults = _core.defaults()["plant"]
    friction = {**defaults["friction"], **plant.get("friction", {})}
    fm = _axis_values(friction["max_static"])
    kv = _axis_values(friction["viscous"])
    rate = _signal_bound(loop.get("reference"), 1)
    disturbance = _signal_bound(loop.get("disturbance"), 0)
    platform = plant.get("platform", {})
    matrices = _core.dynamics([0.0] * 3, [0.0] * 3, platform=platform)
    inertia = np.diag(matrices["G"])
    reading = platform.get("disturbance_input", defaults["platform"]["disturbance_input"])
    disturbance_torque = disturbance if reading == "torque" else disturbance * inertia
    return np.asarray((fm + kv * rate + disturbance_torque) / inertia)


def resolve(
    table: Mapping[str, Any], plant: Mapping[str, Any], loop: Mapping[str, Any]
) -> dict[str, Any]:
    """The controller table with ``bandwidth`` expanded into gains (other tables unchanged)."""
    resolved = copy.deepcopy(dict(table))
    kind = resolved.get("kind")
    if kind not in ("smc", "ftsmc") or "bandwidth" not in resolved:
        return resolved
    omega = resolved.pop("bandwidth")
    valid = isinstance(omega, (int, float)) and not isinstance(omega, bool)
    if not valid or not math.isfinite(omega) or not omega > 0:
        raise ValueError("controller.bandwidth: must be a finite number > 0 (rad/s)")
    rho = uncertainty_bound(plant, loop)
    gains: dict[str, Any] = {
        "switching": rho.tolist(),
        "boundary_layer": float(np.min(rho) / omega),
    }
    if kind == "smc":
        gains["alpha"] = float(omega)
    else:
        gains["beta"] = float(omega)
    for key, value in gains.items():
        resolved.setdefault(key, value)
    return resolved
