"""What a controller written in Python costs per sample in the Rust loop.

The sine-tracking loop of section 5.2 (5000 samples at 1 kHz, the Table 1 plant with stick-slip
friction, RK4 with the default adaptive stepping, every signal recorded) run in pairs that
differ only in where the controller runs, side by side in one process:

- ``zero PID`` (a built-in PID with zero gains, in Rust) against ``zeros object`` (a Python
  object whose ``update`` returns a fixed zero array): the same torque, so the same plant work;
  the difference is the callback itself (taking the GIL, four NumPy arrays and a dict of
  keyword arguments in, the torque read back);
- ``PID`` (the scenario's PID, in Rust) against ``NumPy PD object`` (a PD written with four
  NumPy operations) and ``_core.Controller object`` (the same PID called back through Python,
  whose ControlOutput is read whole): what a simple user controller costs.

Each case is timed on the process's CPU time (``time.process_time``: what the run itself
computes, whatever else the machine runs) and on the wall clock (``time.perf_counter``), best
of N rounds after a warm-up round, every round running every case once (so that a change of
the machine's load hits all cases alike); the per-sample cost is the time over 5000 samples.
Results go to ``benches/results/callback_cost.json``.

Run: ``.venv/bin/python benches/callback_cost.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

import gimbalctl
from gimbalctl import _core, baselines

RESULTS = Path(__file__).resolve().parent / "results" / "callback_cost.json"
SAMPLES = 5000
SCENARIO = gimbalctl.load("sine_tracking")
PID = baselines.resolve(dict(SCENARIO.controllers["PID"]), SCENARIO.plant, SCENARIO.loop)


class Zeros:
    """Returns the same zero torque every sample."""

    def __init__(self) -> None:
        self.torque = np.zeros(3)

    def update(self, *args: Any, **kwargs: Any) -> Any:
        return self.torque


class NumpyPd:
    """``kp (xd - x) - kd ẋ`` with NumPy arrays."""

    def update(self, angles: Any, rates: Any, reference: Any, dt: float, **kwargs: Any) -> Any:
        return 5.0 * (reference - angles) - 0.3 * rates


def best_of(
    runs: int, cases: dict[str, Callable[[], object]], clock: Callable[[], float]
) -> dict[str, float]:
    """Best time of each case on ``clock`` over ``runs`` rounds, every round running every case
    once (so that a change of the machine's load hits all cases alike), after one warm-up
    round."""
    best = dict.fromkeys(cases, float("inf"))
    for _ in range(runs + 1):
        for name, run in cases.items():
            start = clock()
            run()
            best[name] = min(best[name], clock() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="timed runs per case (best kept)")
    args = parser.parse_args()
    zero_pid = {"kind": "pid", "kp": 0.0, "ki": 0.0, "kd": 0.0}
    cases: dict[str, Callable[[], object]] = {
        "zero PID": lambda: gimbalctl.simulate(SCENARIO, zero_pid),
        "zeros object": lambda: gimbalctl.simulate(SCENARIO, Zeros()),
        "PID": lambda: gimbalctl.simulate(SCENARIO, "PID"),
        "NumPy PD object": lambda: gimbalctl.simulate(SCENARIO, NumpyPd()),
        "_core.Controller object": lambda: gimbalctl.simulate(SCENARIO, _core.Controller(PID)),
    }
    #: The Rust run each case is compared with.
    baseline = {
        "zero PID": "zero PID",
        "zeros object": "zero PID",
        "PID": "PID",
        "NumPy PD object": "PID",
        "_core.Controller object": "PID",
    }
    clocks = {"cpu": time.process_time, "wall": time.perf_counter}
    seconds = {kind: best_of(args.runs, cases, clock) for kind, clock in clocks.items()}
    per_sample = {
        kind: {name: s / SAMPLES * 1e6 for name, s in times.items()}
        for kind, times in seconds.items()
    }
    for kind, values in per_sample.items():
        print(f"{kind} time: {'case':26} {'per sample (µs)':>16} {'over Rust (µs)':>15}")
        for name, value in values.items():
            extra = value - values[baseline[name]]
            print(f"{'':10}{name:26} {value:16.2f} {extra:15.2f}")
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
                "python": platform.python_version(),
                "load_average": os.getloadavg()[0],
                "samples": SAMPLES,
                "best_of": args.runs,
                "seconds": seconds,
                "microseconds_per_sample": per_sample,
            },
            indent=2,
        )
        + "\n",
        encoding="utf-8",
    )


if __name__ == "__main__":
    main()
