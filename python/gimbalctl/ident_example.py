"""The example identification experiment: a gimbal whose every inertia and friction value
differs from the paper's, held by the default PID while its reference follows a chirp on all
three axes, logged through a 16-bit encoder and a gyro. It makes the shipped log
(``example_gimbal_log.csv`` among the bundled scenarios: ``gimbalctl identify example_gimbal_log``)
and the logs of the identification tests, which know the answer.

``python -m gimbalctl.ident_example FILE`` writes the log.
"""

from __future__ import annotations

import csv
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .ident_data import Experiment, experiment, plant_with, values_of
from .simulate import AXES

#: The changed plant: every Table 1 inertia and every friction coefficient differs from the
#: default (inertias by -25 % to +30 %, friction by -20 % to +300 %).
CHANGED_PLANT: dict[str, Any] = {
    "platform": {
        "roll_inertia": [0.019, 0.06, 0.017],
        "pitch_inertia": [0.015, 0.0135, 0.029],
        "yaw_inertia": [0.055, 0.052, 0.037],
    },
    "friction": {
        "max_static": [0.075, 0.05, 0.07],
        "coulomb": [0.05, 0.04, 0.055],
        "viscous": [0.4, 0.6, 0.35],
        "stribeck": [2.0, 1.5, 3.0],
    },
}
#: The documented noise level: a 16-bit encoder on every joint (quantization 2π/65536 rad) and
#: a gyro of white noise density 5e-5 rad/s/√Hz (0.003 °/s/√Hz, a tactical-grade MEMS gyro;
#: 2.3e-3 rad/s RMS over the 500 Hz band of a 1 kHz loop).
SENSORS: dict[str, Any] = {
    "angle": {"counts_per_revolution": 65536},
    "rate": {"noise_density": 5e-5},
    "seed": 1,
}
#: The reference chirp: logarithmic, 0.1 to 4 Hz, 0.2 rad on every axis (``amplitude`` may give
#: one per axis), 10 s at 1 kHz.
CHIRP: dict[str, Any] = {"duration": 10.0, "band": (0.1, 4.0), "amplitude": 0.2}


def changed_plant(base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``base`` (default: the paper's plant) with the values of :data:`CHANGED_PLANT`."""
    base = dict(base or {})
    return plant_with(base, values_of({**base, **CHANGED_PLANT}))


def simulate_experiment(
    plant: Mapping[str, Any] | None = None,
    sensors: Mapping[str, Any] | None = None,
    chirp: Mapping[str, Any] | None = None,
    source: str = "example",
    ramp: Mapping[str, float] | None = None,
) -> Experiment:
    """The experiment of the module docs on ``plant`` (default :func:`changed_plant`) with
    ``sensors`` (default :data:`SENSORS`) and ``chirp`` (default :data:`CHIRP`): the logged
    torque is the PID's command, the angles and rates what the sensors measured. ``ramp``
    (axis → rad/s) adds a constant-rate reference on those axes, which never come to rest."""
    from .excitation import profile
    from .scenario import bundled_dir, load
    from .simulate import simulate

    scenario = load(bundled_dir() / "sine_tracking.toml")
    settings = {**CHIRP, **(chirp or {})}
    time, values = profile(
        "chirp",
        duration=float(settings["duration"]),
        band=tuple(settings["band"]),
        amplitude=1.0,
        axes=AXES,
    )
    values = values * np.broadcast_to(np.asarray(settings["amplitude"], dtype=float), (3,))
    for axis, rate in (ramp or {}).items():
        values[:, AXES.index(axis)] += rate * time
    run = simulate(
        scenario,
        "PID",
        plant=dict(plant) if plant is not None else changed_plant(scenario.plant),
        reference={},
        disturbance={},
        series={"reference": {"time": time, "values": values}},
        duration=float(settings["duration"]),
        sensors=dict(sensors) if sensors is not None else SENSORS,
        record=("torque", "measured_angles", "measured_rates"),
    )
    if run.stopped is not None:
        raise RuntimeError(f"the example experiment stopped: {run.stopped}")
    s = run.signals
    return experiment(run.time, s["torque"], s["measured_angles"], s["measured_rates"], source)


def write_log(path: str | Path, run: Experiment) -> None:
    """The experiment as a CSV log ``gimbalctl identify`` reads by default: ``time``,
    ``torque_<axis>``, ``angles_<axis>``, ``rates_<axis>`` (7 significant digits)."""
    with Path(path).open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["time", *(f"{q}_{a}" for q in ("torque", "angles", "rates") for a in AXES)]
        )
        table = np.vstack([run.time[None, :], run.torque, run.angles, run.rates]).T
        writer.writerows([[f"{x:.7g}" for x in row] for row in table])


if __name__ == "__main__":  # pragma: no cover - the make target runs it
    write_log(sys.argv[1], simulate_experiment())
