"""Type stubs of the Rust extension ``gimbalctl._core`` (hand-written, checked by stubtest)."""

from collections.abc import ItemsView, Iterator, Mapping, Sequence
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "MAX_PLANT_STEPS",
    "MAX_RECORDING_BYTES",
    "MAX_RUNS",
    "MAX_SAMPLES",
    "MAX_SUBSTEPS",
    "ControlOutput",
    "Controller",
    "ExtendedStateObserver",
    "Plant",
    "RbfEstimator",
    "TrackingDifferentiator",
    "__version__",
    "batch",
    "batch_gains",
    "defaults",
    "derivative",
    "differentiate",
    "dynamics",
    "fhan",
    "simulate",
    "simulate_object",
    "simulate_open_loop",
]

__version__: str
MAX_SUBSTEPS: int
MAX_SAMPLES: int
MAX_PLANT_STEPS: int
MAX_RECORDING_BYTES: int
MAX_RUNS: int

_Vec3 = Sequence[float]
_Table = Mapping[str, Any]
_Signal = Mapping[str, Any] | Sequence[Mapping[str, Any]]
_F64 = npt.NDArray[np.float64]

def dynamics(angles: _Vec3, rates: _Vec3, platform: _Table | None = None) -> dict[str, _F64]: ...
def derivative(
    angles: _Vec3,
    rates: _Vec3,
    torque: _Vec3,
    disturbance: _Vec3 = ...,
    plant: _Table | None = None,
) -> dict[str, Any]: ...
def simulate_open_loop(
    torques: npt.ArrayLike,
    sample_time: float,
    *,
    plant: _Table | None = None,
    disturbance: _Signal | None = None,
) -> dict[str, _F64]: ...
def simulate(
    controller: _Table,
    loop: _Table,
    plant: _Table | None = None,
    *,
    record: Sequence[str] | None = None,
    record_every: int = 1,
    settling_time: float = 1.0,
) -> dict[str, Any]: ...
def simulate_object(
    controller: object,
    loop: _Table,
    plant: _Table | None = None,
    *,
    torque_limit: float | _Vec3 | None = None,
    record: Sequence[str] | None = None,
    record_every: int = 1,
    settling_time: float = 1.0,
) -> dict[str, Any]: ...
def batch(
    controller: _Table,
    loop: _Table,
    plant: _Table | None = None,
    *,
    runs: int,
    first_run: int = 0,
    seed: int = 0,
    perturbations: _Table | None = None,
    threads: int = 0,
    trajectories: bool = False,
    settling_time: float = 1.0,
    error_bound: float = 10.0,
    stop_when_unbounded: bool = False,
) -> dict[str, Any]: ...
def batch_gains(
    controllers: Sequence[_Table],
    loop: _Table,
    plant: _Table | None = None,
    *,
    variants: Sequence[_Table] | None = None,
    threads: int = 0,
    settling_time: float = 1.0,
    error_bound: float = 10.0,
    stop_when_unbounded: bool = True,
) -> dict[str, Any]: ...
def differentiate(
    samples: npt.ArrayLike,
    sample_time: float,
    *,
    speed_first: float = 40.0,
    speed_second: float = 100.0,
    filter_factor_first: float = 1.0,
    filter_factor_second: float = 1.0,
) -> dict[str, _F64]: ...
def defaults() -> dict[str, Any]: ...
def fhan(x1: float, x2: float, r: float, h0: float) -> float: ...

@final
class Controller:
    def __new__(cls, config: _Table) -> Controller: ...
    def update(
        self,
        angles: _Vec3,
        rates: _Vec3,
        reference: _Vec3,
        dt: float,
        *,
        reference_rate: _Vec3 | None = None,
        reference_acceleration: _Vec3 | None = None,
    ) -> ControlOutput: ...
    def reset(self) -> None: ...
    @property
    def weights(self) -> npt.NDArray[np.float64] | None: ...

@final
class ControlOutput:
    def __getitem__(self, key: str, /) -> Any: ...
    def __contains__(self, key: str, /) -> bool: ...
    def __iter__(self) -> Iterator[str]: ...
    def __len__(self) -> int: ...
    def items(self) -> ItemsView[str, Any]: ...
    @property
    def torque(self) -> npt.NDArray[np.float64]: ...
    @property
    def surface(self) -> npt.NDArray[np.float64]: ...
    @property
    def equivalent(self) -> npt.NDArray[np.float64]: ...
    @property
    def reaching(self) -> npt.NDArray[np.float64]: ...
    @property
    def compensation(self) -> npt.NDArray[np.float64]: ...
    @property
    def proportional(self) -> npt.NDArray[np.float64]: ...
    @property
    def integral(self) -> npt.NDArray[np.float64]: ...
    @property
    def derivative(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference_rate_used(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference_acceleration_used(self) -> npt.NDArray[np.float64]: ...
    @property
    def saturated(self) -> tuple[bool, bool, bool]: ...
    @staticmethod
    def keys() -> list[str]: ...
    def to_dict(self) -> dict[str, Any]: ...

@final
class Plant:
    def __new__(cls, config: _Table | None = None) -> Plant: ...
    def step(
        self, torque: _Vec3, dt: float, *, t: float = 0.0, disturbance: _Vec3 = ...
    ) -> _F64: ...
    def derivative(
        self,
        torque: _Vec3,
        *,
        disturbance: _Vec3 = ...,
        base_rate: _Vec3 = ...,
        base_acceleration: _Vec3 = ...,
    ) -> tuple[_F64, _F64, _F64]: ...
    @property
    def angles(self) -> _F64: ...
    @property
    def rates(self) -> _F64: ...
    def reset(self) -> None: ...

_Triple = tuple[_F64, _F64, _F64]

@final
class TrackingDifferentiator:
    def __new__(
        cls,
        *,
        speed_first: float = 40.0,
        speed_second: float = 100.0,
        filter_factor_first: float = 1.0,
        filter_factor_second: float = 1.0,
    ) -> TrackingDifferentiator: ...
    def update(self, reference: _Vec3, dt: float) -> _Triple: ...
    def reset(self) -> None: ...

@final
class ExtendedStateObserver:
    def __new__(
        cls,
        bandwidth: float | _Vec3 | None = None,
        *,
        form: str | None = None,
        band: float | None = None,
    ) -> ExtendedStateObserver: ...
    def start(self, angles: _Vec3, rates: _Vec3) -> None: ...
    def correct(self, angles: _Vec3, dt: float) -> _Triple: ...
    def predict(self, known_acceleration: _Vec3, dt: float) -> None: ...
    def reset(self) -> None: ...

@final
class RbfEstimator:
    def __new__(cls, network: Mapping[str, Any] | None = None) -> RbfEstimator: ...
    def estimate(self, rates: _Vec3) -> _F64: ...
    def adapt(
        self,
        rates: _Vec3,
        surface_b: _Vec3,
        dt: float,
        frozen: Sequence[bool] | None = None,
    ) -> None: ...
    @property
    def weights(self) -> list[list[float]]: ...
    def reset(self) -> None: ...
