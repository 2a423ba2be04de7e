"""The data of an identification: experiments (logs of torque, joint angles and rates), the
parameters fitted (by Table 1 name for the inertias, ``<friction key>.<axis>`` for friction), and
the coordinates the fit moves in. The method is in :mod:`gimbalctl.identification`."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from .errors import ScenarioError
from .logs import read_columns, uniform_step
from .paper import AXES

Array = npt.NDArray[np.float64]

#: Frame inertias by their Table 1 names: the platform key and the index in it.
INERTIAS: dict[str, tuple[str, int]] = {
    f"J{frame[0].upper()}{axis}{axis}": (f"{frame}_inertia", i)
    for frame in ("roll", "pitch", "yaw")
    for i, axis in enumerate("xyz")
}
#: The friction coefficients fitted per axis, named ``<key>.<axis>``.
FRICTION = ("max_static", "coulomb", "viscous", "stribeck")
#: Inertias fitted by default with the paper's model (the others enter only as differences
#: with these, or not at all: see :mod:`gimbalctl.identification`).
PAPER_INERTIAS = ("JRxx", "JPyy", "JYzz", "JRyy", "JYyy")
#: The inertias each axis's diagonal of the rigid-body mass matrix holds at the zero pose.
RIGID_AXIS_INERTIAS = (("JRxx", "JPxx"), ("JPyy",), ("JYzz", "JRzz", "JPzz"))
#: Fewest samples a log needs, and the most (as a run has at most).
MIN_SAMPLES = 200
MAX_SAMPLES = 10_000_000

_FLOORS = {"inertia": 1e-6, "max_static": 1e-3, "coulomb": 1e-3, "viscous": 1e-3, "stribeck": 1e-2}


@dataclass(frozen=True)
class Experiment:
    """One log: ``time`` (n,), s, uniformly sampled; ``torque``, ``angles``, ``rates`` (3, n) in
    N·m, rad, rad/s, the torque held from each sample to the next."""

    time: Array
    torque: Array
    angles: Array
    rates: Array
    source: str = "arguments"

    @property
    def sample_time(self) -> float:
        """The log's sample interval, s."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))


def experiment(
    time: npt.ArrayLike,
    torque: npt.ArrayLike,
    angles: npt.ArrayLike,
    rates: npt.ArrayLike,
    source: str = "arguments",
) -> Experiment:
    """An :class:`Experiment` from arrays (``(3, n)`` or ``(n, 3)``), checked: sizes, finite
    values, strictly increasing uniform time."""

    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or not MIN_SAMPLES <= t.size <= MAX_SAMPLES:
        raise ScenarioError(source, f"time: {MIN_SAMPLES} to {MAX_SAMPLES} samples, one row")
    arrays = []
    for name, values in (("torque", torque), ("angles", angles), ("rates", rates)):
        a = np.asarray(values, dtype=float)
        if a.shape == (t.size, 3):
            a = a.T
        if a.shape != (3, t.size):
            raise ScenarioError(source, f"{name}: must have shape (3, {t.size}) or ({t.size}, 3)")
        if not np.all(np.isfinite(a)):
            raise ScenarioError(source, f"{name}: not finite at sample {_first_bad(a)}")
        arrays.append(np.ascontiguousarray(a))
    uniform_step(t, source, lambda row: f"time: row {row}")
    return Experiment(t, arrays[0], arrays[1], arrays[2], source)


def _first_bad(a: Array) -> int:
    return int(np.flatnonzero(~np.all(np.isfinite(a), axis=0))[0])


def from_log(
    path: str | Path,
    *,
    time: str = "time",
    torque: str = "torque",
    angles: str = "angles",
    rates: str = "rates",
) -> Experiment:
    """An experiment from a CSV log: columns ``time`` and ``<prefix>_roll``, ``_pitch``, ``_yaw``
    for each of ``torque``, ``angles`` and ``rates`` (a log that ``SimulationResult.to_csv``
    wrote has ``measured_angles`` and ``measured_rates``). Errors name the file, column and line."""

    names = {p: [f"{p}_{a}" for a in AXES] for p in (torque, angles, rates)}
    columns = read_columns(path, [time, *(n for v in names.values() for n in v)], time)
    source = str(path)
    if columns[time].size < MIN_SAMPLES:
        rows = columns[time].size
        raise ScenarioError(source, f"the log has {rows} rows; identification needs {MIN_SAMPLES}")
    stacked = {p: np.vstack([columns[n] for n in v]) for p, v in names.items()}
    return experiment(columns[time], stacked[torque], stacked[angles], stacked[rates], source)


@dataclass(frozen=True)
class Estimate:
    """One parameter: its ``value`` (the fit, or the start when not identifiable), its
    ``standard_error`` (``nan`` when not identifiable), the ``start`` and, when not identifiable,
    the ``reason``."""

    name: str
    value: float
    standard_error: float
    start: float
    identifiable: bool
    reason: str = ""

    @property
    def relative_error(self) -> float:
        """Standard error over the value's magnitude."""
        return self.standard_error / abs(self.value) if self.value else math.inf


@dataclass
class Identification:
    """What ``gimbalctl.identify`` found: ``plant`` (the scenario's plant table with the
    identified values), one :class:`Estimate` per parameter tried, the experiments, the
    simulated rates of each (3, n: every segment from its measured start) and the fit's
    ``summary``: ``fit`` per axis (100 (1 - ‖y - ŷ‖/‖y - ȳ‖), %, over all experiments; NaN for an
    axis that never moves), ``residual_rms`` per axis (rad/s), ``evaluations`` (simulations of
    every segment), ``segment`` (s), ``segment_starts`` (per experiment, s), ``errors_from``
    (``"continuous friction"`` or ``"own"``, the Jacobian the standard errors come from) and
    ``warnings``."""

    plant: dict[str, Any]
    estimates: list[Estimate]
    experiments: list[Experiment]
    simulated: list[Array]
    summary: dict[str, Any] = field(default_factory=dict)

    def estimate(self, name: str) -> Estimate:
        """The estimate of one parameter by name (``JPyy``, ``viscous.pitch``, ...)."""
        for e in self.estimates:
            if e.name == name:
                return e
        raise KeyError(name)


def parameter_names(plant: Mapping[str, Any]) -> list[str]:
    """The default parameters fitted for the plant's model (module docs)."""
    inertias = PAPER_INERTIAS if plant.get("model", "paper") == "paper" else tuple(INERTIAS)
    return [*inertias, *(f"{key}.{axis}" for axis in AXES for key in FRICTION)]


def values_of(plant: Mapping[str, Any]) -> dict[str, float]:
    """Every inertia and per-axis friction value of a plant table (defaults filled in)."""
    defaults = _core.defaults()["plant"]
    out: dict[str, float] = {}
    for group, keys in (
        ("platform", ("roll_inertia", "pitch_inertia", "yaw_inertia")),
        ("friction", FRICTION),
    ):
        table = {**defaults[group], **(plant.get(group) or {})}
        for key in keys:
            vector = np.broadcast_to(np.asarray(table[key], dtype=float), (3,))
            for i, axis in enumerate(AXES):
                out[f"{key}.{axis}" if group == "friction" else _inertia_name(key, i)] = float(
                    vector[i]
                )
    return out


def _inertia_name(key: str, index: int) -> str:
    return next(n for n, (k, i) in INERTIAS.items() if (k, i) == (key, index))


def plant_with(plant: Mapping[str, Any], values: Mapping[str, float]) -> dict[str, Any]:
    """The plant table with ``values`` (names as :func:`values_of`) put in."""
    full = {**values_of(plant), **values}
    out = copy.deepcopy(dict(plant))
    platform = dict(out.get("platform") or {})
    for key in ("roll_inertia", "pitch_inertia", "yaw_inertia"):
        platform[key] = [full[_inertia_name(key, i)] for i in range(3)]
    friction = dict(out.get("friction") or {})
    for key in FRICTION:
        friction[key] = [full[f"{key}.{axis}"] for axis in AXES]
    out["platform"], out["friction"] = platform, friction
    return out


@dataclass(frozen=True)
class _Coordinates:
    """The fitted coordinates ``z``: the free parameters, with ``max_static`` replaced by the
    excess ``Fm - Fc`` so that the bound ``Fm ≥ Fc`` is a bound on one coordinate."""

    free: tuple[str, ...]
    base: dict[str, float]

    def kind(self, name: str) -> str:
        return "inertia" if name in INERTIAS else name.split(".")[0]

    def values(self, z: Array) -> dict[str, float]:
        values = dict(self.base)
        given = dict(zip(self.free, z.tolist(), strict=True))
        for name, v in given.items():
            if not name.startswith("max_static."):
                values[name] = v
        for name, v in given.items():
            if name.startswith("max_static."):
                values[name] = values["coulomb." + name.split(".")[1]] + v
        return values

    def start(self, values: Mapping[str, float]) -> Array:
        return np.array([self._coordinate(n, values) for n in self.free])

    def _coordinate(self, name: str, values: Mapping[str, float]) -> float:
        if name.startswith("max_static."):
            return values[name] - values["coulomb." + name.split(".")[1]]
        return values[name]

    def bounds(self) -> tuple[Array, Array]:
        lower, upper = [], []
        for name in self.free:
            lower.append(1e-9 if self.kind(name) in ("inertia", "stribeck") else 0.0)
            axis = name.split(".")[-1]
            held_static = name.startswith("coulomb.") and f"max_static.{axis}" not in self.free
            upper.append(self.base[f"max_static.{axis}"] if held_static else np.inf)
        return np.array(lower), np.array(upper)

    def scale(self, z: Array) -> Array:
        return np.array(
            [max(abs(v), _FLOORS[self.kind(n)]) for n, v in zip(self.free, z, strict=True)]
        )

    def to_physical(self) -> Array:
        """``A`` with ``values[free] = A z``: the identity but for ``Fm = Fc + (Fm - Fc)``."""
        a = np.eye(len(self.free))
        for i, name in enumerate(self.free):
            partner = "coulomb." + name.split(".")[-1]
            if name.startswith("max_static.") and partner in self.free:
                a[i, self.free.index(partner)] = 1.0
        return a
