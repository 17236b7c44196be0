"""Type stubs of the flexid package (see __init__.py for the docs)."""

from typing import Any, Dict, Iterable, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class ModelError(ValueError):
    """A model that cannot be read, validated, derived or discretised."""

class Estimator:
    def update(self, theta_m: float, gamma_c: float) -> Dict[str, Any]: ...
    def update_many(
        self, theta_m: npt.NDArray[np.float64], gamma_c: npt.NDArray[np.float64]
    ) -> Dict[str, npt.NDArray[Any]]: ...
    def reset(self) -> None: ...
    def rearm(self) -> None: ...
    @property
    def status(self) -> str: ...
    @property
    def estimate_kg(self) -> Optional[float]: ...
    @property
    def converged_sample(self) -> Optional[int]: ...
    @property
    def samples(self) -> int: ...
    @property
    def float(self) -> str: ...

class Model:
    @staticmethod
    def from_file(path: Any) -> "Model": ...
    @staticmethod
    def from_toml(text: str, name: str = ...) -> "Model": ...
    @property
    def name(self) -> str: ...
    @property
    def file(self) -> str: ...
    @property
    def period(self) -> float: ...
    @property
    def method(self) -> str: ...
    def derive(self) -> Dict[str, Any]: ...
    def discretize(self, method: Optional[str] = ...) -> Dict[str, Any]: ...
    def estimator(self, estimator: Optional[str] = ..., float: str = ...) -> Estimator: ...

class _Result:
    report: Dict[str, Any]
    signals: Dict[str, npt.NDArray[np.float64]]
    def __getattr__(self, name: str) -> Any: ...

class SimulationResult(_Result):
    t: npt.NDArray[np.float64]
    theta_m_ref: npt.NDArray[np.float64]
    theta_m: npt.NDArray[np.float64]
    theta_t: npt.NDArray[np.float64]
    gamma_c: npt.NDArray[np.float64]
    estimate: npt.NDArray[np.float64]
    std: npt.NDArray[np.float64]
    estimate_kg: float
    error_pct: float
    converged: bool
    time_s: Optional[float]

class EstimateResult(_Result):
    t: npt.NDArray[np.float64]
    estimate: npt.NDArray[np.float64]
    std: npt.NDArray[np.float64]
    estimate_kg: float
    converged: bool
    sample: Optional[int]
    time_s: Optional[float]

def simulate(
    model: Model,
    payload: float,
    plant: str = ...,
    loop: str = ...,
    reference: str = ...,
    duration: float = ...,
    noise_var: float = ...,
    seed: int = ...,
    damping: Optional[float] = ...,
    estimator: Optional[str] = ...,
    float: str = ...,
    encoder_step: Optional[float] = ...,
) -> SimulationResult: ...
def estimate(
    model: Model,
    t: npt.NDArray[np.float64],
    theta_m: npt.NDArray[np.float64],
    gamma_c: npt.NDArray[np.float64],
    estimator: Optional[str] = ...,
    float: str = ...,
    period_tolerance: Optional[float] = ...,
) -> EstimateResult: ...
def reproduce(
    tables: Iterable[str], seeds: Optional[int] = ..., duration: float = ...
) -> Dict[str, List[Dict[str, Any]]]: ...
