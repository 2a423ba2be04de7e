"""Recorded signals: the loop's ``series`` table, a recorded reference, disturbance or base
motion added to the parametric signals, read from a CSV or NPZ file or given as arrays.

``[loop.series.<signal>]`` with ``<signal>`` one of :data:`SIGNALS` holds either ``path`` (a CSV
file with a header row, or an NPZ file, relative to the scenario's folder), ``time`` (the name of
the time column, default ``"time"``) and ``columns`` (three names, roll, pitch, yaw; one name is
used on every axis), or, from Python, ``time`` and ``values`` as arrays (``(n,)`` and ``(n, 3)``
or ``(n,)``); and ``interpolation``, ``"linear"`` (default) or ``"hold"``. The core adds the
series, read between its samples as said, to the signal's sine terms and profile (before its first
sample: its first value; after its last: its last value). Recorded signals run in
:func:`gimbalctl.simulate`, not in batches (Monte Carlo, tuning).

A series must have at least :data:`MIN_SAMPLES` samples and at most :data:`MAX_SAMPLES`, its times
finite and strictly increasing, its values finite: anything else is a :class:`ScenarioError`
naming the file (or ``arguments``), the field, the column and the row.
"""

from __future__ import annotations

import csv
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import ScenarioError

#: The signals a series can be added to.
SIGNALS = ("reference", "disturbance", "base_motion")
#: Keys of one series table.
KEYS = ("path", "time", "columns", "values", "interpolation")
INTERPOLATIONS = ("linear", "hold")
MIN_SAMPLES = 2
#: Most samples of one series: 10⁷, as many as a run has at most.
MAX_SAMPLES = 10_000_000
#: Largest series file read, bytes (1 GiB), checked before it is read.
MAX_FILE_BYTES = 1 << 30

Array = npt.NDArray[np.float64]


def csv_columns(
    path: Path,
    source: str,
    field: str,
    units_row: bool = False,
    wanted: Sequence[str] | None = None,
) -> tuple[dict[str, Array], list[int]]:
    """The columns of a CSV file with a header row, by name, as floats (only ``wanted`` ones,
    if given; the others are not parsed); with ``units_row``, a second row without a number in
    it (the units row of ``SimulationResult.to_csv``) is skipped, and blank lines always.
    Errors name the file's line (``csv``'s own count, right across quoted line breaks); the
    file line of each sample is returned beside the columns."""
    with path.open(newline="", encoding="utf-8-sig") as handle:
        rows = csv.reader(handle)
        try:
            header = next(rows, None)
            if not header:
                raise ScenarioError(source, f"{field}: {path.name} has no header row")
            names = [name.strip() for name in header]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise ScenarioError(
                    source, f"{field}: {path.name} names column {twice[0]!r} twice in its header"
                )
            keep = [j for j, n in enumerate(names) if wanted is None or n in wanted]
            data: dict[int, list[float]] = {j: [] for j in keep}
            lines: list[int] = []
            for row in rows:
                line = rows.line_num
                if not row or (len(row) == 1 and not row[0].strip()):
                    continue
                if units_row and line == 2 and not any(_is_number(cell) for cell in row):
                    continue
                if len(row) != len(names):
                    raise ScenarioError(
                        source,
                        f"{field}: {path.name} line {line}: {len(row)} fields, the header has "
                        f"{len(names)}",
                    )
                for j in keep:
                    try:
                        data[j].append(float(row[j]))
                    except ValueError:
                        raise ScenarioError(
                            source,
                            f"{field}: {path.name} column {names[j]!r} line {line}: {row[j]!r} "
                            "is not a number",
                        ) from None
                lines.append(line)
                if len(lines) > MAX_SAMPLES:
                    raise ScenarioError(
                        source, f"{field}: {path.name}: more than {MAX_SAMPLES} rows (MAX_SAMPLES)"
                    )
        except csv.Error as error:
            raise ScenarioError(
                source, f"{field}: {path.name} line {rows.line_num}: not CSV: {error}"
            ) from None
    return {names[j]: np.asarray(column, dtype=float) for j, column in data.items()}, lines


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _columns_of_npz(path: Path, source: str, field: str) -> dict[str, Array]:
    try:
        # Opened here, so that the file is closed whatever np.load makes of it.
        with path.open("rb") as handle:
            archive = np.load(handle, allow_pickle=False)
            if not isinstance(archive, np.lib.npyio.NpzFile):
                raise ValueError("it holds one array, not named columns")
            with archive:
                columns = {}
                for name in archive.files:
                    array = archive[name]
                    if array.ndim != 1 or array.dtype.kind not in "fiu":
                        continue  # not a column: only named 1-d numeric arrays are
                    columns[name] = np.asarray(array, dtype=float)
                return columns
    except (OSError, ValueError, zipfile.BadZipFile) as error:
        raise ScenarioError(source, f"{field}: {path.name} is not an NPZ file: {error}") from None


def _from_file(table: Mapping[str, Any], folder: Path, source: str, field: str) -> dict[str, Any]:
    raw = table["path"]
    if not isinstance(raw, str) or not raw:
        raise ScenarioError(source, f"{field}.path: must be the path of a CSV or NPZ file")
    time_name = table.get("time", "time")
    if not isinstance(time_name, str):
        raise ScenarioError(source, f"{field}.time: must be the name of the time column")
    names = table.get("columns")
    if isinstance(names, str):
        names = [names]
    if not (
        isinstance(names, list) and len(names) in (1, 3) and all(isinstance(n, str) for n in names)
    ):
        raise ScenarioError(source, f"{field}.columns: must be one or three column names")
    if len(names) == 1:
        names = names * 3
    path = (folder / raw).resolve()
    file_source = str(path)
    try:
        size = path.stat().st_size
    except OSError as error:
        raise ScenarioError(source, f"{field}.path: cannot read {raw}: {error.strerror}") from None
    if size > MAX_FILE_BYTES:
        raise ScenarioError(source, f"{field}.path: {raw} is over {MAX_FILE_BYTES} bytes")
    try:
        lines: list[int] | None = None
        if path.suffix.lower() == ".npz":
            columns = _columns_of_npz(path, file_source, field)
        else:
            columns, lines = csv_columns(path, file_source, field, units_row=True)
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(source, f"{field}.path: cannot read {raw}: {error}") from None
    for name in [time_name, *names]:
        if name not in columns:
            known = ", ".join(columns) or "none"
            raise ScenarioError(file_source, f"{field}: no column {name!r}; columns: {known}")
    values = np.column_stack([columns[n] for n in names])
    where = _row if lines is None else (lambda index: f"line {lines[index]}")
    return _checked(columns[time_name], values, file_source, field, [time_name, *names], where)


def _row(index: int) -> str:
    """Where sample ``index`` is in an array: its index."""
    return f"row {index}"


def _checked(
    time: Array,
    values: Array,
    source: str,
    field: str,
    names: list[str],
    where: Callable[[int], str],
) -> dict[str, Any]:
    """The series as the core takes it, after the checks of the module docs."""
    if time.shape[0] < MIN_SAMPLES:
        raise ScenarioError(source, f"{field}: {time.shape[0]} samples; at least {MIN_SAMPLES}")
    if time.shape[0] > MAX_SAMPLES:
        raise ScenarioError(source, f"{field}: more than {MAX_SAMPLES} samples (MAX_SAMPLES)")
    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise ScenarioError(
            source, f"{field}: column {names[0]!r} {where(bad[0])}: {time[bad[0]]} is not finite"
        )
    steps = np.flatnonzero(np.diff(time) <= 0)
    if steps.size:
        k = steps[0] + 1
        raise ScenarioError(
            source,
            f"{field}: column {names[0]!r} {where(k)}: {time[k]} does not come after "
            f"{time[k - 1]} (times must increase strictly)",
        )
    bad_rows, bad_columns = np.nonzero(~np.isfinite(values))
    if bad_rows.size:
        row, column = bad_rows[0], bad_columns[0]
        raise ScenarioError(
            source,
            f"{field}: column {names[column + 1]!r} {where(row)}: {values[row, column]} is not "
            "finite",
        )
    return {"time": np.ascontiguousarray(time), "values": np.ascontiguousarray(values)}


def _from_arrays(table: Mapping[str, Any], source: str, field: str) -> dict[str, Any]:
    if "time" not in table:
        raise ScenarioError(source, f"{field}.time: needed beside values (an array of times, s)")
    for key in ("time", "values"):
        # Booleans are not numbers here, as nowhere else in a scenario (NumPy would take
        # True for 1.0).
        if np.asarray(table[key]).dtype.kind == "b":
            raise ScenarioError(source, f"{field}.{key}: must be numbers, not booleans")
    try:
        time = np.asarray(table["time"], dtype=float)
        values = np.asarray(table["values"], dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(source, f"{field}: time and values must be arrays of numbers") from None
    if time.ndim != 1:
        raise ScenarioError(source, f"{field}.time: must have shape (n,), has {time.shape}")
    if values.ndim == 1:
        values = np.repeat(values[:, None], 3, axis=1)
    if values.ndim != 2 or values.shape != (time.shape[0], 3):
        raise ScenarioError(
            source,
            f"{field}.values: must have shape ({time.shape[0]}, 3) or ({time.shape[0]},), has "
            f"{values.shape}",
        )
    return _checked(time, values, source, field, ["time", "roll", "pitch", "yaw"], _row)


def resolve(
    loop: Mapping[str, Any], source: str, folder: Path | None = None, path: str = "loop"
) -> dict[str, Any]:
    """``loop`` with its ``series`` read and checked into the arrays the core takes (a loop
    without one is returned as it is). Files are read relative to ``folder`` (default: the
    current folder); errors name ``source`` or the file."""
    tables = loop.get("series")
    if tables is None:
        return dict(loop)
    if not isinstance(tables, Mapping):
        raise ScenarioError(source, f"{path}.series: must be a table")
    resolved = {}
    for name, table in tables.items():
        field = f"{path}.series.{name}"
        if name not in SIGNALS:
            raise ScenarioError(source, f"{field}: unknown key; allowed: {', '.join(SIGNALS)}")
        if not isinstance(table, Mapping):
            raise ScenarioError(source, f"{field}: must be a table")
        unknown = [key for key in table if key not in KEYS]
        if unknown:
            raise ScenarioError(
                source, f"{field}.{unknown[0]}: unknown key; allowed: {', '.join(KEYS)}"
            )
        interpolation = table.get("interpolation", "linear")
        if interpolation not in INTERPOLATIONS:
            raise ScenarioError(
                source, f"{field}.interpolation: must be one of {', '.join(INTERPOLATIONS)}"
            )
        if "path" in table:
            entry = _from_file(table, folder or Path.cwd(), source, field)
        elif "values" in table:
            entry = _from_arrays(table, source, field)
        else:
            raise ScenarioError(source, f"{field}: needs path (a CSV or NPZ file) or values")
        resolved[name] = {**entry, "interpolation": interpolation}
    return {**loop, "series": resolved}


def folder_of(source: str) -> Path | None:
    """The folder a scenario's relative series paths start from: its file's, or ``None`` (the
    current folder) for a scenario that is no file."""
    path = Path(source)
    return path.parent if path.is_file() else None
