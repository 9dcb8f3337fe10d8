"""Side-by-side benchmark of ergc against the tools people use today (run by bench/run.sh).

Every tool gets the same work (the same CSV traces, the same point-mass filter problem), every
timed quantity is the median of REPS wall-time repetitions after one untimed warm-up, every value
a tool computes is printed and compared with ergc's. A tool that cannot be imported is marked
"not installed" with the reason; nothing is estimated or filled in.

Environment: BENCH_REPS (default 11), BENCH_RTAMT_BUDGET (seconds one rtamt call may be
predicted to take before its case is skipped, default 120), BENCH_QUICK=1 (8,001 samples only).
"""

import csv
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("JAX_ENABLE_X64", "True")
os.environ.setdefault("JAX_PLATFORMS", "cpu")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "bench", "out")
BIN = os.path.join(ROOT, "target", "release", "examples", "bench_ergc")
ERGC = os.path.join(ROOT, "target", "release", "ergc")
PAPER = os.path.join(ROOT, "specs", "paper", "double_integrator.stl")
REPS = int(os.environ.get("BENCH_REPS", "11"))
RTAMT_BUDGET = float(os.environ.get("BENCH_RTAMT_BUDGET", "120"))
SIZES = [8001] if os.environ.get("BENCH_QUICK") else [8001, 80001, 800001]
TOL = 1e-9

FORMULAS = {
    "reach_avoid": {
        "title": "F[5,30](r1 > 0) & F[30,80](r2 > 0) & G[0,80](r3 > 0)",
        "signals": ["r1", "r2", "r3"],
        "stlrom": "phi := (ev_[5,30] (r1[t] > 0)) and (ev_[30,80] (r2[t] > 0)) and (alw_[0,80] (r3[t] > 0))",
        "rtamt": "(eventually[5,30](r1 > 0)) and (eventually[30,80](r2 > 0)) and (always[0,80](r3 > 0))",
    },
    "nested": {
        "title": "G[0,10] F[0,2] (a > 0)",
        "signals": ["a"],
        "stlrom": "phi := alw_[0,10] (ev_[0,2] (a[t] > 0))",
        "rtamt": "always[0,10](eventually[0,2](a > 0))",
    },
}


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def timed(reps, f):
    """Median and minimum wall time of `reps` calls of f after one warm-up; f's last result."""
    result = f()
    times = []
    for _ in range(max(reps, 1)):
        start = time.perf_counter()
        result = f()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), result


def cbfpy_point_mass(cbfpy, jnp, centers, radii, u_max, alpha):
    """cbfpy's CBF for a planar single integrator (ż = u, |u_i| ≤ u_max) kept out of the circles
    (centers, radii) with the class-K gain alpha·h; the elastiqp backend."""

    class PointMass(cbfpy.CBFConfig):
        def __init__(self):
            super().__init__(n=2, m=2, u_min=-u_max * jnp.ones(2), u_max=u_max * jnp.ones(2), backend="elastiqp", solver_tol=1e-9)

        def f(self, z, **kwargs):
            return jnp.zeros(2)

        def g(self, z, **kwargs):
            return jnp.eye(2)

        def h_1(self, z, **kwargs):
            return jnp.linalg.norm(z[None, :] - centers, axis=1) - radii

        def alpha(self, h, **kwargs):
            return alpha * h

    return cbfpy.CBF.from_config(PointMass())


def rtamt_offline(rtamt, formula, dataset, n):
    """rtamt's discrete-time offline monitor of `formula` on `dataset` (10 ms period), timed:
    (median seconds, value at t0, repetitions). rtamt is slow: 3 timed calls up to 8,001
    samples, 1 beyond, no warm-up (parsing, a few ms, is inside the timed call)."""

    def run_rtamt():
        spec = rtamt.StlDiscreteTimeSpecification()
        for s in formula["signals"]:
            spec.declare_var(s, "float")
        spec.set_sampling_period(10, "ms", 0.1)
        spec.unit = "s"
        spec.spec = formula["rtamt"]
        spec.parse()
        return spec.evaluate(dataset)[0][1]

    reps = 3 if n <= 8001 else 1
    times = []
    value = None
    for _ in range(reps):
        start = time.perf_counter()
        value = run_rtamt()
        times.append(time.perf_counter() - start)
    return statistics.median(times), value, reps


def ergc(*args):
    out = subprocess.run([BIN, *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def read_csv(path):
    with open(path, newline="") as fh:
        rows = csv.reader(fh)
        header = next(rows)
        columns = [[] for _ in header]
        for row in rows:
            for c, v in zip(columns, row):
                c.append(float(v))
    return header, columns


def try_import(name):
    try:
        module = __import__(name)
        return module, None
    except Exception as e:  # the reason is printed in the table
        return None, f"{type(e).__name__}: {e}".splitlines()[0][:120]


def version_of(dist):
    try:
        from importlib.metadata import version

        return version(dist)
    except Exception:
        return "not installed"


# ---------------------------------------------------------------------------------------------
# 1. STL robustness


def stlrom_driver(stlrom, formula, header, columns):
    driver = stlrom.STLDriver()
    driver.parse_string("signal " + ", ".join(formula["signals"]) + "\n" + formula["stlrom"] + "\n")
    for row in zip(*columns):
        driver.add_sample(list(row))
    return driver


def robustness_rows():
    stlrom, stlrom_err = try_import("stlrom")
    rtamt, rtamt_err = try_import("rtamt")
    rows = []
    for name, formula in FORMULAS.items():
        spec = os.path.join(ROOT, "bench", "specs", f"{name}.stl")
        rtamt_last = None  # (samples, seconds) of the last rtamt call, to predict the next
        for n in SIZES:
            path = os.path.join(OUT, "traces", f"{name}_{n}.csv")
            log(f"robustness {name} n={n}")
            case = {"formula": formula["title"], "samples": n, "tools": {}}
            lib = ergc("monitor", spec, path, str(REPS))
            case["tools"]["ergc library"] = {"median_s": lib["median_s"], "value": lib["value"]}

            def cli():
                out = subprocess.run([ERGC, "monitor", spec, "--trace", path, "--format", "json"], capture_output=True, text=True)
                # Exit 0: satisfied, 3: violated (these traces violate both formulas).
                if out.returncode not in (0, 3):
                    raise RuntimeError(f"ergc monitor exited {out.returncode}: {out.stderr}")
                return json.loads(out.stdout)["robustness"]

            med, _, value = timed(max(REPS // 2, 3), cli)
            case["tools"]["ergc CLI (CSV file, end to end)"] = {"median_s": med, "value": value}

            header, columns = read_csv(path)
            if stlrom is None:
                case["tools"]["STLRom evaluation"] = {"missing": stlrom_err}
                case["tools"]["STLRom Python API (load + evaluate)"] = {"missing": stlrom_err}
            else:
                driver = stlrom_driver(stlrom, formula, header, columns)
                med, _, value = timed(REPS, lambda: driver.get_rob("phi", 0.0))
                case["tools"]["STLRom evaluation"] = {"median_s": med, "value": value}
                reps = REPS if n < 800001 else max(REPS // 3, 3)
                med, _, value = timed(reps, lambda: stlrom_driver(stlrom, formula, header, columns).get_rob("phi", 0.0))
                case["tools"]["STLRom Python API (load + evaluate)"] = {"median_s": med, "value": value}

            if rtamt is None:
                case["tools"]["rtamt (discrete time, offline)"] = {"missing": rtamt_err}
            else:
                predicted = None if rtamt_last is None else rtamt_last[1] * n / rtamt_last[0]
                if predicted is not None and predicted > RTAMT_BUDGET:
                    case["tools"]["rtamt (discrete time, offline)"] = {
                        "skipped": f"skipped: predicted {predicted:.0f} s per call (linear in samples from the {rtamt_last[0]:,}-sample case) > budget {RTAMT_BUDGET:.0f} s"
                    }
                else:
                    dataset = {"time": columns[0]}
                    for s, c in zip(header[1:], columns[1:]):
                        dataset[s] = c

                    med, value, reps = rtamt_offline(rtamt, formula, dataset, n)
                    rtamt_last = (n, med)
                    case["tools"]["rtamt (discrete time, offline)"] = {"median_s": med, "value": value, "reps": reps}
            rows.append(case)
    return rows


# ---------------------------------------------------------------------------------------------
# 2. The control loop


def filter_rows():
    problem = ergc("filter-problem", PAPER)
    steps = 8000
    out = {"problem": problem, "tools": {}}
    log("control loop: ergc")
    sim = ergc("simulate", PAPER, str(REPS))
    out["tools"]["ergc ERG-CBF step (paper mission, whole run)"] = {"per_step_s": sim["per_step_s"], "note": f"{sim['steps_per_s']:,.0f} steps/s"}
    flt = ergc("filter", PAPER, str(steps), str(REPS))
    out["tools"]["ergc CBF filter, rollout"] = {"per_step_s": flt["per_step_s"], "final_x": flt["final_x"], "u0": flt["u0"]}
    out["tools"]["ergc CBF filter, single call"] = {"per_step_s": flt["single_call_s"], "u0": flt["u0"]}
    ref_x, ref_u0 = flt["final_x"], flt["u0"]

    centers, radii = problem["centers"], problem["radii"]
    alpha, u_max, gain, goal, x0, dt = (problem[k] for k in ("alpha", "u_max", "gain", "goal", "x0", "dt"))
    nobs = len(radii)

    def rows_at(x):
        """CBF rows ∇h_jᵀu ≥ −α h_j as (normals, rhs)."""
        normals, rhs = [], []
        for c, r in zip(centers, radii):
            dx, dy = x[0] - c[0], x[1] - c[1]
            norm = math.hypot(dx, dy)
            normals.append([dx / norm, dy / norm])
            rhs.append(-alpha * (norm - r))
        return normals, rhs

    # cbfpy with the elastiqp backend
    cbfpy, err = try_import("cbfpy")
    if cbfpy is None:
        for k in ("cbfpy safety_filter, jitted single call", "cbfpy lax.scan rollout"):
            out["tools"][k] = {"missing": err}
    else:
        log("control loop: cbfpy")
        import jax
        import jax.numpy as jnp

        C = jnp.array(centers)
        R = jnp.array(radii)

        cbf = cbfpy_point_mass(cbfpy, jnp, C, R, u_max, alpha)
        goal_j = jnp.array(goal)

        @jax.jit
        def control(z):
            return cbf.safety_filter(z, gain * (goal_j - z))

        z0 = jnp.array(x0)
        calls = 1000

        def single():
            u = None
            for _ in range(calls):
                u = control(z0).block_until_ready()
            return u

        med, _, u = timed(max(REPS // 2, 3), single)
        u0 = [float(v) for v in u]
        out["tools"]["cbfpy safety_filter, jitted single call"] = {"per_step_s": med / calls, "u0": u0}

        @jax.jit
        def rollout(z):
            def body(z, _):
                return z + dt * control(z), None

            return jax.lax.scan(body, z, None, length=steps)[0]

        med, _, zf = timed(max(REPS // 2, 3), lambda: rollout(z0).block_until_ready())
        out["tools"]["cbfpy lax.scan rollout"] = {"per_step_s": med / steps, "final_x": [float(v) for v in zf], "u0": u0}

    # Clarabel through Python: rebuild and solve every step (the data changes every step).
    clarabel, err = try_import("clarabel")
    py_steps = 2000
    if clarabel is None:
        out["tools"]["Clarabel (Python), per step"] = {"missing": err}
    else:
        log("control loop: clarabel")
        import numpy as np
        from scipy import sparse

        P = sparse.csc_matrix(np.eye(2))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10

        def solve_clarabel(x):
            normals, rhs = rows_at(x)
            # Clarabel: A z + s = b, s ∈ K; rows −∇h u ≤ α h, then u ≤ u_max, −u ≤ u_max.
            A = np.vstack([-np.array(normals), np.eye(2), -np.eye(2)])
            b = np.concatenate([-np.array(rhs), u_max * np.ones(4)])
            q = -gain * (np.array(goal) - np.array(x))
            solver = clarabel.DefaultSolver(P, q, sparse.csc_matrix(A), b, [clarabel.NonnegativeConeT(nobs + 4)], settings)
            return list(solver.solve().x)

        def rollout_clarabel():
            x = list(x0)
            for _ in range(py_steps):
                u = solve_clarabel(x)
                x = [x[0] + dt * u[0], x[1] + dt * u[1]]
            return x

        med, _, xf = timed(max(REPS // 4, 2), rollout_clarabel)
        out["tools"]["Clarabel (Python), per step"] = {"per_step_s": med / py_steps, "u0": solve_clarabel(x0), "final_x_2000": xf}

    osqp, err = try_import("osqp")
    if osqp is None:
        out["tools"]["OSQP (Python), per step"] = {"missing": err}
    else:
        log("control loop: osqp")
        import numpy as np
        from scipy import sparse

        def osqp_problem(x):
            normals, rhs = rows_at(x)
            A = sparse.csc_matrix(np.vstack([np.array(normals), np.eye(2)]))
            lo = np.concatenate([np.array(rhs), -u_max * np.ones(2)])
            hi = np.concatenate([np.full(nobs, np.inf), u_max * np.ones(2)])
            q = -gain * (np.array(goal) - np.array(x))
            return A, lo, hi, q

        A, lo, hi, q = osqp_problem(x0)
        solver = osqp.OSQP()
        solver.setup(sparse.csc_matrix(np.eye(2)), q, A, lo, hi, verbose=False, eps_abs=1e-9, eps_rel=1e-9, polishing=False, max_iter=100000)

        def solve_osqp(x):
            A, lo, hi, q = osqp_problem(x)
            solver.update(q=q, l=lo, u=hi, Ax=A.data)
            return list(solver.solve().x)

        def rollout_osqp():
            x = list(x0)
            for _ in range(py_steps):
                u = solve_osqp(x)
                x = [x[0] + dt * u[0], x[1] + dt * u[1]]
            return x

        med, _, xf = timed(max(REPS // 4, 2), rollout_osqp)
        out["tools"]["OSQP (Python), per step"] = {"per_step_s": med / py_steps, "u0": solve_osqp(x0), "final_x_2000": xf}

    # ergc's own state after 2,000 steps, to compare the Python loops with.
    out["ergc_final_x_2000"] = ergc("filter", PAPER, str(py_steps), "1")["final_x"]
    out["ref_u0"], out["ref_final_x"] = ref_u0, ref_x
    return out


# ---------------------------------------------------------------------------------------------
# Report


def fmt_time(s):
    if s is None:
        return "—"
    for unit, scale in (("s", 1), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def diff(a, b):
    return max(abs(x - y) for x, y in zip(a, b))


def report(robust, control, tuning, scaling, started, elapsed):
    lines = []
    w = lines.append
    w("# ergc side by side: measured results")
    w("")
    w(f"Written by `bench/run.sh` on {started} (UTC), in {elapsed:.0f} s. Do not edit by hand: rerun the script.")
    w("")
    w(f"Machine: {platform.machine()}, {os.cpu_count()} logical CPUs, {platform.platform()}; load average at start {os.getloadavg()[0]:.1f}.")
    w(f"Python {platform.python_version()}; stlrom {version_of('stlrom')}, rtamt {version_of('rtamt')}, cbfpy {version_of('cbfpy')}, "
      f"elastiqp {version_of('elastiqp')}, jax {version_of('jax')}, clarabel {version_of('clarabel')}, osqp {version_of('osqp')}.")
    w("")
    w(f"Method: every time is the median of {REPS} wall-time repetitions after one untimed warm-up (fewer where the row says), in one run of the script; "
      "the ratio is the tool's median over ergc's in the same block. The machine is shared: wall times are noisy, ratios within one block less so.")
    w("")
    w("## 1. STL robustness at t = 0 (dt = 0.01 s)")
    w("")
    w("| formula | samples | tool | median | × ergc library | robustness | agrees (1e-9) |")
    w("|---|---:|---|---:|---:|---:|---|")
    for case in robust:
        base = case["tools"]["ergc library"]
        for tool, r in case["tools"].items():
            if "missing" in r:
                w(f"| {case['formula']} | {case['samples']:,} | {tool} | not installed | — | — | {r['missing']} |")
                continue
            if "skipped" in r:
                w(f"| {case['formula']} | {case['samples']:,} | {tool} | not run | — | — | {r['skipped']} |")
                continue
            ratio = r["median_s"] / base["median_s"]
            agree = abs(r["value"] - base["value"]) <= TOL
            verdict = "yes" if agree else f"**no**: {tool} gives {r['value']!r}, ergc {base['value']!r} (Δ = {abs(r['value'] - base['value']):.3g})"
            reps = f" ({r['reps']} reps)" if "reps" in r else ""
            w(f"| {case['formula']} | {case['samples']:,} | {tool} | {fmt_time(r['median_s'])}{reps} | {ratio:.3g} | {r['value']!r} | {verdict} |")
    w("")
    w("## 2. The control loop (per control step)")
    w("")
    p = control["problem"]
    w(f"Point-mass safety filter (all tools): ẋ = u, u* = argmin ½‖u − k(goal − x)‖² s.t. ∇h_jᵀu ≥ −α h_j for the paper's {len(p['radii'])} wall discs "
      f"(h_j = ‖x − c_j‖ − r_j), |u_i| ≤ {p['u_max']}, α = {p['alpha']}, k = {p['gain']}, goal {p['goal']}, x₀ = {p['x0']}, x ← x + {p['dt']}·u*. "
      "The ERG-CBF row is the paper mission's full step (DSM, task barriers, governor QP, exact integration, recording).")
    w("")
    w("| tool | per step | × ergc CBF filter (rollout) | u*(x₀) | agreement |")
    w("|---|---:|---:|---|---|")
    base = control["tools"]["ergc CBF filter, rollout"]["per_step_s"]
    for tool, r in control["tools"].items():
        if "missing" in r:
            w(f"| {tool} | not installed | — | — | {r['missing']} |")
            continue
        u0 = r.get("u0")
        u0s = "—" if u0 is None else f"({u0[0]:.9f}, {u0[1]:.9f})"
        notes = []
        if u0 is not None:
            notes.append(f"max |Δu*(x₀)| = {diff(u0, control['ref_u0']):.2g}")
        if "final_x" in r:
            notes.append(f"max |Δx| after 8,000 steps = {diff(r['final_x'], control['ref_final_x']):.2g}")
        if "final_x_2000" in r:
            notes.append(f"max |Δx| after 2,000 steps = {diff(r['final_x_2000'], control['ergc_final_x_2000']):.2g}")
        if "note" in r:
            notes.append(r["note"])
        w(f"| {tool} | {fmt_time(r['per_step_s'])} | {r['per_step_s'] / base:.3g} | {u0s} | {'; '.join(notes)} |")
    w("")
    w("## 3. Tuning")
    w("")
    if tuning is None:
        w("Not measured: `bench_ergc tune` failed (see the log above); the row is left out rather than estimated.")
    else:
        sim = tuning["simulation_median_s"]
        w(f"The paper mission, loss over the whole run, parameters {', '.join(tuning['parameters'])}; medians of {REPS} calls.")
        w("")
        w("| work | median | fastest | ratio to one simulation |")
        w("|---|---:|---:|---:|")
        w(f"| one simulation (+ loss) | {fmt_time(sim)} | {fmt_time(tuning['simulation_min_s'])} | 1 |")
        w(f"| one sensitivity gradient | {fmt_time(tuning['gradient_median_s'])} | {fmt_time(tuning['gradient_min_s'])} | {tuning['gradient_median_s'] / sim:.2f} |")
        w(f"| central differences ({tuning['fd_simulations']} simulations) | {fmt_time(tuning['fd_median_s'])} | {fmt_time(tuning['fd_min_s'])} | {tuning['fd_median_s'] / sim:.2f} |")
        w("")
        w(f"The two gradients differ by {tuning['relative_difference']:.2g} (relative; central step 1e-6 — the whole-run loss is only piecewise smooth after the first goal visit, see docs/results-tune.md).")
    w("")
    w("## 4. Scaling (`bench/scaling.svg`)")
    w("")
    w("ERG-CBF paper run, steps/s (median of 7 whole runs of 8,000 steps) against the number of obstacles: the wall's")
    w("circles, then the wall and a forest of random discs, boxes and pentagons (one per m²) outside the arena, added to the compiled")
    w("program (the same run at every size; `bench_ergc.rs`, `with_obstacles`; the compiler's planner is superlinear")
    w("in the obstacles and is not measured here). Obstacles are searched through the spatial index")
    w("(docs/performance.md#obstacles-in-a-spatial-index).")
    w("")
    pts = scaling["obstacles"]
    at8 = next((v for o, v in pts if o == 8), None)
    w("| obstacles | " + " | ".join(f"{int(o):,}" for o, _ in pts) + " | fitted exponent |")
    w("|---|" + "---:|" * len(pts) + "---:|")
    w("| steps/s | " + " | ".join(f"{v:,.0f}" for _, v in pts) + f" | {scaling['obstacle_exponent']:.2f} |")
    if at8:
        w("| ratio to 8 | " + " | ".join(f"{v / at8:.2f}" for _, v in pts) + " | |")
    if "shapes" in scaling:
        w("| discs / boxes / pentagons | " + " | ".join(f"{a}/{b}/{c}" for a, b, c in scaling["shapes"]) + " | |")
    w("")
    if "load_start" in scaling:
        w(f"Steps/s at 1,000 obstacles / at 8: {scaling['ratio_1000_to_8']:.2f}. Load average while measured: "
          f"{scaling['load_start']:.1f} at the start, {scaling['load_end']:.1f} at the end.")
        w("")
    w("Monitor, every node's robustness signal at every sample, time against trace length:")
    w("")
    for series, e in zip(scaling["monitor"], scaling["monitor_exponents"]):
        w(f"- {series['label']}: exponent {e:.2f}; " + ", ".join(f"{int(n):,} → {fmt_time(t)}" for n, t in series["points"]))
    w("")
    return "\n".join(lines)


def main():
    started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M")
    t0 = time.perf_counter()
    os.makedirs(OUT, exist_ok=True)
    log("writing traces")
    ergc("traces", os.path.join(OUT, "traces"))
    robust = robustness_rows()
    control = filter_rows()
    log("tuning (one simulation, one sensitivity gradient, central differences)")
    try:
        tuning = ergc("tune", PAPER, str(REPS))
    except subprocess.CalledProcessError as e:
        log(f"bench_ergc tune failed: {e.stderr}")
        tuning = None
    log("scaling (steps/s against obstacles, monitor time against length)")
    scaling = ergc("scaling", PAPER, os.path.join(ROOT, "bench", "scaling.svg"))
    text = report(robust, control, tuning, scaling, started, time.perf_counter() - t0)
    with open(os.path.join(OUT, "results.json"), "w") as fh:
        json.dump({"robustness": robust, "control": control, "tuning": tuning, "scaling": scaling}, fh, indent=1)
    with open(os.path.join(ROOT, "bench", "results.md"), "w") as fh:
        fh.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
