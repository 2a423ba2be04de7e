"""REPORT.md of ``gimbalctl reproduce``: the text around the numbers."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import paper, paper_fit, report_beyond, report_front, vehicle
from .comparison import COMPARISONS, FAILS, HOLDS, NO_VERDICT, TIE
from .metrics import DESCRIPTIONS
from .report_figures import caption
from .simulate import AXES
from .tune_report import score_text

if TYPE_CHECKING:
    from .reproduce import Report, Run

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
        "h11, h33",
        "h11 = θ̇P (JRzz - JRyy) sin θP (list under eq. 8), h33 = -(JYyy - JYxx)(θ̇P cos θR sin θP + θ̇R sin θR cos θP)",
        "every row of H is then a constant times the time derivative of the same row of G, as the unambiguous entries h13, h31, h32 are (tested at random states); eq. (6)'s h11 and the h33 with one minus restored break it",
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
        "torque held over each 1 ms sample, plant RK4: one step per sample where the friction is smooth, 10 sub-steps where it is not",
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


def _yes(flag: bool | str) -> str:
    """A claim's outcome: ``yes``, ``tie`` (within the restart spread) or a bold ``no``."""
    if isinstance(flag, str):
        return "**no**" if flag == FAILS else flag
    return "yes" if flag else "**no**"


def _table_section(comparison: dict[str, dict[str, Run]], number: int) -> list[str]:
    experiment, metric, published = paper.TABLES[number]
    runs = comparison[experiment]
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


def _claim_counts(claims: list[dict[str, Any]], key: str) -> str:
    holds = sum(c[key] == HOLDS for c in claims)
    ties = sum(c[key] == TIE for c in claims)
    open_cells = sum(c[key] == NO_VERDICT for c in claims)
    unresolved = f", {open_cells} without a verdict (a search not converged)" if open_cells else ""
    return (
        f"**{holds} of {len(claims)}** cells ({ties} more tied within the restart spread"
        f"{unresolved})"
    )


def render(report: Report) -> str:
    from .reproduce import claims as claims_of

    every = {name: claims_of(report, name) for name in COMPARISONS}
    claims = every["paper gains"]
    paper_lowest = sum(c["paper_nnftsmc_lowest"] for c in claims)
    paper_ordered = sum(c["paper_full_order"] for c in claims)
    lines = [
        "# Reproduction of section 5 of Feng & Zhang (2021)",
        "",
        'W. Feng and X. Zhang, "Controller Design for Three-Axis Stabilized Platform Using Adaptive '
        'Global Fast Terminal Sliding Mode Control with Non-Linear Differentiator", *Energies* '
        "2021, 14(20), 6532.",
        "",
        f"Generated by `gimbalctl reproduce` in {report.seconds:.1f} s. Scenario files: "
        + ", ".join(f"`{Path(v).name}`" for v in report.scenarios.values())
        + ".",
        "",
        "## Summary",
        "",
        "Two comparisons, each with every controller under the same 3 N·m torque limit: **paper "
        "gains** (GFTSMC and NNFTSMC as published, PID, SMC and FTSMC tuned by `gimbalctl tune`) "
        "and **all tuned** (every controller tuned by the same procedure and budget).",
        "",
    ]
    for name in COMPARISONS:
        lines += [
            f"- {name}: **NNFTSMC lowest** (below PID, SMC and FTSMC) in "
            f"{_claim_counts(every[name], 'nnftsmc_lowest')}; **full ordering NNFTSMC < FTSMC < "
            f"SMC < PID** in {_claim_counts(every[name], 'full_order')}.",
        ]
    lines += [
        f"- The paper's own tables: NNFTSMC lowest in {paper_lowest} of {len(claims)} cells, "
        f"full ordering in {paper_ordered} of {len(claims)}.",
        f"- Plant-step convergence: worst relative IAE change {report.convergence['worst']:.2e} "
        "between the runs as reported and a fixed-step reference of 4n sub-steps "
        f"(tolerance {report.convergence['tolerance']:g}): "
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
        "## How the controllers were tuned",
        "",
        "The paper gives no gains for PID, SMC or FTSMC. Every tuned controller here comes from "
        "`gimbalctl tune` (`make tune`) on sine tracking: restarts of scipy's differential "
        "evolution over every gain of the law in log space, each polished by CMA-ES, the same "
        "population, budgets and number of restarts for every controller; objective the mean "
        "over the tuning variants (nominal, plant inertia ±20 % with the model unchanged, sensor "
        "noise with three seeds) of the total Σ|e|; shared constraints: the 3 N·m torque limit, "
        "a torque total variation per axis within 3× that of the ideal feedforward torque (on a "
        "noise variant, plus what the noise forces through the reference design, the default "
        "PID), a step of 0.1 rad on each axis that settles within 2 % by 1 s and stays there "
        "until 3 s, and for PID a stable linearised loop. Gain sets that diverge, break a budget "
        "or fail a check are infeasible. A search is converged when its polished restarts agree "
        "within 2 %; a controller whose search did not converge gives no verdict (n/a) where its "
        "value is not already better. Attitude locking and the held-out runs below were not "
        "used in tuning.",
        "",
        "| controller | gain sets × restarts, seed | best restart | worst restart | spread | "
        "converged | gains on a bound |",
        "|---|---|---:|---:|---:|---|---|",
    ]
    for label, record in report.tuned_record.items():
        best, worst = record.get("best"), record.get("worst")
        spread = (float(worst) - float(best)) / float(best) if best and worst else float("inf")
        bound = ", ".join(record.get("on_bound", [])) or "-"
        sets = f"{record.get('evaluations')} + {record.get('polish_evaluations', 0)}"
        budget = f"({sets}) × {record.get('restarts')}, {record.get('seed')}"
        converged = "yes" if record.get("converged", False) else "**no**"
        lines.append(
            f"| {label} | {budget} | {score_text(best)} | {score_text(worst)} | "
            f"{100 * spread:.2f} % | {converged} | {bound} |"
        )
    lines += [
        "",
        "For reference, the former single-bandwidth rule, no longer the basis of any verdict: "
        "every baseline gets one bandwidth ω (`gimbalctl.baselines`: PID poles at -ω; SMC "
        "s = ė + ω e, FTSMC s = ė + ω sig^(5/9)(e), switching gain the bound of the unmodelled "
        "acceleration, boundary layer min ρ / ω), total Σ|e| on sine tracking over the grid, "
        "without torque limit or variation budget:",
        "",
        "| ω [rad/s] | " + " | ".join(report.bandwidth_rule["scores"]) + " |",
        "|---:|" + "---:|" * len(report.bandwidth_rule["scores"]),
    ]
    for k, omega in enumerate(report.bandwidth_rule["grid"]):
        cells = [
            _fmt(report.bandwidth_rule["scores"][c][k], 2) for c in report.bandwidth_rule["scores"]
        ]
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
    for name in COMPARISONS:
        lines += [
            "",
            f"## Tables 2-5 beside the paper: {name}",
            "",
        ]
        for number in paper.TABLES:
            lines += _table_section(report.comparisons[name], number)
    lines += [
        "## The claims, cell by cell",
        "",
        "A gap is resolved only when the worse value, divided by 1 + the restart spread of that "
        "controller's tuning, is still above the better one; otherwise it is a tie (the paper's "
        "gains have no spread). n/a: a controller of the claim was tuned by a search that did "
        "not converge, and the gap does not already go its way.",
        "",
        "| table | axis | "
        + " | ".join(f"NNFTSMC lowest ({n}) | full order ({n})" for n in COMPARISONS)
        + " | NNFTSMC lowest (paper) | full order (paper) |",
        "|---|---|" + "---|---|" * len(COMPARISONS) + "---|---|",
    ]
    for k, c in enumerate(claims):
        ours = [every[n][k] for n in COMPARISONS]
        pairs = " | ".join(f"{_yes(o['nnftsmc_lowest'])} | {_yes(o['full_order'])}" for o in ours)
        lines.append(
            f"| {c['table']} | {c['axis']} | {pairs} "
            f"| {_yes(c['paper_nnftsmc_lowest'])} | {_yes(c['paper_full_order'])} |"
        )
    lines += [
        "",
        "The paper's FTSMC pitch and yaw cells are identical in Tables 2 and 3 "
        "(276.1214, 22.1856), most likely a copy error in the paper.",
        *_held_out_section(report),
        *report_front.section(),
        *_vehicle_section(report),
        *report_beyond.section(report.beyond, report.vehicle),
        "",
        "## Sensitivity to the open readings",
        "",
        "Comparison with the paper's gains. Change of each controller's total Σ|e| (three axes) "
        "when one reading is switched, in "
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
    if report.paper_fit is not None:
        lines += ["", paper_fit.render(report.paper_fit).rstrip()]
        lines += [
            "",
            "The same distance for both comparisons at the readings chosen above (the search "
            "above varies the readings of the first):",
            "",
            "| comparison | Tables 2-3 | Tables 4-5 |",
            "|---|---:|---:|",
        ]
        for name, runs in report.comparisons.items():
            far = [
                paper_fit.distance({c: r.metrics for c, r in runs[experiment].items()}, tables)
                for experiment, tables in (
                    ("sine_tracking", paper_fit.SINE_TABLES),
                    ("attitude_locking", paper_fit.LOCKING_TABLES),
                )
            ]
            lines.append(f"| {name} | {far[0]:.2f} | {far[1]:.2f} |")
    conv = report.convergence
    lines += [
        "",
        "## Convergence of the plant step",
        "",
        "Total Σ|e| (three axes) as reported above (the scenario's stepping: adaptive takes one "
        "plant step per 1 ms sample where the friction is smooth and n sub-steps where it is not), "
        "against fixed stepping at 2n and 4n sub-steps on every sample; the check is the run "
        f"against 4n, tolerance {conv['tolerance']:g} relative.",
        "",
        "| experiment | controller | stepping, n | Σ\\|e\\| as run | fixed 2n | fixed 4n "
        "| change run→4n | change 2n→4n |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for c in conv["cases"]:
        a, b, d = c["iae"]
        lines.append(
            f"| {c['experiment']} | {c['controller']} | {c['stepping']}, {c['substeps'][0]} | "
            f"{_fmt(a)} | {_fmt(b)} | {_fmt(d)} | {c['relative_to_reference']:.2e} | "
            f"{c['relative_20_40']:.2e} |"
        )
    above = [c for c in conv["cases"] if c["relative_to_reference"] > conv["tolerance"]]
    if not above:
        verdict = "All agree within the tolerance."
    else:
        parts = []
        for c in above:
            trend = (
                "the fixed-step reference has converged (2n→4n is below the tolerance), so the "
                "run under-resolves this loop"
                if c["relative_20_40"] <= conv["tolerance"]
                else "the reference itself is still moving with the step: read with care"
            )
            parts.append(f"{c['controller']} in {c['experiment']} ({trend})")
        verdict = "**Above the tolerance**: " + "; ".join(parts) + "."
    lines += ["", verdict, "", "## Figures", ""]
    for name, path in report.figures.items():
        lines += [f"### {name}", "", f"![{name}]({path})", "", f"*{caption(name)}*", ""]
    return "\n".join(lines) + "\n"


def _vehicle_section(report: Report) -> list[str]:
    """The tuned controllers on the rigid chain and on a moving vehicle (:mod:`gimbalctl.vehicle`)."""
    if not report.vehicle:
        return []
    return [
        "",
        "## Beyond the paper's plant: the rigid chain, a moving vehicle, real sensors",
        "",
        "The paper's eqs. (3)-(10) leave out the inertia each motor carries (docs/model.md); "
        '`plant.model = "rigid_body"` is the chain of three rigid frames, on a base that may '
        f"turn. The held-out scenario `{vehicle.SHIPPED_FILE}` puts it on a swaying vehicle "
        "with the sensors and motor driver of `gimbalctl.vehicle` (representative numbers, "
        "sources there). No controller was tuned on any of this.",
        "",
        *vehicle.markdown_lines(report.vehicle),
    ]


def _held_out_section(report: Report) -> list[str]:
    lines = [
        "",
        "## Held-out runs (not used in tuning)",
        "",
        "Total Σ|e| (three axes), with the largest peak torque [N·m] and share of samples in "
        "saturation over the axes.",
    ]
    for name in COMPARISONS:
        table = report.held_out[name]
        labels = list(next(iter(table.values())))
        lines += [
            "",
            f"{name}:",
            "",
            "| scenario | " + " | ".join(labels) + " |",
            "|---|" + "---:|" * len(labels),
        ]
        for variant, row in table.items():
            cells = [
                f"{_fmt(row[c]['iae_sum'], 2)} ({row[c]['peak_torque']:.2f}, "
                f"{100 * row[c]['saturated_share']:.0f} %)"
                for c in labels
            ]
            lines.append(f"| {_cell(variant)} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "What the network adds: NNFTSMC of each comparison, total Σ|e| (three axes) with and "
        "without its RBF network, the gains unchanged.",
        "",
        "| comparison | experiment | with the network | without | change |",
        "|---|---|---:|---:|---:|",
    ]
    for name, experiments in report.ablation.items():
        for experiment, pair in experiments.items():
            with_net, without = pair["with"], pair["without"]
            change = (
                f"{100 * (with_net - without) / without:+.1f} %"
                if with_net is not None and without
                else "-"
            )
            lines.append(
                f"| {name} | {experiment.replace('_', ' ')} | {_fmt(with_net, 2)} | "
                f"{_fmt(without, 2)} | {change} |"
            )
    return lines
