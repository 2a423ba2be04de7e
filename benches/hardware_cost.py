"""What the model parts beyond the paper cost: the default 5 s sine-tracking run of the tuned
SMC (1 kHz, metrics only, ``gimbalctl._core.simulate``) against the same run with the
sensors and motor driver of ``gimbalctl.vehicle``, on the rigid chain, on the rigid chain with
the vehicle's base motion, and with all of them. Best of N, every round running every case once.

Usage: python benches/hardware_cost.py [--repeats N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import gimbalctl
from gimbalctl import _core, baselines, vehicle


def cases() -> dict[str, tuple[dict[str, Any], dict[str, Any], dict[str, Any]]]:
    """Name → (controller table, loop table, plant table)."""
    tuned = gimbalctl.load("sine_tracking_tuned")
    loop = dict(tuned.loop)
    loop.pop("torque_limit", None)
    plant = dict(tuned.plant)
    table = baselines.resolve(tuned.controllers["SMC"], plant, loop)
    rigid = {**plant, "model": "rigid_body"}
    moving = {**loop, "base_motion": vehicle.BASE_MOTION}
    return {
        "default (paper's model)": (table, loop, plant),
        "sensors and driver": (
            table,
            {**loop, "sensors": vehicle.SENSORS},
            {**plant, "actuator": vehicle.ACTUATOR},
        ),
        "rigid chain": (table, loop, rigid),
        "rigid chain, base motion": (table, moving, rigid),
        "all": (
            table,
            {**moving, "sensors": vehicle.SENSORS},
            {**rigid, "actuator": vehicle.ACTUATOR},
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument(
        "--json", type=Path, default=Path(__file__).parent / "results/hardware_cost.json"
    )
    args = parser.parse_args()
    runs = cases()
    best = dict.fromkeys(runs, float("inf"))
    load_before = os.getloadavg()[0]
    for _ in range(args.repeats):
        for name, (table, loop, plant) in runs.items():
            start = time.perf_counter()
            _core.simulate(table, loop, plant=plant, record=[])
            best[name] = min(best[name], time.perf_counter() - start)
    default = best["default (paper's model)"]
    rows = [{"case": n, "ms": 1e3 * t, "relative": t / default} for n, t in best.items()]
    for row in rows:
        print(f"| {row['case']} | {row['ms']:.2f} ms | {row['relative']:.2f}× |")
    record = {"repeats": args.repeats, "load": [load_before, os.getloadavg()[0]], "rows": rows}
    args.json.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
