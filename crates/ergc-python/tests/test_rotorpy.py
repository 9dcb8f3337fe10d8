"""ergc's controller in rotorpy's loop (docs/python.md#in-rotorpys-loop): rotorpy's multirotor,
with motor dynamics and drag, flies the quadrotor mission; ergc turns rotorpy's measured state
into its acceleration command. Safe by the clearance of rotorpy's own trace to every obstacle,
satisfied by ergc's monitor on that trace."""

import numpy as np

import ergc

rotorpy = __import__("rotorpy")  # pinned by ./test.sh; a missing install fails the test

from test_ergc import at_root, docs_block  # noqa: E402, F401 (at_root: the autouse chdir to the root)


def clearance(shape, path):
    """Signed distance of each point of `path` to `shape` (a box or a ball), computed here."""
    if shape["shape"] == "box":
        lo, hi = np.array(shape["lo"]), np.array(shape["hi"])
        outside = np.linalg.norm(np.maximum(lo - path, 0) + np.maximum(path - hi, 0), axis=1)
        inside = np.min(np.minimum(path - lo, hi - path), axis=1)
        return np.where(outside > 0, outside, -inside)
    assert shape["shape"] == "ball", shape
    return np.linalg.norm(path - np.array(shape["center"]), axis=1) - shape["radius"]


def test_rotorpy_flies_the_quadrotor_mission_safe_and_satisfied():
    from importlib.metadata import version

    assert version("rotorpy") == "3.0.0"
    scope = {"__name__": "docs_python_md", "np": np, "ergc": ergc}
    exec(compile(docs_block("### In rotorpy's loop"), "docs/python.md", "exec"), scope)
    m, path = scope["m"], scope["rp_path"]
    assert len(path) == m.program["simulate"]["steps"] + 1
    # The vehicle's own trace keeps the inflated obstacles' clearance at every sample.
    for o in m.program["obstacles"]:
        d = clearance(o["shape"], path) - o["inflation"]
        assert d.min() > 0, (o["name"], d.min())
    assert "dsm_negative" not in scope["rp_status"]
    assert [c["status"] for c in scope["ctrl"].conjuncts] == ["met", "met"]
    assert scope["rp_rho"] > 0


def test_the_clearance_here_sees_a_collision():
    # The check above can fail: a path through the boulder's centre is inside it.
    ball = {"shape": "ball", "center": [5.5, 0.0, 1.2], "radius": 0.6}
    path = np.array([[5.5, 0.0, 1.2], [7.0, 0.0, 1.2]])
    assert clearance(ball, path)[0] == -0.6 and clearance(ball, path)[1] > 0
    box = {"shape": "box", "lo": [2.0, -3.0, 0.0], "hi": [2.6, -0.3, 3.0]}
    assert clearance(box, np.array([[2.3, -1.0, 1.0]]))[0] < 0
