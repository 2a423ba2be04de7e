"""One simulated hour of NNFTSMC on the sine reference with sensor noise (`make soak`).

3.6·10⁶ samples at 1 kHz, recorded as the network's weight norms once a second and the metrics
over every sample, for three adaptive laws: the paper's eq. (34), with σ-modification and with
projection. Each law runs in its own process, first for one minute and then for the hour, so
the peak resident memory of the two can be compared: memory must not grow with the duration.
Prints one table; exits 1 if a law's weights are not finite, memory grew by more than 10 %, the
projection let a weight norm past its bound, or σ-modification let the norms of the second half
of the run grow past 1.25 times the largest of the first half (bounded weights, as each law
promises). The paper's law promises no bound: its drift (last minute over first) is reported.

    python tests/soak.py [--duration 3600] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np

#: Growth of the largest weight norm from the first half of the run to the second that still
#: counts as bounded.
GROWTH = 1.25
#: The adaptive laws compared: the network table's leakage σ (1/s) and weight bound (‖Ŵ‖_F).
LAWS: dict[str, dict[str, float]] = {
    "paper, eq. (34)": {},
    "σ-modification, σ = 0.1 /s": {"leakage": 0.1},
    "projection, ‖Ŵ‖ ≤ 5": {"weight_bound": 5.0},
}
NOISE = {"angle_amplitude": 1e-4, "rate_amplitude": 1e-3, "seed": 7}
SHORT = 60.0


def run(law: str, duration: float) -> dict[str, Any]:
    """One run of ``law`` for ``duration`` s in this process."""
    import gimbalctl

    scenario = gimbalctl.load("sine_tracking_tuned")
    table = dict(scenario.controllers["NNFTSMC"])
    table["network"] = {**table.get("network", {}), **LAWS[law]}
    start = time.perf_counter()
    result = gimbalctl.simulate(
        scenario,
        table,
        duration=duration,
        noise=NOISE,
        record=("weight_norm",),
        record_every=1000,
    )
    seconds = time.perf_counter() - start
    norms = result.weight_norm
    minute = min(60, norms.shape[1])
    return {
        "samples": result.samples,
        "stopped": result.stopped,
        "seconds": seconds,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "max_weight_norm": float(norms.max()),
        "first_minute_weight_norm": float(norms[:, :minute].max()),
        "last_minute_weight_norm": float(norms[:, -minute:].max()),
        "first_half_weight_norm": float(norms[:, : max(norms.shape[1] // 2, 1)].max()),
        "second_half_weight_norm": float(norms[:, norms.shape[1] // 2 :].max()),
        "iae_per_s": float(result.metrics["iae"].sum() / duration),
        "finite": bool(np.isfinite(norms).all()),
    }


def in_subprocess(law: str, duration: float) -> dict[str, Any]:
    """:func:`run` in a fresh interpreter, so its peak memory is its own."""
    output = subprocess.run(
        [sys.executable, __file__, "--one", law, "--duration", str(duration)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(output)  # type: ignore[no-any-return]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3600.0, help="simulated seconds")
    parser.add_argument("--json", default=None, help="also write the figures here")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(run(args.one, args.duration)))
        return 0
    rows = {law: (in_subprocess(law, SHORT), in_subprocess(law, args.duration)) for law in LAWS}
    print(f"{args.duration:.0f} s simulated at 1 kHz, sensor noise {NOISE}")
    header = (
        "law",
        "wall s",
        f"peak MiB {SHORT:.0f} s / full",
        "max ‖Ŵᵢ‖",
        "first / last minute",
        "∫|e|dt per s",
    )
    print(" | ".join(header))
    healthy = True
    verdicts = []
    for law, (short, full) in rows.items():
        grew = full["peak_rss_mib"] > 1.1 * short["peak_rss_mib"]
        healthy &= full["finite"] and not grew and full["stopped"] is None
        settings = LAWS[law]
        if "weight_bound" in settings:
            within = full["max_weight_norm"] <= settings["weight_bound"] * (1 + 1e-9)
            verdicts.append(f"{law}: weights within the bound: {within}")
            healthy &= within
        elif "leakage" in settings:
            bounded = full["second_half_weight_norm"] <= GROWTH * full["first_half_weight_norm"]
            verdicts.append(f"{law}: weights bounded (second half ≤ {GROWTH}× first): {bounded}")
            healthy &= bounded
        else:
            drift = full["last_minute_weight_norm"] / max(full["first_minute_weight_norm"], 1e-300)
            verdicts.append(f"{law}: weights drift ×{drift:.3g} from the first minute to the last")
        print(
            f"{law} | {full['seconds']:.1f} | {short['peak_rss_mib']:.0f} / "
            f"{full['peak_rss_mib']:.0f} | {full['max_weight_norm']:.3g} | "
            f"{full['first_minute_weight_norm']:.3g} / {full['last_minute_weight_norm']:.3g} | "
            f"{full['iae_per_s']:.3g}"
        )
    for verdict in verdicts:
        print(verdict)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({law: {"short": s, "full": f} for law, (s, f) in rows.items()}, handle)
    return 0 if healthy else 1


if __name__ == "__main__":
    sys.exit(main())
