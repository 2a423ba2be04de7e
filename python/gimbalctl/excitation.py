"""Excitation profiles for measuring and identifying a gimbal: a torque injected beside the
controller's command, or a reference, per axis, as a CSV to play on hardware or in simulation
(``loop.series``).

- ``chirp``: a logarithmic sweep from the band's low to its high frequency,
  ``A sin(2π f0 D (k^(t/D) - 1)/ln k)`` with ``k = f1/f0`` (the core's logarithmic chirp), the
  same on every named axis (one axis at a time tells them apart);
- ``multisine``: every line of the period within the band (the period is the duration over
  ``periods``; lines at multiples of ``1/period``), Schroeder phases for a low crest factor,
  scaled to the amplitude; several axes get interleaved lines, so each line excites one axis;
- ``prbs``: a maximum-length binary sequence of ±A (``scipy.signal.max_len_seq``), each bit held
  a whole number of samples so that the clock is at least 2.5 times the band's high frequency
  (the power is within 3 dB up to 0.44 of the clock), one period long enough to hold the band's
  low frequency (a shorter duration is refused); each axis its own shift.

Every sample is within ``±amplitude``. :func:`check` plays a torque profile in a scenario's
loop, injected beside a controller, and says whether the joints stay within a range and the
motor torque within its limit.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import ScenarioError
from .simulate import AXES

Array = npt.NDArray[np.float64]
KINDS = ("chirp", "multisine", "prbs")
QUANTITIES = ("torque", "reference")
#: Most samples a profile has (10⁷, as a run).
MAX_SAMPLES = 10_000_000


def _axes(axes: Sequence[str], source: str) -> list[int]:
    if not axes or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
        raise ScenarioError(source, f"axes: one or more of {', '.join(AXES)}, each once")
    return [AXES.index(a) for a in axes]


def profile(
    kind: str,
    *,
    duration: float,
    band: tuple[float, float],
    amplitude: float,
    axes: Sequence[str] = ("roll",),
    sample_time: float = 1e-3,
    periods: int = 4,
    source: str = "arguments",
) -> tuple[Array, Array]:
    """``(time (n,), values (n, 3))`` of ``kind`` (module docs), zero on the axes not named."""
    if kind not in KINDS:
        raise ScenarioError(source, f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    for name, value in (
        ("duration", duration),
        ("amplitude", amplitude),
        ("sample_time", sample_time),
    ):
        if not (isinstance(value, int | float) and 0 < value < math.inf):
            raise ScenarioError(source, f"{name}: must be a finite number > 0")
    low, high = band
    nyquist = 0.5 / sample_time
    if not 0 < low < high < nyquist:
        raise ScenarioError(
            source, f"band: must be 0 < low < high < half the sample rate ({nyquist:g} Hz)"
        )
    ratio = duration / sample_time
    if not ratio <= MAX_SAMPLES:
        raise ScenarioError(source, f"duration: over {MAX_SAMPLES} samples (MAX_SAMPLES)")
    n = round(ratio)
    if not 16 <= n <= MAX_SAMPLES:
        raise ScenarioError(source, f"duration: {n} samples; from 16 to {MAX_SAMPLES}")
    columns = _axes(axes, source)
    t = np.arange(n) * sample_time
    values = np.zeros((n, 3))
    if kind == "chirp":
        from scipy.signal import chirp

        sweep = amplitude * chirp(t, low, t[-1], high, method="logarithmic", phi=-90)
        for j in columns:
            values[:, j] = sweep
    elif kind == "multisine":
        values[:, columns] = _multisine(
            n, sample_time, band, amplitude, len(columns), periods, source
        )
    else:
        values[:, columns] = _prbs(n, sample_time, band, amplitude, len(columns), source)
    return np.asarray(t, dtype=float), values


def _multisine(
    n: int,
    dt: float,
    band: tuple[float, float],
    amplitude: float,
    count: int,
    periods: int,
    source: str,
) -> Array:
    if not (isinstance(periods, int) and 1 <= periods <= n // 16):
        raise ScenarioError(source, f"periods: must be an integer from 1 to {n // 16}")
    period = n // periods
    lines = np.arange(1, period // 2)
    f = lines / (period * dt)
    lines = lines[(f >= band[0]) & (f <= band[1])]
    if lines.size < count:
        raise ScenarioError(
            source,
            f"band: holds {lines.size} lines of the {period * dt:g} s period; each axis needs "
            "one (a longer duration or fewer periods)",
        )
    k = np.arange(period)
    out = np.zeros((n, count))
    for axis in range(count):
        mine = lines[axis::count]
        m = np.arange(1, mine.size + 1)
        phases = -np.pi * m * (m - 1) / mine.size
        one = np.cos(2 * np.pi * np.outer(k, mine) / period + phases).sum(axis=1)
        one *= amplitude / np.abs(one).max()
        out[:, axis] = np.resize(one, n)
    return out


def _prbs(
    n: int, dt: float, band: tuple[float, float], amplitude: float, count: int, source: str
) -> Array:
    from scipy.signal import max_len_seq

    # The clock at least 2.5 times the band's top: hold each bit a whole number of samples,
    # rounded down.
    hold = max(1, math.floor(1.0 / (2.5 * band[1] * dt)))
    bits = max(3, math.ceil(math.log2(1.0 / (band[0] * hold * dt) + 1)))
    if bits > 24:
        raise ScenarioError(source, "band: the low frequency needs a sequence over 2**24 bits")
    if n < hold * (2**bits - 1):
        raise ScenarioError(
            source,
            f"duration: shorter than one period of the sequence ({hold * (2**bits - 1) * dt:g} "
            "s), which the band's low frequency needs",
        )
    sequence = max_len_seq(bits)[0].astype(float) * 2 - 1
    out = np.zeros((n, count))
    for axis in range(count):
        shifted = np.roll(sequence, axis * sequence.size // max(count, 1))
        out[:, axis] = amplitude * np.resize(np.repeat(shifted, hold), n)
    return out


def write_csv(path: str | Path, time: Array, values: Array, quantity: str = "torque") -> None:
    """A header row ``time, <quantity>_roll, _pitch, _yaw``, then one row per sample."""
    if quantity not in QUANTITIES:
        raise ScenarioError("arguments", f"quantity: must be one of {', '.join(QUANTITIES)}")
    with Path(path).open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *(f"{quantity}_{a}" for a in AXES)])
        writer.writerows(np.column_stack([time, values]).tolist())


def check(
    scenario: Any,
    controller: str,
    time: Array,
    values: Array,
    *,
    joint_range: float = 0.5,
) -> dict[str, Any]:
    """The torque profile injected beside ``controller`` in ``scenario``'s loop (its reference
    and disturbance off): the largest |joint angle| (rad) and |motor torque| (N·m, the command
    plus the profile) per axis, and whether the run completed with the joints within
    ``joint_range``, the command unsaturated and the motor torque within the controller's
    torque limit (when it has one)."""
    from .simulate import simulate

    series = {"disturbance": {"time": time, "values": values, "interpolation": "hold"}}
    run = simulate(
        scenario,
        controller,
        reference={},
        disturbance={},
        series=series,
        duration=float(time[-1] + (time[1] - time[0])),
        record=("angles", "torque", "disturbance"),
    )
    peak_angle = np.abs(run.angles).max(axis=1)
    peak_torque = np.abs(run.torque + run.disturbance).max(axis=1)
    limit = scenario.controllers[controller].get("torque_limit")
    limits = np.broadcast_to(np.asarray(limit, dtype=float), 3) if limit is not None else None
    torque_within = limits is None or bool(np.all(peak_torque <= limits))
    within = run.stopped is None and bool(np.all(peak_angle <= joint_range)) and torque_within
    excited = np.abs(np.asarray(values)).max(axis=0) > 0
    return {
        "still": [a for a, e, p in zip(AXES, excited, peak_angle, strict=True) if e and p == 0],
        "completed": run.stopped is None,
        "stopped": run.stopped,
        "peak_angle": peak_angle.tolist(),
        "peak_torque": peak_torque.tolist(),
        "saturated": bool(run.saturated.any()),
        "within": within and not bool(run.saturated.any()),
    }


def describe(result: Mapping[str, Any], joint_range: float) -> str:
    """One line for :func:`check`'s result."""
    angles = ", ".join(f"{a:.3g}" for a in result["peak_angle"])
    torques = ", ".join(f"{v:.3g}" for v in result["peak_torque"])
    verdict = "within" if result["within"] else "NOT within"
    stopped = f" (stopped: {result['stopped']})" if result["stopped"] else ""
    still = (
        f"; {', '.join(result['still'])} never moved (static friction held it: a larger "
        "amplitude, or excite the reference)"
        if result["still"]
        else ""
    )
    return (
        f"{verdict} the joint range ±{joint_range:g} rad and the torque limit: peak joint angles "
        f"{angles} rad, peak motor torque {torques} N·m{stopped}{still}"
    )
