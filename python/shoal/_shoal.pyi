"""Type stubs of the native module (python/src/lib.rs)."""

from typing import Optional

import numpy as np
import numpy.typing as npt

__version__: str

class ScenarioError(ValueError):
    message: str
    file: str
    line: Optional[int]
    column: Optional[int]
    key: Optional[str]

class SweepError(ValueError): ...

class SimulationError(RuntimeError):
    t: Optional[float]

class KernelError(ValueError): ...
class GeometryError(ValueError): ...

def scenario_check(label: str, text: str) -> tuple[str, str]: ...
def scenario_with_values(label: str, text: str, values: dict[str, float]) -> str: ...
def run(
    label: str, text: str
) -> tuple[npt.NDArray[np.float64], list[str], npt.NDArray[np.float64], str]: ...
def models_json() -> str: ...
def call_kernel(
    model: str, kernel: str, params: list[float], inputs: list[npt.NDArray[np.float64]]
) -> list[npt.NDArray[np.float64]]: ...
def sweep(
    label: str,
    text: str,
    params: list[str],
    metric: Optional[str] = None,
    threads: Optional[int] = None,
) -> tuple[list[str], list[int], npt.NDArray[np.float64], str, npt.NDArray[np.float64], list[str]]: ...
def sweep_shard(
    label: str,
    text: str,
    params: list[str],
    metric: Optional[str],
    index: int,
    count: int,
    out: str,
    threads: Optional[int] = None,
) -> str: ...
def sweep_merge(dir: str, figures: bool = True) -> int: ...
def geometry_at(model: str, shape: list[float], params: dict[str, float]) -> str: ...
def geometry_grid(
    model: str, axes: list[tuple[float, float, int]], params: dict[str, float]
) -> tuple[list[str], list[str], npt.NDArray[np.float64]]: ...
def gait(label: str, text: str) -> str: ...
def optimize(
    label: str,
    text: str,
    params: list[str],
    metric: str,
    maximize: bool = False,
    restarts: int = 1,
    method: str = "nelder-mead",
    max_iters: int = 200,
) -> str: ...
