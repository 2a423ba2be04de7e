"""Identification (gimbalctl.identify): logs generated from a plant whose every inertia and
friction value differs from the defaults, by gimbalctl and by an independent NumPy/scipy model,
identified back; what the data cannot reach is flagged; bad and implausible logs are refused.

Tolerances: a parameter within 4 standard errors of the truth (over three noise seeds of the
example experiment the largest error was 2.9 standard errors) and within 5 % at the documented
noise level (ident_example.SENSORS; the largest error over those seeds was 3.6 %, the Stribeck
constant of the pitch axis). The paper's model identifies JRyy - JRzz and JYyy - JYxx with JRzz
and JYxx held, so the truth of JRyy and JYyy is the difference plus the held value."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

from gimbalctl import cli, ident_example
from gimbalctl import identification as identify
from gimbalctl.errors import ScenarioError
from gimbalctl.ident_report import scenario_document, table, write_scenario
from gimbalctl.scenario import bundled_dir, from_dict, load
from gimbalctl.simulate import simulate
from gimbalctl.variants import held_out_variants, identified_variants, tuning_variants

SCENARIO = load(bundled_dir() / "sine_tracking.toml")
SHIPPED = bundled_dir() / "example_gimbal_log.csv"


def _truth() -> dict[str, float]:
    truth = identify.values_of(ident_example.changed_plant(SCENARIO.plant))
    held = identify.values_of(SCENARIO.plant)
    truth["JRyy"] += held["JRzz"] - truth["JRzz"]
    truth["JYyy"] += held["JYxx"] - truth["JYxx"]
    return truth


@pytest.fixture(scope="module")
def shipped() -> identify.Identification:
    return identify.identify(identify.from_log(SHIPPED), SCENARIO.plant)


def test_shipped_log_is_the_documented_experiment() -> None:
    """The bundled log is what ident_example.simulate_experiment makes (7 digits in the CSV)."""
    logged = identify.from_log(SHIPPED)
    fresh = ident_example.simulate_experiment()
    for name in ("time", "torque", "angles", "rates"):
        np.testing.assert_allclose(
            getattr(logged, name), getattr(fresh, name), rtol=1e-6, atol=1e-12, err_msg=name
        )


def test_recovers_every_parameter_of_the_changed_plant(shipped: identify.Identification) -> None:
    truth = _truth()
    assert [e.name for e in shipped.estimates] == identify.parameter_names(SCENARIO.plant)
    for e in shipped.estimates:
        assert e.identifiable, (e.name, e.reason)
        error = e.value - truth[e.name]
        assert abs(error) <= 4 * e.standard_error, (e.name, e.value, truth[e.name])
        assert abs(error) <= 0.05 * truth[e.name], (e.name, e.value, truth[e.name])
        assert 0 < e.standard_error < 0.06 * e.value, e.name
    assert min(shipped.summary["fit"]) > 99.0


def test_flags_stribeck_of_an_axis_that_never_comes_near_rest() -> None:
    """Yaw follows a 4 rad/s ramp with a small chirp on it (3.1 to 4.9 rad/s after the first
    second, which is cut): e^(-α1 |θ̇|) is below 1e-4 there, so neither the Stribeck constant nor
    the static level shows in the data; both are flagged, the rest is recovered."""
    full = ident_example.simulate_experiment(
        ramp={"yaw": 4.0}, chirp={"amplitude": [0.2, 0.2, 0.03]}
    )
    k = 1000
    run = identify.experiment(
        full.time[k:], full.torque[:, k:], full.angles[:, k:], full.rates[:, k:]
    )
    assert np.abs(run.rates[2]).min() > 3.0
    result = identify.identify(run, SCENARIO.plant)
    flagged = {e.name for e in result.estimates if not e.identifiable}
    assert flagged == {"stribeck.yaw", "max_static.yaw"}
    truth = _truth()
    for e in result.estimates:
        if e.identifiable and not e.name.endswith(".yaw"):
            assert abs(e.value - truth[e.name]) <= max(4 * e.standard_error, 0.0), e.name
        if not e.identifiable:
            # Not identified: the scenario's value, no standard error, the reason.
            assert e.value == identify.values_of(SCENARIO.plant)[e.name]
            assert np.isnan(e.standard_error) and "do not depend" in e.reason


def test_log_of_an_independent_model() -> None:
    """The pitch axis (decoupled in the paper's model) integrated event by event by
    tests/reference.stick_slip_axis (scipy's RK45, no stick band) under a three-sine torque,
    with changed inertia and friction and gyro noise of 1e-3 rad/s: identified within 1 % and 4
    standard errors. The plant fitted takes a stick band of 1e-3 rad/s (the reference has none;
    the default 1e-2 biases the Stribeck constant by 30 %, docs/identification.md)."""
    sys.path.insert(0, str(Path(__file__).parent))
    from reference import stick_slip_axis

    dt, n = 1e-3, 4000
    t = np.arange(n) * dt
    u = (
        0.25 * np.sin(2 * np.pi * 0.3 * t)
        + 0.12 * np.sin(2 * np.pi * 1.7 * t + 1.0)
        + 0.06 * np.sin(2 * np.pi * 4.1 * t + 2.0)
    )
    truth = {
        "JPyy": 0.015,
        "max_static.pitch": 0.07,
        "coulomb.pitch": 0.05,
        "viscous.pitch": 0.4,
        "stribeck.pitch": 2.5,
    }
    angles, rates = stick_slip_axis(u, dt, inertia=0.015, fm=0.07, fc=0.05, kv=0.4, a1=2.5)
    assert 0.1 < np.mean(rates == 0.0) < 0.3, "the axis should stick for part of the run"
    torque, measured_angles, measured_rates = np.zeros((3, n)), np.zeros((3, n)), np.zeros((3, n))
    torque[1] = u
    # The reference gives the state at each sample's end; a log row holds its start.
    measured_angles[1, 1:], measured_rates[1, 1:] = angles[:-1], rates[:-1]
    measured_rates[1] += np.random.default_rng(5).normal(0.0, 1e-3, n)
    run = identify.experiment(t, torque, measured_angles, measured_rates, source="reference")
    result = identify.identify(run, {"friction": {"stick_band": 1e-3}}, parameters=list(truth))
    for e in result.estimates:
        assert e.identifiable, e.name
        assert abs(e.value - truth[e.name]) <= 4 * e.standard_error, (e.name, e.value)
        assert abs(e.value / truth[e.name] - 1) < 0.01, (e.name, e.value)


def test_identified_scenario_runs_and_tunes_over_the_errors(
    shipped: identify.Identification, tmp_path: Path
) -> None:
    path = tmp_path / "identified.toml"
    write_scenario(path, shipped, SCENARIO)
    identified = load(path)
    values = identify.values_of(identified.plant)
    for e in shipped.estimates:
        assert values[e.name] == e.value
    # The sliding-mode laws take the identified inertias as their model.
    assert identified.controllers["NNFTSMC"]["nominal"]["pitch_inertia"][1] == values["JPyy"]
    run = simulate(identified, "NNFTSMC", duration=0.5)
    assert run.stopped is None and np.all(np.isfinite(run.angles))
    assert held_out_variants(identified)[0].plant == identified.plant
    names = [v.name for v in tuning_variants(identified, noise=None)]
    assert names == ["nominal", *(f"identified plant, draw {k}" for k in range(1, 5))]
    errors = {e.name: e.standard_error for e in shipped.estimates}
    for variant in identified_variants(identified):
        drawn = identify.values_of(variant.plant)
        for name, se in errors.items():
            assert abs(drawn[name] - values[name]) <= 2 * se + 1e-15, name
        assert drawn != values


def test_identification_table_is_checked() -> None:
    document = scenario_document_of_defaults()
    document["identification"]["parameters"]["JPyy"]["standard_error"] = -1.0
    with pytest.raises(ScenarioError, match=r"identification\.parameters\.JPyy\.standard_error"):
        from_dict(document, "x.toml")
    document["identification"]["parameters"] = {"JQzz": {"value": 1.0}}
    with pytest.raises(ScenarioError, match=r"identification\.parameters\.JQzz: unknown"):
        from_dict(document, "x.toml")


def scenario_document_of_defaults() -> dict[str, object]:
    estimates = [identify.Estimate("JPyy", 0.0111, 1e-5, 0.0111, True)]
    result = identify.Identification(dict(SCENARIO.plant), estimates, [], [], {"fit": [0.0] * 3})
    document = scenario_document(result, SCENARIO)
    document["identification"]["logs"] = []
    return document


def _write(path: Path, rows: list[list[object]]) -> Path:
    with path.open("w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    return path


def _log_rows(scale: float = 1.0, rate_scale: float = 1.0) -> list[list[object]]:
    run = ident_example.simulate_experiment(chirp={"duration": 2.0})
    header = [
        "time",
        *(f"{q}_{a}" for q in ("torque", "angles", "rates") for a in ("roll", "pitch", "yaw")),
    ]
    table = np.vstack([run.time[None], run.torque * scale, run.angles, run.rates * rate_scale]).T
    return [header, *table.tolist()]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda rows: [r[:1] + r[2:] for r in rows], "no column 'torque_roll'"),
        (lambda rows: rows[:1] + rows[1:4] + [rows[3]] + rows[4:], "column 'time' line 5"),
        (lambda rows: [*rows[:1], rows[2], rows[1], *rows[3:]], "column 'time' line 3"),
        (
            lambda rows: [*rows[:6], [*rows[6][:4], "nan", *rows[6][5:]], *rows[7:]],
            "column 'angles_roll' line 7: not a finite",
        ),
        (lambda rows: rows[:100], "the log has 99 rows; identification needs 200"),
    ],
    ids=["missing column", "duplicate time", "unsorted time", "nan", "too short"],
)
def test_bad_logs_get_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: object, message: str
) -> None:
    rows = change(_log_rows())  # type: ignore[operator]
    log = _write(tmp_path / "bad.csv", rows)
    assert cli.main(["identify", str(log), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(log) in err and message in err, err


@pytest.mark.parametrize(
    ("scale", "rate_scale", "message"),
    [
        (1e3, 1.0, "axis inertia of"),
        (-1.0, 1.0, "opposite signs"),
        (1.0, 180 / np.pi, "57.3"),
    ],
    ids=["torques in mN·m", "torque sign", "rates in degrees"],
)
def test_implausible_scale_is_flagged_not_fitted(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    scale: float,
    rate_scale: float,
    message: str,
) -> None:
    log = _write(tmp_path / "scaled.csv", _log_rows(scale, rate_scale))
    assert cli.main(["identify", str(log), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--segment", "0"], "--segment: must be a finite number"),
        (["--max-evaluations", "100000"], "--max-evaluations: must be an integer from 1 to 10000"),
        (["--threads", "-1"], "--threads: must be an integer from 0 to 256"),
        (["--fix", "JQzz"], "--fix: unknown parameter 'JQzz'"),
    ],
)
def test_bad_options_are_named(
    capsys: pytest.CaptureFixture[str], arguments: list[str], message: str
) -> None:
    assert cli.main(["identify", "example_gimbal_log", *arguments]) == 2
    assert message in capsys.readouterr().err


def test_fixed_parameters_keep_the_scenarios_value_and_a_still_axis_is_said(
    tmp_path: Path,
) -> None:
    """``fixed`` names keep the scenario's value (not the equation error's start); an axis that
    never moves gets a warning and n/a in the table, and the scenario is still written."""
    run = ident_example.simulate_experiment(chirp={"duration": 3.0})
    still = np.array([[1.0], [1.0], [0.0]])
    run = identify.experiment(run.time, run.torque * still, run.angles * still, run.rates * still)
    result = identify.identify(
        run, SCENARIO.plant, fixed=["JPyy", "viscous.pitch"], max_evaluations=3
    )
    prior = identify.values_of(SCENARIO.plant)
    for name in ("JPyy", "viscous.pitch"):
        e = result.estimate(name)
        assert (e.value, e.identifiable, e.reason) == (prior[name], False, "fixed")
    assert result.summary["warnings"] == [
        "yaw: the axis does not move in the logs, its parameters are a guess"
    ]
    assert "yaw n/a (still)" in table(result)
    write_scenario(tmp_path / "still.toml", result, SCENARIO)
    assert load(tmp_path / "still.toml").identification["fit_percent"].keys() == {"roll", "pitch"}


def test_logs_without_motion_or_with_reversed_time_are_refused(tmp_path: Path) -> None:
    run = ident_example.simulate_experiment(chirp={"duration": 1.0})
    with pytest.raises(ScenarioError, match=r"no axis moves faster than 0\.05 rad/s"):
        identify.identify(
            identify.experiment(run.time, 0 * run.torque, 0 * run.angles, 0 * run.rates)
        )
    rows = _log_rows()
    log = _write(tmp_path / "reversed.csv", [rows[0], *rows[:0:-1]])
    with pytest.raises(ScenarioError, match="column 'time' line 3: the time must increase"):
        identify.from_log(log)
