"""Scenario files: TOML descriptions of one experiment and the controllers run in it.

A scenario has four tables, each passed to the Rust core as it is:

``[plant]``
    ``model`` (``paper`` or ``rigid_body``, docs/model.md), ``platform`` (inertias, model
    readings), ``friction``, ``actuator`` (docs/hardware.md), ``integrator``, ``substeps``,
    ``initial_angles``, ``initial_rates``.
``[loop]``
    ``reference``, ``disturbance``, ``base_motion`` (signals), ``noise``, ``sensors``
    (docs/hardware.md), ``sample_time``, ``duration``, ``reference_derivatives``, and
    ``torque_limit`` (N·m, a number or three): the actuators'
    limit, applied to every controller when the scenario is built (a controller's own, smaller
    limit stays; :meth:`Scenario.with_torque_limit`). It is the one loop key the core never
    sees.
``[controllers.<label>]``
    one table per controller, with ``kind`` one of ``pid``, ``smc``, ``ftsmc``, ``gftsmc``,
    ``nnftsmc`` and its gains (missing gains take the core's presets: the paper's for gftsmc and
    nnftsmc).
``name``, ``description``
    free text.
``[tuning]``
    optional record of how the controllers were tuned (written by ``gimbalctl tune``).

A signal is ``{offset, terms = [[amplitude, frequency_hz(, phase_rad)], ...], window = {start,
end, offset, terms}, steps, ramps, chirp}`` for all three axes, or a list of three such tables.
Every field is checked when the scenario is loaded; mistakes raise :class:`ScenarioError` naming
the file, the field and what is allowed. Sizes are bounded before anything runs:
``_core.MAX_SUBSTEPS`` (1000) plant steps per sample, ``_core.MAX_SAMPLES`` (10⁷) samples and
``_core.MAX_PLANT_STEPS`` (10⁸) plant steps per run, ``_core.MAX_RECORDING_BYTES`` (2 GiB) for
a recorded run, ``_core.MAX_RUNS`` (10⁶) runs per batch call and per Monte Carlo controller.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeGuard

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

import numpy as np

from . import _core, baselines
from .errors import ScenarioError

TOP_LEVEL_KEYS = (
    "name",
    "description",
    "plant",
    "loop",
    "controllers",
    "differentiator",
    "montecarlo",
    "tuning",
    "identification",
)
MONTECARLO_KEYS = ("runs", "seed", "perturbations", "settling_time", "error_bound")

#: Fields of a ``[differentiator]`` table (section 5.1): name → (default, lower bound, strict).
DIFFERENTIATOR_FIELDS: dict[str, tuple[float, float, bool]] = {
    "frequency": (0.5, 0.0, True),
    "sample_time": (0.002, 0.0, True),
    "duration": (5.0, 0.0, True),
    "noise_amplitude": (0.01, 0.0, False),
    "seed": (1, 0.0, False),
    "speed_first": (40.0, 0.0, True),
    "speed_second": (100.0, 0.0, True),
    "filter_factor_first": (1.0, 1.0, False),
    "filter_factor_second": (1.0, 1.0, False),
    "settling_time": (1.0, 0.0, False),
}
CONTROLLER_KINDS = (
    "pid",
    "smc",
    "ftsmc",
    "gftsmc",
    "nnftsmc",
    "gftsmc_eso",
    "nnftsmc_eso",
    "stsmc",
    "ladrc",
)


@dataclass(frozen=True)
class Scenario:
    """One experiment: a plant, a loop (reference, disturbance, noise, timing) and controllers.

    ``plant``, ``loop`` and each entry of ``controllers`` are the plain tables of the file.
    """

    name: str
    plant: dict[str, Any]
    loop: dict[str, Any]
    controllers: dict[str, dict[str, Any]]
    description: str = ""
    source: str = "<scenario>"
    differentiator: dict[str, float] = field(default_factory=dict)
    montecarlo: dict[str, Any] = field(default_factory=dict)
    #: How the controllers were tuned (``gimbalctl tune --scenario-out`` writes it): a record
    #: per label, read by the report, never by a run.
    tuning: dict[str, Any] = field(default_factory=dict)
    #: What ``gimbalctl identify`` found (``parameters``: name → ``value`` and, where the data
    #: identify it, ``standard_error``): ``gimbalctl tune`` draws its plant variants from it.
    identification: dict[str, Any] = field(default_factory=dict)

    @property
    def sample_time(self) -> float:
        """Control sample time, s."""
        return self._loop_number("sample_time")

    @property
    def duration(self) -> float:
        """Run length, s."""
        return self._loop_number("duration")

    def _loop_number(self, key: str) -> float:
        """``loop.<key>`` or the core's default, as a float; :class:`ScenarioError` if the loop or
        the value is of the wrong type (a scenario built by hand is not validated)."""
        if not isinstance(self.loop, Mapping):
            raise ScenarioError(self.source, "loop: must be a table")
        value = self.loop.get(key, _core.defaults()["loop"][key])
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(self.source, f"loop.{key}: must be a number")
        return float(value)

    def with_changes(
        self,
        plant: Mapping[str, Any] | None = None,
        loop: Mapping[str, Any] | None = None,
        controllers: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> Scenario:
        """A copy with tables merged in (nested tables merge key by key)."""
        new_controllers = copy.deepcopy(self.controllers)
        for label, table in (controllers or {}).items():
            new_controllers[label] = _merge(new_controllers.get(label, {}), table)
        new_loop = _merge(self.loop, loop or {})
        limit = torque_limits(new_loop.pop("torque_limit", None), "arguments", "loop.torque_limit")
        return Scenario(
            name=self.name,
            plant=_merge(self.plant, plant or {}),
            loop=new_loop,
            controllers={k: limited(v, limit) for k, v in new_controllers.items()},
            description=self.description,
            source=self.source,
            differentiator=dict(self.differentiator),
            montecarlo=copy.deepcopy(self.montecarlo),
            tuning=copy.deepcopy(self.tuning),
            identification=copy.deepcopy(self.identification),
        )

    def with_torque_limit(self, limit: float | Sequence[float] | None) -> Scenario:
        """A copy with every controller under ``limit`` too (N·m, a number or three; ``None``
        changes nothing): on each axis the smaller of it and the controller's own."""
        checked = torque_limits(limit, "arguments", "torque_limit")
        controllers = {k: limited(v, checked) for k, v in self.controllers.items()}
        return dataclasses.replace(self, controllers=controllers)


def torque_limits(value: object, source: str, path: str) -> list[float] | None:
    """A torque limit given as a number or three, as three limits (N·m; ``None`` stays
    ``None``); :class:`ScenarioError` from ``source`` naming ``path`` unless each is > 0."""
    if value is None:
        return None
    items = value if isinstance(value, Sequence | np.ndarray) else [value] * 3
    numbers = [
        float(x)
        for x in items
        if isinstance(x, int | float | np.number) and not isinstance(x, bool | np.bool_)
    ]
    if len(items) != 3 or len(numbers) != 3 or not all(0 < x < math.inf for x in numbers):
        raise ScenarioError(source, f"{path}: must be a number > 0 or 3 numbers > 0 (N·m)")
    return numbers


def limited(table: dict[str, Any], limit: list[float] | None) -> dict[str, Any]:
    """Controller ``table`` under ``limit`` too: the smaller of it and the table's own on each
    axis (an own limit of the wrong form is left for the table's reader to name)."""
    own = table.get("torque_limit")
    if limit is None:
        return table
    if own is None:
        return {**table, "torque_limit": limit}
    try:
        own_limits = np.broadcast_to(np.asarray(own, dtype=float), (3,))
    except (TypeError, ValueError):
        return table
    return {**table, "torque_limit": np.minimum(limit, own_limits).tolist()}


def _merge(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    merged = copy.deepcopy(dict(base))
    for key, value in changes.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _table(value: Any, source: str, field_name: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(source, f"{field_name}: must be a table, got {type(value).__name__}")
    return value


def from_dict(data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Builds and fully validates a scenario from a mapping (the parsed TOML)."""
    for key in data:
        if key not in TOP_LEVEL_KEYS:
            raise ScenarioError(source, f"{key}: unknown key; allowed: {', '.join(TOP_LEVEL_KEYS)}")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ScenarioError(source, "name: must be a string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(source, "description: must be a string")
    plant = _table(data.get("plant", {}), source, "plant")
    loop = dict(_table(data.get("loop", {}), source, "loop"))
    limit = torque_limits(loop.pop("torque_limit", None), source, "loop.torque_limit")
    differentiator = _differentiator(data.get("differentiator"), source)
    if differentiator and "controllers" not in data:
        return Scenario(name, {}, {}, {}, description, source, differentiator)
    if "controllers" not in data:
        raise ScenarioError(source, "controllers: missing; add at least one [controllers.<label>]")
    controllers = _table(data["controllers"], source, "controllers")
    if not controllers:
        raise ScenarioError(source, "controllers: must hold at least one controller table")
    for label, table in controllers.items():
        table = _table(table, source, f"controllers.{label}")
        if "kind" not in table:
            raise ScenarioError(
                source, f"controllers.{label}.kind: missing; allowed: {', '.join(CONTROLLER_KINDS)}"
            )
    scenario = Scenario(
        name=name,
        plant=copy.deepcopy(plant),
        loop=copy.deepcopy(loop),
        controllers={k: limited(copy.deepcopy(v), limit) for k, v in controllers.items()},
        description=description,
        source=source,
        differentiator=differentiator,
        montecarlo=_montecarlo(data.get("montecarlo"), source),
        tuning=copy.deepcopy(_table(data.get("tuning", {}), source, "tuning")),
        identification=_identification(data.get("identification"), source),
    )
    validate(scenario)
    return scenario


def _montecarlo(value: Any, source: str) -> dict[str, Any]:
    """Checks a ``[montecarlo]`` table (runs, seed, perturbations, settling_time, error_bound)."""
    if value is None:
        return {}
    table = _table(value, source, "montecarlo")
    for key in table:
        if key not in MONTECARLO_KEYS:
            allowed = ", ".join(MONTECARLO_KEYS)
            raise ScenarioError(source, f"montecarlo.{key}: unknown key; allowed: {allowed}")
    for key, lower in (("runs", 1), ("seed", 0)):
        item = table.get(key, lower)
        if isinstance(item, bool) or not isinstance(item, int) or item < lower:
            raise ScenarioError(source, f"montecarlo.{key}: must be an integer >= {lower}")
    if table.get("runs", 1) > _core.MAX_RUNS:
        raise ScenarioError(
            source, f"montecarlo.runs: at most {_core.MAX_RUNS} runs per controller (MAX_RUNS)"
        )
    for key in ("settling_time", "error_bound"):
        item = table.get(key, 1.0)
        valid = isinstance(item, (int, float)) and not isinstance(item, bool)
        if not valid or not math.isfinite(item) or item <= 0:
            raise ScenarioError(source, f"montecarlo.{key}: must be a finite number > 0")
    perturbations = _table(table.get("perturbations", {}), source, "montecarlo.perturbations")
    try:
        # The core reads (and checks) the perturbations; zero runs do nothing else.
        _core.batch({"kind": "pid"}, {}, runs=0, perturbations=perturbations)
    except ValueError as error:
        raise ScenarioError(source, f"montecarlo.{error}") from None
    return copy.deepcopy(table)


def _is_number(item: object) -> TypeGuard[float]:
    return isinstance(item, (int, float)) and not isinstance(item, bool)


def _identification(value: Any, source: str) -> dict[str, Any]:
    """Checks an ``[identification]`` table: its ``parameters``, each a known name with a finite
    ``value`` and, if given, a finite ``standard_error`` >= 0."""
    from .ident_data import parameter_names

    if value is None:
        return {}
    table = _table(value, source, "identification")
    allowed = parameter_names({"model": "rigid_body"})
    parameters = _table(table.get("parameters", {}), source, "identification.parameters")
    for name, entry in parameters.items():
        where = f"identification.parameters.{name}"
        if name not in allowed:
            raise ScenarioError(source, f"{where}: unknown; allowed: {', '.join(allowed)}")
        entry = _table(entry, source, where)
        for key in ("value", "standard_error"):
            item = entry.get(key, 0.0 if key == "standard_error" else None)
            if not (_is_number(item) and math.isfinite(item) and item >= 0):
                raise ScenarioError(source, f"{where}.{key}: must be a finite number >= 0")
    return copy.deepcopy(table)


def _differentiator(value: Any, source: str) -> dict[str, float]:
    """Checks a ``[differentiator]`` table and fills in its defaults."""
    if value is None:
        return {}
    table = _table(value, source, "differentiator")
    checked: dict[str, float] = {}
    for key in table:
        if key not in DIFFERENTIATOR_FIELDS:
            allowed = ", ".join(DIFFERENTIATOR_FIELDS)
            raise ScenarioError(source, f"differentiator.{key}: unknown key; allowed: {allowed}")
    for key, (default, lower, strict) in DIFFERENTIATOR_FIELDS.items():
        item = table.get(key, default)
        bound = f"> {lower:g}" if strict else f">= {lower:g}"
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ScenarioError(source, f"differentiator.{key}: must be a number {bound}")
        if not (item > lower if strict else item >= lower):
            raise ScenarioError(source, f"differentiator.{key}: must be {bound}, got {item}")
        checked[key] = item
    if not float(checked["seed"]).is_integer():
        raise ScenarioError(source, "differentiator.seed: must be an integer >= 0")
    return checked


def validate(scenario: Scenario) -> None:
    """Checks every table against the core (types, ranges, unknown keys, size limits) without
    running it: the plant, then the loop (the controllers' ``bandwidth`` rule reads it), then the
    controllers."""
    from . import series

    loop = series.resolve(scenario.loop, scenario.source, series.folder_of(scenario.source))
    try:
        _core.derivative([0.0] * 3, [0.0] * 3, [0.0] * 3, plant=scenario.plant)
        # Zero runs of a batch read and check every plant and loop field (sizes included); a
        # batch takes no recorded signal, which the run below checks.
        unrecorded = {key: value for key, value in loop.items() if key != "series"}
        _core.batch({"kind": "pid"}, unrecorded, plant=scenario.plant, runs=0)
    except ValueError as error:
        raise ScenarioError(scenario.source, str(error)) from None
    for label, table in scenario.controllers.items():
        try:
            _core.Controller(baselines.resolve(table, scenario.plant, scenario.loop))
        except ValueError as error:
            message = str(error).replace("controller", f"controllers.{label}", 1)
            raise ScenarioError(scenario.source, message) from None
    try:
        # A zero-length run still reads and checks every loop field.
        probe = {**loop, "duration": scenario.sample_time}
        _core.simulate({"kind": "pid"}, probe, plant=scenario.plant)
    except ValueError as error:
        raise ScenarioError(scenario.source, str(error)) from None
    except OverflowError:
        raise ScenarioError(scenario.source, "loop: a value is out of range") from None


def load(path: str | Path) -> Scenario:
    """Loads and validates a scenario file.

    ``path`` is a TOML file or, when no such file exists, the name of a bundled scenario
    (``sine_tracking`` or ``sine_tracking.toml``; :func:`bundled` lists them).
    """
    path = _resolve(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError(source, f"cannot read file: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise ScenarioError(
            source, f"not UTF-8 text (byte {error.start}): a scenario is a UTF-8 TOML file"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(source, f"not valid TOML: {error}") from None
    return from_dict(data, source)


def _resolve(path: str | Path) -> Path:
    """``path`` if it exists, else the bundled scenario of that name (a bare name only)."""
    path = Path(path)
    if path.exists():
        return path
    if len(path.parts) == 1:
        candidate = bundled_dir() / f"{path.name.removesuffix('.toml')}.toml"
        if candidate.is_file():
            return candidate
    names = ", ".join(bundled())
    raise ScenarioError(
        str(path),
        f"cannot read file: no such file or bundled scenario; bundled: {names} "
        "(gimbalctl scenarios lists them)",
    )


def bundled() -> dict[str, Path]:
    """The bundled scenarios (they reproduce section 5), name → file."""
    return {path.stem: path for path in sorted(bundled_dir().glob("*.toml"))}


def bundled_dir() -> Path:
    """The folder of the scenario files that reproduce section 5."""
    folder = Path(__file__).resolve().parent / "scenarios"
    if not folder.is_dir():
        raise FileNotFoundError(f"the bundled scenarios folder is missing: {folder}")
    return folder


def shipped(name: str, folder: Path | None = None) -> Path | None:
    """The file ``name`` in ``folder`` if it is there, else the bundled one, else ``None``."""
    for directory in (folder, bundled_dir()):
        if directory is not None and (directory / name).is_file():
            return directory / name
    return None
