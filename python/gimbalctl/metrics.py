"""Performance metrics of a run, per axis.

The paper's Tables 2-5 cannot be time integrals (PID roll: IAE 492.2 with ISE 59.85, while over
5 s any signal has IAE ≤ sqrt(5·ISE) = 17.3); they are plain sums over the 5000 samples. Both
conventions are given here, labelled: ``iae``/``ise`` (time integrals, rectangle rule ``Σ · dt``
on the samples) and ``iae_sum``/``ise_sum`` (the paper's tables). The integrals are the primary
metrics: they do not change with the sample time, where the sums scale with the number of
samples. The sums are shown where the paper's tables are reproduced, and say so.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from .simulate import SimulationResult

Array = npt.NDArray[np.float64]

#: Metric name → (description, unit).
DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "iae_sum": ("Σ|e_k| over the samples (the paper's IAE of Tables 2 and 4)", "rad"),
    "ise_sum": ("Σe_k² over the samples (the paper's ISE of Tables 3 and 5)", "rad²"),
    "iae": ("∫|e|dt (rectangle rule)", "rad·s"),
    "ise": ("∫e²dt (rectangle rule)", "rad²·s"),
    "itae": ("∫t|e|dt (rectangle rule)", "rad·s²"),
    "rms": ("root mean square of e", "rad"),
    "max_error_settled": ("max |e| after the settling time (NaN if the run ended before)", "rad"),
    "effort": ("∫|u|dt", "N·m·s"),
    "peak_torque": ("max |u|", "N·m"),
    "chattering": ("Σ|u_k - u_(k-1)| over the run, the torque's total variation", "N·m"),
    "saturated_share": ("share of samples with the torque clipped by its limit", "1"),
}


#: The metrics of a results table (``gimbalctl run``), the time integrals first.
TABLE = (
    "iae",
    "ise",
    "rms",
    "max_error_settled",
    "peak_torque",
    "chattering",
    "iae_sum",
    "ise_sum",
)


def compute(
    time: Array,
    error: Array,
    torque: Array,
    settling_time: float = 1.0,
    saturated: npt.ArrayLike | None = None,
) -> dict[str, Array]:
    """Every metric for signal-major ``error`` and ``torque`` of shape ``(3, n)`` sampled at
    ``time`` (uniform step), and ``saturated`` (the same shape, bool: the torque limit clipped
    the axis; none clipped if not given). Returns metric name → array of 3 (roll, pitch, yaw).

    ``max_error_settled`` is taken over ``t ≥ settling_time``; it is NaN if no sample is that
    late (undefined rather than a flattering 0, as in the core's streaming metrics). A run without
    samples (it stopped at t = 0) has every metric 0 but that one.
    """
    time = np.asarray(time, dtype=float)
    error = np.atleast_2d(np.asarray(error, dtype=float))
    torque = np.atleast_2d(np.asarray(torque, dtype=float))
    if time.size == 0:
        empty = {name: np.zeros(error.shape[0]) for name in DESCRIPTIONS}
        return empty | {"max_error_settled": np.full(error.shape[0], np.nan)}
    dt = float(time[1] - time[0]) if time.size > 1 else 0.0
    abs_error = np.abs(error)
    settled = time >= settling_time
    max_settled = (
        abs_error[:, settled].max(axis=1) if settled.any() else np.full(error.shape[0], np.nan)
    )
    clipped = np.zeros(error.shape, dtype=bool) if saturated is None else np.asarray(saturated)
    return {
        "iae_sum": abs_error.sum(axis=1),
        "ise_sum": (error**2).sum(axis=1),
        "iae": abs_error.sum(axis=1) * dt,
        "ise": (error**2).sum(axis=1) * dt,
        "itae": (time * abs_error).sum(axis=1) * dt,
        "rms": np.sqrt((error**2).mean(axis=1)),
        "max_error_settled": max_settled,
        "effort": np.abs(torque).sum(axis=1) * dt,
        "peak_torque": np.abs(torque).max(axis=1),
        "chattering": np.abs(np.diff(torque, axis=1)).sum(axis=1),
        "saturated_share": clipped.sum(axis=1) / max(time.size, 1),
    }


def of_result(result: SimulationResult, settling_time: float = 1.0) -> dict[str, Array]:
    """:func:`compute` on a simulation result recorded whole (every sample, with ``error`` and
    ``torque``); otherwise the result's own ``metrics``, streamed over every sample in the run,
    when they were taken with this ``settling_time``.
    """
    whole = result.record_every == 1 and {"error", "torque"} <= result.signals.keys()
    if not whole:
        if settling_time != result.settling_time:
            raise ValueError(
                f"settling_time: this run's metrics were taken with {result.settling_time} s and "
                "it was not recorded whole; pass settling_time to simulate instead"
            )
        return dict(result.metrics)
    return compute(
        result.time,
        result.signals["error"],
        result.signals["torque"],
        settling_time,
        result.saturated,
    )
