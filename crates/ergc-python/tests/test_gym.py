"""ergc.gym.SafetyFilter (docs/python.md#gymnasium-safety-filter): the docs' example runs, the
filtered run keeps its clearance on the environment's own exact path, the same policy unfiltered
collides, `mode="replace"` is ergc's own run, and bad wrappings are refused."""

import numpy as np
import pytest

import ergc

gymnasium = __import__("gymnasium")  # pinned by ./test.sh; a missing install fails the test

from test_ergc import at_root, docs_block  # noqa: E402, F401 (at_root: the autouse chdir to the root)


def example():
    scope = {"__name__": "docs_python_md", "np": np, "ergc": ergc}
    exec(compile(docs_block("### Gymnasium safety filter"), "docs/python.md", "exec"), scope)
    return scope


def clearance_along(m, path, velocity, applied, dt, points=20):
    """The smallest clearance of the exact held-acceleration path at `points` points per step."""
    worst = np.inf
    s = np.linspace(0.0, dt, points + 1)[1:, None, None]
    p = path[None, :-1] + velocity[None, :-1] * s + 0.5 * applied[None] * s**2
    for o in m.program["obstacles"]:
        c = np.array(o["shape"]["center"])
        worst = min(worst, (np.linalg.norm(p - c, axis=2) - o["shape"]["radius"] - o["inflation"]).min())
    return worst


def rollout(env, policy, steps):
    obs, _ = env.reset(seed=0)
    states, applied = [obs], []
    for _ in range(steps):
        action = policy(obs)
        obs, _, _, _, info = env.step(action)
        applied.append(info["ergc"]["applied"] if "ergc" in info else np.asarray(action))
        states.append(obs)
    return np.array(states), np.array(applied)


def test_the_filter_keeps_the_policy_out_of_the_wall_and_the_bare_policy_hits_it():
    from importlib.metadata import version

    assert version("gymnasium") == "1.4.0"
    scope = example()
    m, env, policy, dt = scope["m"], scope["env"], scope["policy"], 0.01
    admitted = sum(a for _, a in scope["gym_steps"])
    assert 0 < admitted < len(scope["gym_steps"])
    states, applied = rollout(env, policy, 8000)
    assert clearance_along(m, states[:, :2], states[:, 2:], applied, dt) > 0
    bare_states, bare_applied = rollout(scope["PointMass"](dt), policy, 8000)
    assert clearance_along(m, bare_states[:, :2], bare_states[:, 2:], bare_applied, dt) < 0


def test_replace_mode_is_ergcs_own_run_and_satisfies_the_mission():
    scope = example()
    m = scope["m"]
    env = ergc.gym.SafetyFilter(scope["PointMass"](0.01), m, mode="replace")
    states, _ = rollout(env, scope["policy"], 8000)
    times = np.arange(len(states)) * 0.01
    assert ergc.robustness(m, times, {"y0": states[:, 0], "y1": states[:, 1]}) > 0


def test_bad_wrappings_are_refused():
    scope = example()
    m, point_mass = scope["m"], scope["PointMass"]
    with pytest.raises(ValueError, match="dt"):
        ergc.gym.SafetyFilter(point_mass(0.02), m)
    with pytest.raises(ValueError, match="mode"):
        ergc.gym.SafetyFilter(point_mass(0.01), m, mode="shield")
    env = point_mass(0.01)
    env.action_space = gymnasium.spaces.Box(-1.0, 1.0, (3,))
    with pytest.raises(ValueError, match="inputs"):
        ergc.gym.SafetyFilter(env, m)
    with pytest.raises(RuntimeError, match="reset"):
        ergc.gym.SafetyFilter(point_mass(0.01), m).step(np.zeros(2))
    wrapped = ergc.gym.SafetyFilter(point_mass(0.01), m, state=lambda obs: obs[:3])
    wrapped.reset()
    with pytest.raises(ValueError, match="components"):
        wrapped.step(np.zeros(2))


def test_admit_refuses_before_a_step_and_beyond_the_bound():
    c = ergc.Controller(ergc.load("specs/paper/double_integrator.stl"))
    assert c.admit(np.zeros(2))["admitted"] is False
    c.step(0.0, np.zeros(4))
    verdict = c.admit(np.zeros(2))
    assert verdict["admitted"] is True and verdict["reason"] is None and verdict["min_dsm"] > 0
    assert "components" in c.admit(np.zeros(3))["reason"]
