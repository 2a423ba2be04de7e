"""The ``gimbalctl step`` and ``gimbalctl bode`` verbs: step and frequency responses of one axis
for the controllers of a scenario, as a table, a PNG and CSV files (see
:mod:`gimbalctl.responses`)."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from . import cli_measured, responses
from .errors import ScenarioError
from .scenario import Scenario, load
from .simulate import AXES

VERBS = ("step", "bode")
EXIT_OK, EXIT_RUN_FAILED = 0, 1


def add_parsers(verbs: Any, scenario_help: str) -> None:
    """Registers both verbs on ``verbs`` (the sub-parsers of the ``gimbalctl`` parser)."""
    step = verbs.add_parser(
        "step",
        help="step response of one axis for each controller",
        description=(
            "Steps the reference of one axis from 0 to --amplitude rad at t = 0 (other axes at 0, "
            "no disturbance, no noise) for each controller and prints python-control's step_info "
            "characteristics: 10-90 % rise time, 2 % settling time, overshoot, peak, and the "
            "steady-state error (reference minus the mean angle over the last 0.1 s). Writes "
            "<scenario>_step_<axis>.png, .csv (the characteristics) and _response.csv."
        ),
    )
    _common(step, scenario_help, amplitude="0.1", unit="rad")
    step.add_argument("--duration", default="2", help="run length, s (default 2)")

    bode = verbs.add_parser(
        "bode",
        help="closed-loop frequency response of one axis for each controller",
        description=(
            "Excites one axis with a sine of --amplitude at each frequency, as its reference "
            "(gain and phase from reference to angle) or its disturbance torque (from "
            "disturbance to error, rad/(N·m)), on the nonlinear model, and fits gain and phase "
            "by least squares over 5 whole periods after the transient (at least 1 s or 5 "
            "periods). Friction makes the result depend on the amplitude. Writes "
            "<scenario>_bode_<axis>.png and .csv."
        ),
    )
    _common(bode, scenario_help, amplitude=None, unit="rad, or N·m with --input disturbance")
    bode.add_argument(
        "--input",
        default="reference",
        help="where the sine enters: reference, disturbance or base (the base's attitude, on a "
        "rigid_body plant: the isolation) (default reference)",
    )
    bode.add_argument(
        "--frequencies",
        default=None,
        help="comma-separated frequencies, Hz (default 30 from 0.1 to 20 Hz)",
    )
    cli_measured.add_arguments(bode)


def _common(parser: Any, scenario_help: str, amplitude: str | None, unit: str) -> None:
    parser.add_argument("scenario", type=Path, help=scenario_help)
    parser.add_argument(
        "--controller", action="append", default=None, help="only this label (repeatable)"
    )
    parser.add_argument("--axis", default="roll", help=f"one of {', '.join(AXES)} (default roll)")
    default = amplitude or ", ".join(f"{v} on the {k}" for k, v in responses.AMPLITUDES.items())
    parser.add_argument(
        "--amplitude", default=amplitude, help=f"excitation amplitude, {unit} (default {default})"
    )
    add_torque_limit(parser)
    parser.add_argument(
        "--out", type=Path, default=Path("."), help="folder for the files (default: here)"
    )


def add_torque_limit(parser: Any) -> None:
    """``--torque-limit``, for every verb that runs a scenario's controllers."""
    parser.add_argument(
        "--torque-limit",
        default=None,
        help="|torque| limit for every controller, N·m; a controller's own smaller limit stays "
        "(default: the scenario's)",
    )


def load_limited(args: argparse.Namespace) -> Scenario:
    """The scenario ``args.scenario``, every controller under ``--torque-limit`` if given."""
    limit = positive_option("--torque-limit", args.torque_limit, "N·m")
    return load(args.scenario).with_torque_limit(limit)


def positive_option(option: str, text: str | None, what: str) -> float | None:
    """``text`` as a finite number > 0, else a one-line error naming ``option``."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value < math.inf:
        raise ScenarioError(option, f"must be a finite number > 0 ({what}), got {text!r}")
    return value


def _choice(option: str, text: str, allowed: tuple[str, ...]) -> str:
    if text not in allowed:
        raise ScenarioError(option, f"must be one of {', '.join(allowed)}, got {text!r}")
    return text


def _frequencies(text: str | None) -> tuple[float, ...]:
    if text is None:
        return responses.FREQUENCIES
    values = [positive_option("--frequencies", part.strip(), "Hz") for part in text.split(",")]
    return tuple(v for v in values if v is not None)


def _labels(scenario: Scenario, args: argparse.Namespace) -> list[str]:
    labels: list[str] = args.controller or list(scenario.controllers)
    if not labels:
        raise ScenarioError(str(args.scenario), "controllers: none to run")
    for label in labels:
        if label not in scenario.controllers:
            known = ", ".join(scenario.controllers)
            raise ScenarioError(
                str(args.scenario), f"controllers.{label}: no such controller; known: {known}"
            )
    return labels


def main(args: argparse.Namespace) -> int:
    """Runs ``gimbalctl step`` or ``gimbalctl bode``; the exit code."""
    if getattr(args, "from_log", False):
        return cli_measured.main(args)
    _choice("--axis", args.axis, AXES)
    amplitude = positive_option("--amplitude", args.amplitude, "rad or N·m")
    scenario = load_limited(args)
    labels = _labels(scenario, args)
    args.out.mkdir(parents=True, exist_ok=True)
    # Named after the scenario argument, not the file's `name` (a tuned scenario keeps the name
    # of the one it was tuned from, and its files would overwrite that one's).
    stem = args.out / f"{Path(str(args.scenario)).stem}_{args.verb}_{args.axis}"
    options: dict[str, Any] = {"axis": args.axis, "amplitude": amplitude}
    try:
        if args.verb == "step":
            options["duration"] = positive_option("--duration", args.duration, "s")
            return _step(scenario, labels, options, stem)
        options["frequencies"] = _frequencies(args.frequencies)
        excitations = ("reference", "disturbance", "base")
        options["excitation"] = _choice("--input", args.input, excitations)
        return _bode(scenario, labels, options, stem)
    except ScenarioError as error:
        if error.source != "arguments":
            raise
        raise _as_option(error, args.verb) from None


def _as_option(error: ScenarioError, verb: str) -> ScenarioError:
    """An error of an argument the responses checked, named as the option it came from: the
    signal a response builds from ``--amplitude``, the run length from ``--duration`` (step) or
    from the lowest of ``--frequencies`` (bode)."""
    field, message = str(error).removeprefix("arguments: ").split(": ", 1)
    if field == "final_window":
        return ScenarioError(
            "--duration",
            f"must be longer than the last {responses.FINAL_WINDOW:g} s, over which the "
            "steady-state error is read",
        )
    if field == "loop.base_motion" and "rigid_body" in message:
        return ScenarioError("--input", f"base: {message}")
    if field in ("loop.reference", "loop.disturbance", "loop.base_motion"):
        return ScenarioError("--amplitude", f"too large: the excited signal {message}")
    if field == "loop.duration":
        option = "--duration" if verb == "step" else "--frequencies"
        return ScenarioError(option, f"gives a run too long: {message}")
    return ScenarioError(f"--{field.removesuffix('[]')}", message)


def _each(scenario: Scenario, labels: list[str], run: Any, options: dict[str, Any]) -> list[Any]:
    """``run`` for every label; a run that stops is reported and left out."""
    done = []
    for label in labels:
        try:
            done.append(run(scenario, label, **options))
        except responses.RunStoppedError as stopped:
            print(stopped)
    return done


def _step(scenario: Scenario, labels: list[str], options: dict[str, Any], stem: Path) -> int:
    steps = _each(scenario, labels, responses.step_response, options)
    columns = [
        ("RiseTime", "rise [s]", ".4f"),
        ("SettlingTime", "settling [s]", ".4f"),
        ("Overshoot", "overshoot [%]", ".2f"),
        ("Peak", "peak [rad]", ".5f"),
        ("SteadyStateError", "ss error [rad]", ".2e"),
    ]
    print(f"{'controller':<10} " + " ".join(f"{title:>15}" for _, title, _ in columns))
    for r in steps:
        cells = (
            "not reached" if r.info[key] is None else format(r.info[key], spec)
            for key, _, spec in columns
        )
        print(f"{r.label:<10} " + " ".join(f"{c:>15}" for c in cells))
    if steps:
        responses.write_steps_csv(steps, stem.with_suffix(".csv"))
        with stem.with_name(stem.name + "_response.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["time [s]", *(f"{r.label} angle [rad]" for r in steps)])
            writer.writerows(np.vstack([steps[0].time, *(r.output for r in steps)]).T.tolist())
        fig, _ = responses.plot_steps(steps)
        fig.savefig(stem.with_suffix(".png"), dpi=100)
        print(f"wrote {stem}.png, {stem}.csv, {stem}_response.csv")
    return EXIT_OK if len(steps) == len(labels) else EXIT_RUN_FAILED


def _bode(scenario: Scenario, labels: list[str], options: dict[str, Any], stem: Path) -> int:
    bodes = _each(scenario, labels, responses.frequency_response, options)
    print(f"{'controller':<10} {'f [Hz]':>8} {'gain [dB]':>10} {'phase [deg]':>12} {'residual':>9}")
    for r in bodes:
        for f, g, p, e in zip(r.frequencies, r.gain_db, r.phase_deg, r.residual, strict=True):
            print(f"{r.label:<10} {f:8.4g} {g:10.3f} {p:12.2f} {e:9.2g}")
    if bodes:
        responses.write_bode_csv(bodes, stem.with_suffix(".csv"))
        fig, _ = responses.plot_bode(bodes)
        fig.savefig(stem.with_suffix(".png"), dpi=100)
        print(f"wrote {stem}.png, {stem}.csv")
    return EXIT_OK if len(bodes) == len(labels) else EXIT_RUN_FAILED
