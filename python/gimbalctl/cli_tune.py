"""``gimbalctl tune`` and ``gimbalctl front``: the command-line fronts of :mod:`gimbalctl.tune`
and :mod:`gimbalctl.front`."""

from __future__ import annotations

import argparse
import math
from functools import partial
from pathlib import Path
from typing import Any

from .cli_common import EXIT_OK, EXIT_RUN_FAILED, dask_executor
from .errors import ScenarioError
from .limits import MAX_THREADS
from .scenario import load

VERBS = ("tune", "front")
#: Largest --budget, --polish-budget and --restarts: a search of the five controllers at these
#: limits runs for days on two cores, and larger values are typing mistakes.
MAX_EVALUATIONS = 1_000_000
MAX_RESTARTS = 100
#: Largest --seed (CMA-ES takes seeds below 2³²).
MAX_SEED = 2**31 - 2


#: Largest --variation-factor: a budget of a million times the feedforward torque's variation
#: binds nothing, and larger ones overflow the budgets.
MAX_VARIATION_FACTOR = 1e6


def add_parser(verbs: Any, scenario_help: str) -> None:
    from . import tune

    tn = verbs.add_parser(
        "tune",
        help="tune every gain of a controller by the one procedure shared by all",
        description=(
            "Tunes every gain of each chosen controller in log-gain space: restarts of scipy's "
            "differential evolution, each polished by CMA-ES, with the same budgets, torque "
            "limit and torque-variation budget for every controller; objective over the tuning "
            "variants (nominal, plant inertia ±20 % with the model unchanged, sensor noise with "
            "three seeds); every gain set must settle after a step on each axis, and a PID's "
            "linearised loop must be stable. The search is converged when the polished restarts "
            "agree within 2 %. Writes per controller LABEL.toml (a drop-in [controllers.LABEL] "
            "table), LABEL.md (restarts, convergence, gains on a bound, held-out results, ±10 % "
            "sensitivity, network and observer ablations), LABEL.json and LABEL_convergence.png. "
            "Reproducible bit for bit for a seed."
        ),
    )
    _shared_options(tn, scenario_help)
    tn.add_argument(
        "--budget",
        type=int,
        default=tune.EVALUATIONS,
        help=f"gain sets explored per restart by differential evolution, {tune.POPULATION} to "
        f"{MAX_EVALUATIONS} (default {tune.EVALUATIONS}; rounded down to a multiple of "
        f"{tune.POPULATION}, whole generations)",
    )
    tn.add_argument(
        "--polish-budget",
        type=int,
        default=tune.POLISH_EVALUATIONS,
        help=f"gain sets per restart for the CMA-ES polish, 0 (none) to {MAX_EVALUATIONS} "
        f"(default {tune.POLISH_EVALUATIONS})",
    )
    tn.add_argument(
        "--restarts",
        type=int,
        default=tune.RESTARTS,
        help=f"1 to {MAX_RESTARTS} (default {tune.RESTARTS})",
    )
    tn.add_argument("--metric", choices=tune.OBJECTIVES, default="iae_sum")
    tn.add_argument("--aggregate", choices=tune.AGGREGATES, default="mean")
    tn.add_argument(
        "--torque-limit",
        type=float,
        default=tune.TORQUE_LIMIT,
        help=f"shared torque limit, N·m (default {tune.TORQUE_LIMIT:g}; 0: none)",
    )
    tn.add_argument(
        "--variation-factor",
        type=float,
        default=tune.VARIATION_FACTOR,
        help="torque-variation budget per axis as a multiple of the ideal feedforward torque's "
        f"(default {tune.VARIATION_FACTOR:g})",
    )
    tn.add_argument(
        "--no-noise", action="store_true", help="tune without the sensor-noise variants"
    )
    tn.add_argument(
        "--warm-start",
        type=Path,
        default=None,
        metavar="SCENARIO",
        help="a scenario whose controller of the same label (a previous best) joins the first "
        "restart's population",
    )
    tn.add_argument("--out", type=Path, default=Path("tune"), help="output folder (default tune/)")
    tn.add_argument(
        "--scenario-out",
        type=Path,
        default=None,
        help="also write the scenario with every tuned controller to this file",
    )
    tn.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="evaluate on a dask scheduler (see montecarlo)",
    )
    _add_front_parser(verbs, scenario_help)


def _shared_options(parser: Any, scenario_help: str) -> None:
    """The scenario and the options ``tune`` and ``front`` share."""
    parser.add_argument("scenario", type=Path, help=scenario_help)
    parser.add_argument(
        "--controller", action="append", default=None, help="only this label (repeatable)"
    )
    parser.add_argument("--seed", type=int, default=0, help=f"0 to {MAX_SEED} (default 0)")
    parser.add_argument(
        "--threads", type=int, default=0, help=f"0 (all cores, default) to {MAX_THREADS}"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _shared_checks(args: argparse.Namespace, budget_low: int) -> list[tuple[str, bool, str]]:
    """``(option, valid, what is allowed)`` for the options ``tune`` and ``front`` share."""
    return [
        (
            "--budget",
            budget_low <= args.budget <= MAX_EVALUATIONS,
            f"must be an integer from {budget_low} to {MAX_EVALUATIONS}",
        ),
        ("--seed", 0 <= args.seed <= MAX_SEED, f"must be an integer from 0 to {MAX_SEED}"),
        (
            "--threads",
            0 <= args.threads <= MAX_THREADS,
            f"must be an integer from 0 (all cores) to {MAX_THREADS}",
        ),
        ("--out", not args.out.is_file(), f"{args.out} is a file, not a folder"),
    ]


def _refuse(checks: list[tuple[str, bool, str]]) -> None:
    for option, valid, allowed in checks:
        if not valid:
            raise ScenarioError(option, allowed)


def _add_front_parser(verbs: Any, scenario_help: str) -> None:
    from . import front

    fr = verbs.add_parser(
        "front",
        help="best tracking error against the torque-variation budget, per controller",
        description=(
            "For each controller of the scenario (typically tuned ones, which start the search), "
            "the best mean total Σ|e| over the tuning variants at each torque-variation budget "
            f"({', '.join(f'{f:g}' for f in front.FACTORS)} × the feedforward torque's), "
            "without and with sensor noise, under the tuner's torque limit and stability "
            "checks; each point a CMA-ES polish from the best gains found so far. Writes "
            "front.csv, front.md (the tables, the lowest controller per budget, dominance per "
            "pair) and front.png."
        ),
    )
    _shared_options(fr, scenario_help)
    fr.add_argument(
        "--budget",
        type=int,
        default=front.EVALUATIONS,
        help=f"gain sets per point, 1 to {MAX_EVALUATIONS} (default {front.EVALUATIONS})",
    )
    fr.add_argument(
        "--out", type=Path, default=Path("front"), help="output folder (default front/)"
    )


def _check_options(args: argparse.Namespace) -> None:
    """Every option, and where the outputs go, checked before any work starts."""
    from . import tune

    checks = _shared_checks(args, tune.POPULATION)
    checks += [
        (
            "--polish-budget",
            0 <= args.polish_budget <= MAX_EVALUATIONS,
            f"must be an integer from 0 to {MAX_EVALUATIONS}",
        ),
        (
            "--restarts",
            1 <= args.restarts <= MAX_RESTARTS,
            f"must be an integer from 1 to {MAX_RESTARTS}",
        ),
        (
            "--torque-limit",
            math.isfinite(args.torque_limit) and args.torque_limit >= 0,
            "must be a finite number >= 0 (0: none)",
        ),
        (
            "--variation-factor",
            0 < args.variation_factor <= MAX_VARIATION_FACTOR,
            f"must be a number > 0 and at most {MAX_VARIATION_FACTOR:g}",
        ),
    ]
    if args.scenario_out is not None:
        parent = args.scenario_out.parent
        checks += [
            ("--scenario-out", not args.scenario_out.is_dir(), "is a folder, not a file"),
            ("--scenario-out", parent.is_dir(), f"its folder {parent} does not exist"),
        ]
    _refuse(checks)


def _warm_starts(args: argparse.Namespace, scenario: Any, labels: list[str]) -> dict[str, Any]:
    """The warm-start table of each label, every gain written out; a scenario without the
    label, or with a table of another kind, is refused before any work starts."""
    from . import tune

    if args.warm_start is None:
        return dict.fromkeys(labels)
    warm = load(args.warm_start)
    out = {}
    for label in labels:
        table = tune.check_label(warm, label)
        kind = scenario.controllers[label]["kind"]
        if table["kind"] != kind:
            raise ScenarioError(
                str(args.warm_start), f"controllers.{label}: a {table['kind']} table, not {kind}"
            )
        out[label] = table
    return out


def main(args: argparse.Namespace) -> int:
    """Runs ``tune`` or ``front``."""
    if args.verb == "front":
        return _front(args)
    return _tune(args)


def _tune(args: argparse.Namespace) -> int:
    from . import tune, tune_report
    from .progress import Progress

    _check_options(args)
    scenario = load(args.scenario)
    source = str(args.scenario)
    labels = args.controller or list(scenario.controllers)
    if not labels:
        raise ScenarioError(source, "controllers: the scenario has none to tune")
    for label in labels:
        tune.check_label(scenario, label)
    starts = _warm_starts(args, scenario, labels)
    explored = (args.budget // tune.POPULATION) * tune.POPULATION
    per_label = args.restarts * (explored + args.polish_budget)
    progress = Progress(per_label * len(labels), enabled=not args.quiet)
    executor, closer = dask_executor(args.dask)
    results = []
    try:
        for label in labels:
            try:
                result = tune.tune(
                    scenario,
                    label,
                    evaluations=args.budget,
                    polish_evaluations=args.polish_budget,
                    restarts=args.restarts,
                    seed=args.seed,
                    metric=args.metric,
                    aggregate=args.aggregate,
                    torque_limit=args.torque_limit if args.torque_limit > 0 else None,
                    variation_factor=args.variation_factor,
                    noise=not args.no_noise,
                    warm_start=starts[label],
                    executor=executor,
                    threads=args.threads,
                    progress=partial(progress.advance, f"tuning {label}"),
                )
            except ValueError as error:
                raise ScenarioError(source, str(error)) from None
            results.append(result)
            print(tune_report.status_line(result))
            for path in tune_report.write(result, args.out):
                print(f"wrote {path}")
        if args.scenario_out is not None:
            text = tune_report.scenario_toml(scenario, results)
            args.scenario_out.write_text(text, encoding="utf-8")
            print(f"wrote {args.scenario_out}")
    finally:
        closer()
    return EXIT_OK if all(r.best.feasible for r in results) else EXIT_RUN_FAILED


def _front(args: argparse.Namespace) -> int:
    from . import front, tune
    from .progress import Progress

    _refuse(_shared_checks(args, 1))
    scenario = load(args.scenario)
    labels = args.controller or list(scenario.controllers)
    if not labels:
        raise ScenarioError(str(args.scenario), "controllers: the scenario has none")
    tables = {label: tune.check_label(scenario, label) for label in labels}
    points = len(labels) * len(front.FACTORS) * len(front.NOISE_MODES) * args.budget
    progress = Progress(points, enabled=not args.quiet)
    try:
        traced = front.trace(
            scenario,
            tables,
            evaluations=args.budget,
            seed=args.seed,
            threads=args.threads,
            progress=partial(progress.advance, "front"),
        )
    except ValueError as error:
        raise ScenarioError(str(args.scenario), str(error)) from None
    sample_time = float(scenario.loop.get("sample_time", 1e-3))
    for path in front.write(traced, args.out, sample_time):
        print(f"wrote {path}")
    print(front.dominance_text(traced))
    return EXIT_OK if any(p.feasible for p in traced) else EXIT_RUN_FAILED
