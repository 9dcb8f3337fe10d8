"""A Gymnasium safety filter on ergc's controller (docs/python.md#gymnasium-safety-filter).

``SafetyFilter(env, mission)`` wraps an environment whose action is the plant's input (m
components, e.g. an acceleration or a force) and whose observation holds the plant's state. At
every step the controller steps on the measured state (``ergc.Controller.step``); the policy's
action is applied only when the controller admits it (``ergc.Controller.admit``: the last step
was safe, the action is within the plant's bound, and on the controller's model Δ ≥ 0 at ten
points of the step, docs/method.md#admitting-another-input), else ergc's own input is applied.
With ``mode="replace"`` ergc's input is always applied and the policy's action is only recorded.

What it keeps is safety, not the mission: a policy that leads the agent away from the governor
slows the governor (Δ shrinks) and the spec may be violated. ``info["ergc"]`` says at every step
which input was applied and why.

Gymnasium (1.x) is imported with this module, not with ``ergc``.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, Optional, SupportsFloat, Tuple

import gymnasium
import numpy as np

from . import Controller, Mission

__all__ = ["SafetyFilter"]


class SafetyFilter(gymnasium.Wrapper):  # type: ignore[misc]
    """An environment whose applied action is the policy's when ergc admits it, else ergc's.

    ``state`` maps an observation to the plant's state x (n components; default: the
    observation itself, flattened). ``dt`` is the environment's step in seconds; when given (or
    found as ``env.unwrapped.dt``) it must equal the mission's ``simulate { dt }``, the period
    the controller assumes. ``mode`` is ``"filter"`` (default) or ``"replace"``.
    """

    def __init__(
        self,
        env: gymnasium.Env,  # type: ignore[type-arg]
        mission: Mission,
        *,
        state: Optional[Callable[[Any], Any]] = None,
        dt: Optional[float] = None,
        mode: str = "filter",
    ) -> None:
        super().__init__(env)
        if mode not in ("filter", "replace"):
            raise ValueError(f"mode must be 'filter' or 'replace', not {mode!r}")
        self.controller = Controller(mission)
        n, m, _ = self.controller.shape
        shape = getattr(env.action_space, "shape", None)
        if shape is None or int(np.prod(shape)) != m:
            raise ValueError(f"the environment's action space has shape {shape}; the plant has {m} inputs")
        env_dt = dt if dt is not None else getattr(env.unwrapped, "dt", None)
        if env_dt is not None and not math.isclose(float(env_dt), self.controller.dt, rel_tol=1e-9, abs_tol=1e-12):
            raise ValueError(f"the environment steps {env_dt} s; the mission's controller assumes dt = {self.controller.dt} s")
        self.mode = mode
        self._state = state if state is not None else (lambda obs: obs)
        self._n = n
        self._t = 0.0
        self._obs: Any = None

    def _measured(self, obs: Any) -> np.ndarray:
        x = np.asarray(self._state(obs), dtype=float).reshape(-1)
        if x.shape != (self._n,):
            raise ValueError(f"the state read from the observation has {x.size} components; the plant has {self._n}")
        return x

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None) -> Tuple[Any, Dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.controller.reset()
        self._t = 0.0
        self._obs = obs
        return obs, info

    def step(self, action: Any) -> Tuple[Any, SupportsFloat, bool, bool, Dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        own = self.controller.step(self._t, self._measured(self._obs))
        proposed = np.asarray(action, dtype=float).reshape(-1)
        verdict = self.controller.admit(proposed) if self.mode == "filter" else {"admitted": False, "reason": "mode 'replace'", "min_dsm": math.nan}
        applied = proposed if verdict["admitted"] else own
        space = self.env.action_space
        out = applied.reshape(space.shape).astype(space.dtype) if space.shape is not None else applied
        obs, reward, terminated, truncated, info = self.env.step(out)
        info = dict(info)
        info["ergc"] = {
            "t": self._t,
            "admitted": bool(verdict["admitted"]),
            "reason": verdict["reason"],
            "applied": applied,
            "proposed": proposed,
            "safe_action": own,
            "dsm": self.controller.dsm,
            "status": self.controller.status,
        }
        self._t += self.controller.dt
        self._obs = obs
        return obs, reward, terminated, truncated, info
