"""The error-against-variation fronts: dominance, the lowest controller per budget, the files,
and a front traced on a short run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import front
from gimbalctl.front import FrontPoint
from gimbalctl.scenario import bundled_dir


def _points(values: dict[str, list[float | None]], noise: bool = False) -> list[FrontPoint]:
    """Points at factors 1, 2, 3 from Σ|e| values (``None``: infeasible)."""
    out = []
    for label, row in values.items():
        for factor, value in zip((1.0, 2.0, 3.0), row, strict=True):
            out.append(FrontPoint(label, noise, factor, value is not None, value or 0.0, 0.0, {}))
    return out


def test_dominance_needs_a_lower_front_at_every_budget() -> None:
    points = _points(
        {
            "A": [10.0, 8.0, 6.0],
            "B": [12.0, 9.0, 7.0],  # above A everywhere: A dominates
            "C": [None, 7.0, 5.0],  # infeasible at 1×, below A after: the fronts cross
            "D": [None, None, None],  # nothing feasible: dominated by every feasible front
        }
    )
    found = {r["pair"]: r["dominates"] for r in front.dominance(points) if not r["noise"]}
    assert found[("A", "B")] == "A"
    assert found[("A", "C")] is None
    assert found[("B", "C")] is None
    assert found[("A", "D")] == "A" and found[("C", "D")] == "C"
    lowest = front.lowest(points)
    assert lowest == {(False, 1.0): "A", (False, 2.0): "C", (False, 3.0): "C"}
    assert "A dominates B" in front.dominance_text(points)
    assert "with noise: no pair dominated" in front.dominance_text(points)


def test_files_hold_every_point_and_the_tables(tmp_path: Path) -> None:
    points = _points({"A": [10.0, 8.0, 6.0], "B": [None, 9.0, 7.0]}) + _points(
        {"A": [11.0, 9.0, 7.0], "B": [None, None, 8.0]}, noise=True
    )
    paths = front.write(points, tmp_path)
    assert [p.name for p in paths] == ["front.csv", "front.md", "front.png"]
    rows = (tmp_path / "front.csv").read_text(encoding="utf-8").splitlines()
    assert rows[0] == "controller,noise,factor,feasible,iae_sum,iae" and len(rows) == 13
    text = (tmp_path / "front.md").read_text(encoding="utf-8")
    assert "| B | infeasible | 9 | 7 |" in text
    assert "| A / B | A dominates | A dominates |" in text


def test_a_traced_front_falls_as_the_budget_grows() -> None:
    """On a 0.3 s run: at every factor the point is at least as good as at the tighter one (the
    earlier points are candidates), and the ∫|e|dt column is Σ|e| times the sample time."""
    sine = gimbalctl.load(bundled_dir() / "sine_tracking.toml")
    short = sine.with_changes(loop={"duration": 0.3}, plant={"substeps": 2})
    tables = {"FTSMC": gimbalctl.tune.check_label(short, "FTSMC")}
    points = front.trace(short, tables, factors=(2.0, 4.0, 8.0), evaluations=6, seed=2)
    assert len(points) == 6
    for noise in front.NOISE_MODES:
        line = [p for p in points if p.noise == noise]
        assert [p.factor for p in line] == [2.0, 4.0, 8.0]
        feasible = [p.iae_sum for p in line if p.feasible]
        assert feasible == sorted(feasible, reverse=True)
        # Feasible at one budget, feasible at every looser one.
        flags = [p.feasible for p in line]
        assert flags == sorted(flags)
        for p in line:
            assert np.isclose(p.iae, p.iae_sum * 1e-3, rtol=1e-12)


def test_cli_front_writes_the_files_and_names_dominance(tmp_path: Path) -> None:
    text = (bundled_dir() / "sine_tracking.toml").read_text(encoding="utf-8")
    source = tmp_path / "short.toml"
    source.write_text(
        text.replace("duration = 5.0", "duration = 0.3").replace("substeps = 10", "substeps = 2"),
        encoding="utf-8",
    )
    command = [sys.executable, "-m", "gimbalctl.cli", "front", str(source), "--quiet"]
    options = ["--controller", "NNFTSMC", "--controller", "FTSMC", "--budget", "3"]
    done = subprocess.run(
        [*command, *options, "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr  # NNFTSMC finds feasible gains from 3× on
    assert "without noise:" in done.stdout and "with noise:" in done.stdout
    for name in ("front.csv", "front.md", "front.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0


@pytest.mark.parametrize(
    ("option", "value"),
    [("--budget", "0"), ("--budget", "10000000000"), ("--seed", "-1"), ("--threads", "-2")],
)
def test_cli_front_rejects_bad_options_on_one_line(option: str, value: str, tmp_path: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "front",
            "sine_tracking",
            option,
            value,
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.startswith(f"gimbalctl: error: {option}: ")
    assert done.stderr.count("\n") == 1


def test_report_section_reads_the_shipped_front(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No front beside the scenarios: no section. With one: the tables side by side, the
    dominance and the figure, drawn where the section points."""
    from gimbalctl import report_front

    monkeypatch.setattr(report_front, "bundled_dir", lambda: tmp_path)
    assert report_front.section() == []
    report_front.figure(tmp_path / "report")
    assert not (tmp_path / "report" / report_front.FIGURE).exists()
    points = _points({"A": [10.0, 8.0, 6.0], "B": [12.0, 9.0, 7.0]}) + _points(
        {"A": [11.0, 9.0, 7.0], "B": [10.0, 9.5, 8.0]}, noise=True
    )
    front.write(points, tmp_path)
    (tmp_path / "front.csv").rename(tmp_path / front.SHIPPED_FILE)
    assert front.read(tmp_path / front.SHIPPED_FILE)[0] == FrontPoint(
        "A", False, 1.0, True, 10.0, 0.0, {}
    )
    text = "\n".join(report_front.section())
    assert "### Without sensor noise" in text and "### With sensor noise" in text
    assert "| A / B | A dominates | fronts cross |" in text
    report_front.figure(tmp_path / "report")
    assert (tmp_path / "report" / report_front.FIGURE).stat().st_size > 0
    assert f"]({report_front.FIGURE})" in text


def test_dominance_table_reads_a_pair_in_either_order() -> None:
    """A pair asked for in the other order than the points list it still gets its verdict."""
    from gimbalctl.front import FrontPoint, markdown_lines

    points = [
        FrontPoint(label, noise, factor, True, value * factor, 0.0, {})
        for label, value in (("A", 1.0), ("B", 2.0))
        for noise in (False, True)
        for factor in (2.0, 3.0)
    ]
    text = "\n".join(markdown_lines(points, 2, [("B", "A")]))
    assert "| B / A | A dominates | A dominates |" in text


def test_plot_of_fronts_with_no_feasible_point_draws_the_marks() -> None:
    """Every point infeasible (a budget of 1× for every factor): the panels say "none feasible"
    and the figure has no legend to draw, instead of failing."""
    from gimbalctl.front import FrontPoint, plot

    points = [FrontPoint("PID", noise, 1.0, False, 1e9, 1e6, {}) for noise in (False, True)]
    fig, axes = plot(points, 1e-3)
    assert not fig.legends
    assert all("none\nfeasible" in [t.get_text() for t in ax.texts] for ax in axes)
