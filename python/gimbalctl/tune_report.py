"""The outputs of ``gimbalctl tune``: the tuned table as TOML, a summary in Markdown, the result
as JSON and the convergence plot."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .scenario import Scenario
from .simulate import AXES
from .tune import CONVERGENCE_TOLERANCE, HELD_OUT_METRICS, PENALTY, TuneResult


def _without_none(value: Any) -> Any:
    """TOML has no null: keys whose value is ``None`` (an option left at its default) go."""
    if isinstance(value, Mapping):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_without_none(v) for v in value]
    return value


def convergence_text(result: TuneResult) -> str:
    """``converged (restart spread 1.2 %)`` or ``not converged (...)`` with the reason: a
    spread above the tolerance, an infeasible restart, or one restart alone."""
    spread = result.relative_spread
    if result.converged:
        return f"converged (restart spread {100 * spread:.2f} %)"
    if len(result.restarts) < 2:
        return "not converged (one restart: nothing to agree with)"
    if not np.isfinite(spread):
        return "not converged (a restart found nothing feasible)"
    limit = f"{100 * CONVERGENCE_TOLERANCE:g} %"
    return f"not converged (restart spread {100 * spread:.2f} %, above {limit})"


def status_line(result: TuneResult) -> str:
    """One line per tuned controller: best and worst polished restart, convergence, bounds."""
    best, worst = result.spread
    return (
        f"{result.label:<10} best {score_text(best)}  worst restart {score_text(worst)}  "
        f"{convergence_text(result)}  on a bound: {', '.join(result.on_bound) or '-'}"
    )


def _procedure(result: TuneResult) -> str:
    return (
        f"{len(result.restarts)} restarts of {result.evaluations} gain sets of differential "
        f"evolution, each polished by CMA-ES with up to {result.polish_evaluations} more"
    )


def _checks_text(result: TuneResult) -> str:
    if not result.checks:
        return "no stability checks"
    steps = ", ".join(result.checks)
    return f"stability checks: {steps} must settle, a PID's linearised loop be stable"


def controller_toml(result: TuneResult) -> str:
    """``[controllers.<label>]`` with the tuned gains, ready to paste into a scenario file."""
    import tomli_w

    low, high = result.spread
    header = (
        f"# {result.label}: tuned by `gimbalctl tune` on {Path(result.source).name}, seed "
        f"{result.seed}, {_procedure(result)}; objective {result.aggregate} total "
        f"{result.metric} = {score_text(low)} (worst restart {score_text(high)}; "
        f"{convergence_text(result)})\n"
    )
    body = tomli_w.dumps({"controllers": {result.label: _without_none(result.table)}})
    return header + body


def score_text(value: float | None) -> str:
    """A score as text: ``infeasible`` for a penalty."""
    if value is None:
        return "infeasible"
    return "infeasible" if value >= PENALTY else f"{value:.6g}"


def _percent(value: float | None) -> str:
    return "infeasible" if value is None else f"{value:+.2f} %"


def summary(result: TuneResult) -> str:
    """A Markdown account of the tuning: procedure, restarts, gains, held-out results,
    sensitivity and the network and observer ablations."""
    low, high = result.spread
    limit = "none" if result.torque_limit is None else f"{result.torque_limit:g} N·m"
    lines = [
        f"# Tuning of {result.label} ({result.kind})",
        "",
        f"Scenario `{Path(result.source).name}`; objective: {result.aggregate} over the variants "
        f"of the total {result.metric} (three axes); torque limit {limit}; torque variation per "
        f"axis within {result.variation_factor:g}× that of the ideal feedforward torque (plus, "
        "under noise, what the noise forces through the reference design); "
        f"{_checks_text(result)}; {_procedure(result)}, seed {result.seed}; "
        f"{result.seconds:.1f} s.",
        "",
        "| variant | variation budget roll / pitch / yaw [N·m] |",
        "|---|---|",
    ]
    for name, budget in zip(result.variants, result.budgets, strict=True):
        lines.append(f"| {name} | {' / '.join(f'{b:.1f}' for b in budget)} |")
    lines += [
        "",
        f"Score of the table's own gains: {score_text(result.start_score)}. "
        f"Best restart: {score_text(low)}; worst restart: {score_text(high)}: "
        f"{convergence_text(result)}.",
        "",
        "| restart | gain sets evaluated | explored | polished | feasible |",
        "|---:|---:|---:|---:|---|",
    ]
    lines += [
        f"| {r.seed} | {r.history[-1][0] if r.history else 0} | {score_text(r.explored)} | "
        f"{score_text(r.score)} | {r.feasible} |"
        for r in result.restarts
    ]
    lines += ["", "| gain | tuned | search bounds | on a bound |", "|---|---:|---|---|"]
    best = result.best.best
    for gain, x in zip(result.gains, best, strict=True):
        flag = "yes" if gain.name in result.on_bound else ""
        lines.append(f"| {gain.name} | {10.0**x:.5g} | [{gain.low:g}, {gain.high:g}] | {flag} |")
    lines += ["", "## Held-out scenarios (not used in tuning)", ""]
    lines += _held_out_table(result.held_out)
    lines += [
        "",
        "## Sensitivity: each gain alone ×0.9 and ×1.1",
        "",
        "| gain | value | score change ×0.9 | ×1.1 |",
        "|---|---:|---:|---:|",
    ]
    for row in result.sensitivity:
        lines.append(
            f"| {row['gain']} | {row['value']:.5g} | {_percent(row['minus'])} | "
            f"{_percent(row['plus'])} |"
        )
    for part, ablation in result.ablations.items():
        lines += [
            "",
            f"## Ablation: the tuned gains without the {part}",
            "",
            f"Score on the tuning variants: {score_text(ablation['score'])} "
            f"(with the {part}: {score_text(low)}).",
            "",
        ]
        lines += _held_out_table(ablation["held_out"])
    return "\n".join(lines) + "\n"


def _held_out_table(held_out: Mapping[str, Mapping[str, Any]]) -> list[str]:
    head = " | ".join(HELD_OUT_METRICS)
    lines = [
        f"Per axis (roll / pitch / yaw): {head}.",
        "",
        "| scenario | bounded | " + head + " |",
        "|---|---|" + "---:|" * len(HELD_OUT_METRICS),
    ]
    for name, row in held_out.items():
        cells = [" / ".join(f"{v:.4g}" for v in row[m]) for m in HELD_OUT_METRICS]
        lines.append(f"| {name} | {row['bounded']} | " + " | ".join(cells) + " |")
    return lines


def as_json(result: TuneResult) -> dict[str, Any]:
    """The result as plain JSON values (infeasible scores as ``None``)."""

    def score(value: float) -> float | None:
        return None if value >= PENALTY or not np.isfinite(value) else value

    return {
        "label": result.label,
        "kind": result.kind,
        "scenario": Path(result.source).name,
        "metric": result.metric,
        "aggregate": result.aggregate,
        "evaluations": result.evaluations,
        "polish_evaluations": result.polish_evaluations,
        "seed": result.seed,
        "torque_limit": result.torque_limit,
        "variation_factor": result.variation_factor,
        "variants": result.variants,
        "budgets": result.budgets.tolist(),
        "start_score": score(result.start_score),
        "restarts": [
            {
                "seed": r.seed,
                "explored": score(r.explored),
                "score": score(r.score),
                "feasible": r.feasible,
                "gains": {
                    g.name: float(10.0**x) for g, x in zip(result.gains, r.best, strict=True)
                },
                "history": [[n, score(s)] for n, s in r.history],
            }
            for r in result.restarts
        ],
        "best": score(result.spread[0]),
        "worst": score(result.spread[1]),
        "spread": result.relative_spread if np.isfinite(result.relative_spread) else None,
        "converged": result.converged,
        "on_bound": result.on_bound,
        "checks": result.checks,
        "table": _without_none(result.table),
        "held_out": result.held_out,
        "sensitivity": result.sensitivity,
        "ablations": result.ablations,
        "axes": list(AXES),
        "seconds": result.seconds,
    }


def convergence_plot(result: TuneResult) -> tuple[Any, Any]:
    """Best score against gain sets evaluated, one line per restart (feasible scores only), the
    start of the polish marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    for restart in result.restarts:
        points = [(n, s) for n, s in restart.history if s < PENALTY]
        if points:
            n, s = zip(*points, strict=True)
            ax.step(n, s, where="post", label=f"restart {restart.seed}")
    feasible = bool(ax.lines)
    if feasible and result.polish_evaluations > 0:
        ax.axvline(result.evaluations, color="0.5", linestyle=":", label="CMA-ES polish starts")
    ax.set_yscale("log")
    ax.set_xlabel("gain sets evaluated")
    ax.set_ylabel(f"best {result.aggregate} total {result.metric}")
    ax.set_title(f"Tuning {result.label}: best feasible score per restart")
    ax.grid(True, which="both", alpha=0.3)
    if feasible:
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no feasible gain set found", ha="center", transform=ax.transAxes)
    return fig, ax


def scenario_toml(scenario: Scenario, results: Sequence[TuneResult]) -> str:
    """``scenario`` with the tuned controllers in place of its own (other controllers kept) and a
    ``[tuning]`` table recording how each was tuned."""
    import tomli_w

    controllers = dict(scenario.controllers)
    tuning: dict[str, Any] = dict(scenario.tuning)  # earlier records of controllers not re-tuned
    for result in results:
        controllers[result.label] = _without_none(result.table)
        best, worst = result.spread
        tuning[result.label] = {
            "seed": result.seed,
            "restarts": len(result.restarts),
            "evaluations": result.evaluations,
            "polish_evaluations": result.polish_evaluations,
            "metric": result.metric,
            "aggregate": result.aggregate,
            "variation_factor": result.variation_factor,
            "torque_limit": result.torque_limit if result.torque_limit is not None else 0.0,
            "variants": result.variants,
            "best": best,
            "worst": worst,
            "feasible": result.best.feasible,
            "converged": result.converged,
            "on_bound": result.on_bound,
        }
    document = {
        "name": scenario.name,
        "description": scenario.description,
        "plant": scenario.plant,
        "loop": scenario.loop,
        "controllers": controllers,
        "tuning": tuning,
    }
    if scenario.identification:
        document["identification"] = scenario.identification
    labels = ", ".join(r.label for r in results)
    header = (
        f"# {scenario.name} with {labels} tuned by `gimbalctl tune` ({Path(scenario.source).name},"
        " see [tuning] at the end for seeds, budgets and scores). Made by `make tune`.\n"
    )
    return header + tomli_w.dumps(_without_none(document))


def write(result: TuneResult, out: Path) -> list[Path]:
    """``<label>.toml``, ``<label>.md``, ``<label>.json`` and ``<label>_convergence.png``."""
    import json

    out.mkdir(parents=True, exist_ok=True)
    stem = out / result.label
    paths = [stem.with_suffix(".toml"), stem.with_suffix(".md"), stem.with_suffix(".json")]
    paths[0].write_text(controller_toml(result), encoding="utf-8")
    paths[1].write_text(summary(result), encoding="utf-8")
    paths[2].write_text(json.dumps(as_json(result), indent=2), encoding="utf-8")
    fig, _ = convergence_plot(result)
    png = out / f"{result.label}_convergence.png"
    fig.savefig(png, dpi=100)
    paths.append(png)
    return paths
