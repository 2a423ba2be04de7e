"""The docs say what the code and the committed measurements say: docs/readings.md, the
project's account of the paper's readings, covers every reading the report states and every
alternative it runs; benches/README.md quotes the committed instruction counts."""

from __future__ import annotations

import json
from pathlib import Path

from gimbalctl.report_text import READINGS_CHOSEN
from gimbalctl.reproduce import READINGS

READINGS_DOC = Path(__file__).resolve().parents[1] / "docs" / "readings.md"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def test_readings_doc_lists_every_reading_and_alternative() -> None:
    text = READINGS_DOC.read_text(encoding="utf-8")
    for what, chosen, _ in READINGS_CHOSEN:
        assert f"| {_cell(what)} | {_cell(chosen)} |" in text, what
    for name, _, _ in READINGS:
        assert f"| {_cell(name)} |" in text, name


def test_benches_readme_instruction_counts_are_the_committed_ones() -> None:
    """benches/README.md's callgrind table is benches/results/instructions.json, rounded."""
    root = Path(__file__).resolve().parents[1]
    counts = json.loads((root / "benches" / "results" / "instructions.json").read_text())
    text = (root / "benches" / "README.md").read_text(encoding="utf-8")
    names = {"pid": "PID", "smc": "SMC", "ftsmc": "FTSMC", "gftsmc": "GFTSMC", "nnftsmc": "NNFTSMC"}
    for case in counts:
        label = names[case["controller"]]
        if case["stepping"] == "fixed":
            label += ", 10 fixed sub-steps"
        assert f"| {label} | {case['per_sample'] / 1000:.1f} k |" in text, label
