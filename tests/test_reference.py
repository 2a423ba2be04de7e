"""The Rust plant and NNFTSMC against the independent NumPy reference of ``reference.py``."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalctl import _core
from reference import TABLE1, NnftsmcReference, g_matrix, h_matrix, rk4_sample

SMOOTH_PLANT = {"friction": {"model": "smooth"}, "substeps": 4, "stepping": "fixed"}


@pytest.mark.parametrize("seed", range(5))
def test_matrices_match_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-1.2, 1.2, 3)
    omega = rng.uniform(-3, 3, 3)
    d = _core.dynamics(theta.tolist(), omega.tolist())
    np.testing.assert_allclose(d["G"], g_matrix(theta), rtol=0, atol=1e-15)
    np.testing.assert_allclose(d["H"], h_matrix(theta, omega), rtol=0, atol=1e-15)
    # det G = JRxx·JPyy·JYzz·cos θR (eq. 9)
    assert np.linalg.det(d["G"]) == pytest.approx(
        1.579e-2 * 1.112e-2 * 4.297e-2 * np.cos(theta[0]), rel=1e-12
    )
    np.testing.assert_allclose(d["G"] @ d["B"], np.eye(3), atol=1e-12)


@pytest.mark.parametrize("h11", ["list", "eq6"])
@pytest.mark.parametrize("h33", ["derivative", "printed"])
def test_h_readings_match_reference(h11: str, h33: str) -> None:
    """Every reading of h11 and h33 (the platform keys ``h11``, ``h33``) at random states."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        theta = rng.uniform(-1.2, 1.2, 3)
        omega = rng.uniform(-3, 3, 3)
        d = _core.dynamics(theta.tolist(), omega.tolist(), platform={"h11": h11, "h33": h33})
        np.testing.assert_allclose(
            d["H"], h_matrix(theta, omega, h11=h11, h33=h33), rtol=0, atol=1e-15
        )


def test_reference_g_reading_gives_the_published_determinant() -> None:
    """The reading of g31 (-JYzz cos θR sin θP, the sign restored) against eq. (9), which prints
    det G = JRxx·JPyy·JYzz·cos θR: it holds to rounding at random angles, and with g31's sign
    flipped it is off by -2·JRxx·JPyy·JYzz·sin²θP·cos θR (the check tells the readings apart)."""
    j = TABLE1
    rng = np.random.default_rng(5)
    for _ in range(20):
        theta = rng.uniform(-3, 3, 3)
        g = g_matrix(theta)
        published = j["JRxx"] * j["JPyy"] * j["JYzz"] * np.cos(theta[0])
        assert np.linalg.det(g) == pytest.approx(published, rel=1e-12, abs=1e-20)
        flipped = g.copy()
        flipped[2, 0] = -flipped[2, 0]
        gap = -2 * j["JRxx"] * j["JPyy"] * j["JYzz"] * np.sin(theta[1]) ** 2 * np.cos(theta[0])
        assert np.linalg.det(flipped) - published == pytest.approx(gap, rel=1e-9, abs=1e-20)


def test_reference_h_is_derivative_of_g() -> None:
    """The reference's default H is diag(kR, 0, kY)·dG/dt, kR = (JRyy - JRzz)/JRxx,
    kY = (JYyy - JYxx)/JYzz, against a central difference of ``g_matrix`` along
    θ(t) = θ0 + θ̇ t with angle increments of at most s = 1e-5 rad (τ = s/Ω, Ω = |θ̇R| + |θ̇P|).
    With |k|·J ≤ 0.032 kg·m² and Ω ≤ 6 rad/s: truncation ≤ |k| J Ω s²/6 ≤ 3e-12, rounding
    ≤ |k| J Ω eps (2|θ| + 6)/s ≤ 5e-11 (measured 2e-12); tolerance 1e-10, against departures of
    order 1e-2 for the other readings."""
    j = TABLE1
    k = np.array([(j["JRyy"] - j["JRzz"]) / j["JRxx"], 0.0, (j["JYyy"] - j["JYxx"]) / j["JYzz"]])
    rng = np.random.default_rng(11)
    for _ in range(20):
        theta = rng.uniform(-3, 3, 3)
        omega = rng.uniform(-3, 3, 3)
        tau = 1e-5 / (abs(omega[0]) + abs(omega[1]))
        dg = (g_matrix(theta + omega * tau) - g_matrix(theta - omega * tau)) / (2 * tau)
        np.testing.assert_allclose(h_matrix(theta, omega), k[:, None] * dg, rtol=0, atol=1e-10)


@pytest.mark.parametrize(("steps", "limit"), [(300, None), (5000, 1.5)])
def test_nnftsmc_closed_loop_matches_numpy_reference(steps: int, limit: float | None) -> None:
    """Sine tracking with the TD, the network and a smooth-friction RK4 plant: 300 samples
    unlimited, and the whole 5 s with the torque limited to 1.5 N·m (saturated on part of the
    run, where the weights of the saturated axes freeze). Angles agree to 1e-9 rad and torques to
    1e-7 N·m: only rounding differs."""
    dt = 1e-3
    loop = {
        "reference": {"terms": [[1.0, 0.5]]},
        "disturbance": {"terms": [[1.0, 0.5], [0.1, 10.0]]},
        "sample_time": dt,
        "duration": steps * dt,
    }
    controller_table: dict[str, object] = {"kind": "nnftsmc"}
    if limit is not None:
        controller_table["torque_limit"] = limit
    rust = _core.simulate(controller_table, loop, plant=SMOOTH_PLANT)
    assert rust["stopped"] is None
    controller = NnftsmcReference(torque_limit=limit)
    x = np.zeros(6)
    angles, torques = [], []

    def disturbance(t: float) -> np.ndarray:
        return np.full(3, np.sin(np.pi * t) + 0.1 * np.sin(20 * np.pi * t))

    for k in range(steps):
        t = k * dt
        angles.append(x[:3].copy())
        xd = np.full(3, np.sin(np.pi * t))
        torque, _ = controller.update(x[:3], x[3:], xd, dt)
        torques.append(torque)
        x = rk4_sample(x, torque, t, dt, 4, disturbance)
    np.testing.assert_allclose(rust["angles"], np.array(angles).T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rust["torque"], np.array(torques).T, rtol=0, atol=1e-7)
    if limit is not None:
        saturated = np.abs(np.array(torques)) == limit
        assert 0.01 < saturated.mean() < 0.9, f"saturated share {saturated.mean():.3f}"


def test_open_loop_matches_scipy_solve_ivp() -> None:
    """A held-torque open-loop run against scipy's adaptive RK45 at rtol 1e-11: 1e-8 rad.

    The plant takes RK4 steps of 1e-4 s: the tanh friction has a time constant near 3 ms, and
    RK4 error at that step is far below the tolerance."""
    from scipy.integrate import solve_ivp

    from reference import plant_rhs

    dt, steps = 0.01, 100
    rng = np.random.default_rng(3)
    torques = rng.uniform(-0.5, 0.5, (steps, 3))
    plant = {
        "friction": {"model": "smooth"},
        "substeps": 100,
        "stepping": "fixed",
        "initial_rates": [0.5, -0.3, 0.2],
    }
    rust = _core.simulate_open_loop(torques, dt, plant=plant)
    x = np.array([0, 0, 0, 0.5, -0.3, 0.2], dtype=float)
    states = [x]
    for k in range(steps):
        sol = solve_ivp(
            lambda _t, y, u=torques[k]: plant_rhs(y, u, np.zeros(3)),
            (0.0, dt),
            x,
            method="RK45",
            rtol=1e-11,
            atol=1e-13,
        )
        x = sol.y[:, -1]
        states.append(x)
    expected = np.array(states).T
    np.testing.assert_allclose(rust["angles"], expected[:3], rtol=0, atol=1e-8)
    np.testing.assert_allclose(rust["rates"], expected[3:], rtol=0, atol=1e-7)


def test_stick_slip_matches_event_driven_reference() -> None:
    """The pitch axis (decoupled: the pitch rows of G and H are [0, JPyy, 0] and 0) under
    0.09 sin(2πt) N·m, above Fm = 0.06 only near the peaks, for 2 s: it sticks and breaks away
    twice per period, with the default Stribeck curve (Fc = 0.045). The reference integrates
    eqs. (1)-(2) event by event, with no stick band (reference.stick_slip_axis). The plant has
    10 sub-steps of 0.1 ms and a stick band α = 1e-3 rad/s, wide enough that RK4 stages straddling
    zero cannot creep (α > h·Fm/J/2 = 2.7e-4 rad/s). Inside the band the plant applies eq. (1)
    (the driving torque clamped to Fm, no viscous term) where the reference already slips by
    eq. (2); right after a breakaway the net torque u - Fm is small and the axis stays in the band
    longest. Measured 2.5e-6 rad (8e-5 rad with the default α = 1e-2); tolerance 1e-5 rad on angles
    up to 1.1e-2 rad, and the rate exactly zero wherever the reference has been at rest for two
    samples (42 % of the run)."""
    from reference import stick_slip_axis

    dt, steps = 1e-3, 2000
    time = np.arange(steps) * dt
    torques = np.zeros((steps, 3))
    torques[:, 1] = 0.09 * np.sin(2 * np.pi * time)
    plant = {"friction": {"stick_band": 1e-3}, "substeps": 10}
    rust = _core.simulate_open_loop(torques, dt, plant=plant)
    # Row 0 of the plant's arrays is the initial state; the reference gives the sample ends.
    pitch_angle, pitch_rate = rust["angles"][1, 1:], rust["rates"][1, 1:]
    angles, rates = stick_slip_axis(torques[:, 1], dt, inertia=TABLE1["JPyy"])
    assert np.all(rust["angles"][[0, 2]] == 0.0) and np.all(rust["rates"][[0, 2]] == 0.0)
    np.testing.assert_allclose(pitch_angle, angles, rtol=0, atol=1e-5)
    resting = (rates == 0.0) & (np.concatenate([[0.0], rates[:-1]]) == 0.0)
    assert resting.sum() > 0.3 * steps, "the programme should stick for a good part of the run"
    assert np.all(pitch_rate[resting] == 0.0)
    assert np.ptp(angles) > 5e-3, "the programme should break away"
