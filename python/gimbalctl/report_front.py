"""The report's section on the fronts of the shipped tuned controllers (:mod:`gimbalctl.front`,
the CSV that ``make front`` writes beside the tuned scenario): the verdict at each budget with
and without sensor noise, side by side, and the dominance of each pair."""

from __future__ import annotations

from pathlib import Path

from . import front
from .scenario import bundled_dir

#: Where :func:`figure` draws the fronts, relative to the report folder.
FIGURE = "figures/front.png"


def section() -> list[str]:
    """Markdown lines (none when no front is shipped), the plot of :func:`figure` included."""
    path = bundled_dir() / front.SHIPPED_FILE
    if not path.is_file():
        return []
    points = front.read(path)
    lines = [
        "",
        "## Tracking against torque variation, with and without sensor noise",
        "",
        "One variation budget cannot rank controllers. For each tuned controller, the best mean "
        "total Σ|e| over the tuning variants found at each budget (a multiple of the ideal "
        "feedforward torque's variation, plus the noise allowance under noise), under the same "
        "torque limit and stability checks: a CMA-ES polish per point from the best gains found "
        "so far (`gimbalctl front`, `make front`). A controller dominates another when, at every "
        "budget where the other found a feasible gain set, it found one with a lower Σ|e|. "
        "The points are the best found, not proven optima.",
        "",
        *front.markdown_lines(points, 3),
    ]
    caption = (
        "*Each curve one controller's best Σ|e| (left axis) and ∫|e|dt (right) as its torque-"
        "variation budget grows: lower is better, and a curve below another at every budget "
        "dominates it.*"
    )
    return [*lines, f"![Best Σ|e| against the variation budget]({FIGURE})", "", caption, ""]


def figure(out: Path, sample_time: float = 1e-3) -> None:
    """Draws the shipped fronts into ``out /`` :data:`FIGURE` (nothing when none is shipped)."""
    path = bundled_dir() / front.SHIPPED_FILE
    if path.is_file():
        fig, _ = front.plot(front.read(path), sample_time)
        (out / FIGURE).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out / FIGURE, dpi=110)
