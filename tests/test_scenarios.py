"""Scenario files: every bundled one loads and runs; malformed ones get one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gimbalctl
from gimbalctl import ScenarioError
from gimbalctl.scenario import bundled, bundled_dir

BUNDLED = sorted(bundled_dir().glob("*.toml"))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_every_bundled_scenario_loads_and_runs(path: Path) -> None:
    scenario = gimbalctl.load(path)
    if scenario.differentiator:
        _differentiator_scenario_runs(scenario)
        return
    for label in scenario.controllers:
        result = gimbalctl.simulate(scenario, label, duration=0.5)
        assert result.stopped is None
        assert result.time.shape == (500,)
        assert np.all(np.isfinite(result.signals["torque"]))


def _differentiator_scenario_runs(scenario: gimbalctl.Scenario) -> None:
    """Section 5.1 as the scenario sets it (500 Hz, uniform noise of amplitude a = 0.01), against
    independent figures. The difference quotient of the noisy signal has the error of the noise
    difference over h: uniform noise has variance a²/3, the difference of two independent samples
    2a²/3, so its RMS is a·√(2/3)/h = 4.08 rad/s, beside the quotient's own O(h) truncation
    (π²h/2 = 0.01 rad/s); within 10 % (the sample RMS of 2000 samples scatters by ~2 %). The TD
    filters that noise: its RMS stays below a fifth of the quotient's, and without noise its error
    is the lag of Han's TD, below 0.5 rad/s (the core's test measures 0.425)."""
    from gimbalctl.reproduce import differentiator_experiment

    p = scenario.differentiator
    assert p["sample_time"] == 0.002
    cases = differentiator_experiment(scenario)
    noisy = cases["noisy"]["errors"]
    expected = p["noise_amplitude"] * np.sqrt(2 / 3) / p["sample_time"]
    assert noisy["difference quotient"]["rms"] == pytest.approx(expected, rel=0.1)
    assert noisy["differentiator"]["rms"] < noisy["difference quotient"]["rms"] / 5
    assert cases["noise_free"]["errors"]["differentiator"]["max"] < 0.5
    assert cases["noise_free"]["errors"]["difference quotient"]["max"] < 0.02


MINIMAL = '[controllers.a]\nkind = "pid"\n'

CASES = [
    (
        "wrong type",
        '[plant]\nsubsteps = "ten"\n' + MINIMAL,
        "plant.substeps: must be a non-negative integer",
    ),
    (
        "out of range",
        "[plant.friction]\ncoulomb = 0.5\n" + MINIMAL,
        "plant.friction.coulomb: must be <= max_static",
    ),
    (
        "negative inertia",
        "[plant.platform]\nroll_inertia = [-1, 1, 1]\n" + MINIMAL,
        "plant.platform.roll_inertia: must be finite and > 0",
    ),
    (
        "unknown key",
        "[loop]\nsampletime = 0.5\n" + MINIMAL,
        "loop.sampletime: unknown key; allowed: reference",
    ),
    ("unknown top-level key", "colour = 1\n" + MINIMAL, "colour: unknown key"),
    ("missing kind", "[controllers.a]\ngain = 1\n", "controllers.a.kind: missing; allowed: pid"),
    ("bad kind", '[controllers.a]\nkind = "lqr"\n', "controllers.a.kind: must be one of pid, smc"),
    (
        "even p",
        '[controllers.a]\nkind = "nnftsmc"\np = 4\n',
        "controllers.a.p, q: must be odd with p > q > 0",
    ),
    ("missing controllers", "[plant]\nsubsteps = 2\n", "controllers: missing"),
    (
        "bad choice",
        '[plant.platform]\ng32 = "tan"\n' + MINIMAL,
        "plant.platform.g32: must be one of sin, cos",
    ),
    (
        "bad vector",
        '[controllers.a]\nkind = "smc"\nalpha = [1, 2]\n',
        "controllers.a.alpha: must be a number or a list of 3 numbers",
    ),
    (
        "bad signal",
        "[loop.reference]\nterms = [[1, 2, 3, 4]]\n" + MINIMAL,
        "loop.reference.terms: must be a list of",
    ),
    (
        "reference too steep",
        "[loop.reference]\nterms = [[1e150, 100, 0]]\n" + MINIMAL,
        "loop.reference: must be |offset| + sum of |amplitude| <= 6.7e153 (f32: 9.2e18), and sum",
    ),
    (
        "disturbance too large",
        "[loop.disturbance]\noffset = 1e300\n" + MINIMAL,
        "loop.disturbance: must be |offset| + sum of |amplitude| <= 6.7e153",
    ),
    (
        "frequency too high",
        "[loop.disturbance]\nterms = [[1e-9, 1e160, 0]]\n" + MINIMAL,
        "loop.disturbance: must be frequencies with 2 pi |frequency| <= 6.7e153",
    ),
    ("zero sample time", "[loop]\nsample_time = 0.0\n" + MINIMAL, "loop.sample_time: must be > 0"),
    (
        "bad differentiator",
        "[differentiator]\nspeed_first = -1\n",
        "differentiator.speed_first: must be > 0",
    ),
    ("not toml", "[plant\n", "not valid TOML"),
    ("name not a string", "name = 3\n" + MINIMAL, "name: must be a string"),
    ("description not a string", "description = [1]\n" + MINIMAL, "description: must be a string"),
    ("no controller", "[controllers]\n", "controllers: must hold at least one controller table"),
    (
        "montecarlo unknown key",
        "[montecarlo]\nrunz = 3\n" + MINIMAL,
        "montecarlo.runz: unknown key; allowed: runs, seed",
    ),
    (
        "montecarlo perturbation",
        "[montecarlo.perturbations]\ninertia = -1\n" + MINIMAL,
        "montecarlo.perturbations.inertia: must be in [0, 1)",
    ),
    (
        "differentiator unknown key",
        "[differentiator]\nspeed = 3\n",
        "differentiator.speed: unknown key; allowed: frequency",
    ),
    (
        "differentiator not a number",
        '[differentiator]\nduration = "long"\n',
        "differentiator.duration: must be a number > 0",
    ),
    (
        "differentiator seed",
        "[differentiator]\nseed = 1.5\n",
        "differentiator.seed: must be an integer >= 0",
    ),
]


@pytest.mark.parametrize(("case", "text", "expected"), CASES, ids=[c[0] for c in CASES])
def test_malformed_files_name_file_and_field(
    tmp_path: Path, case: str, text: str, expected: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        gimbalctl.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert expected in message, message
    assert "\n" not in message


def test_unreadable_files_name_the_file(tmp_path: Path) -> None:
    """A folder in place of a file, and bytes that are not UTF-8, each get one line."""
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b'name = "a"\n\xff\xfe\n')
    for path, expected in [
        (folder, "cannot read file: Is a directory"),
        (binary, "not UTF-8 text (byte 11): a scenario is a UTF-8 TOML file"),
    ]:
        with pytest.raises(ScenarioError) as info:
            gimbalctl.load(path)
        assert str(info.value) == f"{path}: {expected}"


def test_cli_reports_user_mistakes_in_one_line_without_traceback(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[plant.friction]\ncoulomb = 0.5\n" + MINIMAL, encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", "run", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert "plant.friction.coulomb" in proc.stderr


def test_cli_run_prints_metrics_and_writes_files(tmp_path: Path) -> None:
    text = (bundled_dir() / "attitude_locking.toml").read_text()
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 5.0", "duration = 0.3"), encoding="utf-8")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "run",
            str(short),
            "--controller",
            "PID",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "iae_sum" in proc.stdout
    for suffix in ("csv", "npz", "png"):
        assert (tmp_path / "out" / f"attitude_locking_PID.{suffix}").is_file()


def test_cli_help_for_every_verb() -> None:
    for args in ([], ["run"], ["reproduce"], ["scenarios"], ["montecarlo"], ["tune"]):
        proc = subprocess.run(
            [sys.executable, "-m", "gimbalctl.cli", *args, "--help"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0
        assert "usage: gimbalctl" in proc.stdout


def test_users_can_derive_a_scenario(tmp_path: Path) -> None:
    base = gimbalctl.load(BUNDLED[0].parent / "sine_tracking.toml")
    limited = base.with_changes(controllers={"NNFTSMC": {"torque_limit": 0.5}})
    result = gimbalctl.simulate(limited, "NNFTSMC", duration=0.5)
    assert np.max(np.abs(result.inputs)) <= 0.5 + 1e-12


@pytest.mark.parametrize("name", ["sine_tracking", "sine_tracking.toml"])
def test_load_takes_the_name_of_a_bundled_scenario(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    scenario = gimbalctl.load(name)
    assert scenario.source == str(bundled_dir() / "sine_tracking.toml")
    assert set(bundled()) == {p.stem for p in BUNDLED}


def test_a_file_comes_before_the_bundled_scenario_of_that_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("sine_tracking.toml").write_text('name = "mine"\n' + MINIMAL, encoding="utf-8")
    assert gimbalctl.load("sine_tracking.toml").name == "mine"
    assert gimbalctl.load("sine_tracking").name == "sine_tracking"


@pytest.mark.parametrize("name", ["sine_trakcing", "elsewhere/sine_tracking.toml"])
def test_an_unknown_scenario_lists_the_bundled_ones(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError) as info:
        gimbalctl.load(name)
    message = str(info.value)
    assert message.startswith(f"{name}: cannot read file: no such file or bundled scenario")
    for bundled_name in bundled():
        assert bundled_name in message


def test_cli_lists_and_runs_bundled_scenarios(tmp_path: Path) -> None:
    listing = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", "scenarios"],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    ).stdout
    for name, path in bundled().items():
        assert f"{name} " in listing
        assert str(path) in listing
    assert "Section 5.3: attitude locking" in listing
    for verb, extra in (("run", []), ("montecarlo", ["--runs", "1"]), ("tune", ["--budget", "20"])):
        proc = subprocess.run(
            [sys.executable, "-m", "gimbalctl.cli", verb, "attitude_lockin", *extra],
            capture_output=True,
            text=True,
            check=False,
            cwd=tmp_path,
        )
        assert proc.returncode == 2
        assert "bundled: attitude_locking, beyond_paper_tuned, differentiator" in proc.stderr, (
            proc.stderr
        )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gimbalctl.cli",
            "run",
            "attitude_locking.toml",
            "--controller",
            "PID",
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "scenario attitude_locking: Section 5.3" in proc.stdout


def test_cli_copies_the_bundled_scenarios_and_keeps_existing_files(tmp_path: Path) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "sine_tracking.toml").write_text("# my own\n", encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "gimbalctl.cli", "scenarios", "--copy", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "kept" in proc.stdout
    assert (out / "sine_tracking.toml").read_text(encoding="utf-8") == "# my own\n"
    for name, path in bundled().items():
        if name != "sine_tracking":
            assert (out / path.name).read_bytes() == path.read_bytes()
            assert gimbalctl.load(out / path.name).name
