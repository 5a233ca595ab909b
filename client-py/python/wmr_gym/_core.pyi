"""Type stub of the private native module ``wmr_gym._core`` (checked against the binary by
``tests/native/test_stub.py``)."""

from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

__version__: str
PROTOCOL_VERSION: int
MODES: dict[str, int]
PAPER_CASES: list[str]
METRIC_NAMES: list[str]
METRIC_COLUMNS: list[str]
METRIC_LABELS: dict[str, list[str]]
STATE_COLUMNS: list[str]
SEED_BOUND: int
DEFAULT_SPEC: dict[str, Any]

class WmrError(Exception): ...
class RequestError(WmrError, ValueError): ...
class ServerUnavailable(WmrError, ConnectionError): ...
class ServerDied(WmrError, ConnectionError): ...
class ServerTimeout(ServerDied, TimeoutError): ...

def default_server_name() -> str: ...
def run_server(argv: list[str]) -> int: ...

class Session:
    num_envs: int
    obs_dim: int
    spec: dict[str, Any]
    backend_name: str
    closed: bool
    server_pid: Optional[int]
    def __init__(
        self,
        name: str,
        num_envs: int,
        config: Optional[dict[str, Any]] = None,
        timeout_s: float = 1.0,
        request_timeout_s: float = 10.0,
        reset_options: Optional[dict[str, Any]] = None,
    ) -> None: ...
    @staticmethod
    def local(
        num_envs: int,
        config: Optional[dict[str, Any]] = None,
        reset_options: Optional[dict[str, Any]] = None,
    ) -> Session: ...
    def reset(
        self,
        indices: NDArray[np.uint32],
        seeds: NDArray[np.uint64],
        options: list[Optional[dict[str, Any]]],
        with_info: bool = True,
    ) -> tuple[NDArray[np.float32], list[dict[str, Any]]]: ...
    def step(
        self, actions: NDArray[np.float32], modes: NDArray[np.uint8]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float32],
        NDArray[np.bool_],
        NDArray[np.bool_],
        NDArray[np.float32],
        NDArray[np.bool_],
    ]: ...
    def step_autoreset(
        self,
        actions: NDArray[np.float32],
        modes: NDArray[np.uint8],
        seeds: NDArray[np.uint64],
        autoreset: int,
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float32],
        NDArray[np.bool_],
        NDArray[np.bool_],
        NDArray[np.float32],
        NDArray[np.bool_],
        Optional[NDArray[np.float32]],
        NDArray[np.float64],
    ]: ...
    def step1(
        self, action: NDArray[np.float32], mode: int = 0
    ) -> tuple[
        NDArray[np.float32], float, bool, bool, NDArray[np.float32], bool, Optional[NDArray[np.float64]]
    ]: ...
    def info(self, indices: NDArray[np.uint32]) -> list[Optional[dict[str, Any]]]: ...
    def metrics(self, indices: NDArray[np.uint32]) -> NDArray[np.float64]: ...
    def state(self) -> NDArray[np.float64]: ...
    def close(self) -> None: ...
