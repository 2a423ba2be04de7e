"""The ``gimbalctl identify`` verb: a plant fitted to logs (:mod:`gimbalctl.identification`),
written as a scenario, a table and a figure."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from . import identification
from .errors import ScenarioError
from .ident_report import plot, table, write_scenario
from .limits import MAX_THREADS
from .scenario import bundled_dir, load

VERBS = ("identify",)
#: Most logs one identification takes.
MAX_LOGS = 64


def add_parser(verbs: Any, scenario_help: str) -> None:
    """Registers the verb on ``verbs`` (the sub-parsers of the ``gimbalctl`` parser)."""
    parser = verbs.add_parser(
        "identify",
        help="fit the plant's inertias and friction to logged experiments",
        description=(
            "Fits the frame inertias and the friction of eqs. (1)-(2) per axis to CSV logs of "
            "time, motor torque, joint angles and rates (columns <prefix>_roll, _pitch, _yaw), by "
            "output error through the core's simulation (scipy's least_squares); reports "
            "standard errors and flags what the logs cannot identify. Writes OUT/<log>_identified"
            ".toml (the scenario with the identified plant, for run, tune and montecarlo), "
            "<log>_identification.md and <log>_fit.png, named after the first log (the figure "
            "shows the first log)."
        ),
    )
    parser.add_argument(
        "logs",
        nargs="+",
        help="CSV logs, one per experiment (or example_gimbal_log, the bundled one)",
    )
    parser.add_argument(
        "--scenario",
        default="sine_tracking",
        help="the plant to start from and the loop and controllers to keep: "
        + scenario_help
        + " (default sine_tracking)",
    )
    parser.add_argument("--time", default="time", help="time column, s (default time)")
    for prefix, what in (
        ("torque", "motor torques, N·m"),
        ("angles", "joint angles, rad"),
        ("rates", "joint rates, rad/s"),
    ):
        parser.add_argument(
            f"--{prefix}",
            default=prefix,
            help=f"prefix of the columns <prefix>_roll, _pitch, _yaw of the {what} "
            f"(default {prefix})",
        )
    parser.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="NAME",
        help="hold this parameter at the scenario's value (repeatable; e.g. JRyy, stribeck.yaw)",
    )
    parser.add_argument(
        "--segment",
        default=str(identification.SEGMENT),
        help="seconds of log simulated from each measured start (default "
        f"{identification.SEGMENT:g}; at least 10 samples, at most the log)",
    )
    parser.add_argument(
        "--max-evaluations",
        default=str(identification.MAX_EVALUATIONS),
        help="evaluations per least-squares pass, 1 to "
        f"{identification.EVALUATIONS_LIMIT} (default {identification.MAX_EVALUATIONS})",
    )
    parser.add_argument("--threads", default="0", help=f"0 (all cores, default) to {MAX_THREADS}")
    parser.add_argument(
        "--out", type=Path, default=Path("identified"), help="output folder (default identified/)"
    )


def _integer(option: str, text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ScenarioError(
            option, f"must be an integer from {low} to {high}, got {text!r}"
        ) from None
    if not low <= value <= high:
        raise ScenarioError(option, f"must be an integer from {low} to {high}, got {value}")
    return value


def _log_path(text: str) -> Path:
    path = Path(text)
    if path.exists():
        return path
    bundled = bundled_dir() / f"{text}.csv"
    if bundled.is_file():
        return bundled
    raise ScenarioError(text, "no such log file (nor a bundled log of that name)")


def main(args: argparse.Namespace) -> int:
    """Identifies, prints and writes; the exit code."""
    if len(args.logs) > MAX_LOGS:
        raise ScenarioError("logs", f"at most {MAX_LOGS} logs")
    try:
        segment = float(args.segment)
    except ValueError:
        segment = math.nan
    if not (math.isfinite(segment) and segment > 0):
        raise ScenarioError(
            "--segment", f"must be a finite number of seconds > 0, got {args.segment!r}"
        )
    evaluations = _integer(
        "--max-evaluations", args.max_evaluations, 1, identification.EVALUATIONS_LIMIT
    )
    threads = _integer("--threads", args.threads, 0, MAX_THREADS)
    base = load(args.scenario)
    if not base.controllers:
        raise ScenarioError("--scenario", f"{args.scenario} has no controllers to run or tune")
    identification.check_names(args.fix, "--fix")
    paths = [_log_path(text) for text in args.logs]
    args.out.mkdir(parents=True, exist_ok=True)  # before the work: a bad folder fails now
    runs = [
        identification.from_log(
            p, time=args.time, torque=args.torque, angles=args.angles, rates=args.rates
        )
        for p in paths
    ]
    result = identification.identify(
        runs,
        base.plant,
        fixed=args.fix,
        segment=segment,
        max_evaluations=evaluations,
        threads=threads,
    )
    text = table(result)
    print(text)
    stem = args.out / paths[0].stem
    scenario_path = stem.with_name(f"{paths[0].stem}_identified.toml")
    write_scenario(scenario_path, result, base)
    stem.with_name(f"{paths[0].stem}_identification.md").write_text(
        f"# Identification from {', '.join(p.name for p in paths)}\n\n{text}\n", encoding="utf-8"
    )
    plot(result).savefig(stem.with_name(f"{paths[0].stem}_fit.png"), dpi=100)
    print(f"wrote {scenario_path} (gimbalctl run / tune / montecarlo take it), the table and fit")
    return 0
