"""Scenario variants of ``gimbalctl tune``: the tuning set, the held-out set, and the torque
variation budget derived from the ideal feedforward torque of a variant."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .scenario import Scenario

Array = npt.NDArray[np.float64]

#: Allowed total variation of the torque per axis, as a multiple of the ideal feedforward
#: torque's (sine tracking: 26 N·m per axis, so 78 N·m; the paper's NNFTSMC uses 27-52).
VARIATION_FACTOR = 3.0
#: Relative change of every plant inertia in the inertia variants (the controllers' model stays).
INERTIA_SPREAD = 0.2
#: Sensor noise of the noise variant (uniform, seeded by the scenario): 1e-4 rad on angles, the
#: step of a 16-bit encoder, and 1e-3 rad/s on rates, the order of a good MEMS gyro's noise over
#: the 500 Hz band of a 1 kHz loop.
SENSOR_NOISE = {"angle_amplitude": 1e-4, "rate_amplitude": 1e-3}


@dataclass(frozen=True)
class Variant:
    """One scenario variant: a name and the plant and loop tables it runs."""

    name: str
    plant: dict[str, Any]
    loop: dict[str, Any]

    def table(self) -> dict[str, Any]:
        """The variant as ``_core.batch_gains`` takes it."""
        return {"plant": self.plant, "loop": self.loop}


def scaled_inertia(plant: Mapping[str, Any], factor: float) -> dict[str, Any]:
    """The plant table with every frame inertia times ``factor`` (the controllers' own model,
    in their tables, stays as it is)."""
    defaults = _core.defaults()["plant"]["platform"]
    platform = dict(plant.get("platform", {}))
    for key in ("roll_inertia", "pitch_inertia", "yaw_inertia"):
        value = np.broadcast_to(np.asarray(platform.get(key, defaults[key]), dtype=float), (3,))
        platform[key] = (value * factor).tolist()
    return {**copy.deepcopy(dict(plant)), "platform": platform}


def tuning_variants(
    scenario: Scenario,
    spread: float = INERTIA_SPREAD,
    noise: Mapping[str, float] = SENSOR_NOISE,
) -> list[Variant]:
    """The default tuning set: nominal, plant inertia ×(1 ± ``spread``) with the controllers'
    model unchanged, and sensor ``noise`` on the measured angles and rates."""
    plant, loop = scenario.plant, scenario.loop
    noisy = copy.deepcopy(loop)
    noisy["noise"] = {**noisy.get("noise", {}), **noise}
    return [
        Variant("nominal", plant, loop),
        Variant(f"inertia +{spread:.0%}", scaled_inertia(plant, 1 + spread), loop),
        Variant(f"inertia -{spread:.0%}", scaled_inertia(plant, 1 - spread), loop),
        Variant("sensor noise", plant, noisy),
    ]


def feedforward_torque(plant: Mapping[str, Any], loop: Mapping[str, Any]) -> Array:
    """The torque that makes the plant follow the reference exactly, ``(3, n)``, N·m.

    The plant is affine in the torque while it slides, so with ``a0`` its acceleration on the
    reference state under zero motor torque (friction and disturbance included), the torque
    is ``G(xd) (ẍd - a0)`` (eq. 10). ``ẍd`` is the central difference of the exact ``ẋd``.
    Where static friction would hold an axis at zero torque, ``a0`` is zero there and the
    holding torque is left out (a few samples around each reversal of the reference)."""
    # Any run yields the reference and disturbance signals; a zero-gain controller on a plant a
    # million times heavier barely moves, so it never stops at gimbal lock before the end.
    heavy = scaled_inertia(plant, 1e6)
    raw = _core.simulate({"kind": "pid", "kp": 0.0, "ki": 0.0, "kd": 0.0}, loop, heavy)
    if raw["stopped"] is not None:
        raise ValueError(f"feedforward torque: the signal run stopped at {raw['stopped']}")
    angles, rates, disturbance = raw["reference"], raw["reference_rate"], raw["disturbance"]
    dt = float(raw["time"][1] - raw["time"][0]) if raw["time"].size > 1 else 1.0
    accelerations = np.gradient(rates, dt, axis=1) if rates.shape[1] > 1 else np.zeros_like(rates)
    platform = plant.get("platform")
    torque = np.empty_like(angles)
    for k in range(angles.shape[1]):
        x, v = angles[:, k].tolist(), rates[:, k].tolist()
        free = _core.derivative(x, v, [0.0] * 3, disturbance[:, k].tolist(), plant=dict(plant))
        inertia = _core.dynamics(x, v, platform=platform)["G"]
        torque[:, k] = inertia @ (accelerations[:, k] - free["rates"])
    return np.asarray(torque)


def variation_budget(variant: Variant, factor: float = VARIATION_FACTOR) -> Array:
    """Allowed ``Σ|u_k - u_(k-1)|`` per axis on ``variant``: ``factor`` times that of its
    feedforward torque (at least 1e-3 N·m, for a reference and disturbance that stand still)."""
    torque = feedforward_torque(variant.plant, variant.loop)
    variation = np.abs(np.diff(torque, axis=1)).sum(axis=1)
    return np.asarray(np.maximum(factor * variation, 1e-3))


def held_out_variants(
    scenario: Scenario, spread: float = INERTIA_SPREAD, locking: Scenario | None = None
) -> list[Variant]:
    """The default held-out set, none of it used in tuning: section 5.3's attitude locking
    (``locking``, default the bundled scenario), the tuning scenario with the reference
    ``0.5 sin(2πt)``, and attitude locking with every plant inertia ×(1 ± ``spread``), the
    model unchanged."""
    from .scenario import bundled_dir, load

    locking = locking or load(bundled_dir() / "attitude_locking.toml")
    faster = copy.deepcopy(scenario.loop)
    faster["reference"] = {"terms": [[0.5, 1.0]]}
    return [
        Variant("attitude locking", locking.plant, locking.loop),
        Variant("reference 0.5 sin(2πt)", scenario.plant, faster),
        Variant(
            f"attitude locking, inertia +{spread:.0%}",
            scaled_inertia(locking.plant, 1 + spread),
            locking.loop,
        ),
        Variant(
            f"attitude locking, inertia -{spread:.0%}",
            scaled_inertia(locking.plant, 1 - spread),
            locking.loop,
        ),
    ]
