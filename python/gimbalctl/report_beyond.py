"""The report's section beyond the paper (:mod:`gimbalctl.beyond`): the four laws tuned like the
paper's five, every held-out run, the ablations, the fronts of all nine and the verdict on the
hypothesis that an observer-based law beats tuned NNFTSMC by 2× or more."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import beyond, front

#: Where :func:`figure` draws the nine fronts, relative to the report folder.
FIGURE = "figures/beyond_front.png"


def _number(value: float | None, digits: int = 3) -> str:
    return "diverged" if value is None else f"{value:.{digits}g}"


def _tuning_rows(result: Mapping[str, Any]) -> list[str]:
    lines = [
        "| controller | best score | worst restart | converged |",
        "|---|---:|---:|---|",
    ]
    for label, record in result["tuning"].items():
        best, worst = record.get("best"), record.get("worst")
        converged = "yes" if record.get("converged") else "no"
        if not record.get("feasible"):
            converged += " (nothing feasible)"
        lines.append(f"| {label} | {_number(best, 4)} | {_number(worst, 4)} | {converged} |")
    return lines


def _values_table(values: Mapping[str, Mapping[str, float | None]], labels: list[str]) -> list[str]:
    lines = [
        "| held-out run | " + " | ".join(labels) + " |",
        "|---|" + "---:|" * len(labels),
    ]
    for run, by_label in values.items():
        finite = [v for v in by_label.values() if v is not None]
        low = min(finite) if finite else None
        cells = []
        for label in labels:
            text = _number(by_label.get(label))
            cells.append(f"**{text}**" if low is not None and by_label.get(label) == low else text)
        lines.append(f"| {run} | " + " | ".join(cells) + " |")
    return lines


def _ablation_rows(result: Mapping[str, Any]) -> list[str]:
    parts = {name: name.split(" without the ") for name in next(iter(result["ablations"].values()))}
    lines = [
        "| held-out run | law | part removed | with | without | without / with |",
        "|---|---|---|---:|---:|---:|",
    ]
    for run, by_name in result["ablations"].items():
        for name, (label, part) in parts.items():
            with_part = result["held_out"][run][label]["iae_sum"]
            without = by_name[name]["iae_sum"]
            ratio = (
                f"{without / with_part:.3g}×"
                if with_part is not None and without is not None and with_part > 0
                else "n/a"
            )
            lines.append(
                f"| {run} | {label} | {part} | {_number(with_part)} | {_number(without)} "
                f"| {ratio} |"
            )
    return lines


def verdict_lines(rows: list[dict[str, Any]]) -> list[str]:
    """The plain verdict: the best law per run and by how much, then the hypothesis."""
    lines = []
    for row in rows:
        if row["best"] is None:
            lines.append(f"- **{row['run']}**: every law diverged.")
            continue
        margin = (
            f", {row['margin']:.3g}× better than the next, {row['runner_up']}"
            if row["margin"] is not None
            else ""
        )
        lines.append(f"- **{row['run']}**: {row['best']} is best{margin}.")
    judged = [r for r in rows if r["holds"] is not None]
    held = [r for r in judged if r["holds"]]
    factors = ", ".join(
        f"{r['run']} {r['factor']:.2g}× ({r['observer']})"
        if r["factor"] is not None
        else f"{r['run']} NNFTSMC diverged, {r['observer']} did not"
        for r in judged
    )
    outcome = (
        "holds on every held-out run"
        if judged and len(held) == len(judged)
        else f"holds on {len(held)} of {len(judged)} held-out runs"
    )
    lines += [
        "",
        f"The hypothesis (an observer-based law beats tuned NNFTSMC by "
        f"{beyond.HYPOTHESIS_FACTOR:g}× or more at the same torque limit and variation budget) "
        f"{outcome}. NNFTSMC's value over the best observer-based law's, per run: {factors} "
        "(above 1: the observer-based law is better).",
    ]
    return lines


def section(result: Mapping[str, Any] | None, paper_vehicle: Mapping[str, Any]) -> list[str]:
    """Markdown lines of the section (none when the laws beyond the paper were not tuned)."""
    if result is None:
        return []
    labels = list(result["labels"])
    values = beyond.run_values(result, paper_vehicle)
    points = beyond.fronts()
    four = [label for label in labels if label in beyond.CONTROLLERS]
    pairs = [(a, "NNFTSMC") for a in four] + [(a, "LADRC") for a in four if a != "LADRC"]
    lines = [
        "",
        "## Beyond the paper: observer-based and super-twisting laws",
        "",
        "The paper's network sees only the rates, so it can learn friction but not a disturbance "
        "that depends on time. Four laws that estimate or reject the whole disturbance "
        "(docs/observers.md): GFTSMC and NNFTSMC with an extended state observer whose "
        "estimate joins the compensation (GFTSMC-ESO, NNFTSMC-ESO), super-twisting on the "
        "paper's surface (STSMC), and linear ADRC (LADRC). Each was tuned on sine tracking by "
        "the procedure, 3 N·m torque limit and variation budget that tuned the paper's five "
        "(the shipped `make tune` results), first at the five's budgets, then, because three "
        "of the four did not converge there, again at 2.5 times them, warm-started from the "
        "first (`make beyond`; docs/observers.md has both). Mean total Σ|e| over the tuning "
        "variants:",
        "",
        *_tuning_rows(result),
        "",
        "Held out (none used in tuning): total Σ|e| over the axes (rad) for the report's "
        "held-out runs; for the swaying vehicle of the section above, the RMS attitude error "
        "summed over the axes (degrees). Lowest in bold:",
        "",
        *_values_table(values, labels),
        "",
        "Ablations, on the same runs: each law's tuned gains without the part it adds to the "
        "paper's surface (Σ|e| over the axes):",
        "",
        *_ablation_rows(result),
        "",
        "### Fronts of all nine",
        "",
        *front.markdown_lines(points, 4, pairs),
        f"![Best Σ|e| against the variation budget, all nine]({FIGURE})",
        "",
        "*The fronts of the section above with the four laws beyond the paper: each curve one "
        "controller's best Σ|e| as its torque-variation budget grows; lower is better.*",
        "",
        "### Verdict",
        "",
        *verdict_lines(beyond.verdict(values)),
        "",
    ]
    return lines


def figure(out: Path, sample_time: float = 1e-3) -> None:
    """Draws the nine fronts into ``out /`` :data:`FIGURE` (nothing when none is shipped)."""
    points = beyond.fronts()
    if points:
        fig, _ = front.plot(points, sample_time)
        (out / FIGURE).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out / FIGURE, dpi=110)
