"""Logs read for measurement and identification: named columns of a CSV file (a header row; the
units row that ``SimulationResult.to_csv`` writes is skipped), every wanted column present and
finite, the time column uniformly sampled. Errors name the file, the column and its line."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .errors import ScenarioError

Array = npt.NDArray[np.float64]

#: Largest relative deviation of a sample interval from the log's median that counts as uniform
#: sampling (timestamps with jitter of a thousandth of a sample pass).
UNIFORM_TOLERANCE = 1e-3
#: Largest log read, bytes (1 GiB), checked before it is read.
MAX_LOG_BYTES = 1 << 30


def uniform_step(time: Array, source: str, where: Callable[[int], str]) -> float:
    """The sample time (the median step) of finite, increasing, uniformly sampled ``time``, or
    a :class:`ScenarioError` naming the place of the first bad row as ``where(row)`` says."""
    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise ScenarioError(source, f"{where(int(bad[0]))}: {time[bad[0]]} is not finite")
    steps = np.diff(time)
    dt = float(np.median(steps)) if steps.size else 0.0
    if not dt > 0:
        raise ScenarioError(source, f"{where(min(1, time.size - 1))}: the time must increase")
    uneven = np.flatnonzero(~(np.abs(steps - dt) <= UNIFORM_TOLERANCE * dt))
    if uneven.size:
        raise ScenarioError(
            source,
            f"{where(int(uneven[0]) + 1)}: the step {steps[uneven[0]]:g} s is not the log's "
            f"sample time {dt:g} s (uniform sampling is needed)",
        )
    return dt


def read_columns(path: str | Path, wanted: Sequence[str], time: str = "time") -> dict[str, Array]:
    """The ``wanted`` columns (``time`` among them) of the CSV log at ``path``, the time
    uniformly sampled (:func:`uniform_step`)."""
    from .series import csv_columns

    file = Path(path)
    source = str(file)
    try:
        if file.stat().st_size > MAX_LOG_BYTES:
            raise ScenarioError(source, f"the log is over {MAX_LOG_BYTES} bytes")
        columns, lines = csv_columns(file, source, "log", units_row=True, wanted=list(wanted))
    except OSError as error:
        raise ScenarioError(source, f"cannot read the log: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise ScenarioError(source, "the log is not UTF-8 text") from None
    for name in wanted:
        if name not in columns:
            raise ScenarioError(source, f"no column {name!r} in the log's header")
        bad = np.flatnonzero(~np.isfinite(columns[name]))
        if bad.size:
            line = lines[int(bad[0])]
            raise ScenarioError(source, f"column {name!r} line {line}: not a finite number")
    if columns[time].size > 1:
        uniform_step(columns[time], source, lambda row: f"column {time!r} line {lines[row]}")
    return columns
