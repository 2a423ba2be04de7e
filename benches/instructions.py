"""Instructions per closed-loop sample, counted by callgrind on ``profile_run``.

Each case runs ``target/release/examples/profile_run <controller> <stepping> <runs>`` under
``valgrind --tool=callgrind`` with one run and with three; the difference divided by the 10000
extra samples is the cost of one sample, free of start-up and of the load on the machine (the
same binary and inputs give the same count). Writes ``results/instructions.json``.

    cargo build --release -p gimbalctl-benches --example profile_run
    python3 benches/instructions.py
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "target" / "release" / "examples" / "profile_run"
OUT = ROOT / "benches" / "results" / "instructions.json"
CASES = [(kind, "adaptive") for kind in ("pid", "smc", "ftsmc", "gftsmc", "nnftsmc")] + [
    ("nnftsmc", "fixed")
]
SAMPLES_PER_RUN = 5000


def collected(kind: str, stepping: str, runs: int) -> int:
    """Instructions of one whole `profile_run` invocation."""
    with tempfile.TemporaryDirectory() as scratch:
        done = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={scratch}/out",
                str(DRIVER),
                kind,
                stepping,
                str(runs),
            ],
            capture_output=True,
            text=True,
            check=False,
        )
    match = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or match is None:
        sys.exit(f"instructions.py: callgrind of {kind} {stepping} failed:\n{done.stderr}")
    return int(match.group(1))


def main() -> None:
    if not DRIVER.is_file():
        sys.exit(
            f"instructions.py: {DRIVER} not found: "
            "cargo build --release -p gimbalctl-benches --example profile_run"
        )
    results = []
    for kind, stepping in CASES:
        per_sample = (collected(kind, stepping, 3) - collected(kind, stepping, 1)) / (
            2 * SAMPLES_PER_RUN
        )
        results.append({"controller": kind, "stepping": stepping, "per_sample": per_sample})
        print(f"{kind:8s} {stepping:9s} {per_sample:8.0f} instructions per sample")
    OUT.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
