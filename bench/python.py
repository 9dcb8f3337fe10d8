"""The Python user's view of the speed (run by bench/python.sh): `ergc.robustness` on numpy
arrays against rtamt and STLRom's Python API on the same traces, and `ergc.simulate` against
cbfpy, in one run. Every time is the median of REPS wall-time repetitions after one untimed
warm-up (fewer where the table says); a tool that cannot be imported is reported as such with
the reason, and no number is filled in. Writes bench/results-python.md.

Environment: BENCH_REPS (default 11), BENCH_RTAMT_BUDGET (seconds one rtamt call may be
predicted to take before its case is skipped, default 60).
"""

import datetime
import os
import platform
import sys
import time

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")
os.environ.setdefault("JAX_ENABLE_X64", "True")
os.environ.setdefault("JAX_PLATFORMS", "cpu")

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run import FORMULAS, cbfpy_point_mass, rtamt_offline, stlrom_driver, timed, try_import, version_of  # noqa: E402

import ergc  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = os.path.join(ROOT, "specs", "paper", "double_integrator.stl")
REPS = int(os.environ.get("BENCH_REPS", "11"))
RTAMT_BUDGET = float(os.environ.get("BENCH_RTAMT_BUDGET", "60"))
SIZES = [8001, 80001, 800001]
TOL = 1e-9


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def traces(n):
    """The traces of every formula at n samples, dt = 0.01 s (numpy columns)."""
    t = np.arange(n) * 0.01
    return t, {
        "r1": np.sin(0.3 * t) - 0.2,
        "r2": np.cos(0.17 * t) - 0.5,
        "r3": 1.0 + 0.5 * np.sin(2.1 * t),
        "a": np.sin(1.3 * t) * np.cos(0.07 * t),
    }


def fmt(s):
    if s is None:
        return "—"
    for unit, k in (("s", 1), ("ms", 1e-3), ("µs", 1e-6), ("ns", 1e-9)):
        if s >= k:
            return f"{s / k:.3g} {unit}"
    return f"{s:.3g} s"


def robustness_rows():
    stlrom, stlrom_err = try_import("stlrom")
    rtamt, rtamt_err = try_import("rtamt")
    rows = []
    for name, formula in FORMULAS.items():
        rtamt_last = None
        for n in SIZES:
            log(f"robustness {name} n={n}")
            t, cols = traces(n)
            signals = {s: cols[s] for s in formula["signals"]}
            title = formula["title"]
            med, _, value = timed(REPS, lambda: ergc.robustness(title, t, signals))
            ref = value
            rows.append((title, n, "ergc.robustness (numpy in)", med, value, None))
            if stlrom is None:
                rows.append((title, n, "STLRom Python API (load + evaluate)", None, None, f"not installed: {stlrom_err}"))
            else:
                columns = [list(t)] + [list(signals[s]) for s in formula["signals"]]
                header = ["t"] + formula["signals"]
                reps = REPS if n < 800001 else max(REPS // 3, 3)
                med, _, value = timed(reps, lambda: stlrom_driver(stlrom, formula, header, columns).get_rob("phi", 0.0))
                rows.append((title, n, "STLRom Python API (load + evaluate)", med, value, None))
                driver = stlrom_driver(stlrom, formula, header, columns)
                med, _, value = timed(reps, lambda: driver.get_rob("phi", 0.0))
                rows.append((title, n, "STLRom evaluation only (samples already added)", med, value, None))
            if rtamt is None:
                rows.append((title, n, "rtamt (discrete time, offline)", None, None, f"not installed: {rtamt_err}"))
                continue
            predicted = None if rtamt_last is None else rtamt_last[1] * n / rtamt_last[0]
            if predicted is not None and predicted > RTAMT_BUDGET:
                rows.append((title, n, "rtamt (discrete time, offline)", None, None, f"not run: predicted {predicted:.0f} s per call > budget {RTAMT_BUDGET:.0f} s"))
                continue
            dataset = {"time": list(t)}
            for s in formula["signals"]:
                dataset[s] = list(signals[s])

            med, value, reps = rtamt_offline(rtamt, formula, dataset, n)
            rtamt_last = (n, med)
            rows.append((title, n, f"rtamt (discrete time, offline; {reps} reps, no warm-up)", med, value, None))
            del ref
    return rows


def simulate_rows():
    out = []
    m = ergc.load(PAPER)
    run = ergc.simulate(m)
    steps = len(run.trace["t"]) - 1
    med, _, run = timed(REPS, lambda: ergc.simulate(m))
    out.append(("ergc.simulate, paper mission (ERG governor + CBF QP + report), whole run", steps, med, f"robustness {run.robustness:.6g}, safe {run.safe}"))
    cbfpy, err = try_import("cbfpy")
    if cbfpy is None:
        out.append(("cbfpy", None, None, f"not installed: {err}"))
        return out
    import jax
    import jax.numpy as jnp

    prog = m.program
    obstacles = prog["obstacles"]
    centers = jnp.array([o["shape"]["center"] for o in obstacles if "center" in o.get("shape", {})])
    radii = jnp.array([o["shape"]["radius"] for o in obstacles if "radius" in o.get("shape", {})])
    x0 = jnp.array(prog["plant"]["start"][:2]) if "start" in prog["plant"] else jnp.zeros(2)
    goal = x0 + 5.0
    u_max, alpha, dt, gain = 3.0, 1.0, 0.01, 1.0

    cbf = cbfpy_point_mass(cbfpy, jnp, centers, radii, u_max, alpha)

    @jax.jit
    def rollout(z):
        def body(z, _):
            return z + dt * cbf.safety_filter(z, gain * (goal - z)), None

        return jax.lax.scan(body, z, None, length=steps)[0]

    try:
        med, _, zf = timed(max(REPS // 2, 3), lambda: rollout(x0).block_until_ready())
    except Exception as e:  # a backend cbfpy needs (elastiqp) missing: say so, fill in no number
        out.append(("cbfpy", None, None, f"not runnable: {type(e).__name__} {e}".strip()))
        return out
    out.append((f"cbfpy lax.scan rollout, single-integrator CBF filter on the paper's {len(radii)} obstacles (jitted)", steps, med, f"final x {[round(float(v), 4) for v in zf]}"))
    return out


def main():
    started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")
    load_start = os.getloadavg()[0]
    t0 = time.perf_counter()
    robust = robustness_rows()
    sim = simulate_rows()
    load_end = os.getloadavg()[0]
    w = []
    w.append("# ergc from Python: measured speed")
    w.append("")
    w.append(f"Written by `bench/python.sh` on {started} (UTC), in {time.perf_counter() - t0:.0f} s. Do not edit by hand: rerun the script.")
    w.append("")
    w.append(f"Machine: {platform.machine()}, {os.cpu_count()} logical CPUs, {platform.platform()}; load average {load_start:.1f} at start, {load_end:.1f} at the end (the machine is shared; wall times are noisy, ratios within one block less so).")
    w.append(f"Python {platform.python_version()}; ergc {ergc.__version__}, numpy {np.__version__}, stlrom {version_of('stlrom')}, rtamt {version_of('rtamt')}, cbfpy {version_of('cbfpy')}, jax {version_of('jax')}.")
    w.append("")
    w.append(f"Method: median of {REPS} wall-time repetitions after one untimed warm-up unless the row says otherwise; ratio = the tool's median over `ergc.robustness`'s in the same block.")
    w.append("")
    w.append("## STL robustness at t = 0 on numpy arrays (dt = 0.01 s)")
    w.append("")
    w.append("| formula | samples | tool | median | × ergc | robustness | agrees (1e-9) |")
    w.append("|---|---:|---|---:|---:|---:|---|")
    base = {}
    for title, n, tool, med, value, note in robust:
        if tool.startswith("ergc"):
            base[(title, n)] = (med, value)
        b = base.get((title, n))
        if note:
            w.append(f"| {title} | {n:,} | {tool} | — | — | — | {note} |")
            continue
        ratio = f"{med / b[0]:.3g}" if b and b[0] else "—"
        agree = "yes" if b and abs(value - b[1]) <= TOL * max(1.0, abs(b[1])) else f"**no** (ergc {b[1]!r})"
        w.append(f"| {title} | {n:,} | {tool} | {fmt(med)} | {ratio} | {value!r} | {agree} |")
    w.append("")
    w.append("Where STLRom answers **no**: STLRom reads the trace in continuous time (linear interpolation between samples), ergc and rtamt at the samples; bench/conformance.md#disagreements traces STLRom's differences on its formulas to that interpolation (ergc on a 16× refined trace moves towards STLRom), which is not re-checked for these traces here.")
    w.append("")
    w.append("## Closed loop")
    w.append("")
    w.append("Not the same work: `ergc.simulate` runs the paper mission end to end (governor QP, CBF QP with the STL funnels, the monitor and report); cbfpy's rollout filters a single integrator around the same obstacles. The per-step time is the Python user's cost of one step of each.")
    w.append("")
    w.append("| what | steps | median (whole run) | per step | result |")
    w.append("|---|---:|---:|---:|---|")
    for what, steps, med, note in sim:
        if med is None:
            w.append(f"| {what} | — | — | — | {note} |")
        else:
            w.append(f"| {what} | {steps:,} | {fmt(med)} | {fmt(med / steps)} | {note} |")
    text = "\n".join(w) + "\n"
    with open(os.path.join(ROOT, "bench", "results-python.md"), "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
