"""ergc's controller in MuJoCo's loop (docs/python.md#in-mujocos-loop): MuJoCo integrates a
planar point mass among the mission's obstacles as geoms; ergc turns MuJoCo's measured state into
the force. Safe by MuJoCo's own contact list and by the clearance of its trace, satisfied by
ergc's monitor on that trace."""

import os

import numpy as np

import ergc

mujoco = __import__("mujoco")  # pinned by ./test.sh; a missing install fails the test

from test_ergc import ROOT, at_root, docs_block  # noqa: E402, F401 (at_root: the autouse chdir to the root)

from mujoco_scene import AGENT_RADIUS, SUBSTEPS, point_mass_xml  # noqa: E402


def test_the_mujoco_example_never_touches_an_obstacle_and_satisfies_the_spec():
    scope = {"__name__": "docs_python_md", "np": np, "ergc": ergc}
    exec(compile(docs_block("### In MuJoCo's loop"), "docs/python.md", "exec"), scope)
    assert mujoco.__version__ == "4.2.0"
    m, fine, path, times = scope["m"], scope["mj_fine"], scope["mj_path"], np.array(scope["mj_times"])
    assert scope["contacts"] == 0, "MuJoCo's contact list stayed empty at every physics step"
    assert len(fine) == SUBSTEPS * 8001 + 1
    # The clearance of MuJoCo's trace at every physics step, the agent's radius included.
    for o in m.program["obstacles"]:
        d = np.linalg.norm(fine - np.array(o["shape"]["center"]), axis=1) - o["shape"]["radius"] - AGENT_RADIUS
        assert d.min() > 0, o["name"]
    assert ergc.robustness(m, times, {"y0": path[:, 0], "y1": path[:, 1]}) > 0
    statuses = [c["status"] for c in scope["ctrl"].conjuncts]
    assert statuses[:2] == ["met", "met"], statuses


def test_the_scene_reports_a_contact_when_the_agent_is_pushed_into_the_wall():
    # The check above can fail: an open-loop force toward the wall's lower circle brings MuJoCo's
    # contact list up within its 10 s.
    m = ergc.load(os.path.join(ROOT, "specs", "paper", "double_integrator.stl"))
    model = mujoco.MjModel.from_xml_string(point_mass_xml(m))
    data = mujoco.MjData(model)
    data.ctrl[:] = [3.0, -0.5]
    touched = None
    for i in range(4000):
        mujoco.mj_step(model, data)
        if data.ncon > 0:
            touched = i
            break
    assert touched is not None
    geom = model.geom(data.contact[0].geom1).name, model.geom(data.contact[0].geom2).name
    assert "agent" in geom and any(g.startswith("wall_") for g in geom), geom
