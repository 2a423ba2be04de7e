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
import time
from collections.abc import Callable
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

import gimbalctl
from gimbalctl import _core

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

# Table 1: diagonal frame inertias, kg·m².
JR = np.array([1.579e-2, 5.125e-2, 1.980e-2])  # JRxx, JRyy, JRzz
JP = np.array([1.794e-2, 1.112e-2, 2.482e-2])  # JPxx, JPyy, JPzz
JY = np.array([4.763e-2, 5.929e-2, 4.297e-2])  # JYxx, JYyy, JYzz

# Friction, eq. (2) with tanh(ω/ε) for sgn ω.
FM, FC, KV, ALPHA1, EPS = 0.06, 0.045, 0.5, 1.0, 0.01

# NNFTSMC gains of section 5.
ALPHA = np.array([1.43, 3.20, 5.48])
BETA = np.array([1.95, 1.90, 2.02])
PSI = np.array([45.65, 33.78, 11.81])
PHI = np.array([1.34, 1.36, 2.23])
GAMMA = np.array([0.02, 0.01, 0.02])
Q_OVER_P = 5 / 9
N_OVER_M = 1 / 5
BAND = 1e-3  # the terminal term is a quadratic inside |e| < BAND
CENTRES = np.linspace(-4.5, 4.5, 7)
WIDTH = 4.0
TD_SPEEDS = (40.0, 100.0)


def g_and_h(angles: np.ndarray, rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G(θ) and H(θ, θ̇), eqs. (8)-(9)."""
    sr, cr = np.sin(angles[0]), np.cos(angles[0])
    sp, cp = np.sin(angles[1]), np.cos(angles[1])
    dr, dp = rates[0], rates[1]
    g = np.array(
        [
            [JR[0] * cp, 0.0, JR[0] * sp],
            [0.0, JP[1], 0.0],
            [-JY[2] * cr * sp, JY[2] * sr, JY[2] * cr * cp],
        ]
    )
    kr, ky = JR[1] - JR[2], JY[1] - JY[0]
    h = np.array(
        [
            [dp * kr * sp, 0.0, dp * kr * cp],
            [0.0, 0.0, 0.0],
            [ky * (dr * sr * sp - dp * cr * cp), ky * dr * cr, ky * (dp * cr * sp - dr * sr * cp)],
        ]
    )
    return g, h


def friction(rates: np.ndarray) -> np.ndarray:
    return KV * rates + (FC + (FM - FC) * np.exp(-ALPHA1 * np.abs(rates))) * np.tanh(rates / EPS)


def disturbance(t: float) -> np.ndarray:
    return np.full(3, np.sin(np.pi * t) + 0.1 * np.sin(20 * np.pi * t))


def plant_derivative(x: np.ndarray, torque: np.ndarray, t: float) -> np.ndarray:
    """ẋ of eq. (10): x = [θ, ω], G ω̇ = T_M + d_t - δ(ω) - H ω."""
    g, h = g_and_h(x[:3], x[3:])
    accel = np.linalg.solve(g, torque + disturbance(t) - friction(x[3:]) - h @ x[3:])
    return np.concatenate([x[3:], accel])


def plant_sample(x: np.ndarray, torque: np.ndarray, t: float) -> np.ndarray:
    """One control sample: SUBSTEPS RK4 steps with the torque held."""
    h = DT / SUBSTEPS
    for k in range(SUBSTEPS):
        tk = t + k * h
        k1 = plant_derivative(x, torque, tk)
        k2 = plant_derivative(x + h / 2 * k1, torque, tk + h / 2)
        k3 = plant_derivative(x + h / 2 * k2, torque, tk + h / 2)
        k4 = plant_derivative(x + h * k3, torque, tk + h)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def fhan(x1: np.ndarray, x2: np.ndarray, r: float, h: float) -> np.ndarray:
    """Han's time-optimal synthesis function, eqs. (28)-(29), on arrays."""
    d = r * h
    y = x1 + h * x2
    a0 = np.sqrt(d * d + 8 * r * np.abs(y))
    a = np.where(np.abs(y) > h * d, x2 + (a0 - d) / 2 * np.sign(y), x2 + y / h)
    return np.where(np.abs(a) > d, -r * np.sign(a), -r * a / d)


def sig(x: float, exponent: float) -> float:
    """Signed power |x|^a sgn x."""
    return float(np.sign(x)) * abs(x) ** exponent


def terminal(e: float) -> tuple[float, float]:
    """sig^(q/p)(e) and its slope, with the quadratic inside |e| < BAND."""
    if abs(e) >= BAND:
        return sig(e, Q_OVER_P), Q_OVER_P * abs(e) ** (Q_OVER_P - 1)
    l1 = (2 - Q_OVER_P) * BAND ** (Q_OVER_P - 1)
    l2 = (Q_OVER_P - 1) * BAND ** (Q_OVER_P - 2)
    return l1 * e + l2 * e * abs(e), l1 + 2 * l2 * abs(e)


class Nnftsmc:
    """NNFTSMC, eqs. (18)-(34), with the two-stage tracking differentiator, eqs. (26)-(27)."""

    def __init__(self) -> None:
        self.weights = np.zeros((len(CENTRES), 3))
        self.td: list[np.ndarray] | None = None  # stage I value and rate, stage II value and rate

    def differentiate(self, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.td is None:
            self.td = [xd.copy(), np.zeros(3), np.zeros(3), np.zeros(3)]
        v1, v2, w1, w2 = self.td
        rate = v2 + DT * fhan(v1 - xd, v2, TD_SPEEDS[0], DT)
        accel = w2 + DT * fhan(w1 - rate, w2, TD_SPEEDS[1], DT)
        self.td = [v1 + DT * v2, rate, w1 + DT * w2, accel]
        return rate, accel

    def update(self, angles: np.ndarray, rates: np.ndarray, xd: np.ndarray) -> np.ndarray:
        rate_d, accel_d = self.differentiate(xd)
        g, h = g_and_h(angles, rates)
        b = np.linalg.inv(g)
        a_x2 = -b @ h @ rates
        e = angles - xd
        de = rates - rate_d
        s = np.zeros(3)
        v = np.zeros(3)
        for i in range(3):
            power, slope = terminal(e[i])
            s[i] = de[i] + ALPHA[i] * e[i] + BETA[i] * power
            model = accel_d[i] - a_x2[i] - ALPHA[i] * de[i] - BETA[i] * slope * de[i]
            v[i] = model - PSI[i] * s[i] - PHI[i] * sig(s[i], N_OVER_M)
        basis = np.exp(-((rates[None, :] - CENTRES[:, None]) ** 2).sum(axis=1) / (2 * WIDTH**2))
        torque = g @ v + self.weights.T @ basis
        self.weights -= DT * np.outer(basis, (s @ b) * GAMMA)
        return torque


def numpy_run() -> np.ndarray:
    """The whole closed loop; returns the angles at every sample, shape (3, SAMPLES)."""
    controller = Nnftsmc()
    x = np.zeros(6)
    angles = np.zeros((3, SAMPLES))
    for k in range(SAMPLES):
        t = k * DT
        angles[:, k] = x[:3]
        torque = controller.update(x[:3], x[3:], np.full(3, np.sin(np.pi * t)))
        x = plant_sample(x, torque, t)
    return angles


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
    }
    RESULTS.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"\nwritten {RESULTS}")


if __name__ == "__main__":
    main()
