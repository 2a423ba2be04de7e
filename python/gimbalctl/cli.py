"""The ``gimbalctl`` command.

Exit codes: 0 success, 1 a run failed (diverged or stopped), 2 a usage or scenario error.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import __version__, _core, cli_excite, cli_identify, cli_responses, cli_tune, metrics
from .cli_common import EXIT_INTERRUPTED, EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE
from .errors import ScenarioError
from .limits import MAX_SEED, MAX_THREADS
from .scenario import bundled, load
from .simulate import AXES, simulate

SCENARIO_HELP = "scenario TOML file, or the name of a bundled one (see gimbalctl scenarios)"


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
        help=f"shorten every run to this many seconds, {MIN_REPRODUCE_DURATION:g} to "
        f"{MAX_REPRODUCE_DURATION:g} (quick checks)",
    )
    rep.add_argument("--quiet", action="store_true", help="no progress bar")

    run = verbs.add_parser(
        "run",
        help="run one scenario file",
        description="Runs every controller of a scenario, prints metrics, writes plots and data.",
    )
    run.add_argument("scenario", type=Path, help=SCENARIO_HELP)
    run.add_argument("--out", type=Path, default=None, help="write plots, CSV and NPZ here")
    run.add_argument(
        "--controller",
        action="append",
        default=None,
        help="run only this controller label (repeatable)",
    )
    cli_responses.add_torque_limit(run)
    run.add_argument(
        "--settling-time",
        type=float,
        default=1.0,
        help="max |e| is taken after this time, s (default 1)",
    )
    listing = verbs.add_parser(
        "scenarios",
        help="list the bundled scenarios (or copy them out)",
        description="Lists the bundled scenarios: name, description and file. Every command "
        "taking SCENARIO accepts these names (with or without .toml). With --copy DIR, writes "
        "them into DIR as a starting point (an existing file there is left as it is).",
    )
    listing.add_argument(
        "--copy", type=Path, default=None, metavar="DIR", help="write the scenario files here"
    )
    mc = verbs.add_parser(
        "montecarlo",
        help="many perturbed runs of one scenario",
        description=(
            "Runs each controller of a scenario many times with perturbed plant, friction, "
            "disturbance and model (the scenario's [montecarlo] table, overridden by the options "
            "here); prints the distribution of IAE/ISE and the share of bounded runs, writes "
            "montecarlo_runs.csv, montecarlo_summary.json and box plots. Seeded runs are "
            "reproducible bit for bit."
        ),
    )
    mc.add_argument("scenario", type=Path, help=SCENARIO_HELP)
    mc.add_argument(
        "--runs",
        type=int,
        default=None,
        help=f"runs per controller, 1 to {_core.MAX_RUNS} (default: file, or 100)",
    )
    mc.add_argument("--seed", type=int, default=None, help=f"0 to {MAX_SEED} (default: file, or 0)")
    mc.add_argument(
        "--perturb",
        action="append",
        default=[],
        metavar="KEY=WIDTH",
        help="relative half-width, e.g. inertia=0.2 or max_static=0.5 (repeatable); "
        "keys: inertia, max_static, coulomb, viscous, disturbance, nominal_inertia, base_motion, "
        "actuator_time_constant. Each "
        "replaces that key of the file's [montecarlo.perturbations]; the file's other keys stay "
        "(pass KEY=0 to turn one off)",
    )
    mc.add_argument(
        "--controller", action="append", default=None, help="only this label (repeatable)"
    )
    mc.add_argument("--out", type=Path, default=Path("montecarlo"), help="output folder")
    mc.add_argument(
        "--threads",
        type=int,
        default=0,
        help=f"threads per chunk, 0 (all cores, default) to {MAX_THREADS}",
    )
    mc.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on a dask.distributed scheduler at ADDRESS "
        "('local' starts a local cluster; needs gimbalctl[dask])",
    )
    mc.add_argument("--quiet", action="store_true", help="no progress bar")
    cli_responses.add_torque_limit(mc)
    cli_tune.add_parser(verbs, SCENARIO_HELP)
    cli_responses.add_parsers(verbs, SCENARIO_HELP)
    cli_excite.add_parser(verbs)
    cli_identify.add_parser(verbs, SCENARIO_HELP)
    return parser


def _run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.settling_time) and args.settling_time >= 0):
        raise ScenarioError("--settling-time", "must be a finite number >= 0 (s)")
    scenario = cli_responses.load_limited(args)
    if not scenario.controllers:
        raise ScenarioError(
            str(args.scenario), "controllers: none to run (a [differentiator] table only)"
        )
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
    header = f"{'controller':<10} {'metric':<18} {'unit':<9} " + " ".join(f"{a:>12}" for a in AXES)
    print(f"scenario {scenario.name}: {scenario.description}")
    print(header)
    print("-" * len(header))
    for label in labels:
        result = simulate(scenario, label)
        if result.stopped is not None:
            samples = result.time.size
            print(f"{label:<10} stopped at {result.stopped} (after {samples} samples)")
            failed = True
            if samples == 0:
                continue
        values = metrics.of_result(result, args.settling_time)
        undefined = False
        for name in metrics.TABLE:
            cells = " ".join(
                f"{v:12.5g}" if np.isfinite(v) else f"{'n/a':>12}" for v in values[name]
            )
            undefined |= not np.all(np.isfinite(values[name]))
            unit = f"[{metrics.DESCRIPTIONS[name][1]}]"
            print(f"{label:<10} {name:<18} {unit:<9} {cells}")
        if undefined:
            print(
                f"{label:<10} n/a: no sample after the settling time ({args.settling_time:g} s; "
                "a longer run or a smaller --settling-time)"
            )
        if not np.all(np.isfinite(result.signals["error"])) or np.any(
            np.abs(result.signals["error"]) > 10
        ):
            failed = True
        if args.out is not None:
            result.to_csv(args.out / f"{scenario.name}_{label}.csv")
            result.to_npz(args.out / f"{scenario.name}_{label}.npz")
            fig, _ = result.plot()
            fig.savefig(args.out / f"{scenario.name}_{label}.png", dpi=100)
    for name in ("iae", "iae_sum", "chattering"):
        print(f"{name}: {metrics.DESCRIPTIONS[name][0]}")
    return EXIT_RUN_FAILED if failed else EXIT_OK


def _scenarios(args: argparse.Namespace) -> int:
    if args.copy is not None:
        args.copy.mkdir(parents=True, exist_ok=True)
        for path in bundled().values():
            target = args.copy / path.name
            if target.exists():
                print(f"kept {target} (exists)")
                continue
            target.write_bytes(path.read_bytes())
            print(f"wrote {target}")
        return EXIT_OK
    for name, path in bundled().items():
        scenario = load(path)
        tuned = ", every controller tuned by gimbalctl tune" if scenario.tuning else ""
        print(f"{name:<20} {scenario.description}{tuned}\n{'':<20} {path}")
    return EXIT_OK


#: The range of ``reproduce --duration``, s: ten samples at 1 kHz, and a minute (it shortens
#: the report's runs of 5 s; longer ones only take memory and time).
MIN_REPRODUCE_DURATION = 0.01
MAX_REPRODUCE_DURATION = 60.0


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import iter_claim_summary, reproduce

    duration = args.duration
    if duration is not None and not (
        math.isfinite(duration) and MIN_REPRODUCE_DURATION <= duration <= MAX_REPRODUCE_DURATION
    ):
        raise ScenarioError(
            "--duration",
            f"must be a number of seconds from {MIN_REPRODUCE_DURATION:g} to "
            f"{MAX_REPRODUCE_DURATION:g}",
        )

    report = reproduce(
        args.out, args.scenarios, args.duration, show_progress=not args.quiet, write=print
    )
    from .comparison import COMPARISONS
    from .reproduce import claims

    for name in COMPARISONS:
        print(f"{name}:")
        for line in iter_claim_summary(claims(report, name)):
            print(f"  {line}")
    return EXIT_OK


#: Verbs whose --out names a file, not a folder.
FILE_OUTPUTS = ("excite",)


def _check_out(args: argparse.Namespace) -> None:
    """Output paths refused naming their option before any work: an output folder that is an
    existing file, and an output (``--out``, ``--scenario-out``) where nothing may be written."""
    out = getattr(args, "out", None)
    if out is not None and args.verb not in FILE_OUTPUTS and Path(out).is_file():
        raise ScenarioError("--out", f"{out} is a file, not a folder")
    for option, path in (("--out", out), ("--scenario-out", getattr(args, "scenario_out", None))):
        if path is not None and not _writable(Path(path)):
            raise ScenarioError(option, f"{path}: Permission denied (cannot be written)")


def _writable(path: Path) -> bool:
    """Whether ``path`` could be written or made: it, or the nearest folder that exists above it,
    may be written."""
    for place in (path, *path.absolute().parents):
        if place.exists():
            wanted = os.W_OK | (os.X_OK if place.is_dir() else 0)
            return os.access(place, wanted)
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gimbalctl`` command."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        _check_out(args)
        if args.verb == "run":
            return _run(args)
        if args.verb == "montecarlo":
            from .cli_montecarlo import montecarlo

            return montecarlo(args)
        if args.verb in cli_tune.VERBS:
            return cli_tune.main(args)
        if args.verb == "scenarios":
            return _scenarios(args)
        if args.verb in cli_responses.VERBS:
            return cli_responses.main(args)
        if args.verb in cli_excite.VERBS:
            return cli_excite.main(args)
        if args.verb in cli_identify.VERBS:
            return cli_identify.main(args)
        return _reproduce(args)
    except ScenarioError as error:
        print(f"gimbalctl: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except FileNotFoundError as error:
        print(f"gimbalctl: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except UnicodeDecodeError as error:
        print(f"gimbalctl: error: not UTF-8 text: {error.reason}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        # Ctrl-C: the runs stop where they are (the core asks for signals); no traceback.
        print("gimbalctl: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # Whoever read the output went away (`gimbalctl ... | head`): stop quietly.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as error:
        # An output path that is a file, lies below one, may not be written, has too long a
        # name or loops through links: the system's reason, on one line.
        path = error.filename if error.filename is not None else "output"
        print(f"gimbalctl: error: {path}: {error.strerror or error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
