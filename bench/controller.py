"""Per-step latency of `ergc.Controller.step` from Python (run by bench/run.sh after the Rust
benchmarks): the paper mission's controller stepped by a Python loop that integrates the exact
model (`x ← Φ x + Γ g`, outside the timing), every step timed alone with `time.perf_counter_ns`,
over the whole 80 s run (8,001 steps) REPS times; the median and the 90th percentile per step.
Next to it, where installed, the time of one step of the peer simulators the tests put ergc in
the loop of (MuJoCo's `mj_step` on the planar point mass of crates/ergc-python/tests; rotorpy's
`Multirotor.step` over one control period of the quadrotor mission, hovering, as in
docs/python.md#in-rotorpys-loop), timed the same way, so the costs can be compared.
Writes bench/results-controller.md. Environment: BENCH_REPS (default 5).
"""

import datetime
import os
import platform
import sys
import time

import numpy as np

import ergc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = os.path.join(ROOT, "specs", "paper", "double_integrator.stl")
REPS = int(os.environ.get("BENCH_REPS", "5"))


def load():
    try:
        return tuple(round(v, 2) for v in os.getloadavg())
    except OSError:
        return None


def controller_steps():
    m = ergc.load(PAPER)
    pl = m.program["plant"]
    mat = lambda d: np.array(d["data"]).reshape(d["rows"], d["cols"])  # noqa: E731
    phi, gamma = mat(pl["phi"]), mat(pl["gamma"])
    ctrl = ergc.Controller(m)
    dt = ctrl.dt
    steps = m.program["simulate"]["steps"] + 1
    times = []
    for _ in range(REPS):
        ctrl.reset()
        x = np.array(pl["x0"], dtype=float)
        for k in range(steps):
            t0 = time.perf_counter_ns()
            ctrl.step(k * dt, x)
            times.append(time.perf_counter_ns() - t0)
            x = phi @ x + gamma @ ctrl.g
    return np.array(times) * 1e-9, steps


def mujoco_steps():
    try:
        import mujoco
    except ImportError as e:
        return None, f"not installed ({e})"
    sys.path.insert(0, os.path.join(ROOT, "crates", "ergc-python", "tests"))
    try:
        from mujoco_scene import point_mass_xml
    except ImportError as e:
        return None, f"scene not found ({e})"
    m = ergc.load(PAPER)
    model = mujoco.MjModel.from_xml_string(point_mass_xml(m))
    data = mujoco.MjData(model)
    times = []
    for _ in range(REPS):
        mujoco.mj_resetData(model, data)
        for _ in range(8001):
            t0 = time.perf_counter_ns()
            mujoco.mj_step(model, data)
            times.append(time.perf_counter_ns() - t0)
    return np.array(times) * 1e-9, f"mujoco {mujoco.__version__}"


def rotorpy_steps():
    try:
        from rotorpy.vehicles.hummingbird_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
        from importlib.metadata import version
    except ImportError as e:
        return None, f"not installed ({e})"
    dt = 0.01
    hover = np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    start = {"x": np.array([0.0, 0.0, 1.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
             "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    quad = Multirotor(quad_params, initial_state=start, control_abstraction="cmd_acc", aero=True)
    command = {"cmd_acc": np.array([0.0, 0.0, 9.81])}
    times = []
    for _ in range(REPS):
        state = dict(start)
        for _ in range(1000):
            t0 = time.perf_counter_ns()
            state = quad.step(state, command, dt)
            times.append(time.perf_counter_ns() - t0)
    return np.array(times) * 1e-9, f"rotorpy {version('rotorpy')}"


def fmt(s):
    return f"{s * 1e6:.1f} µs"


def main():
    before = load()
    ctrl, steps = controller_steps()
    mj, mj_what = mujoco_steps()
    rp, rp_what = rotorpy_steps()
    after = load()
    rows = [("`ergc.Controller.step` (paper mission, Python loop)", ctrl, f"ergc {ergc.__version__}")]
    if mj is not None:
        rows.append(("MuJoCo `mj_step` (planar point mass, 8 wall geoms)", mj, mj_what))
    lines = [
        "# Controller step from Python",
        "",
        f"Written by bench/controller.py on {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
        f"{platform.machine()}, Python {platform.python_version()}, {REPS} × {steps} steps per row; "
        f"load average (1, 5, 15 min) before {before}, after {after}.",
        "",
        "| step | median | p90 | version |",
        "|---|---:|---:|---|",
    ]
    for name, t, what in rows:
        lines.append(f"| {name} | {fmt(np.median(t))} | {fmt(np.percentile(t, 90))} | {what} |")
    if mj is None:
        lines.append(f"| MuJoCo `mj_step` | — | — | {mj_what} |")
    if rp is not None:
        lines.append(f"| rotorpy `Multirotor.step` (Hummingbird, one 10 ms period, hovering) | {fmt(np.median(rp))} | {fmt(np.percentile(rp, 90))} | {rp_what} |")
    else:
        lines.append(f"| rotorpy `Multirotor.step` | — | — | {rp_what} |")
    text = "\n".join(lines) + "\n"
    open(os.path.join(ROOT, "bench", "results-controller.md"), "w").write(text)
    print(text)


if __name__ == "__main__":
    main()
