"""Independent NumPy references of the baseline laws: PID, SMC, FTSMC, GFTSMC and LADRC, and of
the laws beyond the paper: GFTSMC and NNFTSMC with an extended state observer, and STSMC.

Each is written from the equations, as plain loops over the axes, to check the Rust core's
closed-loop runs against (``test_reference_laws.py``); the plant, G, H and Han's fhan come from
``reference.py``, which has its own checks.

The sliding-mode laws come from section 3 of the paper. With e = x1 - xd, ė = x2 - ẋd (eq. 17)
and the surface s = ė + α e + β sig^(q/p)(e) (eq. 18), eq. (19) gives on the nominal model
ẋ2 = A x2 + B T (eq. 10, friction and disturbance left to the reaching law)

    ṡ = A x2 + B T - ẍd + α ė + β d/dt sig^(q/p)(e).

Asking for the reaching law ṡ = -Ψ s - Φ sig^(n/m)(s) (eq. 21) and solving for T gives

    B T = ẍd - A x2 - α ė - β d/dt sig^(q/p)(e) - Ψ s - Φ sig^(n/m)(s),

eq. (20) with the signs this derivation gives: the extracted text prints every term of the
bracket with a plus, and the repository reads it the same way as here (``sliding.rs``). Here T is
found by solving that linear system with B = G⁻¹ and A = -B H formed explicitly, as eq. (10)
writes them. The three baselines are special cases:

- GFTSMC: the paper's surface and reaching law with the gains of section 5, no network (NNFTSMC
  without eqs. 30-34).
- FTSMC: the fast terminal surface of eq. (11), s = ė + β sig^(q/p)(e) (α = 0).
- SMC: the linear surface s = ė + c e (β = 0).

The paper states neither the reaching law of SMC and FTSMC nor their gains. This follows the
repository's reading (``crates/gimbalctl-core/src/sliding.rs``): the classical switching law
ṡ = -K sat(s/φ) with a boundary layer φ, and the presets of the bindings (c or β = 10, K = 10,
φ = 0.05). Also the repository's readings, not the paper's text: the C¹ quadratic that replaces
sig^(q/p) inside |e| < ε = 1e-3 rad (``sliding.rs``), the differentiator of eqs. (26)-(29) in
Han's canonical order fhan(x1 - v, x2, r, h0) with h0 = h, started at the first sample with zero
rate and updated before use (``docs/readings.md``), and the torque limit as a plain clamp.

The paper gives no PID law. The reference is the textbook parallel PID on e = xd - x1 with the
derivative of -x1 through a first-order filter, discretised as the repository documents it
(``crates/gimbalctl-core/src/pid.rs``): the integral by the rectangle rule including the
current error, the filter tf·Ḋ + D = Kd·ẏ by backward Euler with ẏ the difference quotient
(zero at the first sample), and conditional integration under a torque limit.

LADRC (Gao 2003) is written from its definition, not from the core's closed-form gains: each
axis is the integrator chain (θ, θ̇, f) with θ̈ = a + f, a the nominal model's acceleration
G⁻¹(T - H θ̇); its exact discretisation over h gives Φ and Γ; the current-estimator gain Lc
comes from Ackermann's formula for the observer poles all at e^(-ω_o h) (L = p(Φ) O⁻¹ e3 with
O the observability matrix, then Lc = Φ⁻¹ L); the law is T = G (ẍd + ω_c² (xd - z1)
+ 2 ω_c (ẋd - z2) - z3) + H θ̇.

Han's nonlinear observer (the ``fal`` form) corrects the rate and the disturbance with
Lc_i δ^(1-α_i) fal(ε, α_i, δ), fal(ε, α, δ) = ε/δ^(1-α) for |ε| ≤ δ and |ε|^α sign ε beyond,
α2 = 1/2, α3 = 1/4, the angle linearly (the repository's scaling, ``eso.rs``).

The sliding-mode law with an observer adds -G z3 to the torque, z3 the total disturbance of
θ̈ = G⁻¹ (T - Ŵᵀh - H θ̇) + f, the observer predicted with the torque applied; with the
network too, Ŵᵀh is part of that known model. Super-twisting (Levant; Moreno and Osorio 2012)
adds -k1 |s|^(1/2) sign s + v to the reaching law with v̇ = -k2 sign s, v stepped by forward
Euler after the sample and held on an axis whose torque is at the limit. The network is eqs.
(30)-(33) as ``reference.NnftsmcReference`` writes it (paper's centres, widths and Γ, zero
initial weights, saturated axes not adapting).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from reference import TABLE1, NnftsmcReference, fhan, g_matrix, h_matrix, spow


class TwoStageDifferentiator:
    """Eqs. (26)-(27): stage I tracks xd and gives ẋd, stage II tracks stage I's rate and gives ẍd.
    Each stage is x1 ← x1 + h x2, x2 ← x2 + h fhan(x1 - v, x2, r, h) with the old x1, x2; stage
    II's input v is stage I's new x2 (eq. 27's xd2(t + Δt))."""

    def __init__(self, speeds: tuple[float, float] = (40.0, 100.0)) -> None:
        self.speeds = speeds
        self.state: list[list[float]] | None = None  # per axis [x1, x2, x3, x4]

    def update(self, xd: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The new xd1, xd2 (ẋd) and xd4 (ẍd)."""
        first = self.state is None
        if self.state is None:
            self.state = [[float(v), 0.0, 0.0, 0.0] for v in xd]
        value = np.zeros(3)
        rate = np.zeros(3)
        accel = np.zeros(3)
        r1, r2 = self.speeds
        for i, axis in enumerate(self.state):
            x1, x2, x3, x4 = axis
            new_x2 = x2 + h * fhan(x1 - xd[i], x2, r1, h)
            if first:  # each stage starts at its first input, at rest
                x3 = new_x2
            new_x4 = x4 + h * fhan(x3 - new_x2, x4, r2, h)
            axis[:] = [x1 + h * x2, new_x2, x3 + h * x4, new_x4]
            value[i], rate[i], accel[i] = axis[0], new_x2, new_x4
        return value, rate, accel


def terminal(e: float, ratio: float, band: float) -> tuple[float, float]:
    """sig^ratio(e) and its derivative d/de, with the quadratic l1 e + l2 e|e| inside |e| < band
    whose value and slope match the power at |e| = band:
    l1 ε + l2 ε² = ε^r and l1 + 2 l2 ε = r ε^(r-1) give l1 = (2 - r) ε^(r-1), l2 = (r - 1) ε^(r-2).
    """
    if abs(e) >= band:
        return float(spow(e, ratio)), ratio * abs(e) ** (ratio - 1.0)
    l1 = (2.0 - ratio) * band ** (ratio - 1.0)
    l2 = (ratio - 1.0) * band ** (ratio - 2.0)
    return l1 * e + l2 * e * abs(e), l1 + 2.0 * l2 * abs(e)


class SlidingModeLaw:
    """Eq. (20) with the switching term: B T = ẍd - A x2 - α ė - β d/dt sig^(q/p)(e) - Ψ s
    - Φ sig^(n/m)(s) - K sat(s/φ), each gain a 3-vector (diagonal matrices)."""

    def __init__(
        self,
        alpha,
        beta,
        psi=(0.0, 0.0, 0.0),
        phi=(0.0, 0.0, 0.0),
        switching=(0.0, 0.0, 0.0),
        layer: float = 0.0,
        q_over_p: float = 5 / 9,
        n_over_m: float = 1 / 5,
        band: float = 1e-3,
        torque_limit: float | None = None,
        error_from_differentiator: bool = False,
        nominal: dict[str, float] | None = None,
        observer: Observer | None = None,
        twisting: tuple[float, float] | None = None,
        network: bool = False,
    ) -> None:
        self.alpha = np.asarray(alpha, float)
        self.beta = np.asarray(beta, float)
        self.psi = np.asarray(psi, float)
        self.phi = np.asarray(phi, float)
        self.switching = np.asarray(switching, float)
        self.layer = layer
        self.q_over_p = q_over_p
        self.n_over_m = n_over_m
        self.band = band
        self.torque_limit = torque_limit
        self.error_from_differentiator = error_from_differentiator
        self.nominal = nominal  # the inertias of the controller's model of eq. (10), or Table 1's
        self.differentiator = TwoStageDifferentiator()
        self.observer = observer
        self.twisting = twisting  # (k1, k2) of the super-twisting term
        self.v = np.zeros(3)
        self.weights = np.zeros((7, 3)) if network else None

    @classmethod
    def gftsmc(cls, torque_limit: float | None = None, **options: Any) -> SlidingModeLaw:
        """Section 5's gains: α, β, Ψ, Φ, p = 9, q = 5, m = 5, n = 1."""
        return cls(
            alpha=(1.43, 3.20, 5.48),
            beta=(1.95, 1.90, 2.02),
            psi=(45.65, 33.78, 11.81),
            phi=(1.34, 1.36, 2.23),
            torque_limit=torque_limit,
            **options,
        )

    @classmethod
    def smc(cls, c: float = 10.0, k: float = 10.0, layer: float = 0.05) -> SlidingModeLaw:
        return cls(alpha=(c,) * 3, beta=(0.0,) * 3, switching=(k,) * 3, layer=layer)

    @classmethod
    def ftsmc(cls, beta: float = 10.0, k: float = 10.0, layer: float = 0.05) -> SlidingModeLaw:
        return cls(alpha=(0.0,) * 3, beta=(beta,) * 3, switching=(k,) * 3, layer=layer)

    @classmethod
    def stsmc(cls, k1: float = 45.0, k2: float = 950.0, **options: Any) -> SlidingModeLaw:
        """GFTSMC's surface and Ψ with the super-twisting term in place of Φ sig^(n/m)(s)."""
        return cls(
            alpha=(1.43, 3.20, 5.48),
            beta=(1.95, 1.90, 2.02),
            psi=(45.65, 33.78, 11.81),
            twisting=(k1, k2),
            **options,
        )

    def update(self, theta, omega, xd, dt):
        tracked, rate_d, accel_d = self.differentiator.update(np.asarray(xd, float), dt)
        z = None if self.observer is None else self.observer.correct(theta, omega, dt)
        b = np.linalg.inv(g_matrix(theta, inertia=self.nominal))
        a = -b @ h_matrix(theta, omega, inertia=self.nominal)
        # e = x1 - xd (eq. 17), or the reading e = x1 - xd1 with the differentiator's angle.
        e = theta - (tracked if self.error_from_differentiator else xd)
        de = omega - rate_d
        s = np.zeros(3)
        wanted = np.zeros(3)  # the right-hand side B T
        a_x2 = a @ omega
        for i in range(3):
            power, slope = terminal(e[i], self.q_over_p, self.band)
            s[i] = de[i] + self.alpha[i] * e[i] + self.beta[i] * power
            if self.layer > 0.0:
                switch = min(1.0, max(-1.0, s[i] / self.layer))
            else:
                switch = float(np.sign(s[i]))
            wanted[i] = (
                accel_d[i]
                - a_x2[i]
                - self.alpha[i] * de[i]
                - self.beta[i] * slope * de[i]
                - self.psi[i] * s[i]
                - self.phi[i] * spow(s[i], self.n_over_m)
                - self.switching[i] * switch
            )
            if self.twisting is not None:
                wanted[i] += self.v[i] - self.twisting[0] * np.sqrt(abs(s[i])) * np.sign(s[i])
        g = g_matrix(theta, inertia=self.nominal)
        torque = np.linalg.solve(b, wanted)
        learned = np.zeros(3)
        if self.weights is not None:
            ref = NnftsmcReference
            hx = np.exp(
                -((omega[None, :] - ref.centres[:, None]) ** 2).sum(axis=1) / (2 * ref.width**2)
            )
            learned = self.weights.T @ hx
        torque = torque + learned
        if z is not None:
            torque = torque - g @ z[2]
        unlimited = torque
        if self.torque_limit is not None:
            torque = np.clip(torque, -self.torque_limit, self.torque_limit)
        free = torque == unlimited
        if self.observer is not None:
            h = h_matrix(theta, omega, inertia=self.nominal)
            self.observer.predict(np.linalg.solve(g, torque - learned - h @ omega), dt)
        if self.twisting is not None:
            self.v = np.where(free, self.v - self.twisting[1] * np.sign(s) * dt, self.v)
        if self.weights is not None:
            step = dt * (-np.outer(hx, (s @ b) * NnftsmcReference.gamma))
            step[:, ~free] = 0.0
            self.weights = self.weights + step
        return torque, s


class PidLaw:
    """u = Kp e + Ki ∫e dt + D, e = xd - x1, tf Ḋ + D = Kd ẏ with y = -x1 (or y = e)."""

    def __init__(
        self,
        bandwidth: float = 20.0,
        derivative_on: str = "measurement",
        torque_limit: float | None = None,
    ) -> None:
        # Pole placement on J θ̈ = u: J s³ + Kd s² + Kp s + Ki = J (s + ω)³.
        w = bandwidth
        inertia = np.array([TABLE1["JRxx"], TABLE1["JPyy"], TABLE1["JYzz"]])
        self.kp = 3 * inertia * w**2
        self.ki = inertia * w**3
        self.kd = 3 * inertia * w
        self.tf = 1 / (10 * w)
        self.derivative_on = derivative_on
        self.torque_limit = torque_limit
        self.integral = np.zeros(3)
        self.filtered = np.zeros(3)
        self.last: np.ndarray | None = None

    def update(self, theta, _omega, xd, dt):
        e = np.asarray(xd, float) - theta
        y = -theta if self.derivative_on == "measurement" else e
        quotient = np.zeros(3) if self.last is None else (y - self.last) / dt
        # Backward Euler: tf (D_k - D_{k-1}) / dt + D_k = Kd ẏ_k.
        self.filtered = (self.tf * self.filtered + dt * self.kd * quotient) / (self.tf + dt)
        self.last = y
        proportional = self.kp * e
        integral = self.integral + self.ki * e * dt
        limit = self.torque_limit
        if limit is not None:
            for i in range(3):
                total = proportional[i] + integral[i] + self.filtered[i]
                # Conditional integration: hold the integral where the torque is past the limit
                # and the error pushes it further out.
                if abs(total) > limit and np.sign(total) == np.sign(e[i]):
                    integral[i] = self.integral[i]
            integral = np.clip(integral, -limit, limit)
        self.integral = integral
        torque = proportional + integral + self.filtered
        if limit is not None:
            torque = np.clip(torque, -limit, limit)
        return torque, e


def ladrc_gains(omega_o: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Φ, Γ and the current-estimator gain Lc of one axis (module docs)."""
    phi = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    gamma = np.array([h * h / 2, h, 0.0])
    c = np.array([1.0, 0.0, 0.0])
    observability = np.vstack([c, c @ phi, c @ phi @ phi])
    beta = np.exp(-omega_o * h)
    shifted = phi - beta * np.eye(3)
    predictive = shifted @ shifted @ shifted @ np.linalg.solve(observability, [0.0, 0.0, 1.0])
    return phi, gamma, np.linalg.solve(phi, predictive)


def fal(e: float, alpha: float, delta: float) -> float:
    """Han's fal(e, α, δ)."""
    if abs(e) <= delta:
        return e / delta ** (1.0 - alpha)
    return abs(e) ** alpha * float(np.sign(e))


class Observer:
    """The extended state observer of every axis: rows θ, θ̇, f, one column per axis."""

    def __init__(self, bandwidth=100.0, fal_band: float | None = None) -> None:
        self.bandwidth = np.broadcast_to(np.asarray(bandwidth, float), (3,))
        self.fal_band = fal_band
        self.z: np.ndarray | None = None
        self.beyond_band = 0  # corrections whose innovation was beyond the fal band
        self.corrections = 0

    def correct(self, theta, omega, dt) -> np.ndarray:
        if self.z is None:
            self.z = np.vstack([theta, omega, np.zeros(3)])
        for i in range(3):
            _, _, lc = ladrc_gains(self.bandwidth[i], dt)
            e = theta[i] - self.z[0, i]
            shaped = np.array([e, e, e])
            self.corrections += 1
            if self.fal_band is not None:
                d = self.fal_band
                self.beyond_band += abs(e) > d
                shaped[1] = d**0.5 * fal(e, 0.5, d)
                shaped[2] = d**0.75 * fal(e, 0.25, d)
            self.z[:, i] += lc * shaped
        return self.z

    def predict(self, known, dt) -> None:
        assert self.z is not None
        for i in range(3):
            phi, gamma, _ = ladrc_gains(self.bandwidth[i], dt)
            self.z[:, i] = phi @ self.z[:, i] + gamma * known[i]


class LadrcLaw:
    """Linear ADRC on the nominal model of Table 1 (module docs)."""

    def __init__(self, bandwidth=20.0, observer=100.0, torque_limit: float | None = None) -> None:
        self.bandwidth = np.broadcast_to(np.asarray(bandwidth, float), (3,))
        self.torque_limit = torque_limit
        self.differentiator = TwoStageDifferentiator()
        self.estimator = Observer(observer)

    def update(self, theta, omega, xd, dt):
        _, rate_d, accel_d = self.differentiator.update(np.asarray(xd, float), dt)
        z = self.estimator.correct(theta, omega, dt)
        g, h = g_matrix(theta), h_matrix(theta, omega)
        w = self.bandwidth
        v = accel_d + w * w * (xd - z[0]) + 2 * w * (rate_d - z[1]) - z[2]
        torque = g @ v + h @ omega
        if self.torque_limit is not None:
            torque = np.clip(torque, -self.torque_limit, self.torque_limit)
        self.estimator.predict(np.linalg.solve(g, torque - h @ omega), dt)
        return torque, np.asarray(xd, float) - theta
