"""The gains ``gimbalctl tune`` searches: per controller kind, every gain of the law with its
bounds, and how a gain is read from and written into a controller table."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core, baselines
from .errors import ScenarioError
from .scenario import Scenario

#: Searched gains per kind: (table key, lower bound, upper bound, one per axis). Keys with a dot
#: are inside a sub-table (``network.gain`` is Γ). Units: PID kp N·m/rad, ki N·m/(rad·s), kd
#: N·m·s/rad, derivative_filter s; alpha, psi 1/s; beta rad^(1-q/p)/s; phi (rad/s)^(1-n/m)/s;
#: switching rad/s²; boundary_layer rad/s; Γ per axis of the adaptive law (33); LADRC's control
#: and observer bandwidths rad/s (the observer's up to 3000 rad/s, three at a 1 kHz sample);
#: STSMC's root_gain (rad/s)^(1/2)/s and integral_gain rad/s³ (the defaults 45 and 950, from
#: Levant's rule, near the middle of their logarithmic ranges). The observer's ``fal`` band is not
#: searched: a tuner would trade it against the bandwidth; set it in the table.
#: The paper's surface and reaching law: α, β, Ψ, Φ.
_PAPER_LAW: tuple[tuple[str, float, float, bool], ...] = (
    ("alpha", 1e-2, 1e3, True),
    ("beta", 1e-2, 1e3, True),
    ("psi", 1e-1, 1e3, True),
    ("phi", 1e-2, 1e4, True),
)
_NETWORK = (("network.gain", 1e-4, 1e1, True),)
_OBSERVER = (("observer_bandwidth", 5e0, 3e3, True),)
SEARCH_SPACE: dict[str, tuple[tuple[str, float, float, bool], ...]] = {
    "pid": (
        ("kp", 1e-2, 1e4, True),
        ("ki", 1e-3, 1e5, True),
        ("kd", 1e-4, 1e2, True),
        ("derivative_filter", 1e-4, 1e-1, False),
    ),
    "smc": (
        ("alpha", 1e-1, 1e3, True),
        ("switching", 1e-1, 1e5, True),
        ("boundary_layer", 1e-4, 1e1, False),
    ),
    "ftsmc": (
        ("beta", 1e-1, 1e3, True),
        ("switching", 1e-1, 1e5, True),
        ("boundary_layer", 1e-4, 1e1, False),
    ),
    "gftsmc": _PAPER_LAW,
    "nnftsmc": _PAPER_LAW + _NETWORK,
    "gftsmc_eso": _PAPER_LAW + _OBSERVER,
    "nnftsmc_eso": _PAPER_LAW + _NETWORK + _OBSERVER,
    "stsmc": (
        *_PAPER_LAW[:3],
        ("root_gain", 1e-1, 1e4, True),
        ("integral_gain", 1e-1, 1e6, True),
    ),
    "ladrc": (("bandwidth", 1e0, 3e2, True), *_OBSERVER),
}


@dataclass(frozen=True)
class Gain:
    """One searched gain: ``key`` of the table (dotted for a sub-table), axis or ``None``."""

    key: str
    axis: int | None
    low: float
    high: float

    @property
    def name(self) -> str:
        return self.key if self.axis is None else f"{self.key}[{self.axis}]"

    def read(self, table: Mapping[str, Any]) -> float | None:
        """The value in ``table``, or ``None`` if the table does not give it."""
        value: Any = table
        for part in self.key.split("."):
            if not isinstance(value, Mapping) or part not in value:
                return None
            value = value[part]
        if self.axis is not None and isinstance(value, (list, tuple)):
            value = value[self.axis]
        return float(value) if isinstance(value, (int, float)) else None

    def write(self, table: dict[str, Any], value: float) -> None:
        """Sets the value in ``table`` (a scalar or an entry of a 3-list)."""
        *parents, last = self.key.split(".")
        target = table
        for part in parents:
            target = target.setdefault(part, {})
        if self.axis is None:
            target[last] = value
            return
        current = target.get(last)
        axes = list(current) if isinstance(current, (list, tuple)) else [current] * 3
        axes[self.axis] = value
        target[last] = axes


def gains_of(kind: str) -> list[Gain]:
    """The searched gains of a controller kind, in search order."""
    if kind not in SEARCH_SPACE:
        raise ValueError(f"kind: must be one of {', '.join(SEARCH_SPACE)}")
    out = []
    for key, low, high, per_axis in SEARCH_SPACE[kind]:
        for axis in range(3) if per_axis else [None]:
            out.append(Gain(key, axis, low, high))
    return out


def written_out(table: Mapping[str, Any], scenario: Scenario) -> dict[str, Any]:
    """The table with every gain written out: a ``bandwidth`` expanded by its rule, missing keys
    from the core's preset of the kind."""
    kind = str(table["kind"])
    resolved = baselines.resolve(table, scenario.plant, scenario.loop)
    if kind == "pid" and "bandwidth" in resolved:
        # PidParams::pole_placement on the axis inertias (see gimbalctl.baselines).
        omega = float(resolved.pop("bandwidth"))
        inertia = np.diag(_core.dynamics([0.0] * 3, [0.0] * 3)["G"])
        preset = {
            "kp": (inertia * (3.0 * omega * omega)).tolist(),
            "ki": (inertia * (omega * omega * omega)).tolist(),
            "kd": (inertia * (3.0 * omega)).tolist(),
            "derivative_filter": 1.0 / (10.0 * omega),
        }
        resolved = {**preset, **resolved}
    defaults: dict[str, Any] = copy.deepcopy(_core.defaults()["controllers"][kind])
    for key, value in resolved.items():
        if isinstance(value, Mapping) and isinstance(defaults.get(key), Mapping):
            defaults[key] = {**defaults[key], **value}
        else:
            defaults[key] = copy.deepcopy(value)
    return defaults


def check_label(scenario: Scenario, label: str) -> dict[str, Any]:
    """The table of controller ``label`` of ``scenario`` with every gain written out."""
    if label not in scenario.controllers:
        known = ", ".join(scenario.controllers) or "none"
        raise ScenarioError(scenario.source, f"controllers.{label}: no such controller ({known})")
    return written_out(scenario.controllers[label], scenario)
