"""Frequency responses measured from logs, as an engineer measures them on a gimbal: an
excitation is injected (a chirp or multisine torque or reference), the signals are logged at
the sample rate, and a response is the ratio of cross spectra with the excitation
(``scipy.signal.csd``), which stays unbiased where the loop feeds the measured signals back:

- :func:`estimate`: ``H = S_ey / S_eu`` for a response ``u → y`` measured with the excitation
  ``e`` (``u = e``: the H1 estimate ``S_uy / S_uu``), with the coherence of ``e`` and ``y``
  (``scipy.signal.coherence``): 1 where ``y`` is all response to ``e``, lower where noise,
  nonlinearity or a limit cycle adds to it.
- :func:`loop_gain`: with a torque ``d`` injected beside the controller's command ``c`` (the
  motor then gets ``v = c + d``), the loop transfer function ``L = -S_dc / S_dv`` (``c = -L v``).
- :class:`MeasuredResponse` converts to python-control's ``FrequencyResponseData``
  (:meth:`MeasuredResponse.to_control`), and :func:`margins` reads its gain and phase margins
  and crossovers with ``control.stability_margins``.

The frequencies kept are those where the excitation's power is at least :data:`POWER_FLOOR`
of its largest and the coherence at least ``min_coherence``: with the default Hann windows
that includes the bins its leakage reaches; a periodic multisine with segments of whole
periods and ``window="boxcar"`` keeps exactly its lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import ScenarioError
from .logs import read_columns, uniform_step

Array = npt.NDArray[np.float64]

#: A frequency is kept where the excitation's power is at least this fraction of its largest.
POWER_FLOOR = 1e-6


@dataclass
class MeasuredResponse:
    """A measured response at ``frequencies`` (Hz): ``response`` (complex, output per input)
    and the ``coherence`` of the excitation with the output there."""

    frequencies: Array
    response: npt.NDArray[np.complex128]
    coherence: Array
    label: str = ""

    @property
    def gain_db(self) -> Array:
        """``20 log10 |H|``, dB."""
        return np.asarray(20.0 * np.log10(np.maximum(np.abs(self.response), 1e-300)))

    @property
    def phase_deg(self) -> Array:
        """Phase, degrees, unwrapped over the frequencies."""
        return np.degrees(np.unwrap(np.angle(self.response)))

    def to_control(self) -> Any:
        """The response as a ``control.FrequencyResponseData`` (frequencies in rad/s)."""
        from .interop import _require

        control = _require("control", "control", "MeasuredResponse.to_control")
        return control.frd(self.response, 2.0 * math.pi * self.frequencies)


def _sample_time(time: npt.ArrayLike, source: str) -> float:
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 16:
        raise ScenarioError(source, "time: at least 16 samples of shape (n,) are needed")
    return uniform_step(t, source, lambda row: f"time: row {row}")


def _signal(values: npt.ArrayLike, n: int, name: str, source: str) -> Array:
    x = np.asarray(values, dtype=float)
    if x.shape != (n,):
        raise ScenarioError(source, f"{name}: must have shape ({n},), has {x.shape}")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ScenarioError(source, f"{name}: row {int(bad[0])}: {x[bad[0]]} is not finite")
    return x


def estimate(
    time: npt.ArrayLike,
    excitation: npt.ArrayLike,
    output: npt.ArrayLike,
    input: npt.ArrayLike | None = None,
    *,
    segment: int | None = None,
    window: str = "hann",
    min_coherence: float = 0.0,
    label: str = "",
    source: str = "arguments",
) -> MeasuredResponse:
    """The response ``input → output`` measured with ``excitation`` (default ``input`` is the
    excitation itself), all sampled at ``time`` (uniform), from cross spectra over segments of
    ``segment`` samples (default: the whole log in 8 segments) with ``window``. For a periodic
    multisine, a segment of whole periods and ``window="boxcar"`` make it exact at the excited
    frequencies."""
    t = np.asarray(time, dtype=float)
    dt = _sample_time(t, source)
    n = t.size
    e = _signal(excitation, n, "excitation", source)
    y = _signal(output, n, "output", source)
    u = e if input is None else _signal(input, n, "input", source)
    if not 0.0 <= min_coherence <= 1.0:
        raise ScenarioError(source, "min_coherence: must be in [0, 1]")
    from scipy import signal

    nperseg = segment or max(16, n // 8)
    if not 16 <= nperseg <= n:
        raise ScenarioError(source, f"segment: must be in [16, {n}] samples")
    fs = 1.0 / dt
    kwargs = {"fs": fs, "nperseg": nperseg, "window": window, "detrend": False}
    f, s_ey = signal.csd(e, y, **kwargs)
    _, s_eu = signal.csd(e, u, **kwargs)
    _, s_ee = signal.welch(e, **kwargs)
    _, coherence = signal.coherence(e, y, **kwargs)
    keep = (s_ee >= POWER_FLOOR * s_ee.max()) & (f > 0) & (np.abs(s_eu) > 0)
    keep &= coherence >= min_coherence
    return MeasuredResponse(
        np.asarray(f[keep]),
        np.asarray(s_ey[keep] / s_eu[keep]),
        np.asarray(coherence[keep]),
        label,
    )


def loop_gain(
    time: npt.ArrayLike,
    injected: npt.ArrayLike,
    command: npt.ArrayLike,
    **options: Any,
) -> MeasuredResponse:
    """``L = -S_dc / S_dv`` from a torque ``injected`` beside the controller's ``command``
    (``v = command + injected`` reaches the motor): the loop transfer function a margin is read
    from. ``options`` as for :func:`estimate`."""
    d = np.asarray(injected, dtype=float)
    c = np.asarray(command, dtype=float)
    if c.shape != d.shape:
        raise ScenarioError(
            options.get("source", "arguments"), "command: must have the shape of injected"
        )
    measured = estimate(time, d, -c, c + d, **options)
    return measured


def from_log(
    path: str | Path,
    excitation: str,
    output: str | None = None,
    input: str | None = None,
    *,
    command: str | None = None,
    time: str = "time",
    **options: Any,
) -> MeasuredResponse:
    """A response from the columns of a CSV log (a header row; the units row of
    ``SimulationResult.to_csv`` is skipped): the loop gain with ``command`` (the controller's
    torque beside the injected ``excitation``, :func:`loop_gain`), else ``input → output``
    measured with ``excitation`` (:func:`estimate`). Errors name the file and the column."""
    file = Path(path)
    source = str(file)
    wanted = [time, excitation, *(c for c in (output, input, command) if c is not None)]
    if command is not None and input is not None:
        raise ScenarioError("arguments", "input: not with command (the loop gain has its own)")
    columns = read_columns(file, wanted, time)
    options = {"label": file.stem, "source": source, **options}
    if command is not None:
        return loop_gain(columns[time], columns[excitation], columns[command], **options)
    if output is None:
        raise ScenarioError("arguments", "output: needed without command (the response's output)")
    through = None if input is None else columns[input]
    return estimate(columns[time], columns[excitation], columns[output], through, **options)


def margins(response: MeasuredResponse) -> dict[str, float]:
    """Gain margin (dB), phase margin (degrees) and the frequencies where they are read (Hz),
    by ``control.stability_margins`` on the response's ``FrequencyResponseData``; ``inf`` where
    the response does not cross (no gain or phase crossover within its frequencies)."""
    from .interop import _require

    control = _require("control", "control", "margins")
    if response.frequencies.size < 2:
        raise ScenarioError(
            response.label or "arguments",
            f"margins: {response.frequencies.size} excited frequencies; at least 2 are needed "
            "(a multisine or chirp across the crossover)",
        )
    gm, pm, _, phase_crossover, gain_crossover, _ = control.stability_margins(response.to_control())
    to_hz = 1.0 / (2.0 * math.pi)
    return {
        "gain_margin_db": float(20.0 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else math.inf,
        "phase_margin_deg": float(pm) if np.isfinite(pm) else math.inf,
        "phase_crossover_hz": float(phase_crossover) * to_hz
        if np.isfinite(phase_crossover)
        else math.nan,
        "gain_crossover_hz": float(gain_crossover) * to_hz
        if np.isfinite(gain_crossover)
        else math.nan,
    }
