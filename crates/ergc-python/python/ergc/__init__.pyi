"""ergc: safety-critical robot missions in Signal Temporal Logic, from Python.

The library's pipeline with numpy arrays in and out; numbers equal the ``ergc`` command's.
See docs/python.md.
"""

import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt
from typing_extensions import final

__all__ = [
    "__version__",
    "CheckError",
    "Mission",
    "Run",
    "Plan",
    "Monitor",
    "Controller",
    "load",
    "loads",
    "_rebuild",
    "simulate",
    "robustness",
    "sweep",
    "sweep_csv",
    "merge_sweeps",
    "perturb",
    "tune",
]

__version__: str

_Controller = Literal["erg", "hocbf"]
_Semantics = Literal["ergc", "rtamt"]
_ArrayLike = npt.ArrayLike
_Shard = Union[Tuple[int, int], Literal["auto"], None]

class CheckError(Exception):
    """A mission (or a sweep's shards) that ergc rejects.

    ``diagnostics`` holds one dict per problem: the objects of
    ``ergc check --message-format json``.
    """

    diagnostics: List[Dict[str, Any]]

@final
class Mission:
    """A loaded mission: parsed, checked and compiled. Pickles as its source."""

    @property
    def name(self) -> str: ...
    @property
    def path(self) -> Optional[str]: ...
    @property
    def source(self) -> str: ...
    @property
    def params(self) -> Dict[str, float]: ...
    @property
    def overrides(self) -> Dict[str, float]: ...
    @property
    def controller(self) -> str: ...
    @property
    def program(self) -> Dict[str, Any]: ...
    @property
    def plan(self) -> Plan: ...
    @property
    def warnings(self) -> List[Dict[str, Any]]: ...
    def __reduce__(self) -> Tuple[Any, ...]: ...

@final
class Plan:
    """The compiler's plan: the governor's nominal path g_nom(t) and one waypoint per reach stage.

    ``t`` (n,) and ``g`` (n, p) sample g_nom (empty without a guide); ``waypoints`` (k, p),
    ``waypoint_t`` (k,) and ``tasks`` give each stage's target, its t* and its task index;
    ``routes`` each stage's planned route, (m, p), empty for a straight pull. Safety does not
    depend on it (docs/method.md#planning).
    """

    @property
    def t(self) -> npt.NDArray[np.float64]: ...
    @property
    def g(self) -> npt.NDArray[np.float64]: ...
    @property
    def waypoints(self) -> npt.NDArray[np.float64]: ...
    @property
    def waypoint_t(self) -> npt.NDArray[np.float64]: ...
    @property
    def tasks(self) -> List[int]: ...
    @property
    def routes(self) -> List[npt.NDArray[np.float64]]: ...

@final
class Run:
    """One finished run, as ``ergc simulate`` makes it."""

    @property
    def controller(self) -> str: ...
    @property
    def safe(self) -> bool: ...
    @property
    def satisfied(self) -> bool: ...
    @property
    def success(self) -> bool: ...
    @property
    def robustness(self) -> float: ...
    @property
    def conjuncts(self) -> List[Dict[str, Any]]: ...
    @property
    def report(self) -> Dict[str, Any]: ...
    @property
    def diagnostics(self) -> List[Dict[str, Any]]: ...
    @property
    def plan(self) -> Optional[Plan]: ...
    @property
    def trace(self) -> Dict[str, np.ndarray]: ...

@final
class Monitor:
    """The streaming monitor: samples pushed one at a time or in batches, final verdicts out.

    Each call returns the verdicts that became final, as arrays ``output``, ``sample``, ``t``,
    ``robustness``, ``satisfied``; they equal ``robustness(..., signal=True)`` on any trace that
    extends the samples given so far.
    """

    def __new__(
        cls,
        spec: Union[str, Mission],
        signals: Optional[Sequence[str]] = None,
        *,
        semantics: _Semantics = "ergc",
        subformulas: bool = False,
    ) -> "Monitor": ...
    @property
    def signals(self) -> List[str]: ...
    @property
    def outputs(self) -> List[str]: ...
    @property
    def samples(self) -> int: ...
    @property
    def finished(self) -> bool: ...
    def update(self, t: Union[float, _ArrayLike], **values: Union[float, _ArrayLike]) -> Dict[str, np.ndarray]: ...
    def finish(self) -> Dict[str, Any]: ...
    def reset(self) -> None: ...
    def bounds(self, output: int = 0) -> Dict[str, np.ndarray]: ...

@final
class Controller:
    """The ERG-CBF controller of a mission, stepped by the caller's own loop.

    ``step(t, x)`` takes the measured state and returns the input to apply for one ``dt``;
    Δ and the safe step use the measured state, and a measured Δ < 0 holds the governor
    (``status == "dsm_negative"``, event E0501). ``step`` releases the GIL.
    """

    def __new__(cls, mission: Mission) -> "Controller": ...
    def step(self, t: float, x: _ArrayLike) -> np.ndarray: ...
    def admit(self, a: _ArrayLike) -> Dict[str, Any]: ...
    def reset(self) -> None: ...
    def feedback(self, x: _ArrayLike) -> np.ndarray: ...
    @property
    def dt(self) -> float: ...
    @property
    def shape(self) -> Tuple[int, int, int]: ...
    @property
    def g(self) -> np.ndarray: ...
    @property
    def g_next(self) -> np.ndarray: ...
    @property
    def u(self) -> np.ndarray: ...
    @property
    def dsm(self) -> float: ...
    @property
    def status(self) -> Literal["idle", "nominal", "shortened", "held", "qp_failed", "dsm_negative"]: ...
    @property
    def step_fraction(self) -> float: ...
    @property
    def slack(self) -> float: ...
    @property
    def clearance(self) -> np.ndarray: ...
    @property
    def active(self) -> List[bool]: ...
    @property
    def conjuncts(self) -> List[Dict[str, Any]]: ...
    @property
    def events(self) -> List[Dict[str, Any]]: ...

def load(
    path: Union[str, "os.PathLike[str]"],
    *,
    params: Optional[Mapping[str, float]] = None,
    controller: Optional[_Controller] = None,
) -> Mission: ...
def loads(
    source: str,
    *,
    name: str = "mission",
    params: Optional[Mapping[str, float]] = None,
    controller: Optional[_Controller] = None,
) -> Mission: ...
def _rebuild(
    source: str,
    name: str,
    path: Optional[str],
    params: Dict[str, float],
    controller: Optional[str],
) -> Mission: ...
def simulate(mission: Mission, controller: Optional[_Controller] = None) -> Run: ...
@overload
def robustness(
    spec: Union[str, Mission],
    t: _ArrayLike,
    signals: Mapping[str, _ArrayLike],
    *,
    signal: Literal[False] = False,
    semantics: _Semantics = "ergc",
    regions: Optional[Union[Mission, Mapping[str, str]]] = None,
) -> float: ...
@overload
def robustness(
    spec: Union[str, Mission],
    t: _ArrayLike,
    signals: Mapping[str, _ArrayLike],
    *,
    signal: Literal[True],
    semantics: _Semantics = "ergc",
    regions: Optional[Union[Mission, Mapping[str, str]]] = None,
) -> np.ndarray: ...
def sweep(
    mission: Mission,
    params: Mapping[str, _ArrayLike],
    *,
    controller: Literal["erg", "hocbf", "both"] = "both",
    alphas: Optional[_ArrayLike] = None,
    shard: _Shard = None,
    threads: Optional[int] = None,
) -> Dict[str, np.ndarray]: ...
def sweep_csv(
    mission: Mission,
    params: Mapping[str, _ArrayLike],
    *,
    controller: Literal["erg", "hocbf", "both"] = "both",
    alphas: Optional[_ArrayLike] = None,
    shard: _Shard = None,
    threads: Optional[int] = None,
) -> str: ...
def merge_sweeps(shards: Sequence[str]) -> str: ...
def perturb(
    mission: Mission,
    copies: int,
    *,
    seed: int = 0,
    start: float = 0.05,
    gain: float = 0.1,
    dt_factors: Optional[_ArrayLike] = None,
    input: float = 0.1,
    hold: float = 0.5,
    shard: _Shard = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...
def tune(
    mission: Mission,
    *,
    iterations: Optional[int] = None,
    step: Optional[float] = None,
    force_gradient: bool = False,
    line_search: bool = True,
) -> Dict[str, Any]: ...
