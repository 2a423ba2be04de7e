"""The ``gimbalctl excite`` verb: an excitation profile as a CSV (:mod:`gimbalctl.excitation`),
checked in a scenario's loop when one is given."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from . import excitation
from .cli_responses import positive_option
from .errors import ScenarioError
from .scenario import load
from .simulate import AXES

VERBS = ("excite",)


def add_parser(verbs: Any) -> None:
    """Registers the verb on ``verbs`` (the sub-parsers of the ``gimbalctl`` parser)."""
    excite = verbs.add_parser(
        "excite",
        help="write an excitation profile (chirp, multisine, PRBS) as a CSV",
        description=(
            "Writes a torque (injected beside the controller's command) or reference profile "
            "per axis as a CSV with columns time, <input>_roll, _pitch, _yaw, to play on "
            "hardware or in a scenario (loop.series). With --scenario, plays a torque profile "
            "beside --controller there and says whether the joints stay within --joint-range "
            "and the command within its limit."
        ),
    )
    excite.add_argument("--kind", default="multisine", help="chirp, multisine (default) or prbs")
    excite.add_argument("--band", default="0.5,50", help="low,high frequency, Hz (default 0.5,50)")
    excite.add_argument("--amplitude", default="0.1", help="peak, N·m or rad (default 0.1)")
    excite.add_argument("--duration", default="20", help="s (default 20)")
    excite.add_argument("--sample-time", default="0.001", help="s (default 0.001)")
    excite.add_argument(
        "--axis",
        action="append",
        default=None,
        help=f"one of {', '.join(AXES)} (repeatable; default roll)",
    )
    excite.add_argument("--input", default="torque", help="torque (default) or reference")
    excite.add_argument("--scenario", type=Path, default=None, help="check the profile there")
    excite.add_argument("--controller", default=None, help="the scenario's controller label")
    excite.add_argument("--joint-range", default="0.5", help="rad (default 0.5)")
    excite.add_argument("--out", type=Path, default=Path("excitation.csv"), help="the CSV file")


def _band(text: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise ScenarioError("--band", f"must be low,high in Hz, got {text!r}")
    low, high = (positive_option("--band", p.strip(), "Hz") for p in parts)
    assert low is not None and high is not None  # positive_option returns a number for text
    return low, high


def main(args: argparse.Namespace) -> int:
    """Writes (and checks) the profile; the exit code."""
    if args.input not in excitation.QUANTITIES:
        raise ScenarioError("--input", f"must be torque or reference, got {args.input!r}")
    number = {
        option: positive_option(option, text, unit)
        for option, text, unit in (
            ("--amplitude", args.amplitude, "N·m or rad"),
            ("--duration", args.duration, "s"),
            ("--sample-time", args.sample_time, "s"),
            ("--joint-range", args.joint_range, "rad"),
        )
    }
    band = _band(args.band)
    scenario, label = None, None
    if args.scenario is not None:
        if args.input != "torque":
            raise ScenarioError("--scenario", "checks torque profiles (--input torque)")
        scenario = load(args.scenario)
        label = args.controller or next(iter(scenario.controllers), None)
        if label not in scenario.controllers:
            known = ", ".join(scenario.controllers) or "none"
            raise ScenarioError(
                "--controller", f"no controller {label!r} in the scenario; known: {known}"
            )
    try:
        time, values = excitation.profile(
            args.kind,
            duration=number["--duration"] or 0.0,
            band=band,
            amplitude=number["--amplitude"] or 0.0,
            axes=args.axis or ["roll"],
            sample_time=number["--sample-time"] or 0.0,
        )
    except ScenarioError as error:
        field, message = str(error).removeprefix("arguments: ").split(": ", 1)
        raise ScenarioError(
            f"--{field.replace('_', '-').replace('axes', 'axis')}", message
        ) from None
    excitation.write_csv(args.out, time, values, args.input)
    print(f"wrote {args.out}: {args.kind}, {time.size} samples, peak {number['--amplitude']:g}")
    if scenario is None or label is None:
        return 0
    joint_range = number["--joint-range"] or 0.0
    result = excitation.check(scenario, label, time, values, joint_range=joint_range)
    print(f"{label}: {excitation.describe(result, joint_range)}")
    return 0 if result["within"] else 1
