"""``gimbalctl reproduce`` end to end on a short horizon."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.slow
def test_reproduce_writes_every_promised_file(tmp_path: Path) -> None:
    out = tmp_path / "report"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "reproduce",
            "--out",
            str(out),
            "--duration",
            "0.4",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Table 2:" in proc.stdout
    report = (out / "REPORT.md").read_text(encoding="utf-8")
    for heading in (
        "## Readings chosen",
        "## How the controllers were tuned",
        "## Tables 2-5 beside the paper: paper gains",
        "## Tables 2-5 beside the paper: all tuned",
        "## The claims, cell by cell",
        "## Held-out runs",
        "## Sensitivity",
        "## What it takes to get the paper's numbers",
        "## Convergence",
        "## Figures",
    ):
        assert heading in report
    for number in range(4, 16):
        assert f"### Figure {number}" in report
    # The shipped fronts, with and without noise, and their plot.
    assert "## Tracking against torque variation, with and without sensor noise" in report
    assert "### Without sensor noise" in report and "### With sensor noise" in report
    assert (out / "figures" / "front.png").is_file()
    # The laws beyond the paper beside the tuned five, with the fronts of all nine.
    assert "## Beyond the paper: observer-based and super-twisting laws" in report
    assert "### Verdict" in report and "The hypothesis (an observer-based law" in report
    assert (out / "figures" / "beyond_front.png").is_file()
    # Every figure has a one-line caption under it.
    lines = report.splitlines()
    images = [i for i, line in enumerate(lines) if line.startswith("![")]
    captions = [lines[i + 2] for i in images]
    assert images and all(c.startswith("*") and c.endswith("*") for c in captions)
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert set(results["comparisons"]) == {"paper gains", "all tuned"}
    for comparison in results["comparisons"].values():
        assert set(comparison["metrics"]) == {"sine_tracking", "attitude_locking"}
        assert len(comparison["claims"]) == 12
        assert {c["nnftsmc_lowest"] for c in comparison["claims"]} <= {"yes", "tie", "no", "n/a"}
    assert set(results["tuned"]) == {"PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC"}
    beyond = results["beyond_the_paper"]
    assert beyond["labels"][5:] == ["GFTSMC-ESO", "NNFTSMC-ESO", "STSMC", "LADRC"]
    for path in results["figures"].values():
        assert (out / path).is_file()
    for experiment in ("sine_tracking", "attitude_locking"):
        for label in ("PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC"):
            assert (out / f"{experiment}_{label}.npz").is_file()
        for label in ("GFTSMC", "NNFTSMC"):
            assert (out / f"{experiment}_{label}_tuned.npz").is_file()
