"""Scenario variants of ``gimbalctl tune``: the tuning set, the held-out set, and the torque
variation budget derived from the ideal feedforward torque of a variant."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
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
#: Plants drawn around an identified scenario's in its tuning set, and the seed of the draws.
IDENTIFIED_VARIANTS = 4
IDENTIFIED_SEED = 0
#: Sensor noise of the noise variant (uniform, seeded by the scenario): 1e-4 rad on angles, the
#: step of a 16-bit encoder, and 1e-3 rad/s on rates, the order of a good MEMS gyro's noise over
#: the 500 Hz band of a 1 kHz loop.
SENSOR_NOISE = {"angle_amplitude": 1e-4, "rate_amplitude": 1e-3}
#: Seeds of the noise variants: one realisation alone would set the score by its luck.
NOISE_SEEDS = (1, 2, 3)
#: Bandwidth of the reference design whose noise torque a noise variant's budget allows, rad/s:
#: the project's default PID (``PidParams::DEFAULT_BANDWIDTH``, pole placement on the axis
#: inertias, derivative of the measured angle through a filter of 1/(10 ω)).
NOISE_REFERENCE_BANDWIDTH = 20.0
#: Samples of the seeded NumPy run that gives the reference design's mean |Δu| per sample under
#: noise (relative standard error about 0.3 %).
NOISE_REFERENCE_SAMPLES = 100_000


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
    noise: Mapping[str, float] | None = SENSOR_NOISE,
    seeds: Sequence[int] = NOISE_SEEDS,
) -> list[Variant]:
    """The default tuning set: nominal, plant inertia ×(1 ± ``spread``) with the controllers'
    model unchanged (for an identified scenario, :func:`identified_variants` instead), and
    sensor ``noise`` on the measured angles and rates, one variant per noise seed
    (``noise=None``: no noise variants)."""
    plant, loop = scenario.plant, scenario.loop
    out = [Variant("nominal", plant, loop)]
    if scenario.identification.get("parameters"):
        out += identified_variants(scenario, spread)
    else:
        out += [
            Variant(f"inertia +{spread:.0%}", scaled_inertia(plant, 1 + spread), loop),
            Variant(f"inertia -{spread:.0%}", scaled_inertia(plant, 1 - spread), loop),
        ]
    for seed in seeds:
        if noise is None:
            break
        noisy = copy.deepcopy(loop)
        noisy["noise"] = {**noisy.get("noise", {}), **noise, "seed": int(seed)}
        out.append(Variant(f"sensor noise, seed {seed}", plant, noisy))
    return out


def identified_variants(
    scenario: Scenario, spread: float = INERTIA_SPREAD, count: int = IDENTIFIED_VARIANTS
) -> list[Variant]:
    """``count`` plants drawn around an identified scenario's (its ``[identification]`` table):
    every parameter with a standard error moves by it times a normal draw clipped to ±2 (each
    on its own: the table keeps no correlations); every inertia the fit tried and could not
    identify by a uniform draw within ±``spread``; inertias it did not try (with the paper's
    model, those that enter only through a difference or not at all) and fixed ones stay; the
    Coulomb level stays at most the static one. Seeded (:data:`IDENTIFIED_SEED`): the same
    variants each time."""
    from .ident_data import INERTIAS, plant_with, values_of

    rng = np.random.default_rng(IDENTIFIED_SEED)
    parameters = scenario.identification["parameters"]
    nominal = values_of(scenario.plant)
    out = []
    for k in range(count):
        values = dict(nominal)
        for name in sorted(parameters):
            entry = parameters[name]
            if "standard_error" in entry:
                draw = float(np.clip(rng.standard_normal(), -2.0, 2.0))
                values[name] = max(nominal[name] + draw * float(entry["standard_error"]), 0.0)
            elif name in INERTIAS and entry.get("reason") != "fixed":
                values[name] = nominal[name] * (1.0 + spread * float(rng.uniform(-1.0, 1.0)))
        for axis in ("roll", "pitch", "yaw"):
            static = values[f"max_static.{axis}"]
            values[f"coulomb.{axis}"] = min(values[f"coulomb.{axis}"], static)
        variant = plant_with(scenario.plant, values)
        out.append(Variant(f"identified plant, draw {k + 1}", variant, scenario.loop))
    return out


def feedforward_torque(plant: Mapping[str, Any], loop: Mapping[str, Any]) -> Array:
    """The torque that makes the plant follow the reference exactly, ``(3, n)``, N·m.

    The plant is affine in the torque while it slides, so with ``a0`` its acceleration on the
    reference state under zero motor torque (friction and disturbance included), the torque
    is ``G(xd) (ẍd - a0)`` (eq. 10). ``ẍd`` is the central difference of the exact ``ẋd``.
    Where static friction would hold an axis at zero torque, ``a0`` is zero there and the
    holding torque is left out (a few samples around each reversal of the reference)."""
    base = loop.get("base_motion") or (loop.get("series") or {}).get("base_motion")
    if base:
        # The paper's G(xd) is no inverse of a moving base's dynamics.
        raise ValueError(
            "feedforward torque: the variation budget is the ideal feedforward on a still base; "
            "a moving base (loop.base_motion, loop.series.base_motion) cannot be tuned on yet"
        )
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


def noise_variation(variant: Variant, bandwidth: float = NOISE_REFERENCE_BANDWIDTH) -> Array:
    """The torque variation ``Σ|Δu|`` per axis that the variant's angle noise alone forces
    through the reference design (the default PID at ``bandwidth``), N·m: its mean ``|Δu|`` per
    sample, from a seeded NumPy run of the PID's own recurrences (``pid.rs``) on
    :data:`NOISE_REFERENCE_SAMPLES` noise samples, times the variant's sample intervals. Zero
    without angle noise. The reference design differentiates the measured angle, so the rate
    noise does not reach it."""
    from scipy.signal import lfilter

    defaults = _core.defaults()["loop"]
    noise = {**defaults["noise"], **variant.loop.get("noise", {})}
    amplitude = float(noise["angle_amplitude"])
    if amplitude == 0.0:
        return np.zeros(3)
    dt = float(variant.loop.get("sample_time", defaults["sample_time"]))
    duration = float(variant.loop.get("duration", defaults["duration"]))
    intervals = max(math.ceil(duration / dt - 1e-9) - 1, 0)
    inertia = np.diag(
        _core.dynamics([0.0] * 3, [0.0] * 3, platform=variant.plant.get("platform"))["G"]
    )
    rng = np.random.default_rng(0)
    shape = (3, NOISE_REFERENCE_SAMPLES)
    if noise["kind"] == "gaussian":
        samples = rng.normal(0.0, amplitude, shape)
    else:
        samples = rng.uniform(-amplitude, amplitude, shape)
    w = bandwidth
    tau = 1.0 / (10.0 * w)
    out = np.empty(3)
    for axis in range(3):
        kp, ki, kd = 3.0 * inertia[axis] * w * w, inertia[axis] * w**3, 3.0 * inertia[axis] * w
        measured = -samples[axis]  # the error and the differentiated signal, reference at 0
        # D_k = τ/(τ+dt) D_(k-1) + kd/(τ+dt) (s_k - s_(k-1)), the filter of pid.rs.
        gain = kd / (tau + dt)
        derivative = lfilter([gain, -gain], [1.0, -tau / (tau + dt)], measured)
        torque = kp * measured + np.cumsum(ki * dt * measured) + derivative
        out[axis] = np.abs(np.diff(torque[100:])).mean() * intervals
    return out


def variation_budget(variant: Variant, factor: float = VARIATION_FACTOR) -> Array:
    """Allowed ``Σ|u_k - u_(k-1)|`` per axis on ``variant``: ``factor`` times that of its
    feedforward torque (at least 1e-3 N·m, for a reference and disturbance that stand still),
    plus, under sensor noise, what the noise alone forces through the reference design
    (:func:`noise_variation`): the feedforward's variation is computed without noise, and a
    controller that tracks as the reference design does cannot avoid passing the noise on."""
    return budget_of(feedforward_variation(variant), noise_variation(variant), factor)


def feedforward_variation(variant: Variant) -> Array:
    """``Σ|Δu|`` per axis of the variant's feedforward torque (:func:`feedforward_torque`)."""
    torque = feedforward_torque(variant.plant, variant.loop)
    return np.asarray(np.abs(np.diff(torque, axis=1)).sum(axis=1))


def budget_of(feedforward: Array, noise: Array, factor: float) -> Array:
    """The rule of :func:`variation_budget` from its two parts, for another ``factor``."""
    return np.asarray(np.maximum(factor * np.asarray(feedforward), 1e-3) + np.asarray(noise))


def held_out_variants(
    scenario: Scenario, spread: float = INERTIA_SPREAD, locking: Scenario | None = None
) -> list[Variant]:
    """The default held-out set, none of it used in tuning: section 5.3's attitude locking
    (``locking``, default the bundled scenario), the tuning scenario with the reference
    ``0.5 sin(2πt)``, and attitude locking with every plant inertia ×(1 ± ``spread``), the
    model unchanged. An identified scenario's attitude locking runs on its own plant."""
    from .scenario import bundled_dir, load

    locking = locking or load(bundled_dir() / "attitude_locking.toml")
    plant = scenario.plant if scenario.identification else locking.plant
    faster = copy.deepcopy(scenario.loop)
    faster["reference"] = {"terms": [[0.5, 1.0]]}
    return [
        Variant("attitude locking", plant, locking.loop),
        Variant("reference 0.5 sin(2πt)", scenario.plant, faster),
        Variant(
            f"attitude locking, inertia +{spread:.0%}",
            scaled_inertia(plant, 1 + spread),
            locking.loop,
        ),
        Variant(
            f"attitude locking, inertia -{spread:.0%}",
            scaled_inertia(plant, 1 - spread),
            locking.loop,
        ),
    ]
