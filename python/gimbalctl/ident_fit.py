"""The output-error fit of :mod:`gimbalctl.identification`: segments simulated open loop in the
core, weighted rate residuals, finite-difference Jacobians evaluated in parallel (the core
releases the GIL), the Newey-West covariance and the identifiability flags."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from . import _core
from .ident_data import Experiment, _Coordinates, plant_with

Array = npt.NDArray[np.float64]

#: Relative step of the finite differences (of coordinates of order one).
DIFF_STEP = 1e-3
#: Eigenvalues of the information matrix (in coordinates scaled by the parameters) below this
#: fraction of the largest count as no information.
NEAR_SINGULAR = 1e-9
#: The residual of a parameter set the plant cannot run (gimbal lock, a failed solve), per
#: sample: far above any fitted residual, so the trust region steps back.
FAILED_RESIDUAL = 1e3


@dataclass(frozen=True)
class Segment:
    """Samples ``first`` to ``last`` (inclusive) of experiment ``experiment``."""

    experiment: int
    first: int
    last: int


def segments_of(experiments: Sequence[Experiment], seconds: float) -> list[Segment]:
    """Each experiment cut into pieces of ``seconds`` (the last one takes the remainder when it
    is shorter than half a piece)."""
    out: list[Segment] = []
    for e, ex in enumerate(experiments):
        n = ex.time.size
        length = max(int(min(seconds / ex.sample_time, n - 1)), 10)
        starts = list(range(0, n - 1, length))
        if len(starts) > 1 and n - 1 - starts[-1] < length // 2:
            starts.pop()
        ends = [*starts[1:], n - 1]
        out.extend(Segment(e, a, b) for a, b in zip(starts, ends, strict=True))
    return out


class Problem:
    """Residuals and Jacobians of one fit: ``experiments`` cut into ``segments``, the base plant
    table, the coordinates, and per experiment and axis the weight of a rate residual."""

    def __init__(
        self,
        experiments: Sequence[Experiment],
        plant: Mapping[str, object],
        coordinates: _Coordinates,
        segments: Sequence[Segment],
        threads: int = 0,
    ) -> None:
        self.experiments = list(experiments)
        self.plant = dict(plant)
        self.coordinates = coordinates
        self.segments = list(segments)
        self.weights = np.ones((len(self.experiments), 3))
        self.threads = threads or os.cpu_count() or 1
        self.evaluations = 0

    def simulate(self, z: Array) -> list[Array | str]:
        """Per segment, the simulated rates after each of its samples (3, last - first), or the
        core's reason when the plant cannot run it with these parameters."""
        plant = plant_with(self.plant, self.coordinates.values(z))
        out: list[Array | str] = []
        self.evaluations += 1
        for s in self.segments:
            ex = self.experiments[s.experiment]
            plant["initial_angles"] = ex.angles[:, s.first].tolist()
            plant["initial_rates"] = ex.rates[:, s.first].tolist()
            try:
                run = _core.simulate_open_loop(
                    ex.torque[:, s.first : s.last].T, ex.sample_time, plant=plant
                )
            except ValueError as error:
                out.append(str(error))
                continue
            out.append(np.asarray(run["rates"])[:, 1:])
        return out

    def residual_blocks(self, z: Array) -> list[Array]:
        """Weighted residual of every segment, (3, last - first); a segment the plant cannot run
        gets :data:`FAILED_RESIDUAL` on every sample."""
        blocks = []
        for s, simulated in zip(self.segments, self.simulate(z), strict=True):
            measured = self.experiments[s.experiment].rates[:, s.first + 1 : s.last + 1]
            if isinstance(simulated, str):
                blocks.append(np.full(measured.shape, FAILED_RESIDUAL))
                continue
            weight = self.weights[s.experiment][:, None]
            blocks.append((simulated - measured) * weight)
        return blocks

    def residual(self, x: Array) -> Array:
        """The flat residual at scaled coordinates ``x`` (``z = x · scale``)."""
        return np.concatenate([b.ravel() for b in self.residual_blocks(x * self.scale)])

    def set_scale(self, z: Array) -> None:
        """The coordinates' scale, so that the fit moves ``x = z / scale`` of order one."""
        self.scale = self.coordinates.scale(z)

    def jacobian(self, x: Array, central: bool = False) -> Array:
        """Finite differences of :meth:`residual` in parallel, each step away from the nearer
        bound (``central``: both sides where the bounds allow)."""
        lower, upper = (b / self.scale for b in self.coordinates.bounds())
        steps = []
        for i in range(x.size):
            h = DIFF_STEP * max(abs(x[i]), 1.0)
            forward = x[i] + h <= upper[i]
            backward = x[i] - h >= lower[i]
            steps.append((h, central and forward and backward, forward))
        points: list[Array] = []
        for i, (h, both, forward) in enumerate(steps):
            for sign in (1.0, -1.0) if both else ((1.0,) if forward else (-1.0,)):
                p = x.copy()
                p[i] += sign * h
                points.append(p)
        with ThreadPoolExecutor(self.threads) as pool:
            values = list(pool.map(self.residual, points))
        base = None if all(both for _, both, _ in steps) else self.residual(x)
        columns, k = [], 0
        for h, both, forward in steps:
            if both:
                columns.append((values[k] - values[k + 1]) / (2 * h))
                k += 2
            else:
                sign = 1.0 if forward else -1.0
                assert base is not None
                columns.append((values[k] - base) / (sign * h))
                k += 1
        return np.column_stack(columns)

    def jacobian_callable(self) -> Callable[[Array], Array]:
        """:meth:`jacobian` as ``least_squares`` calls it (forward differences)."""
        return lambda x: self.jacobian(x)


def covariance(problem: Problem, x: Array, window: float) -> tuple[Array, Array]:
    """At scaled coordinates ``x``: the information matrix ``JᵀJ`` (central differences) and
    the Newey-West sandwich covariance of ``x`` (Bartlett weights over ``window`` seconds of
    lags within each segment, degrees of freedom corrected)."""
    jac = problem.jacobian(x, central=True)
    blocks = problem.residual_blocks(x * problem.scale)
    p = x.size
    info = jac.T @ jac
    meat = np.zeros((p, p))
    row = 0
    for segment, block in zip(problem.segments, blocks, strict=True):
        axes, m = block.shape
        lags = round(window / problem.experiments[segment.experiment].sample_time)
        j = jac[row : row + axes * m].reshape(axes, m, p)
        row += axes * m
        scores = np.einsum("amp,am->mp", j, block)
        meat += scores.T @ scores
        for lag in range(1, min(lags, m - 1) + 1):
            cross = scores[lag:].T @ scores[:-lag]
            meat += (1.0 - lag / (lags + 1.0)) * (cross + cross.T)
    n = jac.shape[0]
    inverse = pseudo_inverse(info)
    return info, inverse @ meat @ inverse * (n / max(n - p, 1))


def pseudo_inverse(info: Array) -> Array:
    """The inverse of the information matrix on the directions it has information on (the
    eigenvalues above :data:`NEAR_SINGULAR` of the largest)."""
    values, vectors = np.linalg.eigh(info)
    keep = values > NEAR_SINGULAR * max(values.max(), 1e-300)
    return np.asarray((vectors[:, keep] / values[keep]) @ vectors[:, keep].T)


def null_directions(info: Array) -> Array:
    """Columns: the unit eigenvectors of the information matrix whose eigenvalues are below
    :data:`NEAR_SINGULAR` of its largest, the combinations of parameters the data cannot see."""
    values, vectors = np.linalg.eigh(info)
    largest = max(values.max(), 1e-300)
    return np.asarray(vectors[:, values <= NEAR_SINGULAR * largest])


def robust_spread(values: Array) -> float:
    """1.4826 × the median absolute deviation: the standard deviation of a normal sample,
    unmoved by a few outliers."""
    return float(1.4826 * np.median(np.abs(values - np.median(values))))


def fit_rms(
    experiments: Sequence[Experiment], simulated: Sequence[Array]
) -> tuple[list[float], list[float]]:
    """Per axis over all experiments: the fit ``100 (1 - ‖y - ŷ‖/‖y - ȳ‖)`` % and the RMS of
    ``y - ŷ``, rad/s."""
    fits, rms = [], []
    for axis in range(3):
        y = np.concatenate([e.rates[axis] for e in experiments])
        yhat = np.concatenate([s[axis] for s in simulated])
        spread = float(np.linalg.norm(y - y.mean()))
        error = float(np.linalg.norm(y - yhat))
        fits.append(100.0 * (1.0 - error / spread) if spread > 0 else math.nan)
        rms.append(error / math.sqrt(y.size))
    return fits, rms
