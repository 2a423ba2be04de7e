"""What ``gimbalctl identify`` writes: the table of estimates, the identified scenario (ready
for ``run``, ``tune`` and ``montecarlo``, with an ``[identification]`` table the tuner draws its
variants from) and the figure of measured against simulated rates."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import ScenarioError
from .ident_data import INERTIAS, Identification
from .scenario import Scenario, from_dict
from .simulate import AXES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Controller kinds with a model of the platform (``nominal``), set to the identified one.
MODEL_BASED = ("smc", "ftsmc", "gftsmc", "nnftsmc", "gftsmc_eso", "nnftsmc_eso", "stsmc", "ladrc")
_UNITS = {"max_static": "N·m", "coulomb": "N·m", "viscous": "N·m·s/rad"}


def unit(name: str, form: str = "product") -> str:
    """The unit of a parameter (``stribeck``: that of α1 in the friction's ``form``)."""
    if name in INERTIAS:
        return "kg·m²"
    key = name.split(".")[0]
    if key == "stribeck":
        return "s/rad" if form == "product" else "rad/s"
    return _UNITS[key]


def table(result: Identification) -> str:
    """A Markdown table: parameter, estimate, standard error, relative error, start, note."""
    form = str((result.plant.get("friction") or {}).get("form", "product"))
    rows = [
        "| parameter | estimate | standard error | relative | start | unit | note |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in result.estimates:
        if e.identifiable:
            cells = [f"{e.value:.5g}", f"{e.standard_error:.2g}", f"{e.relative_error:.2%}"]
        else:
            cells = [f"not identified (held at {e.value:.5g})", "", ""]
        note = e.reason if not e.identifiable else _held_partner(e.name, result.plant)
        rows.append(
            f"| {e.name} | {' | '.join(cells)} | {e.start:.5g} | {unit(e.name, form)} | {note} |"
        )
    fits = ", ".join(
        f"{a} {f:.2f} %" if math.isfinite(f) else f"{a} n/a (still)"
        for a, f in zip(AXES, result.summary["fit"], strict=True)
    )
    rms = ", ".join(f"{r:.3g}" for r in result.summary["residual_rms"])
    rows.append("")
    rows.append(
        f"Fit of the simulated rates (100 (1 - ‖y - ŷ‖/‖y - ȳ‖)): {fits}; residual RMS {rms} "
        f"rad/s; {result.summary['evaluations']} simulations of every segment."
    )
    if result.summary["errors_from"] == "own":
        rows.append(
            "The standard errors come from the stick-slip friction's own Jacobian (the continuous "
            "friction does not fit these logs): they may be too small."
        )
    rows.extend(f"Warning: {w}." for w in result.summary["warnings"])
    return "\n".join(rows)


def _held_partner(name: str, plant: dict[str, Any]) -> str:
    """With the paper's model, ``JRyy`` and ``JYyy`` stand for differences (module docs of
    :mod:`gimbalctl.identification`): say with what."""
    partners = {"JRyy": "JRzz", "JYyy": "JYxx"}
    if plant.get("model", "paper") != "paper" or name not in partners:
        return ""
    other = partners[name]
    key, index = INERTIAS[other]
    return f"identifies {name} - {other} ({other} held at {plant['platform'][key][index]:.5g})"


def scenario_document(result: Identification, base: Scenario) -> dict[str, Any]:
    """``base`` with the identified plant and an ``[identification]`` table."""
    parameters: dict[str, Any] = {}
    for e in result.estimates:
        entry: dict[str, Any] = {"value": e.value, "start": e.start}
        if e.identifiable:
            entry["standard_error"] = e.standard_error
        else:
            entry["reason"] = e.reason
        parameters[e.name] = entry
    document: dict[str, Any] = {
        "name": f"{base.name}_identified",
        "description": (
            f"{base.name} with the plant identified from "
            f"{', '.join(Path(r.source).name for r in result.experiments)} by gimbalctl identify"
        ),
        "plant": result.plant,
        "loop": base.loop,
        "controllers": {k: _with_model(v, result.plant) for k, v in base.controllers.items()},
        "identification": {
            "logs": [str(r.source) for r in result.experiments],
            "fit_percent": {
                a: float(f)
                for a, f in zip(AXES, result.summary["fit"], strict=True)
                if math.isfinite(f)
            },
            "parameters": parameters,
        },
    }
    if base.montecarlo:
        document["montecarlo"] = base.montecarlo
    return document


def _with_model(controller: dict[str, Any], plant: dict[str, Any]) -> dict[str, Any]:
    """A model-based controller's table with the identified inertias as its model (``nominal``;
    its readings of G and H kept); a PID's as it is."""
    if controller.get("kind") not in MODEL_BASED:
        return controller
    inertias = {k: plant["platform"][k] for k in ("roll_inertia", "pitch_inertia", "yaw_inertia")}
    return {**controller, "nominal": {**(controller.get("nominal") or {}), **inertias}}


def write_scenario(path: str | Path, result: Identification, base: Scenario) -> None:
    """Writes :func:`scenario_document` as TOML, checked as a scenario first."""
    import tomli_w

    document = _finite(scenario_document(result, base))
    from_dict(document, str(path))
    header = "# Made by gimbalctl identify: [identification] at the end says from what.\n"
    body = tomli_w.dumps(document)
    Path(path).write_text(header + body, encoding="utf-8")


def _finite(value: Any) -> Any:
    """The document without ``None`` entries (TOML has none); a non-finite number, which TOML
    would hold but no scenario field takes, is a :class:`ScenarioError`."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError("identification", f"a value is {value}, which no scenario takes")
    return value


def plot(result: Identification, experiment: int = 0) -> Figure:
    """Measured and simulated rates of one experiment, one panel per axis, with the segment
    starts marked (each segment is simulated from the measured state there)."""
    from matplotlib.figure import Figure

    run = result.experiments[experiment]
    simulated = result.simulated[experiment]
    fig = Figure(figsize=(11.0, 7.0), layout="constrained")
    panels = fig.subplots(3, 2, sharex=True, width_ratios=(3, 2))
    starts = result.summary["segment_starts"][experiment]
    for i, (ax, err) in enumerate(panels):
        ax.plot(run.time, run.rates[i], color="0.6", lw=1.0, label="measured")
        ax.plot(run.time, simulated[i], color="C0", lw=0.9, ls="--", label="simulated")
        err.plot(run.time, 1e3 * (run.rates[i] - simulated[i]), color="C3", lw=0.5)
        for a in (ax, err):
            for start in starts:
                a.axvline(start, color="0.8", lw=0.8, zorder=0)
            a.grid(alpha=0.3)
        fit = result.summary["fit"][i]
        ax.set_ylabel(f"{AXES[i]} rate [rad/s]")
        ax.set_title(f"{AXES[i]}: fit {fit:.2f} %", fontsize=9, loc="left")
        err.set_ylabel("residual [mrad/s]")
        err.set_title("measured - simulated", fontsize=9, loc="left")
    panels[0][0].legend(loc="upper left", fontsize=8)
    for a in panels[-1]:
        a.set_xlabel("time [s] (grey lines: segment starts)")
    fig.suptitle(f"Identified plant against {Path(run.source).name}")
    return fig
