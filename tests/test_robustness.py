"""Malformed input never gives a traceback, a crash, a hang or a NaN: one line naming the source,
the field and what is allowed (exit code 2 from the command, ValueError from the extension)."""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gimbalctl import _core, baselines, metrics
from gimbalctl.errors import ScenarioError
from gimbalctl.scenario import Scenario, load
from gimbalctl.simulate import simulate

PID = '[controllers.a]\nkind = "pid"\n'
SHORT = "[loop]\nduration = 0.01\n"
#: Every malformed call must come back well within this, s (a size limit is checked up front).
QUICK = 20.0


def _gimbalctl(*args: str) -> subprocess.CompletedProcess[str]:
    start = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
    )
    assert time.monotonic() - start < QUICK
    return proc


def _one_line_error(proc: subprocess.CompletedProcess[str], *expected: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    for text in expected:
        assert text in lines[0], lines[0]
    return lines[0]


# (scenario text, what the one line must name). A loop table is added when the case has none.
FILE_CASES: list[tuple[str, tuple[str, ...]]] = [
    # Booleans where numbers belong.
    ("[plant]\nsubsteps = true\n" + PID, ("plant.substeps", "non-negative integer")),
    ("[plant.friction]\nmax_static = true\n" + PID, ("plant.friction.max_static", "number")),
    ("[loop]\nsample_time = true\n" + PID, ("loop.sample_time", "must be a number")),
    ("[loop]\nduration = true\n" + PID, ("loop.duration", "must be a number")),
    ("[plant.platform]\ngimbal_lock_margin = true\n" + PID, ("gimbal_lock_margin", "number")),
    ("[plant]\ninitial_angles = [true, 0, 0]\n" + PID, ("plant.initial_angles",)),
    ("[loop.noise]\nseed = false\n" + PID, ("loop.noise.seed", "non-negative integer")),
    ('[controllers.a]\nkind = "pid"\nkp = true\n', ("controllers.a.kp", "number")),
    ('[controllers.a]\nkind = "smc"\nq = true\n', ("controllers.a.q", "non-negative integer")),
    ("[loop.reference]\nterms = [[true, 1.0]]\n" + PID, ("loop.reference.terms",)),
    # Wrong types and shapes in the loop.
    ('[loop]\nsample_time = "abc"\n' + PID, ("loop.sample_time", "must be a number")),
    ("[loop]\nsample_time = [0.001]\n" + PID, ("loop.sample_time", "must be a number")),
    ("[loop]\nsample_time = { a = 1 }\n" + PID, ("loop.sample_time", "must be a number")),
    ('[loop]\nduration = "5"\n' + PID, ("loop.duration", "must be a number")),
    ('[loop]\nreference = "x"\n' + PID, ("loop.reference", "table")),
    ("[loop]\nreference = 3\n" + PID, ("loop.reference", "table")),
    ("[loop]\nreference = [{ offset = 0.0 }]\n" + PID, ("loop.reference", "3 tables")),
    ("[loop.reference]\nterms = [[1.0]]\n" + PID, ("loop.reference.terms", "amplitude")),
    ("[loop.reference]\nterms = [[1, 2, 3, 4]]\n" + PID, ("loop.reference.terms",)),
    ('[loop.reference]\nterms = [["a", 1]]\n' + PID, ("loop.reference.terms",)),
    ("[loop.reference]\nterms = 5\n" + PID, ("loop.reference.terms",)),
    ("[loop.reference]\nterms = [1, 2]\n" + PID, ("loop.reference.terms",)),
    ("[loop.disturbance]\nwindow = 3\n" + PID, ("loop.disturbance.window", "table")),
    (
        "[loop.disturbance]\nwindow = { start = 2.0, end = 1.0 }\n" + PID,
        ("loop.disturbance.window.end", ">= start"),
    ),
    ("loop = 3\n" + PID, ("loop", "table")),
    ("[plant]\ninitial_rates = [1, 2]\n" + PID, ("plant.initial_rates", "3 numbers")),
    ('[loop]\nreference_derivatives = "x"\n' + PID, ("loop.reference_derivatives", "exact")),
    # The bandwidth rule of the sliding-mode baselines reads the loop: it is checked first.
    (
        '[loop]\nreference = "x"\n[controllers.a]\nkind = "smc"\nbandwidth = 10\n',
        ("loop.reference",),
    ),
    (
        '[loop.reference]\nterms = [[1.0]]\n[controllers.a]\nkind = "smc"\nbandwidth = 10\n',
        ("loop.reference.terms",),
    ),
    ('[loop]\ndisturbance = 5\n[controllers.a]\nkind = "ftsmc"\nbandwidth = 10\n', ("loop.dist",)),
    ('[plant]\nfriction = 3\n[controllers.a]\nkind = "smc"\nbandwidth = 10\n', ("plant.friction",)),
    (
        '[loop.reference]\nterms = [[1.0, "f"]]\n[controllers.a]\nkind = "smc"\nbandwidth = 10\n',
        ("loop.reference.terms",),
    ),
    # Sizes: refused up front, with the limit.
    ("[loop]\nduration = 1e9\n" + PID, ("loop.duration", "MAX_SAMPLES", "10000000")),
    ("[loop]\nduration = 1e5\n" + PID, ("loop.duration", "MAX_SAMPLES")),
    ("[loop]\nsample_time = 1e-12\n" + PID, ("loop.sample_time", "MAX_SAMPLES")),
    ("[plant]\nsubsteps = 10000000\n" + PID, ("plant.substeps", "MAX_SUBSTEPS", "1000")),
    ("[plant]\nsubsteps = 4294967295\n" + PID, ("plant.substeps", "MAX_SUBSTEPS")),
    ("[plant]\nsubsteps = -1\n" + PID, ("plant.substeps", "non-negative integer")),
    ("[plant]\nsubsteps = 0\n" + PID, ("plant.substeps", ">= 1")),
    (
        "[plant]\nsubsteps = 100\n[loop]\nduration = 2000.0\n" + PID,
        ("loop.duration", "plant.substeps", "MAX_PLANT_STEPS"),
    ),
    # 9·10⁶ samples are allowed by MAX_SAMPLES but not recorded by `run` (4 GB).
    ("[loop]\nduration = 9000.0\n" + PID, ("loop.duration", "MAX_RECORDING_BYTES", "GiB")),
    ("[montecarlo]\nruns = 10000000\n" + SHORT + PID, ("montecarlo.runs", "MAX_RUNS")),
    # The noise table: named once.
    ("[loop.noise]\nangle_amplitude = -1.0\n" + PID, ("loop.noise.angle_amplitude", ">= 0")),
    ("[loop.noise]\nrate_amplitude = -1.0\n" + PID, ("loop.noise.rate_amplitude", ">= 0")),
    ('[loop.noise]\nkind = "pink"\n' + PID, ("loop.noise.kind", "gaussian")),
    # Bandwidths name themselves.
    ('[controllers.a]\nkind = "pid"\nbandwidth = 0\n', ("controllers.a.bandwidth", "> 0")),
    ('[controllers.a]\nkind = "pid"\nbandwidth = -5.0\n', ("controllers.a.bandwidth", "> 0")),
    ('[controllers.a]\nkind = "pid"\nbandwidth = 1e200\n', ("controllers.a.bandwidth", "finite")),
    ('[controllers.a]\nkind = "pid"\nbandwidth = nan\n', ("controllers.a.bandwidth", "finite")),
    ('[controllers.a]\nkind = "smc"\nbandwidth = 0\n', ("controllers.a.bandwidth", "> 0")),
    ('[controllers.a]\nkind = "smc"\nbandwidth = inf\n', ("controllers.a.bandwidth", "finite")),
    # Sub-tables and stages keep their place in the path.
    (
        '[controllers.a]\nkind = "nnftsmc"\nnetwork = { widths = -1.0 }\n',
        ("controllers.a.network.widths",),
    ),
    (
        '[controllers.a]\nkind = "nnftsmc"\nnetwork = { gain = 0.0 }\n',
        ("controllers.a.network.gain",),
    ),
    (
        '[controllers.a]\nkind = "nnftsmc"\nnetwork = { centres = [[1, 2]] }\n',
        ("controllers.a.network.centres", "7 numbers"),
    ),
    (
        '[controllers.a]\nkind = "nnftsmc"\nnetwork = { leakage = -1.0 }\n',
        ("controllers.a.network.leakage", ">= 0"),
    ),
    (
        '[controllers.a]\nkind = "gftsmc"\ndifferentiator = { speed_first = 0.0 }\n',
        ("controllers.a.differentiator.speed_first", "> 0"),
    ),
    (
        '[controllers.a]\nkind = "gftsmc"\ndifferentiator = { filter_factor_second = 0.5 }\n',
        ("controllers.a.differentiator.filter_factor_second", ">= 1"),
    ),
    (
        '[controllers.a]\nkind = "nnftsmc"\nnominal = { gimbal_lock_margin = 2.0 }\n',
        ("controllers.a.nominal.gimbal_lock_margin",),
    ),
    # Nonsense settings.
    ("[montecarlo]\nsettling_time = nan\n" + SHORT + PID, ("montecarlo.settling_time", "finite")),
    ("[montecarlo]\nsettling_time = -1.0\n" + SHORT + PID, ("montecarlo.settling_time",)),
    ("[montecarlo]\nerror_bound = inf\n" + SHORT + PID, ("montecarlo.error_bound", "finite")),
    ("[montecarlo]\nruns = true\n" + SHORT + PID, ("montecarlo.runs", "integer")),
    ("[plant]\ninitial_angles = [1.5707963267948966, 0, 0]\n" + PID, ("plant.initial_angles",)),
]


@pytest.mark.parametrize(("text", "expected"), FILE_CASES)
def test_bad_scenario_file_is_one_line(
    tmp_path: Path, text: str, expected: tuple[str, ...]
) -> None:
    path = tmp_path / "bad.toml"
    if "[loop" not in text and "loop =" not in text:
        text = SHORT + text
    path.write_text(text, encoding="utf-8")
    verb = "montecarlo" if "[montecarlo]" in text else "run"
    extra = (
        ["--runs", "2", "--quiet", "--out", str(tmp_path / "mc")] if verb == "montecarlo" else []
    )
    line = _one_line_error(_gimbalctl(verb, str(path), *extra), str(path), *expected)
    assert "noise.noise" not in line


def test_sliding_mode_unknown_key_lists_only_its_own_keys(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(SHORT + '[controllers.a]\nkind = "smc"\nkp = 1.0\n', encoding="utf-8")
    line = _one_line_error(_gimbalctl("run", str(path)), "controllers.a.kp", "unknown key")
    allowed = line.split("allowed:", 1)[1]
    assert "derivative_filter" not in allowed and "bandwidth" not in allowed
    assert allowed.count("kind") == 1


def test_not_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "caf\xe9"\n' + PID.encode())
    _one_line_error(_gimbalctl("run", str(path)), str(path), "UTF-8")


OPTION_CASES: list[tuple[list[str], tuple[str, ...]]] = [
    (["run", "{file}", "--settling-time", "nan"], ("--settling-time", "finite")),
    (["run", "{file}", "--settling-time", "inf"], ("--settling-time", "finite")),
    (["run", "{file}", "--settling-time", "-1"], ("--settling-time", ">= 0")),
    (["run", "{file}", "--out", "{file}"], ("--out", "{file} is a file, not a folder")),
    (["scenarios", "--copy", "x" * 300], ("File name too long",)),
    (["run", "{file}", "--out", "{file}/below"], ("{file}",)),
    (["montecarlo", "{file}", "--runs", "0", "--quiet"], ("--runs", "MAX_RUNS")),
    (["montecarlo", "{file}", "--runs", "10000000", "--quiet"], ("--runs", "MAX_RUNS")),
    (["montecarlo", "{file}", "--threads", "-1", "--quiet"], ("--threads",)),
    (["montecarlo", "{file}", "--seed", "-1", "--quiet"], ("--seed",)),
    (["montecarlo", "{file}", "--seed", str(2**64), "--quiet"], ("--seed", str(2**64 - 1))),
    (["montecarlo", "{file}", "--threads", "257", "--quiet"], ("--threads", "to 256")),
    (["tune", "{file}", "--threads", "100000", "--quiet"], ("--threads", "to 256")),
    (["identify", "example_gimbal_log", "--threads", "257"], ("--threads", "to 256")),
    # Errors of what a response builds from an option name the option (issue 23).
    (["step", "{file}", "--duration", "0.05"], ("--duration: must be longer than the last 0.1 s",)),
    (["step", "{file}", "--amplitude", "1e300"], ("--amplitude: too large",)),
    (["step", "{file}", "--duration", "1e9"], ("--duration: gives a run too long",)),
    (["bode", "{file}", "--frequencies", "1e-9"], ("--frequencies: gives a run too long",)),
    (["bode", "{file}", "--amplitude", "1e300"], ("--amplitude: too large",)),
    (["bode", "{file}", "--input", "base"], ("--input: base: needs plant.model",)),
    (["run", "{file}", "--controller", "b"], ("{file}", "controllers.b", "known: a")),
    (["run", "{differentiator}"], ("{differentiator}", "controllers: none to run")),
    (["tune", "{differentiator}", "--quiet"], ("controllers: the scenario has none to tune",)),
]


@pytest.mark.parametrize(("args", "expected"), OPTION_CASES)
def test_bad_option_is_one_line(tmp_path: Path, args: list[str], expected: tuple[str, ...]) -> None:
    path = tmp_path / "good.toml"
    path.write_text(SHORT + PID, encoding="utf-8")
    only_differentiator = tmp_path / "differentiator.toml"
    only_differentiator.write_text("[differentiator]\nduration = 1\n", encoding="utf-8")

    def fill(text: str) -> str:
        return text.replace("{file}", str(path)).replace(
            "{differentiator}", str(only_differentiator)
        )

    _one_line_error(_gimbalctl(*map(fill, args)), *map(fill, expected))


def test_no_verb_prints_the_usage() -> None:
    proc = _gimbalctl()
    assert proc.returncode == 2 and proc.stderr == ""
    assert proc.stdout.startswith("usage: gimbalctl")


def test_run_stopped_at_start_says_so(tmp_path: Path) -> None:
    # Within what the loop accepts (6.7e153), but 1e150 N·m overflows the rates at once.
    path = tmp_path / "huge.toml"
    path.write_text(SHORT + "[loop.disturbance]\noffset = 1e150\n" + PID, encoding="utf-8")
    proc = _gimbalctl("run", str(path))
    assert proc.returncode == 1 and proc.stderr == ""
    assert "stopped at t = 0" in proc.stdout and "after 0 samples" in proc.stdout
    assert "nan" not in proc.stdout.lower()


LOOP = {"duration": 0.01}
CONTROLLER = {"kind": "pid"}


def _update(**changes: Any) -> Any:
    args: dict[str, Any] = {"angles": [0.0] * 3, "rates": [0.0] * 3, "reference": [0.0] * 3}
    args.update(changes)
    return _core.Controller(CONTROLLER).update(**{"dt": 1e-3, **args})


CORE_CASES: list[tuple[Any, tuple[str, ...]]] = [
    (lambda: _update(dt=True), ("dt", "number")),
    (lambda: _update(dt="0.001"), ("dt", "number")),
    (lambda: _update(angles=[True, 0, 0]), ("angles", "3 numbers")),
    (lambda: _update(rates=[0, 0]), ("rates", "3 numbers")),
    (lambda: _update(reference_rate=[0, 0, "x"]), ("reference_rate",)),
    (lambda: _core.Plant().step([0.0] * 3, True), ("dt", "number")),
    (lambda: _core.Plant().step([0.0] * 3, 1e-3, t=False), ("t", "number")),
    (lambda: _core.Plant().step([0.0] * 3, 1e-3, disturbance=3), ("disturbance",)),
    (lambda: _core.Plant({"substeps": True}), ("plant.substeps",)),
    (lambda: _core.Plant({"substeps": 2**32 - 1}), ("plant.substeps", "MAX_SUBSTEPS")),
    (lambda: _core.Plant({"substeps": 2**64}), ("plant.substeps",)),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=2**40), ("runs", "MAX_RUNS")),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=True), ("runs", "non-negative integer")),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=-1), ("runs", "non-negative integer")),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=1, threads=-1), ("threads",)),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=1, seed=2**64), ("seed",)),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=2, first_run=2**64 - 1), ("first_run",)),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=1, settling_time=math.nan), ("settling_time",)),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=1, settling_time=True), ("settling_time",)),
    (lambda: _core.batch(CONTROLLER, LOOP, runs=1, error_bound=math.nan), ("error_bound",)),
    (
        lambda: _core.batch(CONTROLLER, {"duration": 5000.0}, runs=1000, trajectories=True),
        ("runs", "MAX_RECORDING_BYTES"),
    ),
    (lambda: _core.batch(CONTROLLER, {"duration": 1e9}, runs=1), ("loop.duration", "MAX_SAMPLES")),
    (
        lambda: _core.batch_gains([CONTROLLER] * 1001, LOOP, variants=[{}] * 1000),
        ("controllers", "MAX_RUNS"),
    ),
    (lambda: _core.batch_gains([CONTROLLER], LOOP, threads=True), ("threads",)),
    (
        lambda: _core.batch_gains([CONTROLLER], LOOP, variants=[{"loop": {"duration": 1e9}}]),
        ("variants[0].loop.duration", "MAX_SAMPLES"),
    ),
    (lambda: _core.simulate(CONTROLLER, {"duration": 1e9}), ("loop.duration", "MAX_SAMPLES")),
    (lambda: _core.simulate(CONTROLLER, {"duration": 9000.0}), ("MAX_RECORDING_BYTES",)),
    (lambda: _core.simulate(CONTROLLER, {"sample_time": True}), ("loop.sample_time",)),
    (
        lambda: _core.simulate(CONTROLLER, {"noise": {"angle_amplitude": -1.0}}),
        ("loop.noise.angle_amplitude",),
    ),
    (lambda: _core.simulate({"kind": "pid", "bandwidth": 0}, LOOP), ("controller.bandwidth",)),
    (lambda: _core.simulate({"kind": "pid", "bandwidth": -1}, LOOP), ("controller.bandwidth",)),
    (lambda: _core.differentiate(np.zeros(3), True), ("sample_time", "number")),
    (lambda: _core.differentiate(np.zeros(3), 1e-3, speed_first=True), ("speed_first",)),
    (lambda: _core.simulate_open_loop(np.zeros((2, 3)), True), ("sample_time", "number")),
    (lambda: _core.fhan(math.nan, 0.0, 1.0, 1e-3), ("x1", "finite")),
    (lambda: _core.fhan(0.0, 0.0, True, 1e-3), ("r", "number")),
    (lambda: _core.dynamics("abc", [0.0] * 3), ("angles", "3 numbers")),
    (lambda: _core.derivative([0.0] * 3, [0.0] * 3, [0.0] * 3, plant={"friction": 3}), ("plant",)),
    (
        lambda: baselines.resolve({"kind": "smc", "bandwidth": 10}, {}, {"reference": "x"}),
        ("loop",),
    ),
    (lambda: baselines.resolve({"kind": "smc", "bandwidth": 10}, {"friction": []}, {}), ("plant",)),
]


@pytest.mark.parametrize(("call", "expected"), CORE_CASES)
def test_bad_core_call_is_a_value_error(call: Any, expected: tuple[str, ...]) -> None:
    start = time.monotonic()
    with pytest.raises(ValueError) as caught:
        call()
    assert time.monotonic() - start < QUICK
    message = str(caught.value)
    assert "\n" not in message and "noise.noise" not in message
    for text in expected:
        assert text in message, message


def test_booleans_are_still_booleans() -> None:
    """Real booleans stay accepted where a boolean belongs."""
    out = _core.batch(CONTROLLER, LOOP, runs=1, perturbations={"noise_seed": False})
    assert out["samples"][0] == 10


def test_errors_from_arguments_name_arguments(tmp_path: Path) -> None:
    path = tmp_path / "good.toml"
    path.write_text(SHORT + PID, encoding="utf-8")
    scenario = load(path)
    with pytest.raises(ScenarioError, match=r"^arguments: loop\.duration: .*MAX_SAMPLES"):
        simulate(scenario, "a", duration=1e9)
    with pytest.raises(ScenarioError, match=r"^arguments: loop\.reference"):
        simulate(controller={"kind": "smc", "bandwidth": 10}, reference="x")  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"^arguments: plant\.substeps"):
        simulate(scenario, "a", substeps=True)
    broken = scenario.with_changes(controllers={"a": {"kp": -1.0}})
    with pytest.raises(ScenarioError, match=rf"^{path}: controllers\.a\.kp"):
        simulate(broken, "a")


def test_hand_built_scenario_sample_time() -> None:
    scenario = Scenario("x", {}, {"sample_time": [1]}, {}, source="mine")
    with pytest.raises(ScenarioError, match=r"^mine: loop\.sample_time: must be a number"):
        _ = scenario.sample_time
    assert Scenario("x", {}, {}, {}).duration == 5.0


def test_metrics_of_an_empty_run_are_zero_and_the_settled_error_undefined() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values = metrics.compute(np.zeros(0), np.zeros((3, 0)), np.zeros((3, 0)))
    assert set(values) == set(metrics.DESCRIPTIONS)
    for name, value in values.items():
        expected = np.nan if name == "max_error_settled" else 0.0
        np.testing.assert_array_equal(value, np.full(3, expected), err_msg=name)


def test_valid_limits_still_run() -> None:
    """The limits leave every ordinary run alone: the largest substeps, and a long metrics run."""
    out = _core.batch(CONTROLLER, LOOP, {"substeps": _core.MAX_SUBSTEPS}, runs=1)
    assert out["samples"][0] == 10 and out["bounded"][0]
    assert _core.MAX_PLANT_STEPS >= _core.MAX_SAMPLES * 10


def test_numpy_booleans_are_not_numbers() -> None:
    import numpy as np

    import gimbalctl

    for value, field in (
        (np.bool_(True), "controller.kp"),
        (np.array([True, False, True]), "controller.kp"),
    ):
        with pytest.raises(gimbalctl.ScenarioError, match=f"^arguments: {field}: must be a number"):
            gimbalctl.simulate(controller={"kind": "pid", "kp": value}, duration=0.01)
    with pytest.raises(
        gimbalctl.ScenarioError, match=r"^arguments: loop\.duration: must be a number"
    ):
        gimbalctl.simulate(controller={"kind": "pid"}, duration=np.bool_(True))
    time = np.arange(5) * 0.1
    for key, time_of, values in (
        ("values", time, np.ones((5, 3), dtype=bool)),
        ("time", time > 0.15, np.zeros((5, 3))),
    ):
        series = {"reference": {"time": time_of, "values": values}}
        with pytest.raises(gimbalctl.ScenarioError, match=f"reference.{key}: must be numbers"):
            gimbalctl.simulate(controller={"kind": "pid"}, series=series, duration=0.2)


def test_a_run_without_a_sample_is_refused_and_undefined_metrics_say_why(tmp_path: Path) -> None:
    import gimbalctl

    for duration in (1e-12, 5e-4, 9.99e-4):  # below the 1 ms sample: only t = 0 would run
        with pytest.raises(gimbalctl.ScenarioError, match="shorter than one sample"):
            gimbalctl.simulate(controller={"kind": "pid"}, duration=duration)
    assert gimbalctl.simulate(controller={"kind": "pid"}, duration=1e-3).time.shape == (1,)
    path = tmp_path / "half.toml"
    path.write_text('[loop]\nduration = 0.5\n[controllers.PID]\nkind = "pid"\n', encoding="utf-8")
    proc = _gimbalctl("run", str(path))
    assert proc.returncode == 0, proc.stderr
    assert "nan" not in proc.stdout.lower()
    assert "n/a: no sample after the settling time (1 s" in proc.stdout


def test_every_integer_option_names_its_limits_in_the_help() -> None:
    """Each option that takes a count or a seed says in --help from what to what (issue 23)."""
    import argparse
    import re

    from gimbalctl import cli

    counts = ("--runs", "--seed", "--threads", "--budget", "--polish-budget", "--restarts")
    parser = cli._parser()
    verbs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    seen = 0
    for verb, sub in verbs.choices.items():
        for action in sub._actions:
            if action.type is int or set(action.option_strings) & {
                "--max-evaluations",
                *counts,
            }:
                assert re.search(r"\d+( \(.*?\))? to \d+", action.help or ""), (verb, action.help)
                seen += 1
    assert seen >= 12


INTERRUPTED_RUN = """
import numpy as np
from gimbalctl import _core
print("start", flush=True)
try:
    {call}
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    print("runs again", _core.simulate({{"kind": "pid"}}, {{"duration": 0.01}})["samples"])
"""


@pytest.mark.parametrize(
    "call",
    [
        '_core.simulate({"kind": "pid"}, {"duration": 9000.0}, record=())',
        # The pitch axis alone (decoupled): turning, with no gimbal lock ahead.
        "_core.simulate_open_loop(np.tile([0.0, 0.1, 0.0], (3_000_000, 1)), 1e-3)",
        '_core.batch({"kind": "pid"}, {"duration": 5.0}, runs=20_000)',
        '_core.batch_gains([{"kind": "pid"}] * 20_000, {"duration": 5.0})',
    ],
    ids=["simulate", "simulate_open_loop", "batch", "batch_gains"],
)
def test_ctrl_c_stops_a_long_rust_loop(call: str) -> None:
    """Ctrl-C a second into a run of minutes ends it with KeyboardInterrupt (a loop asks
    Python for signals every 32768 samples; a batch's waiting thread every 20 ms, and its
    workers stop after their current run), and the module runs again at once."""
    import signal

    process = subprocess.Popen(
        [sys.executable, "-c", INTERRUPTED_RUN.format(call=call)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None and process.stdout.readline().strip() == "start"
    time.sleep(1.0)
    process.send_signal(signal.SIGINT)
    out, _ = process.communicate(timeout=120)
    assert out.split("\n")[:2] == ["interrupted", "runs again 10"], out


def test_controller_whose_update_raises_when_read_is_a_controller_error() -> None:
    from gimbalctl.custom import ControllerError

    class Broken:
        @property
        def update(self) -> Any:
            raise ValueError("boom")

    with pytest.raises(ControllerError, match="reading its update raised ValueError: boom"):
        simulate(controller=Broken(), duration=0.01)


def test_soak_checks_what_it_reports() -> None:
    """`make soak` (tests/soak.py) on two simulated minutes: the projection and σ-modification
    verdicts are printed and hold, the paper law's drift is reported, and the exit status is 0."""
    soak = Path(__file__).parent / "soak.py"
    done = subprocess.run(
        [sys.executable, str(soak), "--duration", "120"],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "projection, ‖Ŵ‖ ≤ 5: weights within the bound: True" in done.stdout
    assert "weights bounded (second half ≤ 1.25× first): True" in done.stdout
    assert "paper, eq. (34): weights drift ×" in done.stdout


def test_ctrl_c_on_the_command_line_is_one_line() -> None:
    """Ctrl-C a second into a long Monte Carlo sweep ends the command with one line and the
    shell's status for SIGINT, 130, not a traceback."""
    import signal

    process = subprocess.Popen(
        [sys.executable, "-m", "gimbalctl.cli", "montecarlo", "sine_tracking", "--runs",
         "100000", "--quiet", "--out", tempfile.mkdtemp()],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    time.sleep(3.0)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err == "gimbalctl: interrupted\n"


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["reproduce", "--duration", "0", "--quiet"], "--duration"),
        (["reproduce", "--duration", "nan", "--quiet"], "--duration"),
        (["reproduce", "--duration", "1e30", "--quiet"], "--duration"),
        (["tune", "sine_tracking", "--variation-factor", "1e308", "--quiet"], "--variation-factor"),
    ],
)
def test_options_out_of_range_are_refused_before_work(args: list[str], option: str) -> None:
    done = _gimbalctl(*args)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"gimbalctl: error: {option}: ") and done.stderr.count("\n") == 1


def test_an_output_that_cannot_be_written_is_refused_before_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """--out and --scenario-out where nothing may be written are refused before the work (a
    sweep of 3000 runs here, or a search): the nearest existing folder is asked. (Faked with
    os.access: the tests may run as root, whom permissions do not stop.)"""
    import os

    from gimbalctl import cli

    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: Path(p) != locked and real(p, mode))
    cases = [
        (["montecarlo", "sine_tracking", "--runs", "3000", "--out", str(locked / "sub")], "--out"),
        (["tune", "sine_tracking", "--out", str(locked)], "--out"),
        (["tune", "sine_tracking", "--scenario-out", str(locked / "x.toml")], "--scenario-out"),
        (["front", "sine_tracking", "--out", str(locked / "a" / "b")], "--out"),
    ]
    for args, option in cases:
        started = time.perf_counter()
        assert cli.main(args) == 2
        assert time.perf_counter() - started < 5.0
        err = capsys.readouterr().err
        assert err.startswith(f"gimbalctl: error: {option}: ") and "Permission denied" in err
    assert not any(locked.iterdir())


def test_block_arguments_name_themselves() -> None:
    block = _core.RbfEstimator()
    rates, surface = [0.1, 0.2, 0.3], [1.0, 1.0, 1.0]
    block.adapt(rates, surface, 1e-3, frozen=[True, False, True])
    block.adapt(rates, surface, 1e-3, frozen=np.array([True, False, False]))
    for bad in ((1, 0, 1), [True, False], 0, "abc"):
        with pytest.raises(ValueError, match="frozen: must be 3 booleans"):
            block.adapt(rates, surface, 1e-3, frozen=bad)
    assert _core.ExtendedStateObserver(50.0, form=None) is not None
    with pytest.raises(ValueError, match="form: must be one of linear, fal"):
        _core.ExtendedStateObserver(50.0, form=3)
