"""Step and frequency responses of one axis of the closed loop, on the nonlinear model.

- :func:`step_response`: the reference of one axis steps from 0 to ``amplitude`` at ``t = 0``
  (the other axes held at 0, no disturbance, no noise); :func:`step_info` gives
  python-control's ``step_info`` characteristics of the angle, with its names and definitions
  (rise time from 10 % to 90 % of the steady-state value, settling time to within 2 % of it),
  and the steady-state error.
- :func:`frequency_response`: a sine of ``amplitude`` at each frequency excites one axis, either
  as its reference (closed-loop gain and phase from reference to angle), as its disturbance
  torque (from disturbance to error, rad/(N·m)) or as the base's attitude on that axis (from
  base motion to the platform's attitude error, rad/rad: the isolation of a stabilizer, on a
  ``rigid_body`` plant); after the transient, gain and phase are fitted
  by least squares over whole periods (:func:`fit_sine`). Friction makes the loop nonlinear, so
  both depend on the amplitude, which the result states; the fit's residual says how far the
  response is from a sine.

Any controller :func:`gimbalctl.simulate` takes (a label, a table, a controller object) runs.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core
from .custom import ControllerObject
from .errors import ScenarioError
from .scenario import Scenario
from .simulate import AXES, SimulationResult, simulate

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Array = npt.NDArray[np.float64]
Controller = str | Mapping[str, Any] | ControllerObject | None

#: The characteristics of :func:`step_info`, in python-control's names, with their units
#: (``"ref"``: the unit of the response, rad here).
STEP_INFO: dict[str, str] = {
    "RiseTime": "s",
    "SettlingTime": "s",
    "SettlingMin": "ref",
    "SettlingMax": "ref",
    "Overshoot": "%",
    "Undershoot": "%",
    "Peak": "ref",
    "PeakTime": "s",
    "SteadyStateValue": "ref",
    "SteadyStateError": "ref",
}

#: The lowest gain :attr:`FrequencyResponse.gain_db` shows, dB (1e-10): an axis that did not
#: move at all (static friction above the excitation) shows here rather than as -inf.
GAIN_FLOOR_DB = -200.0

#: Default excitation amplitudes of :func:`frequency_response`: 0.05 rad on the reference,
#: 0.5 N·m on the disturbance (the attitude-locking disturbance; above the 0.06 N·m of static
#: friction, which holds an axis still under a smaller one), and 2° (0.0349 rad) of base motion.
AMPLITUDES = {"reference": 0.05, "disturbance": 0.5, "base": 0.0349}

#: Seconds at the end of a step response over which the steady-state error is read.
FINAL_WINDOW = 0.1
#: Default excitation frequencies of :func:`frequency_response`, Hz: 0.1 to 20 Hz, 30 points
#: (a step of 20 %, fine enough to resolve the peaks of the tuned loops near 5-8 Hz).
FREQUENCIES = tuple(float(f) for f in np.round(np.logspace(-1, math.log10(20.0), 30), 4))


def axis_index(axis: int | str) -> int:
    """0, 1, 2 for ``"roll"``, ``"pitch"``, ``"yaw"`` (or the index itself)."""
    if isinstance(axis, str) and axis in AXES:
        return AXES.index(axis)
    if isinstance(axis, int) and not isinstance(axis, bool) and 0 <= axis < 3:
        return axis
    raise ScenarioError("arguments", f"axis: must be one of {', '.join(AXES)} (or 0, 1, 2)")


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value < math.inf:
        raise ScenarioError("arguments", f"{name}: must be a finite number > 0")
    return float(value)


def step_info(
    time: npt.ArrayLike,
    output: npt.ArrayLike,
    *,
    final_value: float | None = None,
    reference: float | None = None,
    settling_threshold: float = 0.02,
    rise_time_limits: tuple[float, float] = (0.1, 0.9),
) -> dict[str, float | None]:
    """python-control's step characteristics of a response ``output`` starting from 0.

    ``final_value`` (``y∞``) defaults to the last sample. ``RiseTime``: from the first sample at
    ``rise_time_limits[0]·y∞`` or beyond to the first at ``rise_time_limits[1]·y∞``;
    ``SettlingTime``: the first time from which ``|y/y∞ - 1|`` stays below
    ``settling_threshold``; ``SettlingMin``/``SettlingMax``: extremes from the rise's end on
    (``y∞`` included); ``Overshoot``/``Undershoot``: percent of ``|y∞|`` beyond it or on the
    other side of 0; ``Peak``, ``PeakTime``: largest ``|y|`` and when. ``SteadyStateError`` is
    ``reference - y∞`` (``None`` without a reference). A characteristic that does not exist
    (never reached, never settled, ``y∞ = 0``) is ``None``.
    """
    t = np.asarray(time, dtype=float)
    y = np.asarray(output, dtype=float)
    final = float(y[-1]) if final_value is None else float(final_value)
    info: dict[str, float | None] = dict.fromkeys(STEP_INFO)
    if reference is not None:
        info["SteadyStateError"] = float(reference) - final
    peak = int(np.argmax(np.abs(y)))
    info["Peak"], info["PeakTime"] = float(abs(y[peak])), float(t[peak])
    info["SteadyStateValue"] = final
    if final == 0.0 or not math.isfinite(final):
        return info
    sign = math.copysign(1.0, final)
    low = np.flatnonzero(sign * (y - rise_time_limits[0] * final) >= 0)
    high = np.flatnonzero(sign * (y - rise_time_limits[1] * final) >= 0)
    if low.size and high.size:
        info["RiseTime"] = float(t[high[0]] - t[low[0]])
        after_rise = y[high[0] :]
        info["SettlingMin"] = float(min(after_rise.min(), final))
        info["SettlingMax"] = float(max(after_rise.max(), final))
    outside = np.flatnonzero(np.abs(y / final - 1.0) >= settling_threshold)
    settled = 0 if outside.size == 0 else int(outside[-1]) + 1
    if settled < t.size:
        info["SettlingTime"] = float(t[settled])
    beyond = float((sign * y).max()) - abs(final)
    info["Overshoot"] = 100.0 * beyond / abs(final) if beyond > 0 else 0.0
    other_side = float((sign * y).min())
    info["Undershoot"] = -100.0 * other_side / abs(final) if other_side < 0 else 0.0
    return info


@dataclass
class StepResponse:
    """The step response of one axis: ``time`` (s), the axis angle ``output`` (rad), the
    :func:`step_info` characteristics ``info`` and the whole run ``result``."""

    label: str
    axis: int
    amplitude: float
    time: Array
    output: Array
    info: dict[str, float | None]
    result: SimulationResult


def step_response(
    scenario: Scenario | None = None,
    controller: Controller = None,
    *,
    axis: int | str = "roll",
    amplitude: float = 0.1,
    duration: float = 2.0,
    final_window: float = FINAL_WINDOW,
    settling_threshold: float = 0.02,
    rise_time_limits: tuple[float, float] = (0.1, 0.9),
    torque_limit: float | Sequence[float] | None = None,
    plant: Mapping[str, Any] | None = None,
) -> StepResponse:
    """The reference of ``axis`` steps from 0 to ``amplitude`` rad at ``t = 0``, the other axes'
    references stay 0; the scenario's disturbance, base motion, recorded series and loop noise
    are off (its sensors stay). The steady-state value is
    the mean angle over the last ``final_window`` s of the ``duration`` s run (a controller
    that chatters has no single last value); :func:`step_info` does the rest. Arguments as
    for :func:`gimbalctl.simulate`. A run that stops early raises :class:`RunStoppedError`
    saying why."""
    index = axis_index(axis)
    amplitude = _positive("amplitude", amplitude)
    duration = _positive("duration", duration)
    if not 0 < _positive("final_window", final_window) < duration:
        raise ScenarioError("arguments", "final_window: must be > 0 and < duration")
    reference = [{"offset": amplitude if i == index else 0.0} for i in range(3)]
    result = simulate(
        scenario,
        controller,
        plant=plant,
        reference=reference,
        disturbance={},
        base_motion={},
        series={},
        noise={},
        duration=duration,
        torque_limit=torque_limit,
    )
    _check_complete(result)
    output = result.angles[index]
    final = float(output[result.time >= result.time[-1] - final_window].mean())
    info = step_info(
        result.time,
        output,
        final_value=final,
        reference=amplitude,
        settling_threshold=settling_threshold,
        rise_time_limits=rise_time_limits,
    )
    return StepResponse(result.label, index, amplitude, result.time, output, info, result)


class RunStoppedError(ValueError):
    """A response's run ended early (gimbal lock, a controller's rejected update)."""


def _check_complete(result: SimulationResult) -> None:
    if result.stopped is not None:
        raise RunStoppedError(f"controller {result.label}: the run stopped at {result.stopped}")


def fit_sine(time: npt.ArrayLike, signal: npt.ArrayLike, frequency: float) -> dict[str, float]:
    """Least-squares fit of ``signal ≈ amplitude·sin(2πf·t + phase) + offset``
    (``numpy.linalg.lstsq`` on the columns sin, cos, 1). Returns ``amplitude``, ``phase``
    (rad, in (-π, π]), ``offset`` and ``residual``, the RMS of what the fit leaves, relative to
    the fitted amplitude."""
    t = np.asarray(time, dtype=float)
    y = np.asarray(signal, dtype=float)
    w = 2.0 * math.pi * frequency
    columns = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, offset), *_ = np.linalg.lstsq(columns, y, rcond=None)
    amplitude = math.hypot(a, b)
    left = y - columns @ np.array([a, b, offset])
    # Relative to the amplitude; 0 for a constant signal (amplitude and remainder both 0).
    residual = float(np.sqrt(np.mean(left**2))) / max(amplitude, np.finfo(float).tiny)
    return {
        "amplitude": amplitude,
        "phase": math.atan2(b, a),
        "offset": float(offset),
        "residual": residual,
    }


Excitation = Literal["reference", "disturbance", "base"]


@dataclass
class FrequencyResponse:
    """Gain and phase of one axis at each excitation frequency.

    ``frequencies`` in Hz; ``gain`` in rad/rad (reference → angle, base → error) or rad/(N·m)
    (disturbance → error); ``phase`` in rad, unwrapped over the frequencies; ``residual`` as in
    :func:`fit_sine`. Measured with a sine of ``amplitude`` (rad or N·m) on ``excitation``.
    """

    label: str
    axis: int
    excitation: Excitation
    amplitude: float
    frequencies: Array
    gain: Array
    phase: Array
    residual: Array

    @property
    def gain_db(self) -> Array:
        """``20 log10(gain)``, dB; at least :data:`GAIN_FLOOR_DB` (a gain of 0: friction held
        the axis still)."""
        floor = 10.0 ** (GAIN_FLOOR_DB / 20.0)
        return np.asarray(20.0 * np.log10(np.maximum(self.gain, floor)))

    @property
    def phase_deg(self) -> Array:
        """Phase, degrees."""
        return np.degrees(self.phase)

    @property
    def unit(self) -> str:
        """Unit of the gain."""
        return "rad/(N·m)" if self.excitation == "disturbance" else "rad/rad"


def frequency_response(
    scenario: Scenario | None = None,
    controller: Controller = None,
    *,
    axis: int | str = "roll",
    amplitude: float | None = None,
    frequencies: Sequence[float] = FREQUENCIES,
    excitation: Excitation = "reference",
    settle_periods: int = 5,
    settle_time: float = 1.0,
    measure_periods: int = 5,
    torque_limit: float | Sequence[float] | None = None,
    plant: Mapping[str, Any] | None = None,
) -> FrequencyResponse:
    """One run per frequency ``f`` (Hz): ``amplitude·sin(2πf·t)`` as the reference of ``axis``
    (``excitation="reference"``, rad; the output is the angle), as its disturbance
    (``"disturbance"``, N·m as the scenario's plant reads it, reference 0; the output is the
    error) or as the base's attitude about it (``"base"``, rad, reference 0, on a plant with
    ``model = "rigid_body"``; the output is the platform's inertial attitude error);
    ``amplitude`` defaults to :data:`AMPLITUDES`. The other axes' references are 0,
    their disturbances, the base's motion (but for the excited axis with ``"base"``), the
    recorded series and the loop's noise off; the scenario's sensors (``loop.sensors``) stay,
    their noise included. Each run lasts ``max(settle_periods / f,
    settle_time)`` s plus ``measure_periods / f`` s, and the fit takes the samples of those last
    ``measure_periods`` whole periods. Frequencies must lie below half the sample rate."""
    index = axis_index(axis)
    if excitation not in AMPLITUDES:
        raise ScenarioError("arguments", "excitation: must be reference, disturbance or base")
    amplitude = _positive("amplitude", AMPLITUDES[excitation] if amplitude is None else amplitude)
    for name, count in (("settle_periods", settle_periods), ("measure_periods", measure_periods)):
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ScenarioError("arguments", f"{name}: must be an integer >= 1")
    settle_time = float(settle_time)
    if not 0 <= settle_time < math.inf:
        raise ScenarioError("arguments", "settle_time: must be a finite number >= 0 (s)")
    default_step = _core.defaults()["loop"]["sample_time"]
    sample_time = float((scenario.loop if scenario else {}).get("sample_time", default_step))
    values = [_positive("frequencies[]", f) for f in frequencies]
    if not values:
        raise ScenarioError("arguments", "frequencies: must hold at least one frequency")
    nyquist = 0.5 / sample_time
    if max(values) >= nyquist:
        raise ScenarioError(
            "arguments", f"frequencies: must be below half the sample rate, {nyquist:g} Hz"
        )
    gains, phases, residuals, label = [], [], [], ""
    for f in values:
        sine = {"terms": [[amplitude, f]]}
        signal = [sine if i == index else {} for i in range(3)]
        measure = measure_periods / f
        result = simulate(
            scenario,
            controller,
            plant=plant,
            reference=signal if excitation == "reference" else {},
            disturbance=signal if excitation == "disturbance" else {},
            base_motion=signal if excitation == "base" else {},
            series={},
            noise={},
            duration=max(settle_periods / f, settle_time) + measure,
            torque_limit=torque_limit,
        )
        _check_complete(result)
        label = result.label
        samples = max(round(measure / sample_time), 3)
        output = result.angles if excitation == "reference" else result.error
        fit = fit_sine(result.time[-samples:], output[index, -samples:], f)
        gains.append(fit["amplitude"] / amplitude)
        phases.append(fit["phase"])
        residuals.append(fit["residual"])
    return FrequencyResponse(
        label,
        index,
        excitation,
        amplitude,
        np.array(values),
        np.array(gains),
        np.unwrap(np.array(phases)),
        np.array(residuals),
    )


def plot_steps(responses: Sequence[StepResponse]) -> tuple[Figure, Any]:
    """The angle of each response against time, the step reference dashed."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    if responses:
        first = responses[0]
        ax.step([0, first.time[-1]], [first.amplitude] * 2, "k--", lw=1.0, label="reference")
        ax.set_title(f"step of {first.amplitude:g} rad on {AXES[first.axis]}")
    for r in responses:
        ax.plot(r.time, r.output, lw=1.0, label=r.label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("angle [rad]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    return fig, ax


def plot_bode(responses: Sequence[FrequencyResponse]) -> tuple[Figure, Any]:
    """Bode plot: gain (dB) and phase (degrees) against frequency, one line per response."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 6), layout="constrained")
    gain_ax, phase_ax = fig.subplots(2, 1, sharex=True)
    for r in responses:
        gain_ax.semilogx(r.frequencies, r.gain_db, "o-", ms=3, lw=1.0, label=r.label)
        phase_ax.semilogx(r.frequencies, r.phase_deg, "o-", ms=3, lw=1.0, label=r.label)
    if responses:
        first = responses[0]
        unit = "N·m" if first.excitation == "disturbance" else "rad"
        output = "angle" if first.excitation == "reference" else "error"
        gain_ax.set_title(
            f"{first.excitation} → {output} on {AXES[first.axis]}, "
            f"sine of {first.amplitude:g} {unit}"
        )
        gain_ax.set_ylabel(f"gain [dB of {first.unit}]")
    phase_ax.set_ylabel("phase [deg]")
    phase_ax.set_xlabel("frequency [Hz]")
    for ax in (gain_ax, phase_ax):
        ax.grid(alpha=0.3, which="both")
    gain_ax.legend(loc="best", fontsize=8)
    return fig, (gain_ax, phase_ax)


def write_steps_csv(responses: Sequence[StepResponse], path: Path) -> None:
    """One row per controller: its step characteristics (units in the header)."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        unit = {"ref": "rad"}
        writer.writerow(["controller", *(f"{k} [{unit.get(u, u)}]" for k, u in STEP_INFO.items())])
        for r in responses:
            writer.writerow([r.label, *("" if v is None else repr(v) for v in r.info.values())])


def write_bode_csv(responses: Sequence[FrequencyResponse], path: Path) -> None:
    """One row per controller and frequency (units in the header)."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        unit = responses[0].unit if responses else ""
        writer.writerow(
            [
                "controller",
                "frequency [Hz]",
                f"gain [{unit}]",
                "gain [dB]",
                "phase [deg]",
                "fit residual [1]",
            ]
        )
        for r in responses:
            for row in zip(r.frequencies, r.gain, r.gain_db, r.phase_deg, r.residual, strict=True):
                writer.writerow([r.label, *(repr(float(v)) for v in row)])
