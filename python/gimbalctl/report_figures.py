"""Figures 4-15 of ``gimbalctl reproduce`` and the torque comparisons, written as PNG files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import plots, report_beyond, report_front
from .tune import TORQUE_LIMIT

if TYPE_CHECKING:
    from .reproduce import Report, Run


#: What to look at in each figure of a closed-loop experiment, by its place in the five (6-10,
#: 11-15).
_EXPERIMENT_CAPTIONS = (
    "The disturbance d_t on each axis and the NNFTSMC platform rate it drives.",
    "The NNFTSMC angle on each axis against the reference.",
    "Each controller's tracking error e = x - xd per axis: smaller and flatter is better.",
    "Each controller's angle against the reference (dashed).",
    "Each controller's rate against the reference rate (dashed).",
)


def caption(name: str) -> str:
    """One line under figure ``name`` (a key of :func:`figures`) saying what to look at."""
    if name in ("Figure 4", "Figure 5"):
        return (
            "How closely each estimate follows the true rate π cos(πt) (dashed), and the "
            "noise each leaves."
        )
    if name.startswith("Figure "):
        return _EXPERIMENT_CAPTIONS[(int(name.removeprefix("Figure ")) - 6) % 5]
    if name.startswith("torque "):
        return (
            f"The torque each controller commands, within the shared {TORQUE_LIMIT:g} N·m "
            "limit: its size and chatter."
        )
    return (
        "The same for every controller tuned by one procedure: compare it with the paper-gains "
        "figure."
    )


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=110)


def _experiment_figures(
    runs: dict[str, Run], first: int, experiment: str
) -> list[tuple[int, str, tuple[Any, Any]]]:
    """Figures ``first`` to ``first + 4`` of one closed-loop experiment (6-10 or 11-15)."""
    results = [r.result for r in runs.values()]
    nn = runs["NNFTSMC"].result
    title = experiment.replace("_", " ")
    disturbance = [
        ("d_t", nn.signals["disturbance"], "N·m"),
        ("NNFTSMC rate", nn.signals["rates"], "rad/s"),
    ]
    angle = [
        ("reference", nn.signals["reference"], "rad"),
        ("NNFTSMC angle", nn.signals["angles"], "rad"),
    ]
    return [
        (
            first,
            "disturbance_and_rate",
            plots.signals_panel(
                nn.time, disturbance, f"Figure {first}: disturbance and platform rate ({title})"
            ),
        ),
        (
            first + 1,
            "angle",
            plots.signals_panel(
                nn.time, angle, f"Figure {first + 1}: platform angle under NNFTSMC ({title})"
            ),
        ),
        (
            first + 2,
            "error",
            plots.compare(results, "error", f"Figure {first + 2}: tracking error ({title})"),
        ),
        (
            first + 3,
            "attitude",
            plots.compare(
                results, "angles", f"Figure {first + 3}: attitude ({title})", reference=True
            ),
        ),
        (
            first + 4,
            "rate",
            plots.compare(
                results,
                "rates",
                f"Figure {first + 4}: angular velocity ({title})",
                reference=True,
            ),
        ),
    ]


def figures(report: Report, out: Path) -> dict[str, str]:
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    made: dict[str, str] = {}
    for number, case in ((4, "noise_free"), (5, "noisy")):
        c = report.differentiator[case]
        title = f"Figure {number}: rate of sin(πt) at 500 Hz, {case.replace('_', '-')}"
        fig, _ = plots.differentiator(c["time"], c["truth"], c["td"], c["quotient"], title)
        name = f"figure{number:02d}_differentiator_{case}.png"
        _save(fig, fig_dir / name)
        made[f"Figure {number}"] = f"figures/{name}"
    for first, experiment in ((6, "sine_tracking"), (11, "attitude_locking")):
        for number, suffix, (fig, _) in _experiment_figures(
            report.runs[experiment], first, experiment
        ):
            name = f"figure{number:02d}_{experiment}_{suffix}.png"
            _save(fig, fig_dir / name)
            made[f"Figure {number}"] = f"figures/{name}"
    for experiment, runs in report.runs.items():
        fig, _ = plots.compare(
            [r.result for r in runs.values()],
            "torque",
            f"Motor torque ({experiment.replace('_', ' ')})",
        )
        name = f"torque_{experiment}.png"
        _save(fig, fig_dir / name)
        made[f"torque {experiment}"] = f"figures/{name}"
    report_front.figure(out)
    if report.beyond is not None:
        report_beyond.figure(out)
    # The second comparison: every controller tuned by the same procedure.
    for experiment, runs in report.comparisons["all tuned"].items():
        title = experiment.replace("_", " ")
        for signal, what in (("error", "tracking error"), ("torque", "motor torque")):
            fig, _ = plots.compare(
                [r.result for r in runs.values()], signal, f"All tuned: {what} ({title})"
            )
            name = f"tuned_{experiment}_{signal}.png"
            _save(fig, fig_dir / name)
            made[f"all tuned: {what}, {title}"] = f"figures/{name}"
    return made
