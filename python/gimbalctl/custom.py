"""Your own controller in the loop: any Python object with an ``update`` method.

:func:`gimbalctl.simulate` takes such an object wherever it takes a controller label or table.
The plant, reference, disturbance, noise, sub-stepping, torque limit and recording stay in Rust;
once per control sample the loop calls ``update`` (holding the GIL only for the call) with the
measurement and the reference, and applies the torque it returns over the next sample. The
result is a :class:`~gimbalctl.simulate.SimulationResult` like any other: metrics, plots and
files work the same.

``update`` has the signature of ``gimbalctl._core.Controller.update``, so a built-in controller
object fits too (and runs exactly as its table does: its ``ControlOutput`` is read whole). It
returns the torque, three numbers in N·m, or a dict with ``"torque"`` and optionally any other
term of :data:`OUTPUT_TERMS` (logged as the built-ins' terms are, zero when absent) and
``"saturated"`` (three booleans). A callable
``reset()``, if present, is called before every run, so one object serves many runs.

Anything the object does wrong ends the run with a :class:`ControllerError` naming the object,
the sample time and what happened, on one line: an exception raised by ``update`` or ``reset``
(chained as ``__cause__``; ``KeyboardInterrupt`` and other non-``Exception`` exceptions propagate
as they are), a torque that is not three finite numbers, an unknown key.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any, Protocol, TypeGuard

import numpy as np
import numpy.typing as npt

from . import _core

Array = npt.NDArray[np.float64]

#: Terms ``update`` may return in a dict besides ``"torque"`` (and ``"saturated"``).
OUTPUT_TERMS = (
    "surface",
    "equivalent",
    "reaching",
    "compensation",
    "proportional",
    "integral",
    "derivative",
    "reference_rate_used",
    "reference_acceleration_used",
)


class ControllerObject(Protocol):
    """What :func:`gimbalctl.simulate` needs of a controller written in Python.

    ``update`` is called once per sample ``t_k = k·dt`` with the measured ``angles`` (rad) and
    ``rates`` (rad/s), the desired angles ``reference`` (rad), each an array of 3 (roll, pitch,
    yaw), and the sample time ``dt`` (s). ``reference_rate`` (rad/s) and
    ``reference_acceleration`` (rad/s²) are the reference's exact derivatives when the loop's
    ``reference_derivatives`` is ``"exact"``, else ``None`` (derive them yourself, as the
    built-ins do with their tracking differentiator). Returns the motor torque (N·m, 3 numbers)
    or a dict with ``"torque"`` and other named terms. A ``reset()`` method is optional.
    """

    def update(
        self,
        angles: Array,
        rates: Array,
        reference: Array,
        dt: float,
        *,
        reference_rate: Array | None = None,
        reference_acceleration: Array | None = None,
    ) -> npt.ArrayLike | Mapping[str, Any] | _core.ControlOutput: ...


class ControllerError(RuntimeError):
    """A controller object failed during a run: the message names it, the sample time and what
    it did, on one line."""


def is_controller_object(value: object) -> TypeGuard[ControllerObject]:
    """Whether ``value`` is a controller object rather than a label or a table: it has an
    ``update`` (found without reading it, so a property that raises is the object's failure,
    reported by :func:`run`, not an error here)."""
    if isinstance(value, str | Mapping):
        return False
    found = inspect.getattr_static(value, "update", None)
    return isinstance(found, property) or callable(found)


def label_of(controller: object) -> str:
    """The object's ``label`` attribute if it is a string, else its class name."""
    try:
        label = getattr(controller, "label", None)
    except Exception:
        label = None
    return label if isinstance(label, str) and label else type(controller).__name__


def run(
    controller: ControllerObject,
    loop: Mapping[str, Any],
    plant: Mapping[str, Any],
    torque_limit: list[float] | None,
    recording: Mapping[str, Any],
) -> dict[str, Any]:
    """One run of ``controller`` in Rust, recorded as ``recording`` says (``record``,
    ``record_every``, ``settling_time`` of :func:`gimbalctl.simulate`); the raw dict of
    ``_core.simulate_object``. Raises :class:`ControllerError` if the object ended the run,
    ``ValueError`` naming the field of an invalid table."""
    for name in ("update", "reset"):
        try:
            getattr(controller, name, None)
        except Exception as error:
            # An attribute that raises when it is read (a property) is the object's failure.
            raise ControllerError(
                f"controller {label_of(controller)}: reading its {name} raised "
                f"{type(error).__name__}: {error}"
            ) from error
    raw = _core.simulate_object(
        controller, loop, plant=plant, torque_limit=torque_limit, **recording
    )
    raw = dict(raw)
    failure, exception = raw.pop("controller_failure"), raw.pop("controller_exception")
    if failure is None:
        return raw
    if exception is not None and not isinstance(exception, Exception):
        raise exception
    raise ControllerError(f"controller {label_of(controller)}: {failure}") from exception
