"""REPORT.md of ``gimbalctl reproduce``: the text around the numbers."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from . import paper
from .metrics import DESCRIPTIONS
from .simulate import AXES

if TYPE_CHECKING:
    from .reproduce import Report

READINGS_CHOSEN = (
    (
        "Signs of G and H (eqs. 5-8)",
        "minus restored wherever an operator is missing; g31 = -JYzz cos θR sin θP",
        "plus signs survive extraction, so a missing operator was a minus; det G = JRxx·JPyy·JYzz·cos θR holds only with these signs (tested for all angles)",
    ),
    (
        "g32",
        "JYzz sin θR (eq. 5)",
        "the equation is the derivation; h32 = (JYyy-JYxx) θ̇R cos θR is the derivative of sin θR",
    ),
    (
        "Angles inside G, H",
        "θR, θP = platform roll and pitch angles x1[0], x1[1]",
        "eq. (10) identifies the platform rates with ω_P",
    ),
    (
        "d_t",
        "a torque (N·m) beside the motor torque",
        "as an acceleration the attitude-locking disturbance never exceeds static friction: the platform never moves and every controller scores 0",
    ),
    (
        "Fc, α, α1, exponent",
        "Fc = 0.75 Fm = 0.045 N·m, α = 0.01 rad/s, α1 = 1, e^(-α1|θ̇|)",
        "the servo examples the friction model comes from",
    ),
    (
        "Driving force in eq. (1)",
        "the friction torque that holds the axis at zero acceleration given every other torque (coupled solve)",
        "the stick branch must see the net non-friction torque, not the motor torque alone",
    ),
    (
        "Stick-slip integration",
        "stuck state: an axis in the band whose holding torque is within Fm is set exactly at rest at each plant sub-step",
        "the literal band lets axes creep at up to α and results drift with the step",
    ),
    (
        "Control hold / plant step",
        "torque held over each 1 ms sample, plant RK4 with 10 sub-steps",
        "convergence check below",
    ),
    (
        "Adaptive law sign",
        "Ŵ̇ = -h sᵀ B Γ",
        "the only sign for which L̇ ≤ 0 in eqs. (35)-(39); the printed sign diverges",
    ),
    (
        "Ŵ(0), integration of Ŵ",
        "Ŵ(0) = 0 (`initial_weights`), forward Euler at the 1 ms sample, network evaluated before the update",
        "not stated in the paper",
    ),
    (
        "Terminal singularity",
        "sig^(5/9) replaced by a C¹ quadratic inside |e| < 1e-3 rad",
        "keeps d/dt sig^(q/p)(e) finite at e = 0",
    ),
    (
        "Differentiator",
        "canonical fhan(x1 - v, x2, r, h0), h0 = h, r = 40 and 100, started at the first sample with zero rate, updated before use",
        "the printed order of stage I is positive feedback and diverges",
    ),
    ("Error reference", "e = x1 - xd (the reference itself)", "eq. (17)"),
    (
        "Reference derivatives",
        "every sliding-mode controller takes ẋd, ẍd from its own differentiator (Figure 2); PID needs none",
        "the same front end for every model-based law",
    ),
    ("Initial conditions", "platform at rest at 0 rad", "not stated; the reference starts at 0"),
    (
        "Attitude-locking burst",
        "d_tx = d_ty = sin(5πt), d_tz = 0.5 sin(πt) on 3 ≤ t ≤ 3.2 s, all with + sign",
        "signs possibly lost; + is the reading that keeps the printed text",
    ),
)


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None or not np.isfinite(value):
        return "diverged"
    return f"{value:.{digits}f}"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def _yes(flag: bool) -> str:
    return "yes" if flag else "**no**"


def _table_section(report: Report, number: int) -> list[str]:
    experiment, metric, published = paper.TABLES[number]
    runs = report.runs[experiment]
    integral = {"iae_sum": "iae", "ise_sum": "ise"}[metric]
    name = "IAE" if metric == "iae_sum" else "ISE"
    lines = [
        f"### Table {number}: {experiment.replace('_', ' ')}, {name} "
        f"(Σ over the {len(runs['PID'].result.time)} samples, the paper's convention)",
        "",
        "| axis | "
        + " | ".join(f"{c} paper | {c} ours" for c in paper.CONTROLLERS)
        + " | GFTSMC ours |",
        "|---|" + "---:|---:|" * len(paper.CONTROLLERS) + "---:|",
    ]
    for i, axis in enumerate(AXES):
        cells = []
        for c in paper.CONTROLLERS:
            cells.append(f"{published[c][i]:.4f} | {_fmt(runs[c].value(metric, i))}")
        gf = runs["GFTSMC"].value(metric, i)
        lines.append(f"| {axis} | " + " | ".join(cells) + f" | {_fmt(gf)} |")
    lines += [
        "",
        f"Same runs as time integrals ({DESCRIPTIONS[integral][0]}, {DESCRIPTIONS[integral][1]}):",
        "",
        "| axis | " + " | ".join(runs) + " |",
        "|---|" + "---:|" * len(runs),
    ]
    for i, axis in enumerate(AXES):
        values = [_fmt(r.value(integral, i), 5) for r in runs.values()]
        lines.append(f"| {axis} | " + " | ".join(values) + " |")
    lines.append("")
    return lines


def render(report: Report, claims: list[dict[str, Any]]) -> str:
    lowest = sum(c["nnftsmc_lowest"] for c in claims)
    ordered = sum(c["full_order"] for c in claims)
    paper_lowest = sum(c["paper_nnftsmc_lowest"] for c in claims)
    paper_ordered = sum(c["paper_full_order"] for c in claims)
    chosen = report.tuning["chosen"]
    lines = [
        "# Reproduction of section 5 of Feng & Zhang (2021)",
        "",
        'W. Feng and X. Zhang, "Controller Design for Three-Axis Stabilized Platform Using Adaptive '
        'Global Fast Terminal Sliding Mode Control with Non-Linear Differentiator", *Energies* '
        "2021, 14(20), 6532.",
        "",
        f"Generated by `gimbalctl reproduce` in {report.seconds:.1f} s. Scenario files: "
        + ", ".join(f"`{v}`" for v in report.scenarios.values())
        + ".",
        "",
        "## Summary",
        "",
        f"- **NNFTSMC lowest** (below PID, SMC and FTSMC): holds in **{lowest} of {len(claims)}** "
        f"table cells here (the paper's own tables: {paper_lowest} of {len(claims)}).",
        f"- **Full ordering NNFTSMC < FTSMC < SMC < PID**: holds in **{ordered} of {len(claims)}** "
        f"cells here (the paper's own tables: {paper_ordered} of {len(claims)}).",
        f"- Baselines tuned by one rule (below): PID ω = {chosen['PID']:g}, SMC ω = {chosen['SMC']:g}, "
        f"FTSMC ω = {chosen['FTSMC']:g} rad/s"
        + (
            " (the top of the grid: the cap at the NNFTSMC's fastest pole binds)."
            if all(w == max(report.tuning["grid"]) for w in chosen.values())
            else "."
        ),
        f"- Plant-step convergence: worst relative IAE change {report.convergence['worst']:.2e} "
        f"between 10 and 20 sub-steps (tolerance {report.convergence['tolerance']:g}): "
        f"{'holds' if report.convergence['holds'] else '**does not hold**'}.",
        "",
        "Where a claim does not hold in our runs, the tables below say so cell by cell. Our "
        "numbers are not expected to match the paper's digits: the paper leaves the readings "
        "listed next open and gives no baseline gains.",
        "",
        "## Readings chosen",
        "",
        "| what | chosen | why |",
        "|---|---|---|",
    ]
    lines += [f"| {_cell(a)} | {_cell(b)} | {_cell(c)} |" for a, b, c in READINGS_CHOSEN]
    lines += [
        "",
        "## How the baselines were tuned",
        "",
        "The paper gives no gains for PID, SMC or FTSMC. Every baseline gets one free bandwidth ω, "
        "mapped to gains by the same rule (`gimbalctl.baselines`): PID places the three poles of "
        "each axis J θ̈ = u at -ω; SMC uses s = ė + ω e and FTSMC s = ė + ω sig^(5/9)(e), both with "
        "the switching gain K_i equal to the bound ρ_i of the acceleration they do not model "
        "(static plus viscous friction at the largest reference rate plus the largest disturbance, "
        "over the axis inertia) and a boundary layer φ = min ρ / ω. ω is picked for each family "
        "from the same grid, capped at the paper NNFTSMC's fastest pole (Ψ_roll = 45.65 rad/s), "
        "by the lowest total Σ|e| on sine tracking, and then used unchanged for attitude locking. "
        "GFTSMC and NNFTSMC use the paper's gains.",
        "",
        "| ω [rad/s] | " + " | ".join(report.tuning["scores"]) + " |",
        "|---:|" + "---:|" * len(report.tuning["scores"]),
    ]
    for k, omega in enumerate(report.tuning["grid"]):
        cells = [_fmt(report.tuning["scores"][c][k], 2) for c in report.tuning["scores"]]
        lines.append(f"| {omega:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Section 5.1: the tracking differentiator",
        "",
        "Error of the rate estimate of sin(πt) sampled at 500 Hz, after 1 s (rad/s):",
        "",
        "| case | estimator | RMS | max |",
        "|---|---|---:|---:|",
    ]
    for case, value in report.differentiator.items():
        for name, err in value["errors"].items():
            lines.append(
                f"| {case.replace('_', '-')} | {name} | {err['rms']:.4f} | {err['max']:.4f} |"
            )
    lines += ["", "## Tables 2-5 beside the paper", ""]
    for number in paper.TABLES:
        lines += _table_section(report, number)
    lines += [
        "## The claims, cell by cell",
        "",
        "| table | axis | NNFTSMC lowest (ours) | full order (ours) | NNFTSMC lowest (paper) | full order (paper) |",
        "|---|---|---|---|---|---|",
    ]
    for c in claims:
        lines.append(
            f"| {c['table']} | {c['axis']} | {_yes(c['nnftsmc_lowest'])} | {_yes(c['full_order'])} "
            f"| {_yes(c['paper_nnftsmc_lowest'])} | {_yes(c['paper_full_order'])} |"
        )
    lines += [
        "",
        "The paper's FTSMC pitch and yaw cells are identical in Tables 2 and 3 "
        "(276.1214, 22.1856), most likely a copy error in the paper.",
        "",
        "## Sensitivity to the open readings",
        "",
        "Change of each controller's total Σ|e| (three axes) when one reading is switched, in "
        "percent of the chosen reading's value; last column: which of the paper's four "
        "controllers is lowest under that reading.",
        "",
        "| reading | experiment | " + " | ".join(report.runs["sine_tracking"]) + " | lowest |",
        "|---|---|" + "---:|" * len(report.runs["sine_tracking"]) + "---|",
    ]
    for row in report.sensitivity:
        cells = [
            ("diverged" if v is None else f"{v:+.1f}%") for v in row["change_percent"].values()
        ]
        lines.append(
            f"| {_cell(row['reading'])} ({_cell(row['what'])}) | {row['experiment']} | "
            + " | ".join(cells)
            + f" | {row['lowest_of_paper_four']} |"
        )
    conv = report.convergence
    lines += [
        "",
        "## Convergence of the plant step",
        "",
        f"Total Σ|e| (three axes) with 10 (used above), 20 and 40 plant sub-steps per 1 ms "
        f"sample; the check is 10 against 20, tolerance {conv['tolerance']:g} relative.",
        "",
        "| experiment | controller | Σ\\|e\\| (10) | (20) | (40) | change 10→20 | change 20→40 |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for c in conv["cases"]:
        a, b, d = c["iae"]
        lines.append(
            f"| {c['experiment']} | {c['controller']} | {_fmt(a)} | {_fmt(b)} | "
            f"{_fmt(d)} | {c['relative_10_20']:.2e} | {c['relative_20_40']:.2e} |"
        )
    above = [c for c in conv["cases"] if c["relative_10_20"] > conv["tolerance"]]
    if not above:
        verdict = "All agree within the tolerance."
    else:
        parts = []
        for c in above:
            trend = (
                "still converging: the change shrinks from 10→20 to 20→40, so 10 sub-steps "
                "under-resolve this high-gain switching loop"
                if c["relative_20_40"] < c["relative_10_20"] / 2
                else "not converging with the step: read this case with care"
            )
            parts.append(f"{c['controller']} in {c['experiment']} ({trend})")
        verdict = "**Above the tolerance**: " + "; ".join(parts) + "."
    lines += ["", verdict, "", "## Figures", ""]
    for name, path in report.figures.items():
        lines += [f"### {name}", "", f"![{name}]({path})", ""]
    return "\n".join(lines) + "\n"
