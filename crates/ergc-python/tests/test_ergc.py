"""The Python package against the command line: every function on specs/paper/*.stl gives the
numbers `ergc` writes (run by ./test.sh; ERGC_BIN names the release binary)."""

import csv
import glob
import io
import json
import math
import os
import pickle
import subprocess
import threading
import time

import numpy as np
import pytest

import ergc

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
ERGC = os.environ.get("ERGC_BIN", os.path.join(ROOT, "target", "release", "ergc"))


def paper_specs():
    return sorted(os.path.relpath(p, ROOT) for p in glob.glob(os.path.join(ROOT, "specs", "paper", "*.stl")))


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    # Paths as the CLI is given them, so that diagnostics name the same file.
    monkeypatch.chdir(ROOT)


def cli(*args, env=None, check=True):
    out = subprocess.run([ERGC, *args], capture_output=True, text=True, env=env)
    if check and out.returncode not in (0, 3):
        raise AssertionError(f"ergc {' '.join(args)} exited {out.returncode}: {out.stderr}")
    return out


def read_csv(path_or_text, text=False):
    rows = list(csv.reader(io.StringIO(path_or_text) if text else open(path_or_text, newline="")))
    header, body = rows[0], rows[1:]
    return {name: [r[i] for r in body] for i, name in enumerate(header)}


def same_number(cell, value):
    """A CSV cell (ergc's number rule: shortest round trip, nan/inf, empty = absent) equals a value."""
    if cell == "":
        return isinstance(value, float) and math.isnan(value) or value in (False, -1)
    if cell in ("true", "false"):
        return bool(value) == (cell == "true")
    x = float(cell)
    return (math.isnan(x) and math.isnan(value)) or x == value


def without_timing(report):
    report = dict(report)
    report.pop("timing", None)
    return report


# --- load -------------------------------------------------------------------------------------


@pytest.mark.parametrize("spec", paper_specs())
def test_load_gives_the_program_of_ergc_compile(spec):
    m = ergc.load(spec)
    out = cli("compile", spec, "--emit", "json")
    assert m.program == json.loads(out.stdout)
    assert m.name == os.path.splitext(os.path.basename(spec))[0]
    assert pickle.loads(pickle.dumps(m)).program == m.program


def error_specs():
    out = []
    for p in sorted(glob.glob(os.path.join(ROOT, "specs", "errors", "E*.stl"))):
        out.append(os.path.relpath(p, ROOT))
    return out


@pytest.mark.parametrize("spec", error_specs())
def test_check_error_carries_the_diagnostics_of_ergc_check(spec):
    # `// param: NAME=VALUE` header lines are overrides (as tests/specs.rs reads them).
    params = {}
    for line in open(os.path.join(ROOT, spec), encoding="utf-8", errors="replace"):
        if line.startswith("// param:"):
            name, value = line.split(":", 1)[1].strip().split("=")
            params[name.strip()] = float(value)
    flags = [a for k, v in params.items() for a in ("--param", f"{k}={v!r}")]
    out = cli("check", "--message-format", "json", spec, *flags, check=False)
    expected = [json.loads(line) for line in out.stderr.splitlines() if line.strip()]
    with pytest.raises(ergc.CheckError) as e:
        ergc.load(spec, params=params)
    got = e.value.diagnostics
    if any(d["severity"] == "error" for d in expected):
        assert got == expected
    else:
        # The front end accepted it; the compiler's errors follow its warnings, as `ergc compile` prints them.
        compile_out = cli("compile", "--message-format", "json", spec, *flags, check=False)
        assert got == [json.loads(line) for line in compile_out.stderr.splitlines() if line.strip()]
    assert all(d["code"] in str(e.value) for d in got if d["severity"] == "error")


def test_params_override_and_unknown_params_are_e0216():
    m = ergc.load("specs/paper/double_integrator.stl", params={"gap": 0.9})
    assert m.params["gap"] == 0.9
    assert m.program == json.loads(cli("compile", "specs/paper/double_integrator.stl", "--emit", "json", "--param", "gap=0.9").stdout)
    with pytest.raises(ergc.CheckError) as e:
        ergc.load("specs/paper/double_integrator.stl", params={"nope": 1.0})
    assert [d["code"] for d in e.value.diagnostics] == ["E0216"]


# --- simulate ---------------------------------------------------------------------------------


@pytest.mark.parametrize("spec", paper_specs())
def test_simulate_gives_report_json_and_trace_csv(spec, tmp_path):
    m = ergc.load(spec)
    run = ergc.simulate(m)
    cli("simulate", spec, "--out", str(tmp_path), "--force")
    report = json.load(open(tmp_path / "report.json"))
    assert without_timing(run.report) == without_timing(report)
    assert (run.safe, run.satisfied) == (report["verdict"]["safe"], report["verdict"]["satisfied"])
    assert run.robustness == report["agent"]["robustness"]
    assert run.conjuncts == report["agent"]["conjuncts"]
    trace = read_csv(str(tmp_path / "trace.csv"))
    assert list(run.trace) == list(trace)
    for name, cells in trace.items():
        col = run.trace[name]
        assert len(col) == len(cells), name
        if col.dtype.kind in "fi":
            assert all(same_number(c, float(v)) for c, v in zip(cells, col)), name
        else:
            assert list(col) == cells, name


def test_plan_is_the_programs_guide_and_stages_as_arrays():
    # The slalom: a tangent-graph route round three pylons, followed by the guide.
    m = ergc.load("specs/examples/slalom.stl")
    plan, prog = m.plan, m.program
    guide, stages = prog["guide"], prog["construction"]["stages"]
    assert plan.t.shape == (len(guide["t"]),) and plan.g.shape == (len(guide["t"]), 2)
    np.testing.assert_array_equal(plan.t, guide["t"])
    np.testing.assert_array_equal(plan.g, np.array(guide["g"]))
    np.testing.assert_array_equal(plan.waypoints, np.array([s["target"] for s in stages]))
    np.testing.assert_array_equal(plan.waypoint_t, [s["t_star"] for s in stages])
    assert plan.tasks == [s["task"] for s in stages]
    np.testing.assert_array_equal(plan.routes[0], np.array(stages[0]["route"]["points"]))
    # g_nom keeps out of every pylon (the route's clearance is 0.5 m).
    for o in prog["obstacles"]:
        lo, hi = np.array(o["shape"]["lo"]), np.array(o["shape"]["hi"])
        outside = np.linalg.norm(np.maximum(np.maximum(lo - plan.g, plan.g - hi), 0.0), axis=1)
        assert outside.min() > 0.4, o["name"]
    assert "waypoints" in repr(plan)
    # The ERG run is guided by it; the HOCBF baseline is not.
    run = ergc.simulate(m)
    np.testing.assert_array_equal(run.plan.g, plan.g)
    assert ergc.simulate(ergc.load("specs/paper/narrow_passage.stl"), controller="hocbf").plan is None
    # Without a guide (a straight pull to a dock chosen at compile time) only the waypoint is planned.
    dock = ergc.load("specs/examples/either_dock.stl").plan
    assert dock.t.shape == (0,) and dock.g.shape == (0, 2) and dock.routes[0].shape == (0, 2)
    assert dock.waypoints.shape == (1, 2)


def test_simulate_hocbf_equals_the_cli(tmp_path):
    spec = "specs/paper/narrow_passage.stl"
    run = ergc.simulate(ergc.load(spec), controller="hocbf")
    cli("simulate", spec, "--controller", "hocbf", "--out", str(tmp_path), "--force")
    assert without_timing(run.report) == without_timing(json.load(open(tmp_path / "report.json")))
    assert run.controller == "hocbf"


# --- robustness -------------------------------------------------------------------------------


@pytest.mark.parametrize("spec", paper_specs())
def test_robustness_of_a_mission_equals_ergc_monitor(spec, tmp_path):
    cli("simulate", spec, "--out", str(tmp_path), "--force")
    trace = str(tmp_path / "trace.csv")
    expected = json.loads(cli("monitor", spec, "--trace", trace, "--format", "json").stdout)["robustness"]
    cols = np.genfromtxt(trace, delimiter=",", names=True, dtype=None, encoding="utf-8")
    signals = {n: np.asarray(cols[n], dtype=float) for n in ("y0", "y1", "y2") if n in cols.dtype.names}
    rho = ergc.robustness(ergc.load(spec), cols["t"], signals)
    assert rho == expected


def test_robustness_of_a_formula_equals_ergc_monitor(tmp_path):
    formula = "G[0, 10] F[0, 2] (a > 0) & (b < 1 U[0, 5] a >= 2)"
    spec = tmp_path / "f.stl"
    spec.write_text(f"signal a, b\nspec {formula}\n")
    trace = "specs/traces/monitor_only.csv"
    out = json.loads(cli("monitor", str(spec), "--trace", trace, "--format", "json").stdout)
    data = np.genfromtxt(trace, delimiter=",", names=True)
    rho = ergc.robustness(formula, data["t"], {"a": data["a"], "b": data["b"]})
    assert rho == out["robustness"]
    sig = ergc.robustness(formula, data["t"], {"a": data["a"], "b": data["b"]}, signal=True)
    assert sig.shape == data["t"].shape and sig[0] == rho
    signal_csv = cli("monitor", str(spec), "--trace", trace, "--signal").stdout
    table = signal_csv[signal_csv.index("t,robustness,satisfied\n"):]
    assert [float(r[1]) for r in list(csv.reader(io.StringIO(table)))[1:]] == list(sig)


def test_robustness_refuses_nan_wrong_length_and_time_going_back():
    t = np.linspace(0, 1, 11)
    x = np.ones(11)
    assert ergc.robustness("G[0, 1](x > 0.5)", t, {"x": x}) == 0.5
    with pytest.raises(ValueError, match="not finite"):
        ergc.robustness("G[0, 1](x > 0.5)", t, {"x": np.where(t > 0.5, np.nan, 1.0)})
    with pytest.raises(ValueError, match="10 samples, t has 11"):
        ergc.robustness("G[0, 1](x > 0.5)", t, {"x": x[:10]})
    with pytest.raises(ValueError, match="increase strictly"):
        ergc.robustness("G[0, 1](x > 0.5)", t[::-1], {"x": x})
    with pytest.raises(ValueError, match="not finite"):
        ergc.robustness("G[0, 1](x > 0.5)", np.append(t[:-1], np.inf), {"x": x})
    with pytest.raises(ValueError, match="no column"):
        ergc.robustness(ergc.load("specs/paper/double_integrator.stl"), t, {"x": x})
    with pytest.raises(ergc.CheckError) as e:
        ergc.robustness("G[0, 1](z > 0.5)", t, {"x": x})
    assert "E0201" in [d["code"] for d in e.value.diagnostics]
    # A strided view is read as it is, not refused.
    assert ergc.robustness("G[0, 1](x > 0.5)", np.linspace(0, 2, 21)[::2], {"x": np.ones(22)[::2]}) == 0.5


def test_robustness_in_rtamt_semantics_equals_ergc_monitor_semantics_rtamt(tmp_path):
    formula = "(a > 0) until[0:3] (b < 1)"
    spec = tmp_path / "u.stl"
    spec.write_text(f"signal a, b\nspec {formula}\n")
    trace = "specs/traces/monitor_only.csv"
    data = np.genfromtxt(trace, delimiter=",", names=True)
    for semantics in ("ergc", "rtamt"):
        out = json.loads(cli("monitor", str(spec), "--trace", trace, "--format", "json", "--semantics", semantics).stdout)
        rho = ergc.robustness(formula, data["t"], {"a": data["a"], "b": data["b"]}, semantics=semantics)
        assert rho == out["robustness"]
    with pytest.raises(ValueError, match="semantics must be"):
        ergc.robustness(formula, data["t"], {"a": data["a"], "b": data["b"]}, semantics="stlrom")


@pytest.mark.parametrize("origin, unit", [(0.0, 1.0), (1.7e9, 1.0), (1.7e18, 1e9)])
def test_windows_at_epoch_times_are_as_wide_as_at_zero(origin, unit):
    # F[0, 0.1 s] (x > 0), the only x > 0 sample 1.5 s after the first: violated at any clock
    # origin, in Unix seconds and nanoseconds (docs/semantics.md#time).
    formula = f"F[0, {0.1 * unit:.0f}] (x > 0)" if unit > 1 else "F[0, 0.1] (x > 0)"
    t = origin + np.array([0.0, 1.0, 1.5]) * unit
    x = np.array([-1.0, -1.0, 1.0])
    for semantics in ("ergc", "rtamt"):
        assert ergc.robustness(formula, t, {"x": x}, semantics=semantics) == -1.0
        m = ergc.Monitor(formula, ["x"], semantics=semantics)
        finals = [m.update(float(t[k]), x=float(x[k])) for k in range(3)] + [m.finish()["verdicts"]]
        verdicts = {int(s): (r, bool(v)) for out in finals for s, r, v in zip(out["sample"], out["robustness"], out["satisfied"])}
        assert verdicts[0] == (-1.0, False)


# --- the streaming monitor --------------------------------------------------------------------

MONITOR_FORMULAS = [
    "G[0, 2](a > 0) & F[0.5, 1.5](b < 1)",
    "(a > 0) U[0, 3] (b < 1)",
    "H[0, 1](a > -1) | O[0.2, 0.8](b > 2)",
    "F[0, 1] G[0, 0.5](abs(a) < 2)",
]


@pytest.mark.parametrize("formula", MONITOR_FORMULAS)
def test_monitor_sample_by_sample_equals_the_offline_signal(formula):
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.05, 0.3, 60))
    a, b = rng.normal(0, 1.5, 60), rng.normal(1, 1.5, 60)
    offline = ergc.robustness(formula, t, {"a": a, "b": b}, signal=True)
    m = ergc.Monitor(formula, ["a", "b"])
    seen, pending = {}, []
    for k in range(len(t)):
        out = m.update(float(t[k]), a=float(a[k]), b=float(b[k]))
        for s, r in zip(out["sample"], out["robustness"]):
            assert s not in seen
            seen[int(s)] = r
        bounds = m.bounds()
        for s, lo, hi in zip(bounds["sample"], bounds["lower"], bounds["upper"]):
            assert s not in seen and s <= k and lo <= hi
            pending.append((int(s), lo, hi))
    out = m.finish()["verdicts"]
    seen.update({int(s): r for s, r in zip(out["sample"], out["robustness"])})
    assert [seen[k] for k in range(len(t))] == list(offline)
    # Every pending interval held the value the sample finally got.
    assert all(lo <= offline[s] <= hi for s, lo, hi in pending)
    assert m.finished and m.samples == len(t)


def test_monitor_batches_reset_and_subformulas():
    t = np.linspace(0, 5, 51)
    x = np.sin(t)
    formula = "G[0, 1](x > -0.5) & F[0, 2](x > 0.9)"
    offline = ergc.robustness(formula, t, {"x": x}, signal=True)
    m = ergc.Monitor(formula, ["x"], subformulas=True)
    assert m.outputs[0] == formula and "x > -0.5" in m.outputs and "G[0, 1](x > -0.5)" in m.outputs
    first = m.update(t[:20], x=x[:20])
    rest = m.update(t[20:], x=x[20:])
    end = m.finish()["verdicts"]
    root = np.concatenate([d["robustness"][d["output"] == 0] for d in (first, rest, end)])
    assert list(root) == list(offline)
    sub = m.outputs.index("x > -0.5")
    pred = np.concatenate([d["robustness"][d["output"] == sub] for d in (first, rest, end)])
    assert np.array_equal(pred, x + 0.5)
    m.reset()
    assert m.samples == 0 and not m.finished
    again = m.update(t, x=x)
    again_end = m.finish()["verdicts"]
    root2 = np.concatenate([d["robustness"][d["output"] == 0] for d in (again, again_end)])
    assert list(root2) == list(offline)


def test_monitor_of_a_mission_reads_trace_csv_columns(tmp_path):
    spec = "specs/paper/double_integrator.stl"
    cli("simulate", spec, "--out", str(tmp_path), "--force")
    cols = np.genfromtxt(str(tmp_path / "trace.csv"), delimiter=",", names=True, dtype=None, encoding="utf-8")
    mission = ergc.load(spec)
    m = ergc.Monitor(mission)
    given = {n: np.asarray(cols[n], dtype=float) for n in ("y0", "y1") if n in cols.dtype.names}
    m.update(cols["t"], **given)
    out = m.finish()["verdicts"]
    first = out["robustness"][(out["output"] == 0) & (out["sample"] == 0)]
    assert list(first) == [ergc.robustness(mission, cols["t"], given)]


def test_monitor_finish_returns_the_whole_result():
    # The first sample's verdict becomes final early (G[0, 1] needs 1 s of samples): finish()
    # still returns it, with the spec's satisfaction, the sample count and the last verdicts.
    t = np.linspace(0, 5, 51)
    x = np.sin(t)
    formula = "G[0, 1](x > -0.5) & F[0, 2](x > 0.9)"
    m = ergc.Monitor(formula, ["x"])
    early = m.update(t, x=x)
    assert 0 in list(early["sample"]), "the first verdict was final before finish()"
    end = m.finish()
    assert end["robustness"] == ergc.robustness(formula, t, {"x": x})
    assert end["satisfied"] == (end["robustness"] > 0)
    assert end["samples"] == len(t)
    rest = end["verdicts"]
    assert len(rest["sample"]) > 0 and 0 not in list(rest["sample"])
    empty = ergc.Monitor(formula, ["x"]).finish()
    assert np.isnan(empty["robustness"]) and empty["satisfied"] is None and empty["samples"] == 0


def test_robustness_of_region_atoms_with_inline_regions_or_a_mission(tmp_path):
    # The paper mission's trace, its goal regions read inline or from the mission itself.
    spec = "specs/paper/double_integrator.stl"
    cli("simulate", spec, "--out", str(tmp_path), "--force")
    cols = np.genfromtxt(str(tmp_path / "trace.csv"), delimiter=",", names=True, dtype=None, encoding="utf-8")
    t, sig = cols["t"], {"x": np.asarray(cols["y0"], dtype=float), "y": np.asarray(cols["y1"], dtype=float)}
    mission = ergc.load(spec)
    formula = "F[5, 30] in(goal1) & F[30, 80] in(goal2) & G[0, 80] in(arena)"
    whole = ergc.robustness(mission, t, sig)
    assert ergc.robustness(formula, t, sig, regions=mission) == whole
    inline = {"goal1": "circle((5.5, 2.0), 0.5)", "goal2": "circle((8.0, -1.5), 0.5)", "arena": "circle((4.0, 1.5), 7.0)"}
    assert ergc.robustness(formula, t, sig, regions=inline) == whole
    # By hand: the distance to goal1's boundary at the closest sample, within its window.
    d = 0.5 - np.hypot(sig["x"] - 5.5, sig["y"] - 2.0)
    window = (t >= 5) & (t <= 30)
    assert ergc.robustness("F[5, 30] in(goal1)", t, sig, regions=inline) == pytest.approx(d[window].max(), abs=1e-12)
    sig_rho = ergc.robustness("G[0, 80] !in(goal2)", t, sig, regions=mission, signal=True)
    assert sig_rho.shape == t.shape
    # An obstacle of the mission is a region for out(…); a misspelled region is E0201.
    assert ergc.robustness("G[0, 80] out(wall_up0)", t, sig, regions=mission) > 0
    with pytest.raises(ergc.CheckError) as e:
        ergc.robustness("F[0, 80] in(goal3)", t, sig, regions=inline)
    assert "E0201" in [d["code"] for d in e.value.diagnostics]
    with pytest.raises(TypeError, match="regions"):
        ergc.robustness(formula, t, sig, regions=[1, 2])
    with pytest.raises(TypeError, match="own regions"):
        ergc.robustness(mission, t, sig, regions=inline)


def test_simulate_carries_the_compile_warnings_as_diagnostics():
    m = ergc.load("specs/errors/W0311-unreachable-deadline.stl")
    run = ergc.simulate(m)
    codes = [d["code"] for d in run.diagnostics]
    assert codes == ["W0311"], codes
    d = run.diagnostics[0]
    # Where the spec's header says: `// expect: W0311 @ LINE:COL`.
    text = open(os.path.join(ROOT, "specs/errors/W0311-unreachable-deadline.stl")).read()
    at = next(l for l in text.splitlines() if l.startswith("// expect: W0311 @ ")).split("@ ")[1].strip()
    line, column = (int(v) for v in at.split(":"))
    assert d["severity"] == "warning" and d["start"] == {"line": line, "column": column} and d["help"]
    assert d == m.warnings[0], "the same diagnostic as Mission.warnings"
    assert [e["code"] for e in run.report["compile_events"]] == ["W0311"]
    assert ergc.simulate(ergc.load("specs/paper/double_integrator.stl")).diagnostics == []


def test_monitor_refuses_bad_samples_and_keeps_its_state():
    m = ergc.Monitor("G[0, 1](x > 0)", ["x"])
    m.update(0.0, x=1.0)
    with pytest.raises(ValueError, match="increase strictly"):
        m.update(0.0, x=1.0)
    with pytest.raises(ValueError, match="not finite"):
        m.update(0.5, x=float("nan"))
    with pytest.raises(ValueError, match="no value for signal"):
        m.update(0.5)
    with pytest.raises(ValueError, match="no signal"):
        m.update(0.5, x=1.0, y=2.0)
    with pytest.raises(ValueError, match="sample 1 of the batch"):
        m.update(np.array([0.5, 0.4]), x=np.array([1.0, 1.0]))
    assert m.samples == 2  # the batch's first sample was taken
    with pytest.raises(ValueError, match="has 1 samples, t has 2"):
        m.update(np.array([0.6, 0.7]), x=np.array([1.0]))
    m.finish()
    with pytest.raises(ValueError, match="reset"):
        m.update(2.0, x=1.0)
    with pytest.raises(ergc.CheckError) as e:
        ergc.Monitor("G[0, 1](z > 0)", ["x"])
    assert "E0201" in [d["code"] for d in e.value.diagnostics]
    with pytest.raises(TypeError, match="needs its signals"):
        ergc.Monitor("G[0, 1](x > 0)")


# --- the controller in the caller's loop --------------------------------------------------------


def docs_block(heading):
    """The first python block under `heading` in docs/python.md."""
    text = open(os.path.join(ROOT, "docs", "python.md")).read()
    return text[text.index(heading) :].split("```python\n", 1)[1].split("```", 1)[0]


def test_the_closed_loop_example_is_safe_and_satisfied_on_its_own_trace():
    scope = {"__name__": "docs_python_md"}
    exec(compile(docs_block("## Controller: ergc"), "docs/python.md", "exec"), scope)
    path, fine, times, m = scope["path"], scope["fine"], np.array(scope["times"]), scope["m"]
    # Safety from the user's own trace, at every RK4 sub-step, against every obstacle.
    assert len(fine) == 4 * 8001 + 1
    for o in m.program["obstacles"]:
        assert o["shape"]["shape"] == "ball"
        d = np.linalg.norm(fine - np.array(o["shape"]["center"]), axis=1) - o["shape"]["radius"]
        assert d.min() > 0, o["name"]
    # Satisfaction by ergc's monitor on the user's samples (the same as the streaming monitor's).
    rho = ergc.robustness(m, times, {"y0": path[:, 0], "y1": path[:, 1]})
    assert rho > 0 and rho == scope["rho"]
    mon = ergc.Monitor(m)
    first = mon.update(times, y0=path[:, 0], y1=path[:, 1])
    end = mon.finish()
    outs = [first, end["verdicts"]]
    samples = np.concatenate([o["sample"] for o in outs])
    at0 = np.concatenate([o["robustness"] for o in outs])[samples == 0]
    assert list(at0) == [rho] and end["robustness"] == rho
    ctrl = scope["ctrl"]
    assert [c["status"] for c in ctrl.conjuncts][:2] == ["met", "met"]
    assert all(e["code"] != "E0501" for e in ctrl.events)


def test_a_loop_on_the_exact_model_is_simulate_sample_for_sample():
    m = ergc.load("specs/paper/double_integrator.stl")
    run = ergc.simulate(m)
    tr = run.trace
    pl = m.program["plant"]
    mat = lambda d: np.array(d["data"]).reshape(d["rows"], d["cols"])  # noqa: E731
    phi, gamma = mat(pl["phi"]), mat(pl["gamma"])
    ctrl = ergc.Controller(m)
    assert ctrl.dt == m.program["simulate"]["dt"] and ctrl.shape == (4, 2, 2) and ctrl.status == "idle"
    x = np.array(pl["x0"], dtype=float)
    for k in range(len(tr["t"])):
        u = ctrl.step(float(tr["t"][k]), x)
        assert ctrl.dsm == tr["dsm"][k] and list(u) == [tr["u0"][k], tr["u1"][k]], k
        assert list(ctrl.g) == [tr["g0"][k], tr["g1"][k]], k
        assert list(ctrl.active).count(True) == tr["active_tasks"][k], k
        x = phi @ x + gamma @ ctrl.g
    assert ctrl.status == "nominal"


def test_a_measured_state_off_the_model_holds_the_governor():
    m = ergc.load("specs/paper/double_integrator.stl")
    ctrl = ergc.Controller(m)
    for k in range(20):
        ctrl.step(k * ctrl.dt, np.zeros(4))
    g = ctrl.g_next
    u = ctrl.step(20 * ctrl.dt, [0.0, 0.0, 30.0, 0.0])   # pushed toward the wall at 30 m/s
    assert ctrl.dsm < 0 and ctrl.status == "dsm_negative"
    assert list(ctrl.g) == list(g) and list(ctrl.g_next) == list(g), "the governor holds"
    assert list(ctrl.feedback([0.0, 0.0, 30.0, 0.0])) == list(u)
    (e,) = [e for e in ctrl.events if e["code"] == "E0501"]
    assert e["kind"] == "dsm_negative" and e["count"] == 1 and e["worst"] == ctrl.dsm
    with pytest.raises(ValueError, match="3 components"):
        ctrl.step(21 * ctrl.dt, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="earlier"):
        ctrl.step(0.0, np.zeros(4))
    with pytest.raises(RuntimeError, match="E0504"):
        ctrl.step(21 * ctrl.dt, [float("nan"), 0.0, 0.0, 0.0])
    ctrl.reset()
    assert ctrl.events == [] and ctrl.status == "idle" and math.isnan(ctrl.dsm)
    assert list(ctrl.step(0.0, np.zeros(4))) == list(ergc.Controller(m).step(0.0, np.zeros(4)))


def test_the_clearance_to_every_obstacle_on_a_large_map():
    # 80 discs (more than the 64 whose clearance a step computes): `clearance` still has one
    # entry per obstacle, each the disc's signed distance from the measured output.
    discs = [((3.0 + 0.5 * (k % 10), -6.0 + 1.5 * (k // 10)), 0.2) for k in range(80)]
    text = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n"
    text += "".join(f"obstacle d{k} = circle(({c[0]}, {c[1]}), {r})\n" for k, (c, r) in enumerate(discs))
    text += "region goal = circle((1, 1), 0.5)\nspec F[0, 10] in(goal)\n"
    ctrl = ergc.Controller(ergc.loads(text))
    assert len(ctrl.clearance) == 0, "nothing measured before the first step"
    x = np.array([0.3, -0.2, 0.0, 0.0])
    ctrl.step(0.0, x)
    expected = [math.hypot(x[0] - c[0], x[1] - c[1]) - r for c, r in discs]
    assert len(ctrl.clearance) == 80
    assert np.allclose(ctrl.clearance, expected, rtol=0, atol=1e-12)


# --- sweep ------------------------------------------------------------------------------------

GRID = ["--param", "gap=0.4,0.9"]


def test_sweep_equals_ergc_sweep(tmp_path):
    spec = "specs/paper/narrow_passage.stl"
    cli("sweep", spec, *GRID, "--out", str(tmp_path / "one"))
    expected = open(tmp_path / "one" / "sweep.csv").read()
    m = ergc.load(spec)
    assert ergc.sweep_csv(m, {"gap": [0.4, 0.9]}) == expected
    table = ergc.sweep(m, {"gap": np.array([0.4, 0.9])})
    cells = read_csv(expected, text=True)
    assert list(table) == list(cells)
    for name, col in table.items():
        if col.dtype.kind in "fib":
            assert all(same_number(c, v) for c, v in zip(cells[name], col.tolist())), name
        else:
            assert list(col) == cells[name], name


def test_sweep_shards_merge_to_the_whole_sweep(tmp_path):
    spec = "specs/paper/narrow_passage.stl"
    cli("sweep", spec, *GRID, "--out", str(tmp_path / "one"))
    expected = open(tmp_path / "one" / "sweep.csv").read()
    m = ergc.load(spec)
    shards = [ergc.sweep_csv(m, {"gap": [0.4, 0.9]}, shard=(i, 3)) for i in range(3)]
    assert all(s.startswith("# ergc sweep shard ") for s in shards)
    assert ergc.merge_sweeps(shards[::-1]) == expected
    with pytest.raises(ergc.CheckError) as e:
        ergc.merge_sweeps(shards[:2])
    assert [d["code"] for d in e.value.diagnostics] == ["E0703"]
    with pytest.raises(ergc.CheckError) as e:
        ergc.merge_sweeps(shards + shards[1:2])
    assert [d["code"] for d in e.value.diagnostics] == ["E0704"]
    # A shard made by the CLI merges with the Python ones.
    cli("sweep", spec, *GRID, "--shard", "1/3", "--out", str(tmp_path / "s1"))
    assert ergc.merge_sweeps([shards[0], open(tmp_path / "s1" / "sweep.csv").read(), shards[2]]) == expected


def test_shard_auto_reads_slurm_variables(monkeypatch):
    m = ergc.load("specs/paper/narrow_passage.stl")
    whole = ergc.sweep_csv(m, {"gap": [0.4, 0.9]}, controller="erg")
    parts = []
    for task in (1, 2):  # a 1-based array, --array=1-2
        monkeypatch.setenv("SLURM_ARRAY_TASK_ID", str(task))
        monkeypatch.setenv("SLURM_ARRAY_TASK_MIN", "1")
        monkeypatch.setenv("SLURM_ARRAY_TASK_MAX", "2")
        monkeypatch.setenv("SLURM_ARRAY_TASK_COUNT", "2")
        parts.append(ergc.sweep_csv(m, {"gap": [0.4, 0.9]}, controller="erg", shard="auto"))
    assert parts[0].startswith("# ergc sweep shard 0/2") and parts[1].startswith("# ergc sweep shard 1/2")
    assert ergc.merge_sweeps(parts) == whole
    monkeypatch.delenv("SLURM_ARRAY_TASK_ID")
    with pytest.raises(ValueError, match="E0705"):
        ergc.sweep(m, {"gap": [0.4]}, shard="auto")


def test_sweep_refuses_bad_grids():
    m = ergc.load("specs/paper/narrow_passage.stl")
    with pytest.raises(ValueError, match="not a `param`"):
        ergc.sweep(m, {"nope": [1.0]})
    with pytest.raises(ValueError, match="not finite"):
        ergc.sweep(m, {"gap": [np.nan]})
    with pytest.raises(ValueError, match="0 <= i < n"):
        ergc.sweep(m, {"gap": [0.4]}, shard=(3, 3))
    with pytest.raises(ValueError, match="without params="):
        ergc.sweep(ergc.load("specs/paper/narrow_passage.stl", params={"r": 0.7}), {"gap": [0.4]})


def test_a_long_sweep_releases_the_gil_and_stops_on_ctrl_c():
    import _thread

    m = ergc.load("specs/paper/double_integrator.stl")
    grid = {"gap": np.linspace(0.3, 1.5, 200)}
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.01)

    ticker = threading.Thread(target=tick)
    ticker.start()
    threading.Timer(1.0, _thread.interrupt_main).start()
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        ergc.sweep(m, grid, controller="erg", threads=1)
    elapsed = time.perf_counter() - start
    stop.set()
    ticker.join()
    # The other thread ran during the sweep (the GIL was released) ...
    assert len([t for t in ticks if start < t < start + elapsed]) > 20
    # ... and the interrupt stopped it long before its 200 runs (≈ 0.1 s or more each).
    assert elapsed < 10, elapsed


# --- tune -------------------------------------------------------------------------------------


def test_tune_equals_ergc_tune(tmp_path):
    spec = "specs/paper/double_integrator.stl"
    res = ergc.tune(ergc.load(spec), iterations=2)
    cli("tune", spec, "--iterations", "2", "--out", str(tmp_path), "--force")
    cells = read_csv(str(tmp_path / "tune.csv"))
    cols = res["columns"]
    assert list(cols) == list(cells)
    for name, col in cols.items():
        assert all(same_number(c, v) for c, v in zip(cells[name], col.tolist())), name
    assert res["names"] == ["kp", "kd"]
    assert res["theta"].shape == (len(cells["iteration"]), 2)
    assert list(res["loss"]) == [float(c) for c in cells["loss"]]


def test_tune_line_search_equals_the_cli_flag(tmp_path):
    # boulder_field: plain descent raises the loss at iteration 12 (docs/results-tune.md), the
    # line search never does.
    spec = "specs/examples/boulder_field.stl"
    searched = ergc.tune(ergc.load(spec), iterations=12)
    plain = ergc.tune(ergc.load(spec), iterations=12, line_search=False)
    assert all(b < a for a, b in zip(searched["loss"], searched["loss"][1:]))
    assert any(b >= a for a, b in zip(plain["loss"], plain["loss"][1:]))
    cli("tune", spec, "--iterations", "12", "--no-line-search", "--out", str(tmp_path), "--force")
    cells = read_csv(str(tmp_path / "tune.csv"))
    assert list(plain["loss"]) == [float(c) for c in cells["loss"]]


# --- the Dask example -------------------------------------------------------------------------


def test_dask_example_is_byte_identical_to_one_machine(tmp_path):
    import sys

    sys.path.insert(0, os.path.join(ROOT, "crates", "ergc-python", "examples"))
    import dask_sweep

    spec = "specs/paper/narrow_passage.stl"
    merged = dask_sweep.main(spec, {"gap": [0.4, 0.6, 0.9]}, shards=3, workers=2)
    cli("sweep", spec, "--param", "gap=0.4,0.6,0.9", "--out", str(tmp_path / "one"))
    assert merged.encode() == open(tmp_path / "one" / "sweep.csv", "rb").read()


# --- the stubs --------------------------------------------------------------------------------


def test_the_wheel_ships_stubs_and_py_typed():
    here = os.path.dirname(ergc.__file__)
    assert os.path.exists(os.path.join(here, "py.typed")) and os.path.exists(os.path.join(here, "__init__.pyi")), os.listdir(here)


def test_docs_python_md_examples_run(capsys):
    text = open(os.path.join(ROOT, "docs", "python.md")).read()
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    assert len(blocks) >= 7
    scope = {"__name__": "docs_python_md"}
    for block in blocks:
        exec(compile(block, "docs/python.md", "exec"), scope)


def test_stubs_pass_stubtest():
    import sys

    allowlist = os.path.join(os.path.dirname(__file__), "stubtest-allowlist.txt")
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "ergc", "--allowlist", allowlist], capture_output=True, text=True, cwd=os.path.dirname(__file__)
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_a_long_robustness_call_releases_the_gil():
    # 4 million samples, a nested formula: a call of about a second, during which another
    # Python thread must keep running (it ran at about 1 % speed while the GIL was held).
    n = 4_000_000
    t = np.arange(n) * 0.01
    a = np.sin(t)
    formula = "G[0, 5] F[0, 2] (a > -0.5) & F[0, 3] G[0, 1] (a < 2)"
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.005)

    ticker = threading.Thread(target=tick)
    ticker.start()
    time.sleep(0.05)
    start = time.perf_counter()
    rho = ergc.robustness(formula, t, {"a": a}, signal=True)
    elapsed = time.perf_counter() - start
    stop.set()
    ticker.join()
    assert rho.shape == t.shape
    during = len([x for x in ticks if start < x < start + elapsed])
    # At 5 ms per tick the thread would tick elapsed / 5 ms times; ask for a third of that.
    assert during >= max(3, elapsed / 0.005 / 3), (during, elapsed)


def test_masked_and_complex_arrays_are_refused_not_read_lossily():
    t = np.linspace(0, 1, 11)
    x = np.ones(11)
    masked = np.ma.masked_array(np.where(t > 0.5, -5.0, 1.0), mask=t > 0.5)
    with pytest.raises(TypeError, match="masked array"):
        ergc.robustness("G[0, 1](x > 0.5)", t, {"x": masked})
    with pytest.raises(TypeError, match="complex"):
        ergc.robustness("G[0, 1](x > 0.5)", t, {"x": x + 1j})
    with pytest.raises(TypeError, match="masked array"):
        ergc.robustness("G[0, 1](x > 0.5)", np.ma.masked_array(t), {"x": x})
    m = ergc.Monitor("G[0, 1](x > 0.5)", ["x"])
    with pytest.raises(TypeError, match="complex"):
        m.update(t, x=x + 1j)
    assert ergc.robustness("G[0, 1](x > 0.5)", t, {"x": x}) == 0.5


def test_perturb_equals_ergc_simulate_perturb(tmp_path):
    spec = "specs/paper/double_integrator.stl"
    cli("simulate", spec, "--perturb", "6", "--seed", "3", "--out", str(tmp_path / "p"))
    expected = open(tmp_path / "p" / "perturb.csv").read()
    m = ergc.load(spec)
    r = ergc.perturb(m, 6, seed=3)
    assert r["csv"] == expected
    assert r["copies"] == 6 and 0 <= r["satisfied"] <= r["safe"] <= 6
    rows = expected.strip().splitlines()[1:]
    assert r["safe"] == sum(1 for row in rows if row.split(",")[5] == "true")
    value, copy = r["worst_robustness"]
    assert min(float(row.split(",")[8]) for row in rows) == value and 0 <= copy < 6
    # Shards concatenate to the whole check.
    parts = [ergc.perturb(m, 6, seed=3, shard=(i, 2))["csv"] for i in range(2)]
    assert parts[0] + parts[1].split("\n", 1)[1] == expected
    with pytest.raises(ValueError):
        ergc.perturb(m, 0)
    with pytest.raises(ValueError):
        ergc.perturb(m, 2, start=-1.0)


def test_perturb_flies_a_perturbed_quadrotor(tmp_path):
    # A quadrotor's copies perturb its rigid body, as `ergc simulate --perturb` does.
    spec = "specs/paper/quadrotor.stl"
    cli("simulate", spec, "--perturb", "3", "--seed", "2", "--out", str(tmp_path / "q"))
    expected = open(tmp_path / "q" / "perturb.csv").read()
    r = ergc.perturb(ergc.load(spec), 3, seed=2)
    assert r["csv"] == expected
    # A gust of a third of g, held 3 s, takes the vehicle out of the tube the reference covers.
    gust = ergc.perturb(ergc.load(spec), 2, seed=1, start=0.0, gain=0.0, dt_factors=[1.0], input=8.0, hold=3.0)
    assert gust["verified"] < 2
