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
        "## How the baselines were tuned",
        "## Tables 2-5",
        "## The claims, cell by cell",
        "## Sensitivity",
        "## Convergence",
        "## Figures",
    ):
        assert heading in report
    for number in range(4, 16):
        assert f"### Figure {number}" in report
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert set(results["metrics"]) == {"sine_tracking", "attitude_locking"}
    assert len(results["claims"]) == 12
    for path in results["figures"].values():
        assert (out / path).is_file()
    for experiment in ("sine_tracking", "attitude_locking"):
        for label in ("PID", "SMC", "FTSMC", "GFTSMC", "NNFTSMC"):
            assert (out / f"{experiment}_{label}.npz").is_file()
