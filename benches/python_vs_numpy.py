"""NNFTSMC sine tracking, 5 s at 1 kHz: a plain per-step NumPy loop against gimbalctl's Rust core.

The scenario of section 5.2: ``xd = sin(πt)`` on every axis, ``d_t = sin(πt) + 0.1 sin(20πt)``
as a torque, 1 kHz control for 5 s (5000 samples), the Table 1 platform integrated by RK4 under a
held torque (10 fixed sub-steps per sample for the NumPy loop and the like-for-like core runs;
the core's default adaptive stepping too), NNFTSMC with the paper's gains, network and two-stage
tracking differentiator, no measurement noise.

The NumPy loop below is written from the paper's equations the way a user would write it: one
Python iteration per sample, NumPy for the 3-vectors and 3×3 matrices. It uses the smooth
friction (``tanh`` in place of ``sgn``), so it is compared with the Rust core on the same smooth
friction; the core's default stick-slip friction is timed too. Every case is timed with
``time.perf_counter``, best and median of N runs, in one run of this script, and given as a ratio
to the NumPy loop. Results go to ``benches/results/python_vs_numpy.json`` and, as the table
printed, ``benches/results/python_vs_numpy.md``.

Run: ``.venv/bin/python benches/python_vs_numpy.py [--numpy-runs N] [--rust-runs N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from datetime import datetime, timezone
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

import gimbalctl
from gimbalctl import _core

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import reference

RESULTS = Path(__file__).resolve().parent / "results" / "python_vs_numpy.json"
TABLE = RESULTS.with_suffix(".md")

# The scenario.
DT = 1e-3
DURATION = 5.0
SAMPLES = 5000
SUBSTEPS = 10
REFERENCE = {"terms": [[1.0, 0.5]]}  # sin(πt): 1 rad at 0.5 Hz
DISTURBANCE = {"terms": [[1.0, 0.5], [0.1, 10.0]]}  # sin(πt) + 0.1 sin(20πt), N·m
LOOP = {"reference": REFERENCE, "disturbance": DISTURBANCE, "sample_time": DT, "duration": DURATION}
CONTROLLER = {"kind": "nnftsmc"}
PLANTS = {
    "smooth, fixed 10": {
        "substeps": SUBSTEPS,
        "stepping": "fixed",
        "friction": {"model": "smooth"},
    },
    "stick-slip, fixed 10": {"substeps": SUBSTEPS, "stepping": "fixed"},
    "smooth, adaptive": {"friction": {"model": "smooth"}},
    "stick-slip, adaptive": {},  # the defaults
}


def numpy_run() -> np.ndarray:
    """The whole closed loop as a per-step NumPy loop; returns the angles, shape (3, SAMPLES).

    The loop is the NumPy reference of the test suite (``tests/reference.py``), written from the
    paper's equations independently of the core: what a user writes without this project.
    """
    controller = reference.NnftsmcReference()
    x = np.zeros(6)
    angles = np.zeros((3, SAMPLES))
    for k in range(SAMPLES):
        t = k * DT
        angles[:, k] = x[:3]
        torque, _ = controller.update(x[:3], x[3:], np.full(3, np.sin(np.pi * t)), DT)
        x = reference.rk4_sample(x, torque, t, DT, SUBSTEPS, disturbance)
    return angles


def disturbance(t: float) -> np.ndarray:
    """``d_t = sin(πt) + 0.1 sin(20πt)`` on every axis, N·m."""
    return np.full(3, np.sin(np.pi * t) + 0.1 * np.sin(20 * np.pi * t))


def montecarlo_throughput(runs: int, plant: str, threads: int) -> dict[str, Any]:
    """Five-second NNFTSMC runs per second on ``threads`` threads (perturbed inertia and
    friction, metrics only)."""
    widths = {"inertia": 0.2, "max_static": 0.5}
    table = PLANTS[plant]
    _core.batch(CONTROLLER, LOOP, table, runs=4, perturbations=widths, threads=threads)
    start = time.perf_counter()
    _core.batch(CONTROLLER, LOOP, table, runs=runs, perturbations=widths, seed=1, threads=threads)
    seconds = time.perf_counter() - start
    return {
        "runs": runs,
        "plant": plant,
        "threads": threads,
        "seconds": seconds,
        "runs_per_second": runs / seconds,
    }


def update_cost(calls: int) -> float:
    """Seconds per ``Controller.update`` from Python (NNFTSMC, numpy inputs, torque read)."""
    controller = _core.Controller(CONTROLLER)
    zeros, reference = np.zeros(3), np.full(3, 0.1)
    best = float("inf")
    # Ten rounds: a short slowdown of the machine (seen right after the two-thread batches)
    # must not decide the figure.
    for _ in range(10):
        start = time.perf_counter()
        for _ in range(calls):
            _ = controller.update(zeros, zeros, reference, DT).torque
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def core_run(plant: str, duration: float = DURATION) -> dict[str, Any]:
    return _core.simulate(CONTROLLER, {**LOOP, "duration": duration}, plant=PLANTS[plant])


def api_run(plant: str) -> gimbalctl.SimulationResult:
    return gimbalctl.simulate(
        controller=CONTROLLER,
        plant=PLANTS[plant],
        reference=REFERENCE,
        disturbance=DISTURBANCE,
        sample_time=DT,
        duration=DURATION,
    )


def timed(call: Callable[[], Any], runs: int) -> tuple[dict[str, float | int], Any]:
    """Best and median wall time of `runs` calls (s), and what the last call returned."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - start)
    return {"runs": runs, "best_s": min(times), "median_s": statistics.median(times)}, result


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--numpy-runs", type=int, default=2, help="runs of the NumPy loop")
    parser.add_argument("--rust-runs", type=int, default=50, help="runs of each Rust case")
    parser.add_argument(
        "--montecarlo-runs", type=int, default=1000, help="runs of the Monte Carlo batch"
    )
    args = parser.parse_args()

    load_before = os.getloadavg()
    numpy_stats, numpy_angles = timed(numpy_run, args.numpy_runs)
    # Same scenario: the NumPy loop and the core agree on the smooth-friction trajectory.
    angle_gap = float(np.max(np.abs(numpy_angles - core_run("smooth, fixed 10")["angles"])))
    results = [
        {"case": "NumPy per-step loop", "plant": "smooth, fixed 10", "samples": SAMPLES}
        | numpy_stats
    ]
    rust_cases: list[tuple[str, str, int, Callable[[], Any]]] = [
        *[("gimbalctl._core.simulate", p, SAMPLES, partial(core_run, p)) for p in PLANTS],
        *[("gimbalctl.simulate", p, SAMPLES, partial(api_run, p)) for p in PLANTS],
        # One sample: what a call costs besides the loop (reading the tables, building arrays).
        (
            "gimbalctl._core.simulate",
            "stick-slip, adaptive",
            1,
            partial(core_run, "stick-slip, adaptive", DT),
        ),
    ]
    for name, plant, samples, call in rust_cases:
        call()  # warm-up: first-call costs
        stats, _ = timed(call, args.rust_runs)
        results.append({"case": name, "plant": plant, "samples": samples} | stats)
    throughput = [
        montecarlo_throughput(args.montecarlo_runs, plant, threads)
        for plant in ("stick-slip, adaptive", "stick-slip, fixed 10")
        for threads in (1, 2)
    ]
    update_s = update_cost(20000)
    load_after = os.getloadavg()

    lines = [
        f"NNFTSMC sine tracking, {DURATION:g} s at {1 / DT:g} Hz; "
        f"max |angle(NumPy) - angle(core)| on the smooth fixed-step plant: {angle_gap:.3g} rad; "
        f"load average {load_before[0]:.2f} before, {load_after[0]:.2f} after",
        "",
        "| case | plant | samples | runs | best | median | NumPy / case (best) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        # The speed-up over the NumPy loop, for the whole runs.
        r["numpy_ratio"] = numpy_stats["best_s"] / r["best_s"] if r["samples"] == SAMPLES else None
        ratio = f"{r['numpy_ratio']:.0f}×" if r["numpy_ratio"] else ""
        lines.append(
            f"| {r['case']} | {r['plant']} | {r['samples']} | {r['runs']} | "
            f"{r['best_s'] * 1e3:.3f} ms | {r['median_s'] * 1e3:.3f} ms | {ratio} |"
        )
    lines += [
        "",
        "| Monte Carlo (metrics only) | threads | runs | runs per second |",
        "|---|---:|---:|---:|",
    ]
    for row in throughput:
        lines.append(
            f"| {row['plant']} | {row['threads']} | {row['runs']} | {row['runs_per_second']:.0f} |"
        )
    lines += [
        "",
        f"`Controller.update` from Python (NNFTSMC, reading the torque): {update_s * 1e6:.2f} µs",
    ]
    print("\n".join(lines))
    TABLE.parent.mkdir(parents=True, exist_ok=True)
    TABLE.write_text("\n".join(lines) + "\n", encoding="utf-8")

    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    report = {
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "gimbalctl": gimbalctl.__version__,
        },
        "scenario": {
            "controller": CONTROLLER,
            "loop": LOOP,
            "plants": PLANTS,
            "samples": SAMPLES,
        },
        "load_average": {"before": load_before, "after": load_after},
        "max_angle_difference_rad": angle_gap,
        "cases": results,
        "montecarlo": throughput,
        "controller_update_s": update_s,
    }
    RESULTS.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"\nwritten {RESULTS} and {TABLE}")


if __name__ == "__main__":
    main()
