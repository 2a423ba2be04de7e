"""Figures: per-run plots and the comparisons of section 5. Functions return the figure and its
axes and never call ``show()``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from .simulate import AXES, SIGNALS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .simulate import SimulationResult

Array = npt.NDArray[np.float64]


#: The reference curve drawn with a signal: its desired value.
REFERENCES = {"angles": "reference", "rates": "reference_rate"}


def _label(signal: str) -> str:
    return f"{signal.replace('_', ' ')} [{SIGNALS.get(signal, '')}]"


def _figure(**options: Any) -> Figure:
    """A new figure; matplotlib is imported only when one is drawn (``import gimbalctl`` stays
    fast)."""
    from matplotlib.figure import Figure

    return Figure(**options)


def _legend_below(fig: Figure, ax: Any) -> None:
    """One legend for the figure, below the panels, outside the data (the title is above)."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6), fontsize=8)


def plot_result(result: SimulationResult, signals: Sequence[str]) -> tuple[Figure, Any]:
    """One row per signal, one column per axis; angles and rates with their reference dashed."""
    fig = _figure(figsize=(11, 2.4 * len(signals)), layout="constrained")
    axes = fig.subplots(len(signals), 3, squeeze=False, sharex=True)
    for row, name in enumerate(signals):
        values = result.signals[name]
        for col, axis in enumerate(AXES):
            ax = axes[row, col]
            ax.plot(result.time, values[col], lw=0.9, label=result.label or name)
            if name in REFERENCES:
                reference = result.signals[REFERENCES[name]][col]
                ax.plot(result.time, reference, "k--", lw=0.8, label="reference")
            ax.set_title(f"{axis}", fontsize=9)
            ax.set_ylabel(_label(name), fontsize=8)
            ax.grid(alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
    with_reference = [row for row, name in enumerate(signals) if name in REFERENCES]
    if with_reference:
        _legend_below(fig, axes[with_reference[0], 0])
    fig.suptitle(f"{result.label}")
    return fig, axes


def compare(
    results: Sequence[SimulationResult],
    signal: str,
    title: str,
    reference: bool = False,
) -> tuple[Figure, Any]:
    """One panel per axis, one line per controller; with ``reference`` the desired value of an
    angle or rate signal (:data:`REFERENCES`; other signals have none) dashed. One legend below
    the panels."""
    fig = _figure(figsize=(8, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for col, (ax, axis) in enumerate(zip(axes, AXES, strict=True)):
        if reference and results and signal in REFERENCES:
            ax.plot(
                results[0].time,
                results[0].signals[REFERENCES[signal]][col],
                "k--",
                lw=1.0,
                label="reference",
            )
        for result in results:
            ax.plot(result.time, result.signals[signal][col], lw=0.9, label=result.label)
        ax.set_ylabel(f"{axis}\n{_label(signal)}", fontsize=8)
        ax.grid(alpha=0.3)
    _legend_below(fig, axes[0])
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig, axes


def signals_panel(
    time: Array, series: Sequence[tuple[str, Array, str]], title: str
) -> tuple[Figure, Any]:
    """One panel per axis with several named ``(3, n)`` series ``(label, values, unit)``."""
    fig = _figure(figsize=(8, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    units = " | ".join(dict.fromkeys(unit for _, _, unit in series))
    for col, (ax, axis) in enumerate(zip(axes, AXES, strict=True)):
        for label, values, unit in series:
            ax.plot(time, values[col], lw=0.9, label=f"{label} [{unit}]")
        ax.set_ylabel(f"{axis} [{units}]", fontsize=8)
        ax.grid(alpha=0.3)
    _legend_below(fig, axes[0])
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig, axes


def differentiator(
    time: Array, true_rate: Array, td_rate: Array, quotient_rate: Array, title: str
) -> tuple[Figure, Any]:
    """Figures 4 and 5: (a) the tracking differentiator, (b) the difference quotient, each against
    the true derivative."""
    fig = _figure(figsize=(8, 6.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, estimate, name in (
        (axes[0], td_rate, "(a) nonlinear tracking differentiator"),
        (axes[1], quotient_rate, "(b) difference quotient"),
    ):
        ax.plot(time, estimate, lw=0.9, label="estimate")
        ax.plot(time, true_rate, "k--", lw=1.0, label="true derivative π cos(πt)")
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("rate [rad/s]")
        ax.grid(alpha=0.3)
    _legend_below(fig, axes[0])
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig, axes


def boxplot(values: dict[str, Array], ylabel: str, title: str) -> tuple[Figure, Any]:
    """One box per label (Monte Carlo distributions)."""
    fig = _figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.subplots()
    labels = list(values)
    ax.boxplot([values[k] for k in labels], tick_labels=labels)
    ax.set_ylabel(ylabel)
    if all(np.size(v) and np.min(v) > 0 for v in values.values()):
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.set_title(title)
    return fig, ax
