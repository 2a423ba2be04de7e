"""Closed-loop simulation from Python; the loop itself runs in Rust in one call.

Arrays follow python-control and ``scipy.integrate.solve_ivp``: time first, signals
signal-major, shape ``(3, n)`` for per-axis signals (rows roll, pitch, yaw), ``n`` samples at
``t_k = k·dt``. The state at ``t_k`` is logged with the torque applied over ``[t_k, t_k + dt)``.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import _core, baselines, custom
from . import series as recorded
from .errors import ScenarioError
from .paper import AXES as AXES
from .scenario import Scenario, limited, torque_limits

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Array = npt.NDArray[np.float64]
#: A reference or disturbance signal: one table for all axes, or one per axis.
Signal = Mapping[str, Any] | Sequence[Mapping[str, Any]]


#: Per-axis signals of a result, with their units.
SIGNALS: dict[str, str] = {
    "reference": "rad",
    "reference_rate": "rad/s",
    "angles": "rad",
    "rates": "rad/s",
    "measured_angles": "rad",
    "measured_rates": "rad/s",
    "error": "rad",
    "torque": "N·m",
    "friction": "N·m",
    "disturbance": "(torque N·m or acceleration rad/s²)",
    "surface": "rad/s",
    "equivalent": "N·m",
    "reaching": "N·m",
    "compensation": "N·m",
    "proportional": "N·m",
    "integral": "N·m",
    "derivative": "N·m",
    "reference_rate_used": "rad/s",
    "reference_acceleration_used": "rad/s²",
    "weight_norm": "N·m",
    "motor_torque": "N·m",
    "joint_angles": "rad",
    "joint_rates": "rad/s",
    "base_angles": "rad",
}

#: Signals recorded only when ``record`` names them: ``weight_norm`` (‖Ŵᵢ‖, the norm of each
#: axis's network weights, eq. 34), which a long run asks for to watch the weights drift, and
#: ``motor_torque`` (what the motor driver of ``plant.actuator`` held over each sample; the
#: command ``torque`` itself without one), and with a moving base (``base_motion``) the
#: ``joint_angles`` and ``joint_rates`` of the plant and the ``base_angles``; ``angles`` and
#: ``rates`` are then the platform's inertial attitude, the joint state on a still base.
OPTIONAL_RECORD: tuple[str, ...] = (
    "weight_norm",
    "motor_torque",
    "joint_angles",
    "joint_rates",
    "base_angles",
)
#: Signals recorded unless ``record`` says otherwise: all but the optional ones.
DEFAULT_RECORD: tuple[str, ...] = tuple(name for name in SIGNALS if name not in OPTIONAL_RECORD)


@dataclass
class SimulationResult:
    """The recorded signals and the metrics of one closed-loop run.

    ``time`` has shape ``(n,)``; every per-axis signal ``(3, n)``. ``error = angles - reference``
    (the paper's e of eq. 17). ``estimated_friction`` is the network's compensation
    ``Ŵᵀh`` (zero without a network). Unpacks as ``t, y = result`` with ``y = angles``.
    ``metrics`` (name → array of 3, :mod:`gimbalctl.metrics`) cover every sample run, ``samples``
    of them, whatever was recorded; ``record_every`` is the recording's decimation.
    """

    time: Array
    signals: dict[str, Array]
    saturated: npt.NDArray[np.bool_]
    label: str = ""
    stopped: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Array] = field(default_factory=dict)
    samples: int = 0
    record_every: int = 1
    settling_time: float = 1.0

    def __getattr__(self, name: str) -> Array:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]  # type: ignore[no-any-return]
        raise AttributeError(name)

    def __iter__(self) -> Iterator[Array]:
        return iter((self.time, self.signals["angles"]))

    @property
    def states(self) -> Array:
        """Angles and rates stacked, shape ``(6, n)``."""
        return np.vstack([self.signals["angles"], self.signals["rates"]])

    @property
    def inputs(self) -> Array:
        """Motor torque, shape ``(3, n)``."""
        return self.signals["torque"]

    @property
    def estimated_friction(self) -> Array:
        """Network friction estimate ``Ŵᵀh``, shape ``(3, n)``."""
        return self.signals["compensation"]

    @property
    def true_friction(self) -> Array:
        """True friction in the plant, shape ``(3, n)``."""
        return self.signals["friction"]

    def plot(self, signals: tuple[str, ...] = ("angles", "error", "torque")) -> tuple[Figure, Any]:
        """One row per signal, one column per axis; returns ``(figure, axes)``, never shows."""
        from .plots import plot_result

        return plot_result(self, signals)

    def to_npz(self, path: str | Path) -> None:
        """Writes every array to a NumPy ``.npz`` file."""
        arrays: dict[str, Any] = {"time": self.time, "saturated": self.saturated}
        arrays.update(self.signals)
        np.savez_compressed(Path(path), **arrays)

    def to_csv(self, path: str | Path) -> None:
        """Writes a header row (``time``, ``<signal>_<axis>`` columns, ``saturated_<axis>``), a
        row of units, then one row per sample (the flags as 0 or 1). Read it back with
        ``pandas.read_csv(path, header=[0, 1])`` or skip the units with ``skiprows=[1]``."""
        names = list(self.signals)
        header = ["time"] + [f"{n}_{a}" for n in names for a in AXES]
        units = ["s"] + [SIGNALS.get(n, "") for n in names for _ in AXES]
        with Path(path).open("w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(header + [f"saturated_{a}" for a in AXES])
            writer.writerow(units + ["bool"] * 3)
            stacked = np.vstack(
                [self.time[None, :]] + [self.signals[n] for n in names] + [self.saturated]
            )
            writer.writerows(stacked.T.tolist())

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` indexed by time, one column per signal and axis, units in
        ``frame.attrs["units"]`` (:func:`gimbalctl.interop.result_frame`; needs pandas)."""
        from .interop import result_frame

        return result_frame(self)


_NOT_SIGNALS = ("time", "saturated", "stopped", "metrics", "samples")


def _result(
    raw: Mapping[str, Any], label: str, record_every: int, settling_time: float
) -> SimulationResult:
    return SimulationResult(
        time=np.asarray(raw["time"]),
        signals={k: np.asarray(v) for k, v in raw.items() if k not in _NOT_SIGNALS},
        saturated=np.asarray(raw["saturated"]),
        label=label,
        stopped=raw["stopped"],
        metrics={k: np.asarray(v) for k, v in raw["metrics"].items()},
        samples=int(raw["samples"]),
        record_every=record_every,
        settling_time=settling_time,
    )


def simulate(
    scenario: Scenario | None = None,
    controller: str | Mapping[str, Any] | custom.ControllerObject | None = None,
    *,
    plant: Mapping[str, Any] | None = None,
    reference: Signal | None = None,
    disturbance: Signal | None = None,
    base_motion: Signal | None = None,
    series: Mapping[str, Any] | None = None,
    noise: Mapping[str, Any] | None = None,
    sensors: Mapping[str, Any] | None = None,
    actuator: Mapping[str, Any] | None = None,
    sample_time: float | None = None,
    substeps: int | None = None,
    duration: float | None = None,
    record: Sequence[str] | None = None,
    record_every: int = 1,
    settling_time: float = 1.0,
    torque_limit: float | Sequence[float] | None = None,
) -> SimulationResult:
    """Runs one closed loop in Rust and returns its recorded signals and metrics.

    Either pass a :class:`Scenario` and the label of one of its controllers (``controller`` may
    be left out if it has only one), a controller table or a controller object (any object with
    ``update``, :class:`gimbalctl.custom.ControllerObject`), or build the run from its parts.
    Keyword arguments left at ``None`` keep the scenario's value (or the core's default); the
    others replace it whole (``substeps`` and ``actuator`` only that key of the plant table).

    controller
        ``{"kind": "pid" | "smc" | "ftsmc" | "gftsmc" | "nnftsmc" | "gftsmc_eso" |
        "nnftsmc_eso" | "stsmc" | "ladrc", ...}`` with its gains: ``bandwidth`` (baselines,
        LADRC), or ``kp``, ``ki``, ``kd`` (PID); ``alpha``, ``beta``, ``p``, ``q``, ``psi``,
        ``phi``, ``m``, ``n``, ``switching``, ``boundary_layer``, ``network``,
        ``differentiator``, ``nominal`` (sliding-mode laws); ``observer_bandwidth``,
        ``observer_form``, ``observer_band`` (``*_eso``, LADRC); ``root_gain``,
        ``integral_gain`` (STSMC); ``torque_limit`` (N·m). Missing
        gains take the paper's values (``gimbalctl._core.defaults()["controllers"]``).
    plant
        ``integrator`` (``"rk4"``, ``"euler"``), ``substeps``, ``stepping`` (``"adaptive"``:
        one step of at most ``max_step`` s where the friction is smooth, ``substeps`` where it is
        not; ``"fixed"``: ``substeps`` on every sample), ``max_step``, ``initial_angles``,
        ``initial_rates``, ``model`` (``"paper"``, eqs. 3-10; ``"rigid_body"``, the chain of
        three rigid frames, docs/model.md), ``platform`` (inertias, ``g32``, ``h11``, ``h33``,
        ``disturbance_input``, ``gimbal_lock_margin``), ``friction`` (``max_static``,
        ``coulomb``, ``viscous``, ``stick_band``, ``stribeck``, ``form``, ``model``,
        ``smoothing``), ``actuator`` (below).
    reference, disturbance, base_motion
        Signals, in rad, in N·m (rad/s² with ``disturbance_input = "acceleration"``) and in rad
        (the base's attitude ``[roll, pitch, yaw]``, felt by a ``plant.model = "rigid_body"``
        only): ``{"offset": c, "terms": [[amplitude, frequency_hz, phase_rad], ...], "window":
        {"start", "end", "offset", "terms"}, "steps": [[time_s, height], ...], "ramps":
        [[start_s, end_s, slope], ...], "chirp": {"amplitude", "start_frequency",
        "end_frequency", "start", "duration", "sweep": "linear" | "logarithmic"}}`` for all
        three axes, or a list of three such tables. Zero when absent.
    series
        Recorded signals added to those: ``{"reference" | "disturbance" | "base_motion":
        {"path", "time", "columns", "interpolation"}}`` (a CSV or NPZ file, relative to the
        scenario's folder) or ``{"time": array, "values": array}`` (:mod:`gimbalctl.series`).
    noise
        ``{"angle_amplitude", "rate_amplitude", "kind": "uniform" | "gaussian", "seed"}``, added
        to what the sensors read.
    sensors
        ``{"angle": {...}, "rate": {...}, "seed"}`` (the loop's ``sensors`` table: the angle
        channel, an encoder or an attitude estimate, and the rate channel, a gyro), each channel
        with ``delay`` (samples, at most 32), ``quantization`` (or, for an angle,
        ``counts_per_revolution``), ``bias``, ``bias_walk`` (unit/s/√Hz), ``noise_density``
        (unit/√Hz), ``bandwidth`` (Hz), ``filter_order`` (``"first"``, ``"second"``) and
        ``damping``; perfect sensors when absent (docs/hardware.md).
    actuator
        The plant's ``actuator`` table: ``time_constant`` (s, the current loop's first-order
        lag), ``slew_rate`` (N·m/s), ``ripple`` (``{"amplitude", "periods", "phase"}``, a torque
        ``amplitude·sin(periods·θ + phase)`` per joint); none when absent.
    sample_time, substeps, duration
        Control sample time (s), plant integration steps per sample where the friction needs
        them (every sample with ``stepping = "fixed"``), run length (s).
    record, record_every
        The signals to record (names of :data:`SIGNALS`; default :data:`DEFAULT_RECORD`; ``()``
        for metrics only) and every how many samples (1: all). A recorded sample costs 8 bytes
        for the time, 24 per signal and 3 for the saturation flags: 467 bytes with the default
        signals, so an hour at 1 kHz takes 1.7 GB, 42 MB with ``record_every=40`` and 212 MB with
        ``record=("angles", "torque")``.
    settling_time
        ``max_error_settled`` of ``metrics`` is taken over ``t ≥ settling_time`` (s).
    torque_limit
        ``|T_i| ≤ limit_i`` (N·m, a number or three) on the controller's torque; with a table
        that has a ``torque_limit`` of its own, the smaller of the two applies on each axis.

    The :class:`SimulationResult` holds ``time`` ``(n,)`` and, in ``signals`` (also as
    attributes), ``(3, n)`` arrays: ``reference``, ``reference_rate``, ``angles``, ``rates``,
    ``measured_angles``, ``measured_rates``, ``error`` (angles - reference), ``torque``,
    ``friction`` (true), ``disturbance``, ``surface`` (s), the control-law terms
    ``equivalent``, ``reaching``, ``compensation`` (the network's friction estimate),
    ``proportional``, ``integral``, ``derivative``, and the reference derivatives the controller
    used, ``reference_rate_used`` and ``reference_acceleration_used`` (units in
    :data:`SIGNALS`), and those of :data:`OPTIONAL_RECORD` when asked for; ``saturated``
    ``(3, n)``;
    ``stopped``, ``None`` or why the run ended early; and ``metrics`` over every sample run
    (``samples``). Raises :class:`ScenarioError` naming the field of an invalid table, and as
    its source the scenario's file, or ``arguments`` when the field came from the arguments here;
    :class:`gimbalctl.custom.ControllerError` when a controller object fails.
    """
    base = scenario or Scenario(name="custom", plant={}, loop={}, controllers={})
    if controller is None:
        if len(base.controllers) != 1:
            raise ValueError("controller: pass the label of one of the scenario's controllers")
        controller = next(iter(base.controllers))
    # Where a field came from: the arguments here, or the scenario (its file).
    given: list[str] = []
    table: dict[str, Any] | None = None
    controller_object = controller if custom.is_controller_object(controller) else None
    if controller_object is not None:
        label = custom.label_of(controller_object)
    elif isinstance(controller, str):
        if controller not in base.controllers:
            known = ", ".join(base.controllers) or "none"
            raise ValueError(f"controller: unknown label {controller!r}; known: {known}")
        label, table = controller, base.controllers[controller]
    else:
        if not isinstance(controller, Mapping):
            raise ScenarioError(
                "arguments",
                "controller: must be a label, a controller table or an object with a callable "
                "update(angles, rates, reference, dt, *, reference_rate=None, "
                "reference_acceleration=None)",
            )
        label, table = str(controller.get("kind", "controller")), dict(controller)
        given.append("controller")
    if plant is not None and not isinstance(plant, Mapping):
        raise ScenarioError("arguments", "plant: must be a table")
    plant_table = dict(base.plant) if plant is None else dict(plant)
    if plant is not None:
        given.append("plant")
    if substeps is not None:
        plant_table["substeps"] = substeps
        given.append("plant.substeps")
    if actuator is not None:
        plant_table["actuator"] = actuator
        given.append("plant.actuator")
    loop = dict(base.loop)
    for key, value in (
        ("reference", reference),
        ("disturbance", disturbance),
        ("base_motion", base_motion),
        ("series", series),
        ("noise", noise),
        ("sensors", sensors),
        ("sample_time", sample_time),
        ("duration", duration),
    ):
        if value is not None:
            loop[key] = value
            given.append(f"loop.{key}")
    given += ["record", "record_every", "settling_time"]
    recording: dict[str, Any] = {
        "record": record,
        "record_every": record_every,
        "settling_time": settling_time,
    }
    limit = torque_limits(torque_limit, "arguments", "torque_limit")
    series_source = "arguments" if series is not None or scenario is None else base.source
    loop = recorded.resolve(loop, series_source, recorded.folder_of(base.source))
    try:
        if controller_object is not None:
            raw = custom.run(controller_object, loop, plant_table, limit, recording)
        elif table is not None:
            table = baselines.resolve(limited(table, limit), plant_table, loop)
            raw = _core.simulate(table, loop, plant=plant_table, **recording)
    except ValueError as error:
        message = str(error)
        if isinstance(controller, str) and message.startswith(("controller.", "controller:")):
            message = f"controllers.{label}{message.removeprefix('controller')}"
        field_path = message.split(":", 1)[0]
        from_arguments = scenario is None or any(
            field_path == g or field_path.startswith((f"{g}.", f"{g}[")) for g in given
        )
        raise ScenarioError("arguments" if from_arguments else base.source, message) from None
    result = _result(raw, label, record_every, settling_time)
    result.meta.update(
        scenario=base.name,
        controller=table if table is not None else controller,
        sample_time=float(loop.get("sample_time", _core.defaults()["loop"]["sample_time"])),
    )
    return result
