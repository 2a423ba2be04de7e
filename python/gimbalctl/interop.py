"""gimbalctl in the tools a control engineer already uses: python-control and pandas.

Both are optional extras (``gimbalctl[control]``, ``gimbalctl[pandas]``); a function that needs
one that is not installed raises :class:`MissingExtraError`, one line saying what to install.

- :func:`nonlinear_system`: the plant of eqs. (3)-(10) with its friction (eqs. 1-2) as a
  ``control.NonlinearIOSystem``: states the angles and rates (rad, rad/s), inputs the motor
  torques (N·m), outputs the angles. Its right-hand side is the core's (``_core.derivative``),
  so it is the very model the runs integrate.
- :func:`linearize`: that system linearized about an operating point by python-control
  (``control.linearize``, forward differences), a ``control.StateSpace``.
- :func:`result_frame`, :func:`montecarlo_frame`: a
  :class:`~gimbalctl.simulate.SimulationResult` or a
  :class:`~gimbalctl.montecarlo.MonteCarloResult` as a ``pandas.DataFrame`` (their
  ``to_pandas``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from .simulate import AXES, SIGNALS

if TYPE_CHECKING:
    from .montecarlo import MonteCarloResult
    from .simulate import SimulationResult

STATES = [f"{axis}" for axis in AXES] + [f"{axis}_rate" for axis in AXES]
INPUTS = [f"torque_{axis}" for axis in AXES]
OUTPUTS = list(AXES)
#: Step of the forward differences of :func:`linearize` (python-control's default).
LINEARIZE_STEP = 1e-6


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message says which and how to get it."""


def _require(module: str, extra: str, what: str) -> Any:
    try:
        return __import__(module)
    except ImportError:
        raise MissingExtraError(
            f"{what} needs {module}, which is not installed: pip install {module} "
            f"(or the gimbalctl[{extra}] extra)"
        ) from None


def nonlinear_system(
    plant: Mapping[str, Any] | None = None,
    *,
    disturbance: Sequence[float] = (0.0, 0.0, 0.0),
    name: str = "gimbal",
) -> Any:
    """The plant table ``plant`` (``None``: the core's defaults) as a
    ``control.NonlinearIOSystem`` with a constant ``disturbance`` (as the plant reads it).

    With the default stick-slip friction the right-hand side is discontinuous at rest (an axis
    held by static friction has zero acceleration); the ``smooth`` friction model suits
    python-control's adaptive integrators better."""
    control = _require("control", "control", "nonlinear_system")
    table = dict(plant or {})
    _core.Plant(table)  # validated here, so that the system's first evaluation cannot fail
    d = [float(x) for x in disturbance]

    def update(_t: float, x: Any, u: Any, _params: Any) -> Any:
        out = _core.derivative(x[:3], x[3:], u, d, plant=table)
        return np.concatenate([out["angles"], out["rates"]])

    def output(_t: float, x: Any, _u: Any, _params: Any) -> Any:
        return x[:3]

    return control.NonlinearIOSystem(
        update, output, states=STATES, inputs=INPUTS, outputs=OUTPUTS, name=name
    )


def linearize(
    plant: Mapping[str, Any] | None = None,
    *,
    angles: Sequence[float] = (0.0, 0.0, 0.0),
    rates: Sequence[float] = (0.0, 0.0, 0.0),
    torque: Sequence[float] = (0.0, 0.0, 0.0),
    disturbance: Sequence[float] = (0.0, 0.0, 0.0),
) -> Any:
    """The plant linearized about ``angles`` (rad), ``rates`` (rad/s) and ``torque`` (N·m), a
    ``control.StateSpace`` ``ẋ = A x + B u``, ``y = C x`` with the states, inputs and outputs
    of :func:`nonlinear_system` (deviations from the operating point).

    Raises ``ValueError`` if static friction holds an axis there under the differences' small
    torque (:data:`LINEARIZE_STEP`): its acceleration is then 0, and the linearization would
    say the axis cannot move. Linearize with ``friction.model = "smooth"`` instead (with
    ``max_static = coulomb = 0`` it is viscous friction alone, exactly linear; the stick-slip
    model ignores ``viscous`` within its stick band)."""
    control = _require("control", "control", "linearize")
    table = dict(plant or {})
    # Held under the small torque the differences apply: static friction above it.
    nudged = [float(x) + LINEARIZE_STEP for x in torque]
    held = _core.derivative(angles, rates, nudged, disturbance, plant=table)["held"]
    if any(held):
        stuck = ", ".join(axis for axis, h in zip(AXES, held, strict=True) if h)
        raise ValueError(
            f"linearize: static friction holds {stuck} at this operating point; use "
            'plant.friction.model = "smooth" (max_static = coulomb = 0 for viscous alone)'
        )
    system = nonlinear_system(table, disturbance=disturbance)
    x0 = np.concatenate([np.asarray(angles, dtype=float), np.asarray(rates, dtype=float)])
    u0 = np.asarray(torque, dtype=float)
    return control.linearize(system, x0, u0, eps=LINEARIZE_STEP, copy_names=True)


def result_frame(result: SimulationResult) -> Any:
    """``result`` as a ``pandas.DataFrame``: indexed by ``time`` (s), one column per signal and
    axis (``angles_roll``, ...) and the ``saturated_<axis>`` flags; ``frame.attrs["units"]``
    maps every column to its unit, ``attrs["label"]`` and ``attrs["stopped"]`` are the run's."""
    pandas = _require("pandas", "pandas", "to_pandas")
    columns: dict[str, Any] = {}
    units: dict[str, str] = {}
    for name, values in result.signals.items():
        for i, axis in enumerate(AXES):
            columns[f"{name}_{axis}"] = values[i]
            units[f"{name}_{axis}"] = SIGNALS.get(name, "")
    for i, axis in enumerate(AXES):
        columns[f"saturated_{axis}"] = result.saturated[i]
        units[f"saturated_{axis}"] = "bool"
    frame = pandas.DataFrame(columns, index=pandas.Index(result.time, name="time"))
    frame.attrs.update(units={"time": "s", **units}, label=result.label, stopped=result.stopped)
    return frame


def montecarlo_frame(result: MonteCarloResult) -> Any:
    """``result`` as a ``pandas.DataFrame``, one row per run (index ``run``): every metric per
    axis (``iae_roll``, ...), the drawn factors by name, ``bounded`` and ``stopped`` (the
    reason, or empty); ``frame.attrs["units"]`` gives the metrics' units, ``attrs["label"]``
    and ``attrs["seed"]`` the sweep's."""
    pandas = _require("pandas", "pandas", "to_pandas")
    from .metrics import DESCRIPTIONS

    columns: dict[str, Any] = {}
    units: dict[str, str] = {}
    for name, values in result.metrics.items():
        for i, axis in enumerate(AXES):
            columns[f"{name}_{axis}"] = values[:, i]
            units[f"{name}_{axis}"] = DESCRIPTIONS[name][1]
    for j, name in enumerate(result.factor_names):
        columns[name] = result.factors[:, j]
        units[name] = "1"
    columns["bounded"] = result.bounded
    columns["stopped"] = [reason or "" for reason in result.stopped]
    frame = pandas.DataFrame(columns, index=pandas.RangeIndex(result.runs, name="run"))
    frame.attrs.update(units=units, label=result.label, seed=result.seed)
    return frame
