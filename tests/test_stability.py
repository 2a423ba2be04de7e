"""Stability constraints of the tuner: the linearised PID loop, the step checks and the tiers an
infeasible gain set ranks in."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalctl
from gimbalctl import _core, baselines, stability, tune, variants
from gimbalctl.scenario import bundled_dir

SCENARIOS = bundled_dir()
#: The yaw PID shipped before stability was a constraint: tuned on the sine alone, it hunts in a
#: limit cycle after a step (docs/responses.md gave its linearised poles as +1.5 ± 18.7j rad/s).
UNSTABLE_PID = {
    "kind": "pid",
    "kp": [43.30816087588102, 159.4502714845848, 12.310689562535025],
    "ki": [1.0559256338828116, 1130.9918383746608, 315.42465558453284],
    "kd": [0.08061516508795065, 0.013623044636811651, 0.26618055636187415],
    "derivative_filter": 0.0015377655026164012,
    "derivative_on": "measurement",
    "torque_limit": 3.0,
}


def _continuous_poles(j: float, b: float, kp: float, ki: float, kd: float, tau: float) -> object:
    """Roots of the continuous loop of one axis, plant 1/(J s² + b s) and PID
    kp + ki/s + kd s/(τ s + 1):
    (J s² + b s) s (τ s + 1) + kp s (τ s + 1) + ki (τ s + 1) + kd s² = 0."""
    plant = np.polymul(np.polymul([j, b, 0.0], [1.0, 0.0]), [tau, 1.0])
    terms = [np.polymul([kp, 0.0], [tau, 1.0]), np.polymul([ki], [tau, 1.0]), [kd, 0.0, 0.0]]
    total = plant
    for term in terms:
        total = np.polyadd(total, term)
    return np.roots(total)


def test_sampled_pid_loop_tends_to_the_continuous_one() -> None:
    """The growth rate of the sampled loop (ZOH plant, the PID's own recurrences) against the
    roots of the continuous characteristic polynomial, an independent computation: within 2 %
    at 1 kHz (half a sample of delay on a 19 rad/s oscillation) and 0.1 % at 100 kHz."""
    poles = np.asarray(
        _continuous_poles(
            0.04297,
            0.5,
            *(UNSTABLE_PID[k][2] for k in stability.GAIN_KEYS),
            UNSTABLE_PID["derivative_filter"],
        )
    )  # type: ignore[index]
    expected = float(poles.real.max())
    assert expected == pytest.approx(1.509, abs=1e-3)
    assert stability.pid_growth_rate(UNSTABLE_PID, None, 1e-3) == pytest.approx(expected, rel=2e-2)
    assert stability.pid_growth_rate(UNSTABLE_PID, None, 1e-5) == pytest.approx(expected, rel=1e-3)


def test_pole_placement_pid_is_stable_and_its_poles_match_the_design() -> None:
    """The default design (poles at -20 rad/s on J s², filter 1/(10 ω)) on a plant without
    viscous friction: the slowest sampled mode decays as the continuous roots say (5 %)."""
    plant = {"friction": {"viscous": 0.0}}
    inertia = np.diag(_core.dynamics([0.0] * 3, [0.0] * 3)["G"])
    w = 20.0
    table = {
        "kind": "pid",
        "kp": (3 * inertia * w * w).tolist(),
        "ki": (inertia * w**3).tolist(),
        "kd": (3 * inertia * w).tolist(),
        "derivative_filter": 1 / (10 * w),
    }
    rate = stability.pid_growth_rate(table, plant, 1e-3)
    roots = _continuous_poles(
        inertia[0], 0.0, 3 * inertia[0] * w * w, inertia[0] * w**3, 3 * inertia[0] * w, 1 / (10 * w)
    )
    assert rate < 0
    assert rate == pytest.approx(float(np.asarray(roots).real.max()), rel=5e-2)
    assert stability.linear_violation([table, {"kind": "smc"}], plant, 1e-3).tolist() == [0.0, 0.0]


def test_step_check_fails_the_unstable_pid_on_yaw_and_passes_a_stable_design() -> None:
    """On the nonlinear model: the unstable PID does not stay within 2 % of the yaw step after
    1 s (it hunts), while the pole-placement design at 20 rad/s settles on every axis."""
    sine = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    steps = stability.step_variants(sine)
    assert [v.name for v in steps] == ["step roll", "step pitch", "step yaw"]
    stable = {"kind": "pid", "bandwidth": 20.0}
    tables = [UNSTABLE_PID, baselines.resolve(stable, sine.plant, sine.loop)]
    raw = _core.batch_gains(
        tables,
        steps[0].loop,
        steps[0].plant,
        variants=[v.table() for v in steps],
        settling_time=stability.STEP_SETTLE,
    )
    settled = raw["max_error_settled"]
    band = stability.STEP_BAND * stability.STEP_AMPLITUDE
    assert settled[0, 2, 2] > 10 * band  # the yaw step of the unstable PID
    assert np.all(settled[1] < band)
    violation = stability.step_violation(settled, raw["bounded"])
    assert violation[0] > 0 and violation[1] == 0.0


def test_an_unstable_pid_is_infeasible_in_the_last_tier_and_never_simulated() -> None:
    """The tiers: failing only a step check scores in [1, 2)·PENALTY, an over-budget run in
    [2, 3)·PENALTY (however far over), an unstable linearised loop in [3, 4)·PENALTY."""
    sine = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    short = sine.with_changes(loop={"duration": 0.3})
    variants = tune.tuning_variants(short)[:1]
    problem = tune.Problem(
        UNSTABLE_PID, variants, np.full((1, 3), 1e3), checks=stability.step_variants(sine)
    )
    designed = sine.with_changes(controllers={"PID": {"kind": "pid", "bandwidth": 20.0}})
    stable = tune.check_label(designed, "PID")
    hunting = {**stable, "ki": [0.0, 0.0, 0.0], "kp": [0.2, 0.2, 0.2], "kd": [0.05] * 3}
    tight = tune.Problem(stable, variants, np.full((1, 3), 1e-3), checks=problem.checks)
    scores, feasible, evaluation = problem.score_tables([UNSTABLE_PID, stable, hunting])
    assert feasible.tolist() == [False, True, False]
    assert 3 * tune.PENALTY < scores[0] < 4 * tune.PENALTY
    assert evaluation.samples[0].sum() == 0  # not run
    assert tune.PENALTY <= scores[2] < 2 * tune.PENALTY  # tracks in budget, fails the step
    over, over_feasible, _ = tight.score_tables([stable])
    assert not over_feasible[0] and 2 * tune.PENALTY <= over[0] < 3 * tune.PENALTY


def test_noise_allowance_matches_the_core_running_the_reference_design() -> None:
    """The allowance from the NumPy recurrences against the core's own PID at 20 rad/s on a
    plant too heavy to move, under the noise variant's noise (another realisation, so 3 %)."""
    sine = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    noisy = tune.tuning_variants(sine)[3]
    allowance = variants.noise_variation(noisy)
    reference = baselines.resolve({"kind": "pid", "bandwidth": 20.0}, sine.plant, sine.loop)
    still = tune.scaled_inertia(noisy.plant, 1e9)
    loop = {**noisy.loop, "reference": {}, "disturbance": {}}
    raw = _core.simulate(reference, loop, still)
    measured = np.abs(np.diff(raw["torque"], axis=1)).sum(axis=1)
    np.testing.assert_allclose(allowance, measured, rtol=3e-2)
    assert variants.noise_variation(tune.tuning_variants(sine)[0]).tolist() == [0.0, 0.0, 0.0]


def test_two_fixed_steps_give_the_settled_error_of_ten() -> None:
    """The step checks run two fixed RK4 steps per sample (stability.STEP_SUBSTEPS); on the
    shipped tuned SMC, a switching law at rest, ten give the same settled error to 1e-9 rad
    (half a millionth of the 2 mrad band)."""
    sine = gimbalctl.load(SCENARIOS / "sine_tracking.toml")
    table = gimbalctl.load(SCENARIOS / "sine_tracking_tuned.toml").controllers["SMC"]
    settled = []
    for substeps in (stability.STEP_SUBSTEPS, 10):
        steps = [
            {**v.table(), "plant": {**v.plant, "substeps": substeps}}
            for v in stability.step_variants(sine)
        ]
        raw = _core.batch_gains(
            [table], steps[0]["loop"], steps[0]["plant"], variants=steps, settling_time=1.0
        )
        settled.append(raw["max_error_settled"])
    np.testing.assert_allclose(settled[0], settled[1], rtol=0, atol=1e-9)
    assert np.all(settled[0] < stability.STEP_BAND * stability.STEP_AMPLITUDE)
