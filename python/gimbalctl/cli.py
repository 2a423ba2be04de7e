"""The ``gimbalctl`` command.

Exit codes: 0 success, 1 a run failed (diverged or stopped), 2 a usage or scenario error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import __version__, metrics
from .errors import ScenarioError
from .scenario import load
from .simulate import AXES, simulate

EXIT_OK = 0
EXIT_RUN_FAILED = 1
EXIT_USAGE = 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gimbalctl",
        description=(
            "Sliding-mode stabilization of three-axis gimbals (Feng & Zhang, Energies 2021): "
            "run scenarios and reproduce section 5 of the paper."
        ),
        epilog="Exit codes: 0 success, 1 a run failed, 2 usage or scenario error.",
    )
    parser.add_argument("--version", action="version", version=f"gimbalctl {__version__}")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB")

    rep = verbs.add_parser(
        "reproduce",
        help="run section 5 of the paper and write the report",
        description=(
            "Runs the differentiator experiment, sine tracking and attitude locking for PID, SMC, "
            "FTSMC, GFTSMC and NNFTSMC; writes REPORT.md, results.json, figures and run data."
        ),
    )
    rep.add_argument(
        "--out", type=Path, default=Path("report"), help="output folder (default: report/)"
    )
    rep.add_argument(
        "--scenarios",
        type=Path,
        default=None,
        help="folder holding differentiator.toml, sine_tracking.toml, attitude_locking.toml",
    )
    rep.add_argument(
        "--duration",
        type=float,
        default=None,
        help="shorten every run to this many seconds (quick checks)",
    )
    rep.add_argument("--quiet", action="store_true", help="no progress bar")

    run = verbs.add_parser(
        "run",
        help="run one scenario file",
        description="Runs every controller of a scenario, prints metrics, writes plots and data.",
    )
    run.add_argument("scenario", type=Path, help="scenario TOML file")
    run.add_argument("--out", type=Path, default=None, help="write plots, CSV and NPZ here")
    run.add_argument(
        "--controller",
        action="append",
        default=None,
        help="run only this controller label (repeatable)",
    )
    run.add_argument(
        "--settling-time",
        type=float,
        default=1.0,
        help="max |e| is taken after this time, s (default 1)",
    )
    return parser


def _run(args: argparse.Namespace) -> int:
    scenario = load(args.scenario)
    labels = args.controller or list(scenario.controllers)
    for label in labels:
        if label not in scenario.controllers:
            known = ", ".join(scenario.controllers)
            raise ScenarioError(
                str(args.scenario), f"controllers.{label}: no such controller; known: {known}"
            )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    failed = False
    header = f"{'controller':<10} {'metric':<18} " + " ".join(f"{a:>12}" for a in AXES)
    print(f"scenario {scenario.name}: {scenario.description}")
    print(header)
    print("-" * len(header))
    for label in labels:
        result = simulate(scenario, label)
        if result.stopped is not None:
            print(f"{label:<10} stopped at {result.stopped}")
            failed = True
        values = metrics.of_result(result, args.settling_time)
        for name in (
            "iae_sum",
            "ise_sum",
            "iae",
            "ise",
            "rms",
            "max_error_settled",
            "peak_torque",
            "chattering",
        ):
            cells = " ".join(f"{v:12.5g}" for v in values[name])
            print(f"{label:<10} {name:<18} {cells}")
        if not np.all(np.isfinite(result.signals["error"])) or np.any(
            np.abs(result.signals["error"]) > 10
        ):
            failed = True
        if args.out is not None:
            result.to_csv(args.out / f"{scenario.name}_{label}.csv")
            result.to_npz(args.out / f"{scenario.name}_{label}.npz")
            fig, _ = result.plot()
            fig.savefig(args.out / f"{scenario.name}_{label}.png", dpi=100)
    return EXIT_RUN_FAILED if failed else EXIT_OK


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import iter_claim_summary, reproduce

    report = reproduce(
        args.out, args.scenarios, args.duration, show_progress=not args.quiet, write=print
    )
    from .reproduce import claims

    for line in iter_claim_summary(claims(report)):
        print(line)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gimbalctl`` command."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        if args.verb == "run":
            return _run(args)
        return _reproduce(args)
    except ScenarioError as error:
        print(f"gimbalctl: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except FileNotFoundError as error:
        print(f"gimbalctl: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
