"""A gimbal on a moving vehicle: the shipped held-out stabilization scenario and the study that
runs every tuned controller in it.

The scenario (:data:`SHIPPED_FILE`, made by :func:`vehicle_scenario` from the tuned controllers)
puts the Table 1 platform, as the rigid chain of ``plant.model = "rigid_body"``
(docs/model.md), on a base whose attitude sways on every axis, holds the platform level
(reference 0, no external disturbance: the base's motion is the disturbance), and gives the loop
the sensors and motor driver of :data:`SENSORS` and :data:`ACTUATOR`. The numbers are
representative, not a measured vehicle: base motion of a few degrees at 1-5 Hz per axis, the
band of the attitude motion of ground vehicles and multirotors that a camera gimbal must reject;
a MEMS gyro at the noise density of an InvenSense ICM-20602 data sheet (0.004 °/s/√Hz) behind a
100 Hz low-pass; an attitude estimate two samples late, read at 14 bits per revolution (an ams
AS5048A encoder's resolution); a current loop of 0.5 ms and the cogging of a 12-slot 14-pole
gimbal motor (84 periods per revolution).

:func:`study` measures, for each tuned controller: sine tracking on the paper's model against the
rigid chain (the model mismatch the controllers' nominal G and H meet), the held-out
stabilization run with ideal and with the shipped sensors and driver, and the isolation (base
attitude → platform attitude error, dB) at :data:`ISOLATION_FREQUENCIES` on each axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .responses import RunStoppedError, frequency_response
from .scenario import Scenario, from_dict
from .simulate import AXES, simulate

DEG = math.pi / 180.0
#: The shipped scenario's file name, beside the tuned one.
SHIPPED_FILE = "vehicle_base_motion.toml"
#: The base's attitude ``[roll, pitch, yaw]``: two sines per axis, rad.
BASE_MOTION: list[dict[str, Any]] = [
    {"terms": [[2.0 * DEG, 1.3], [0.5 * DEG, 4.2]]},
    {"terms": [[2.0 * DEG, 1.7], [0.5 * DEG, 3.1]]},
    {"terms": [[1.5 * DEG, 0.9], [0.3 * DEG, 2.6]]},
]
#: The loop's sensors (module docs for the sources).
SENSORS: dict[str, Any] = {
    "angle": {"delay": 2, "counts_per_revolution": 16384, "noise_density": 1e-5},
    "rate": {
        "noise_density": 0.004 * DEG,
        "bandwidth": 100.0,
        "filter_order": "second",
        "bias": 1e-3,
        "bias_walk": 5e-5,
    },
    "seed": 1,
}
#: The motor driver (module docs).
ACTUATOR: dict[str, Any] = {
    "time_constant": 5e-4,
    "slew_rate": 300.0,
    "ripple": {"amplitude": 0.005, "periods": 84},
}
#: Length of the held-out run, s.
DURATION = 10.0
#: Frequencies of the isolation, Hz.
ISOLATION_FREQUENCIES = (1.0, 2.0, 5.0)
#: A response whose fit leaves more than this (RMS, relative to the fitted amplitude) is not a
#: sine at the excitation's frequency: a limit cycle or the sensors' noise dominates it.
NOT_A_SINE = 1.0


def vehicle_scenario(tuned: Scenario) -> Scenario:
    """The held-out stabilization scenario with the controllers of ``tuned``."""
    plant = {**tuned.plant, "model": "rigid_body", "actuator": ACTUATOR}
    loop = {
        key: value
        for key, value in tuned.loop.items()
        if key not in ("reference", "disturbance", "noise")
    }
    loop.update(duration=DURATION, base_motion=BASE_MOTION, sensors=SENSORS)
    data = {
        "name": "vehicle_base_motion",
        "description": (
            "Held-out: the tuned controllers hold the rigid-body platform level on a swaying "
            "vehicle, with realistic sensors and motor driver (gimbalctl.vehicle)"
        ),
        "plant": plant,
        "loop": loop,
        "controllers": tuned.controllers,
    }
    return from_dict(data, f"<{SHIPPED_FILE}>")


def write_scenario(tuned: Scenario, path: Path) -> None:
    """Writes :func:`vehicle_scenario` of ``tuned`` as TOML."""
    import tomli_w

    scenario = vehicle_scenario(tuned)
    data = {
        "name": scenario.name,
        "description": scenario.description,
        "plant": scenario.plant,
        "loop": scenario.loop,
        "controllers": scenario.controllers,
    }
    header = (
        f"# Made by gimbalctl.vehicle.write_scenario from {Path(tuned.source).name} "
        "(make vehicle): see that module for the sources of the numbers.\n"
    )
    path.write_text(header + tomli_w.dumps(data), encoding="utf-8")


def _axes(values: Any, scale: float = 1.0) -> list[float]:
    return [float(v) / scale for v in values]


def study(
    tuned: Scenario, duration: float | None = None, step: Callable[[], None] | None = None
) -> dict[str, Any]:
    """Every tuned controller on the rigid chain and in the held-out vehicle scenario
    (module docs); ``duration`` shortens the tracking and held-out runs (tests), ``step`` is
    called after each controller."""
    vehicle = vehicle_scenario(tuned)
    if duration is not None:
        tuned = tuned.with_changes(loop={"duration": duration})
        vehicle = vehicle.with_changes(loop={"duration": min(duration, DURATION)})
    out: dict[str, Any] = {
        "duration": vehicle.duration,
        "rigid_body": {},
        "base_motion": {},
        "isolation": {},
    }
    for label in tuned.controllers:
        paper = simulate(tuned, label, record=())
        rigid = simulate(tuned, label, plant={**tuned.plant, "model": "rigid_body"}, record=())
        out["rigid_body"][label] = {
            "paper_iae": _axes(paper.metrics["iae"]),
            "rigid_iae": _axes(rigid.metrics["iae"]),
            "stopped": rigid.stopped,
        }
        held_out: dict[str, Any] = {}
        for name, plant, sensors in (
            ("ideal", {**vehicle.plant, "actuator": {}}, {}),
            ("shipped", None, None),
        ):
            run = simulate(vehicle, label, plant=plant, sensors=sensors, record=())
            held_out[name] = {
                "rms_deg": _axes(run.metrics["rms"], DEG),
                "max_deg": _axes(run.metrics["max_error_settled"], DEG),
                "stopped": run.stopped,
            }
        out["base_motion"][label] = held_out
        out["isolation"][label] = {axis: _isolation(vehicle, label, axis) for axis in AXES}
        if step is not None:
            step()
    return out


def _isolation(vehicle: Scenario, label: str, axis: str) -> dict[str, list[float | None]]:
    """Gain (dB) from the base's attitude to the platform's error on ``axis`` and the fit's
    residual at each frequency; ``None`` where a run stopped early."""
    try:
        response = frequency_response(
            vehicle, label, axis=axis, excitation="base", frequencies=ISOLATION_FREQUENCIES
        )
    except RunStoppedError:
        return {"gain_db": [None] * len(ISOLATION_FREQUENCIES), "residual": []}
    return {
        "gain_db": [float(g) for g in response.gain_db],
        "residual": [float(r) for r in response.residual],
    }


def _isolation_cells(result: Mapping[str, list[float | None]]) -> str:
    cells = []
    for k, gain in enumerate(result["gain_db"]):
        residual = result["residual"][k] if k < len(result["residual"]) else None
        mark = "†" if residual is not None and residual > NOT_A_SINE else ""
        cells.append("n/a" if gain is None else f"{gain:.1f}{mark}")
    return " | ".join(cells)


def _cells(values: list[float | None], digits: int = 1) -> str:
    return " | ".join("n/a" if v is None else f"{v:.{digits}f}" for v in values)


def markdown_lines(result: Mapping[str, Any]) -> list[str]:
    """The study as Markdown tables."""
    lines = [
        "Sine tracking of section 5.2 with the tuned gains, ∫|e|dt per axis (rad·s), on the "
        "paper's model and on the rigid chain (every controller keeps the paper's G and H as "
        "its nominal model):",
        "",
        "| controller | paper roll | paper pitch | paper yaw | rigid roll | rigid pitch | "
        "rigid yaw | rigid / paper (sum) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, r in result["rigid_body"].items():
        ratio = sum(r["rigid_iae"]) / max(sum(r["paper_iae"]), 1e-300)
        lines.append(
            f"| {label} | {_cells(r['paper_iae'], 4)} | {_cells(r['rigid_iae'], 4)} "
            f"| {ratio:.2f}× |"
        )
    lines += [
        "",
        f"Held out: holding the platform level on the swaying vehicle for {result['duration']:g} "
        "s, RMS "
        "attitude error per axis (degrees; the base sways 1.5 RMS on roll and pitch, 1.1 on "
        "yaw), with ideal sensors and a direct torque, then with the shipped sensors and motor "
        "driver:",
        "",
        "| controller | ideal roll | ideal pitch | ideal yaw | shipped roll | shipped pitch | "
        "shipped yaw |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, r in result["base_motion"].items():
        cells = [
            "stopped" if r[k]["stopped"] else _cells(r[k]["rms_deg"], 3)
            for k in ("ideal", "shipped")
        ]
        lines.append(f"| {label} | {cells[0]} | {cells[1]} |")
    header = " | ".join(f"{a} {f:g} Hz" for a in AXES for f in ISOLATION_FREQUENCIES)
    lines += [
        "",
        "Isolation: a 2° sine of the base's attitude about one axis at a time, the platform's "
        "attitude error on that axis over it, dB (negative: the base's motion is attenuated; "
        "0 dB: the platform follows the base as if rigidly mounted), with the shipped sensors "
        "and driver:",
        "",
        f"| controller | {header} |",
        "|---|" + "---:|" * (3 * len(ISOLATION_FREQUENCIES)),
    ]
    for label, axes in result["isolation"].items():
        lines.append(f"| {label} | " + " | ".join(_isolation_cells(axes[a]) for a in AXES) + " |")
    lines += [
        "",
        f"† The response is not a sine at that frequency (the fit leaves more than "
        f"{NOT_A_SINE:g}× its amplitude): the loop oscillates by itself or the sensors' noise "
        "dominates, and the fitted gain understates the error; the held-out table has the "
        "whole of it.",
    ]
    return lines
