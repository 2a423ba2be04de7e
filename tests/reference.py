"""An independent NumPy implementation of the plant and the NNFTSMC law, written from the
paper's equations (with the signs restored as documented), to check the Rust core against.

Deliberately plain: loops and explicit formulas, no shared code with the package. It does share
the readings of the garbled signs with the core (g31, g32, h11, h33; docs/readings.md), so
agreement checks the implementation, not the readings; those are checked on their own in
test_reference.py: g31 by the determinant the paper prints (eq. 9), g32, h11 and h33 by H being
diag(kR, 0, kY)·dG/dt, a derivation independent of the printed list.
"""

from __future__ import annotations

import numpy as np

TABLE1 = {
    "JRxx": 1.579e-2,
    "JRyy": 5.125e-2,
    "JRzz": 1.980e-2,
    "JPxx": 1.794e-2,
    "JPyy": 1.112e-2,
    "JPzz": 2.482e-2,
    "JYxx": 4.763e-2,
    "JYyy": 5.929e-2,
    "JYzz": 4.297e-2,
}


def g_matrix(
    theta: np.ndarray, g32: str = "sin", inertia: dict[str, float] | None = None
) -> np.ndarray:
    """G(θ) of eqs. (8)-(9), with the inertias of Table 1 or ``inertia``."""
    r, p = theta[0], theta[1]
    j = TABLE1 if inertia is None else inertia
    g = np.zeros((3, 3))
    g[0, 0] = j["JRxx"] * np.cos(p)
    g[0, 2] = j["JRxx"] * np.sin(p)
    g[1, 1] = j["JPyy"]
    g[2, 0] = -j["JYzz"] * np.cos(r) * np.sin(p)
    g[2, 1] = j["JYzz"] * (np.sin(r) if g32 == "sin" else np.cos(r))
    g[2, 2] = j["JYzz"] * np.cos(r) * np.cos(p)
    return g


def h_matrix(
    theta: np.ndarray,
    omega: np.ndarray,
    h11: str = "list",
    h33: str = "derivative",
    inertia: dict[str, float] | None = None,
) -> np.ndarray:
    """H(θ, θ̇) of eqs. (8)-(9), with the inertias of Table 1 or ``inertia``.

    ``h11``: ``"list"`` is θ̇P (JRzz - JRyy) sin θP as the list under eq. (8) prints it,
    ``"eq6"`` is θ̇P (JRyy - JRzz) sin θP from eq. (6). ``h33``: ``"derivative"`` is
    -(JYyy - JYxx)(θ̇P cos θR sin θP + θ̇R sin θR cos θP), ``"printed"`` is
    (JYyy - JYxx)(θ̇P cos θR sin θP - θ̇R sin θR cos θP), the list with only its operator lost.
    The defaults make each row of H a constant times d/dt of the same row of G.
    """
    r, p = theta[0], theta[1]
    dr, dp = omega[0], omega[1]
    j = TABLE1 if inertia is None else inertia
    k_roll = j["JRyy"] - j["JRzz"]
    k_yaw = j["JYyy"] - j["JYxx"]
    h = np.zeros((3, 3))
    if h11 == "list":
        h[0, 0] = dp * (j["JRzz"] - j["JRyy"]) * np.sin(p)
    elif h11 == "eq6":
        h[0, 0] = dp * k_roll * np.sin(p)
    else:
        raise ValueError(f"h11 = {h11!r}")
    h[0, 2] = dp * k_roll * np.cos(p)
    h[2, 0] = k_yaw * (dr * np.sin(r) * np.sin(p) - dp * np.cos(r) * np.cos(p))
    h[2, 1] = k_yaw * dr * np.cos(r)
    if h33 == "derivative":
        h[2, 2] = -k_yaw * (dp * np.cos(r) * np.sin(p) + dr * np.sin(r) * np.cos(p))
    elif h33 == "printed":
        h[2, 2] = k_yaw * (dp * np.cos(r) * np.sin(p) - dr * np.sin(r) * np.cos(p))
    else:
        raise ValueError(f"h33 = {h33!r}")
    return h


def smooth_friction(omega: np.ndarray, fm=0.06, fc=0.045, kv=0.5, a1=1.0, eps=0.01) -> np.ndarray:
    """Eq. (2) with tanh(θ̇/ε) in place of sgn θ̇."""
    return kv * omega + (fc + (fm - fc) * np.exp(-a1 * np.abs(omega))) * np.tanh(omega / eps)


def plant_rhs(x: np.ndarray, torque: np.ndarray, dist_torque: np.ndarray) -> np.ndarray:
    """ẋ of eq. (10) with d_t a torque and smooth friction; x = [θ, ω]."""
    theta, omega = x[:3], x[3:]
    g = g_matrix(theta)
    h = h_matrix(theta, omega)
    accel = np.linalg.solve(g, torque + dist_torque - smooth_friction(omega) - h @ omega)
    return np.concatenate([omega, accel])


def rk4_sample(x, torque, t, dt, substeps, disturbance):
    h = dt / substeps
    for k in range(substeps):
        tk = t + k * h
        k1 = plant_rhs(x, torque, disturbance(tk))
        k2 = plant_rhs(x + 0.5 * h * k1, torque, disturbance(tk + 0.5 * h))
        k3 = plant_rhs(x + 0.5 * h * k2, torque, disturbance(tk + 0.5 * h))
        k4 = plant_rhs(x + h * k3, torque, disturbance(tk + h))
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def fhan(x1, x2, r, h0):
    """Han's fhan (eqs. 28-29), scalar, textbook form."""
    d = r * h0
    d0 = h0 * d
    y = x1 + h0 * x2
    a0 = np.sqrt(d * d + 8 * r * abs(y))
    a = x2 + (a0 - d) / 2 * np.sign(y) if abs(y) > d0 else x2 + y / h0
    return -r * np.sign(a) if abs(a) > d else -r * a / d


def spow(x, a):
    return np.sign(x) * np.abs(x) ** a


class NnftsmcReference:
    """NNFTSMC of eqs. (18)-(34) with the paper's gains, the two-stage TD for ẋd, ẍd, and the
    C¹ quadratic regularisation of the terminal term inside |e| < ε."""

    alpha = np.array([1.43, 3.20, 5.48])
    beta = np.array([1.95, 1.90, 2.02])
    psi = np.array([45.65, 33.78, 11.81])
    phi = np.array([1.34, 1.36, 2.23])
    gamma = np.array([0.02, 0.01, 0.02])
    r_exp = 5 / 9
    s_exp = 1 / 5
    eps = 1e-3
    centres = np.array([-4.5, -3.0, -1.5, 0.0, 1.5, 3.0, 4.5])
    width = 4.0

    def __init__(self, torque_limit: float | None = None) -> None:
        self.w = np.zeros((7, 3))
        self.td = None  # [x1, x2, x3, x4] per axis once started
        self.torque_limit = torque_limit

    def _terminal(self, e):
        if abs(e) >= self.eps:
            return spow(e, self.r_exp), self.r_exp * abs(e) ** (self.r_exp - 1)
        l1 = (2 - self.r_exp) * self.eps ** (self.r_exp - 1)
        l2 = (self.r_exp - 1) * self.eps ** (self.r_exp - 2)
        return l1 * e + l2 * e * abs(e), l1 + 2 * l2 * abs(e)

    def _differentiate(self, xd, dt):
        if self.td is None:
            self.td = np.array([xd, np.zeros(3), np.zeros(3), np.zeros(3)], dtype=float)
        x1, x2, x3, x4 = self.td
        n1 = x1 + dt * x2
        n2 = x2 + dt * np.array([fhan(x1[i] - xd[i], x2[i], 40.0, dt) for i in range(3)])
        n3 = x3 + dt * x4
        n4 = x4 + dt * np.array([fhan(x3[i] - n2[i], x4[i], 100.0, dt) for i in range(3)])
        self.td = np.array([n1, n2, n3, n4])
        return n2, n4

    def update(self, theta, omega, xd, dt):
        rate_d, accel_d = self._differentiate(np.asarray(xd, float), dt)
        g = g_matrix(theta)
        b = np.linalg.inv(g)
        a = -b @ h_matrix(theta, omega)
        e = theta - xd
        de = omega - rate_d
        s = np.zeros(3)
        v = np.zeros(3)
        for i in range(3):
            power, slope = self._terminal(e[i])
            s[i] = de[i] + self.alpha[i] * e[i] + self.beta[i] * power
            v[i] = (
                accel_d[i]
                - (a @ omega)[i]
                - self.alpha[i] * de[i]
                - self.beta[i] * slope * de[i]
                - self.psi[i] * s[i]
                - self.phi[i] * spow(s[i], self.s_exp)
            )
        hx = np.exp(
            -((omega[None, :] - self.centres[:, None]) ** 2).sum(axis=1) / (2 * self.width**2)
        )
        torque = g @ v + self.w.T @ hx
        step = dt * (-np.outer(hx, (s @ b) * self.gamma))
        if self.torque_limit is not None:
            limited = np.clip(torque, -self.torque_limit, self.torque_limit)
            # A saturated axis's weights do not adapt (no wind-up of the estimate).
            step[:, limited != torque] = 0.0
            torque = limited
        self.w = self.w + step
        return torque, s


def stribeck_slip(omega: float, direction: float, fm=0.06, fc=0.045, kv=0.5, a1=1.0) -> float:
    """Eq. (2) on one axis, N·m, with sgn θ̇ = ``direction`` (fixed over a slip phase, so that the
    right-hand side is smooth up to the stop): kv θ̇ + (Fc + (Fm - Fc) e^(-α1 |θ̇|)) direction."""
    return kv * omega + (fc + (fm - fc) * np.exp(-a1 * abs(omega))) * direction


def stick_slip_axis(
    torques,
    dt: float,
    inertia: float,
    rate0: float = 0.0,
    fm: float = 0.06,
    fc: float = 0.045,
    kv: float = 0.5,
    a1: float = 1.0,
):
    """One decoupled axis under eqs. (1)-(2), integrated event by event (no stick band): while
    slipping, J θ̇' = u - eq. (2) by scipy's RK45 until the rate reaches 0; there the axis sticks
    if |u| ≤ Fm (eq. 1), else slips on towards sgn u; at rest it stays while |u| ≤ Fm.

    ``torques`` are held over each sample of ``dt``. Returns angles and rates at the sample ends.
    """
    from scipy.integrate import solve_ivp

    def slipping(_t, y, u, direction):
        return [y[1], (u - stribeck_slip(y[1], direction, fm, fc, kv, a1)) / inertia]

    def stops(_t, y, _u, _direction):
        return y[1]

    stops.terminal = True
    angle, rate = 0.0, rate0
    angles, rates = [], []
    for u in torques:
        left = dt
        while left > 0.0:
            if rate == 0.0:
                if abs(u) <= fm:
                    break
                # Breakaway: start just off zero towards u, so the event is not at t = 0.
                rate = np.sign(u) * 1e-12
            sol = solve_ivp(
                slipping,
                (0.0, left),
                [angle, rate],
                args=(u, np.sign(rate)),
                events=stops,
                rtol=1e-10,
                atol=1e-13,
            )
            angle, rate = sol.y[0, -1], sol.y[1, -1]
            if sol.status == 1:  # the rate reached zero
                left -= sol.t_events[0][0]
                angle = sol.y_events[0][0][0]
                rate = 0.0 if abs(u) <= fm else np.sign(u) * 1e-12
            else:
                left = 0.0
        angles.append(angle)
        rates.append(rate)
    return np.array(angles), np.array(rates)
