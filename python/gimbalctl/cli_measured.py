"""``gimbalctl bode LOG.csv --from-log``: a frequency response measured from the columns of a
log (:mod:`gimbalctl.measured`), as a table, the margins of a loop gain, a PNG and a CSV."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import measured
from .errors import ScenarioError

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def add_arguments(bode: Any) -> None:
    """The ``--from-log`` options of the ``bode`` verb."""
    group = bode.add_argument_group(
        "from a log",
        "with --from-log the positional argument is a CSV log (a header row; a units row as "
        "SimulationResult.to_csv writes is skipped) and the response is measured from its "
        "columns by cross spectra with the excitation",
    )
    group.add_argument("--from-log", action="store_true", help="measure from a log")
    group.add_argument("--excitation", help="column of the injected excitation")
    group.add_argument("--output", help="column of the response's output")
    group.add_argument(
        "--through", help="column of the response's input (default: the excitation itself)"
    )
    group.add_argument(
        "--command",
        help="column of the controller's torque beside an injected torque: measures the loop "
        "gain L = -S_dc/S_dv and its margins",
    )
    group.add_argument("--time", default="time", help="column of the time, s (default time)")
    group.add_argument("--segment", default=None, help="samples per spectral segment")
    group.add_argument("--window", default="hann", help="hann (default) or boxcar")


def _segment(text: str | None) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 16:
        raise ScenarioError("--segment", f"must be a whole number of samples >= 16, got {text!r}")
    return value


def main(args: argparse.Namespace) -> int:
    """Measures, prints and writes the response; the exit code."""
    if args.excitation is None or (args.output is None and args.command is None):
        raise ScenarioError("--from-log", "needs --excitation and --output (or --command)")
    if args.through is not None and args.command is not None:
        raise ScenarioError("--through", "not with --command (the loop gain's input is its own)")
    if args.window not in ("hann", "boxcar"):
        raise ScenarioError("--window", f"must be hann or boxcar, got {args.window!r}")
    response = measured.from_log(
        args.scenario,
        args.excitation,
        args.output,
        args.through,
        command=args.command,
        time=args.time,
        segment=_segment(args.segment),
        window=args.window,
    )
    print(f"{'f [Hz]':>9} {'gain [dB]':>10} {'phase [deg]':>12} {'coherence':>10}")
    rows = zip(
        response.frequencies, response.gain_db, response.phase_deg, response.coherence, strict=True
    )
    for f, g, p, c in rows:
        print(f"{f:9.4g} {g:10.3f} {p:12.2f} {c:10.4f}")
    if args.command is not None:
        m = measured.margins(response)
        print(
            f"gain margin {m['gain_margin_db']:.2f} dB at {m['phase_crossover_hz']:.4g} Hz, "
            f"phase margin {m['phase_margin_deg']:.2f} deg at {m['gain_crossover_hz']:.4g} Hz"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / f"{Path(args.scenario).stem}_bode"
    with stem.with_suffix(".csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["frequency [Hz]", "gain [dB]", "phase [deg]", "coherence"])
        for row in zip(
            response.frequencies,
            response.gain_db,
            response.phase_deg,
            response.coherence,
            strict=True,
        ):
            writer.writerow([float(x) for x in row])
    _plot(response, "loop gain" if args.command else f"{args.output}").savefig(
        stem.with_suffix(".png"), dpi=100
    )
    print(f"wrote {stem}.png, {stem}.csv")
    return 0


def _plot(response: measured.MeasuredResponse, what: str) -> Figure:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 7), layout="constrained")
    gain, phase, coherence = fig.subplots(3, 1, sharex=True)
    gain.semilogx(response.frequencies, response.gain_db, "o-", ms=3, lw=1.0)
    phase.semilogx(response.frequencies, response.phase_deg, "o-", ms=3, lw=1.0)
    coherence.semilogx(response.frequencies, response.coherence, "o-", ms=3, lw=1.0)
    gain.set_title(f"{response.label}: {what}, measured by cross spectra with the excitation")
    gain.set_ylabel("gain [dB]")
    phase.set_ylabel("phase [deg]")
    coherence.set_ylabel("coherence")
    coherence.set_ylim(0.0, 1.05)
    coherence.set_xlabel("frequency [Hz]")
    for ax in (gain, phase, coherence):
        ax.grid(alpha=0.3, which="both")
    if math.isfinite(float(response.gain_db.max(initial=-math.inf))):
        gain.axhline(0.0, color="0.5", lw=0.8)
    return fig
