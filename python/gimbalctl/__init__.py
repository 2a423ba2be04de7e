"""gimbalctl: sliding-mode stabilization control of three-axis gimbals.

After Feng & Zhang, "Controller Design for Three-Axis Stabilized Platform Using Adaptive Global
Fast Terminal Sliding Mode Control with Non-Linear Differentiator", Energies 2021, 14(20), 6532.
The dynamics, friction, differentiator and controllers live in a Rust core (``gimbalctl._core``);
this package holds scenarios, metrics, plots, Monte Carlo sweeps, tuning, the report and the
``gimbalctl`` command.
"""

from __future__ import annotations

from . import custom, identification, metrics, montecarlo, responses, tune
from ._core import __version__
from .errors import ScenarioError
from .identification import identify
from .responses import frequency_response, step_response
from .scenario import Scenario, from_dict, load
from .simulate import DEFAULT_RECORD, SIGNALS, SimulationResult, simulate

__all__ = [
    "DEFAULT_RECORD",
    "SIGNALS",
    "Scenario",
    "ScenarioError",
    "SimulationResult",
    "__version__",
    "custom",
    "frequency_response",
    "from_dict",
    "identification",
    "identify",
    "load",
    "metrics",
    "montecarlo",
    "responses",
    "simulate",
    "step_response",
    "tune",
]
