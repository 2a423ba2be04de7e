"""NNFTSMC sine tracking, 5 s at 1 kHz: a plain per-step NumPy loop against gimbalctl's Rust core.

The scenario of section 5.2: ``xd = sin(πt)`` on every axis, ``d_t = sin(πt) + 0.1 sin(20πt)``
as a torque, 1 kHz control for 5 s (5000 samples), the Table 1 platform integrated by RK4 with
10 sub-steps per sample under a held torque, NNFTSMC with the paper's gains, network and two-stage
tracking differentiator, no measurement noise.

The NumPy loop below is written from the paper's equations the way a user would write it: one
Python iteration per sample, NumPy for the 3-vectors and 3×3 matrices. It uses the smooth
friction (``tanh`` in place of ``sgn``), so it is compared with the Rust core on the same smooth
friction; the core's default stick-slip friction is timed too. Every case is timed with
``time.perf_counter``, best of N runs. Results go to ``benches/results/python_vs_numpy.json``.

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
from pathlib import Path
from typing import Any

import numpy as np

import gimbalctl
from gimbalctl import _core

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import reference

RESULTS = Path(__file__).resolve().parent / "results" / "python_vs_numpy.json"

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
    "smooth": {"substeps": SUBSTEPS, "friction": {"model": "smooth"}},
    "stick-slip": {"substeps": SUBSTEPS},  # the default friction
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


def montecarlo_throughput(runs: int, substeps: int) -> dict[str, float | int]:
    """Five-second NNFTSMC runs per second over all cores (perturbed inertia and friction)."""
    plant = {"substeps": substeps}
    widths = {"inertia": 0.2, "max_static": 0.5}
    _core.batch(CONTROLLER, LOOP, plant, runs=4, perturbations=widths)  # warm-up
    start = time.perf_counter()
    _core.batch(CONTROLLER, LOOP, plant, runs=runs, perturbations=widths, seed=1)
    seconds = time.perf_counter() - start
    return {
        "runs": runs,
        "substeps": substeps,
        "seconds": seconds,
        "runs_per_second": runs / seconds,
    }


def core_run(friction_model: str, duration: float = DURATION) -> dict[str, Any]:
    return _core.simulate(CONTROLLER, {**LOOP, "duration": duration}, plant=PLANTS[friction_model])


def api_run(friction_model: str) -> gimbalctl.SimulationResult:
    return gimbalctl.simulate(
        controller=CONTROLLER,
        plant=PLANTS[friction_model],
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

    numpy_stats, numpy_angles = timed(numpy_run, args.numpy_runs)
    # Same scenario: the NumPy loop and the core agree on the smooth-friction trajectory.
    angle_gap = float(np.max(np.abs(numpy_angles - core_run("smooth")["angles"])))
    results = [
        {"case": "NumPy per-step loop", "friction": "smooth", "samples": SAMPLES, **numpy_stats}
    ]

    rust_cases: list[tuple[str, str, int, Callable[[], Any]]] = [
        ("gimbalctl._core.simulate", "smooth", SAMPLES, lambda: core_run("smooth")),
        ("gimbalctl._core.simulate", "stick-slip", SAMPLES, lambda: core_run("stick-slip")),
        ("gimbalctl.simulate", "smooth", SAMPLES, lambda: api_run("smooth")),
        ("gimbalctl.simulate", "stick-slip", SAMPLES, lambda: api_run("stick-slip")),
        # One sample: what a call costs besides the loop (reading the tables, building arrays).
        ("gimbalctl._core.simulate", "stick-slip", 1, lambda: core_run("stick-slip", DT)),
    ]
    for name, friction_model, samples, call in rust_cases:
        call()  # warm-up: first-call costs
        stats, _ = timed(call, args.rust_runs)
        results.append({"case": name, "friction": friction_model, "samples": samples, **stats})

    print(f"NNFTSMC sine tracking, {DURATION:g} s at {1 / DT:g} Hz, RK4 x{SUBSTEPS} sub-steps")
    print(f"max |angle(NumPy) - angle(core)| on smooth friction: {angle_gap:.3g} rad\n")
    header = f"{'case':<26} {'friction':<10} {'samples':>7} {'runs':>4} {'best':>11} {'median':>11}"
    print(f"{header} {'NumPy/case':>10}")
    for r in results:
        # The speed-up over the NumPy loop, for the whole runs.
        r["numpy_ratio"] = numpy_stats["best_s"] / r["best_s"] if r["samples"] == SAMPLES else None
        ratio = f"{r['numpy_ratio']:>9.1f}x" if r["numpy_ratio"] else f"{'':>10}"
        print(
            f"{r['case']:<26} {r['friction']:<10} {r['samples']:>7} {r['runs']:>4} "
            f"{r['best_s'] * 1e3:>8.3f} ms {r['median_s'] * 1e3:>8.3f} ms {ratio}"
        )

    throughput = [montecarlo_throughput(args.montecarlo_runs, n) for n in (SUBSTEPS, 1)]
    print()
    for row in throughput:
        print(
            f"Monte Carlo, {os.cpu_count()} cores, {row['substeps']:>2} sub-steps: "
            f"{row['runs_per_second']:.0f} five-second runs per second"
        )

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
            "substeps": SUBSTEPS,
        },
        "max_angle_difference_rad": angle_gap,
        "cases": results,
        "montecarlo": throughput,
    }
    RESULTS.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"\nwritten {RESULTS}")


if __name__ == "__main__":
    main()
