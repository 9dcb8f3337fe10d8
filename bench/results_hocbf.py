"""The HOCBF baseline against the ERG over passage widths (docs/results-hocbf.md): runs the two
`ergc sweep` commands the document states with the release `ergc` binary, reads their sweep.csv
files and prints the document's header paragraph and its three tables (u_max = 10, 3, 1) as
markdown on stdout, then a table of the safe step's shortened proposals at every ERG point
(`ergc simulate` there, W0503 of its report; each verdict checked against the sweep's row) and
the counts its prose relies on. Nothing is filled in: a cell
comes from one CSV row, a count from counting rows.

Records the machine's load average (os.getloadavg) before and after each sweep and each sweep's
wall time and CPU time (the children's user + system time, getrusage).

Usage: python3 bench/results_hocbf.py [OUT_DIR]   (default bench/out/results_hocbf; builds
`cargo build --release -p ergc-cli` first unless ERGC_NO_BUILD=1).
"""

import csv
import datetime
import json
import os
import resource
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ERGC = os.path.join(ROOT, "target", "release", "ergc")
SPEC = "specs/paper/narrow_passage.stl"
GRID = ["--param", "gap=0.2:2.0:10", "--param", "umax=10,3,1"]
ALPHAS = [0.5, 1.0, 2.0, 4.0]
UMAX = [10.0, 3.0, 1.0]
KG = [1.0, 2.0, 4.0]
SWEEPS = {
    "hocbf": GRID + ["--controller", "hocbf", "--alpha-grid", ",".join(f"{a:g}" for a in ALPHAS)],
    "erg": GRID + ["--param", "kg=" + ",".join(f"{k:g}" for k in KG), "--controller", "erg"],
}


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def git(*args):
    return subprocess.run(["git", "-C", ROOT, *args], capture_output=True, text=True, check=True).stdout.strip()


def run_sweep(name, args, out_dir):
    """Runs one sweep into out_dir/name; its rows, wall time, CPU time and the load around it."""
    target = os.path.join(out_dir, name)
    cmd = [ERGC, "sweep", SPEC, *args, "--out", target, "--force"]
    log("+ " + " ".join(cmd))
    load_before = os.getloadavg()
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    load_after = os.getloadavg()
    if proc.returncode != 0:
        log(proc.stdout + proc.stderr)
        raise SystemExit(f"ergc sweep ({name}) exited with {proc.returncode}")
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    with open(os.path.join(target, "sweep.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    return {"rows": rows, "wall": wall, "cpu": cpu, "load": (load_before, load_after), "cmd": args}


def num(s):
    return float(s) if s not in ("", None) else None


def key(x):
    """A grid value as a key: the CSV's linspace noise (0.6000000000000001) rounded off."""
    return round(float(x), 9)


def fmt_g(x):
    return f"{x:g}"


def f3(x):
    return "—" if x is None else f"{x:.3f}"


def is_true(s):
    return s == "true"


def success(r):
    return r["status"] == "ok" and is_true(r["safe"]) and is_true(r["satisfied"])


def erg_verdict(r):
    """`**yes**` (safe and satisfied), `sat., Δ<0` / `sat., unsafe` (satisfied, not safe: Δ stepped
    below zero / another safety failure), `no` (not satisfied, safe), `no, unsafe`, or the status."""
    if r["status"] != "ok":
        return r["status"]
    safe, sat = is_true(r["safe"]), is_true(r["satisfied"])
    if safe and sat:
        return "**yes**"
    if sat:
        return "sat., Δ<0" if int(r["dsm_negative"]) > 0 else "sat., unsafe"
    return "no" if safe else "no, unsafe"


def hocbf_best(rows):
    """docs/results-hocbf.md's rule (the sweep's `best`): a success first, then the largest
    robustness; ties keep the earlier row (rows are in α₁, then α₂ order)."""
    best = None
    for r in rows:
        if r["status"] != "ok":
            continue
        score = (success(r), float(r["robustness"]))
        if best is None or score > best[0]:
            best = (score, r)
    return best[1] if best else None


def shortened(erg, out_dir):
    """`ergc simulate` at every ERG grid point: the safe step's shortened proposals (W0503: count and
    smallest λ; 0 when the report has no W0503) and the wall time of all runs. Each run's verdict
    is checked against its sweep row."""
    counts = {}
    t0 = time.perf_counter()
    for r in erg["rows"]:
        vals = [("gap", r["gap"]), ("umax", r["umax"]), ("kg", r["kg"])]
        target = os.path.join(out_dir, "simulate", "_".join(f"{n}{key(v):g}" for n, v in vals))
        cmd = [ERGC, "simulate", SPEC, *sum((["--param", f"{n}={v}"] for n, v in vals), []), "--controller", "erg", "--out", target, "--force"]
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        with open(os.path.join(target, "report.json")) as f:
            report = json.load(f)
        verdict = report["verdict"]
        if (verdict["safe"], verdict["satisfied"]) != (is_true(r["safe"]), is_true(r["satisfied"])):
            raise SystemExit(f"simulate and sweep disagree at {vals}: {verdict} (exit {proc.returncode})")
        w = [e for e in report["events"] if e["code"] == "W0503"]
        counts[(key(r["gap"]), key(r["umax"]), key(r["kg"]))] = (w[0]["count"], w[0]["worst"]) if w else (0, 1.0)
    return counts, time.perf_counter() - t0


def shortened_table(counts):
    gaps = sorted({g for g, _, _ in counts})
    head = " | ".join(f"u_max {fmt_g(u)}, k_g {fmt_g(k)}" for u in UMAX for k in KG)
    out = [f"| gap w | {head} |", "|---|" + "---|" * (len(UMAX) * len(KG))]
    for g in gaps:
        cells = []
        for u in UMAX:
            for k in KG:
                n, lam = counts[(g, u, k)]
                cells.append("0" if n == 0 else f"{n} (1/{round(1 / lam)})" if lam > 0 else f"{n} (0)")
        out.append(f"| {fmt_g(g)} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def tables(hocbf, erg):
    gaps = sorted({key(r["gap"]) for r in hocbf["rows"]})
    out = []
    for umax in UMAX:
        out.append(f"### Agent input bound u_max = {fmt_g(umax)}\n")
        out.append(
            "| gap w | HOCBF best (α₁, α₂) | HOCBF at best: success (ρ; t_a; min clearance) | HOCBF pairs succeeding / 16 (with QP infeasible) | ERG k_g = 1 (ρ; Δ<0 samples; min clearance) | ERG k_g = 2 | ERG k_g = 4 |"
        )
        out.append("|---|---|---|---|---|---|---|")
        for gap in gaps:
            hs = [r for r in hocbf["rows"] if key(r["gap"]) == gap and key(r["umax"]) == umax]
            b = hocbf_best(hs)
            if b is None:
                hcell, hbest = "no run ran", "—"
            else:
                hbest = f"({fmt_g(float(b['alpha1']))}, {fmt_g(float(b['alpha2']))})"
                yes = "**yes**" if success(b) else "no"
                t_a = num(b["t_a"])
                ta = "never" if t_a is None else f"{t_a:.2f} s"
                hcell = f"{yes} ({float(b['robustness']):.3f}; {ta}; {float(b['min_clearance']):.3f})"
            n_ok = sum(success(r) for r in hs)
            n_inf = sum(r["status"] == "ok" and int(r["qp_infeasible"]) > 0 for r in hs)
            n_err = sum(r["status"] != "ok" for r in hs)
            pairs = f"{n_ok} ({n_inf})" + (f", {n_err} did not run" if n_err else "")
            cells = []
            for kg in KG:
                es = [r for r in erg["rows"] if key(r["gap"]) == gap and key(r["umax"]) == umax and key(r["kg"]) == kg]
                if len(es) != 1:
                    cells.append(f"{len(es)} rows")
                    continue
                e = es[0]
                if e["status"] != "ok":
                    cells.append(e["status"])
                    continue
                cells.append(f"{erg_verdict(e)} ({float(e['robustness']):.3f}; {e['dsm_negative']}; {float(e['min_clearance']):.3f})")
            out.append(f"| {fmt_g(gap)} | {hbest} | {hcell} | {pairs} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def counts(hocbf, erg):
    """The counts the document's prose states, from the rows."""
    h, e = hocbf["rows"], erg["rows"]
    allr = h + e
    ok = [r for r in allr if r["status"] == "ok"]
    lines = [
        f"- runs: {len(h)} HOCBF + {len(e)} ERG = {len(allr)}; not `ok`: {len(allr) - len(ok)}"
        + "".join(f" ({r['controller']} gap={fmt_g(key(r['gap']))} umax={r['umax']}: {r['status']})" for r in allr if r["status"] != "ok"),
        f"- runs with QP solver trouble: {sum(int(r['qp_solver_trouble']) > 0 for r in ok)} of {len(ok)}",
        f"- HOCBF runs with QP steps `Infeasible`: {sum(int(r['qp_infeasible']) > 0 for r in h if r['status'] == 'ok')}"
        + " (by umax: "
        + ", ".join(f"{fmt_g(u)}: {sum(int(r['qp_infeasible']) > 0 for r in h if r['status'] == 'ok' and key(r['umax']) == u)}" for u in UMAX)
        + ")",
        f"- ERG runs with Δ < 0 at a sample: {sum(int(r['dsm_negative']) > 0 for r in e if r['status'] == 'ok')} of {len(e)}",
        f"- ERG runs not safe: {sum(not is_true(r['safe']) for r in e if r['status'] == 'ok')}; HOCBF runs not safe: {sum(not is_true(r['safe']) for r in h if r['status'] == 'ok')}",
        f"- runs that used task slack (max slack > 0): HOCBF {sum(float(r['max_slack']) > 0 for r in h if r['status'] == 'ok')} of {len(h)}, ERG {sum(float(r['max_slack']) > 0 for r in e if r['status'] == 'ok')} of {len(e)}",
    ]
    for u in UMAX:
        hs = [r for r in h if key(r["umax"]) == u and r["status"] == "ok"]
        es = [r for r in e if key(r["umax"]) == u and r["status"] == "ok"]
        succ = [r for r in hs if success(r)]
        lines.append(
            f"- umax {fmt_g(u)}: HOCBF successes {len(succ)} of {len(hs)} runs"
            + (f", robustness of successes {min(float(r['robustness']) for r in succ):.3f}–{max(float(r['robustness']) for r in succ):.3f}" if succ else "")
            + f"; ERG successes {sum(success(r) for r in es)} of {len(es)}, ERG min Δ {min(num(r['min_dsm']) for r in es if num(r['min_dsm']) is not None):.3f}"
            + f", ERG max slack {min(float(r['max_slack']) for r in es):.2f}–{max(float(r['max_slack']) for r in es):.2f}"
        )
    return "\n".join(lines)


def header(hocbf, erg, commit, dirty):
    def cmdline(args, indent):
        flat = " ".join(args)
        return flat.replace(" --param kg", " \\\n" + indent + "--param kg").replace(" --controller hocbf", " \\\n" + indent + "--controller hocbf")

    def stats(s):
        (b1, _, _), (a1, _, _) = s["load"]
        return f"{len(s['rows'])} runs, {s['wall']:.1f} s wall, {s['cpu']:.1f} s CPU, load {b1:.1f} → {a1:.1f}"

    today = datetime.datetime.now(datetime.timezone.utc)
    return (
        f"Measured on {today:%Y-%m-%d} ({today:%H:%M} UTC) with `ergc` at commit `{commit}`{' (with uncommitted changes to the code or specs)' if dirty else ''} "
        f"(release build) by `bench/results_hocbf.py`, on the 2-core machine shared with other builds "
        f"(`os.getloadavg()` 1-minute average before → after each sweep below). Every number of the three tables below is in "
        f"the CSVs these two commands write; nothing was tuned to make a claim come out.\n\n"
        "```\n"
        f"ergc sweep {SPEC} {cmdline(SWEEPS['hocbf'], '    ')}\n"
        f"    # {stats(hocbf)}\n"
        f"ergc sweep {SPEC} {cmdline(SWEEPS['erg'], '    ')}\n"
        f"    # {stats(erg)}\n"
        "```\n"
    )


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "bench", "out", "results_hocbf")
    os.makedirs(out_dir, exist_ok=True)
    if os.environ.get("ERGC_NO_BUILD") != "1":
        log("+ cargo build --release -p ergc-cli")
        subprocess.run(["cargo", "build", "--release", "-p", "ergc-cli"], cwd=ROOT, check=True)
    commit = git("rev-parse", "--short", "HEAD")
    # Only what the binary and the sweeps read: code, manifests, specs.
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", "crates", "Cargo.toml", "Cargo.lock", "specs") != ""
    hocbf = run_sweep("hocbf", SWEEPS["hocbf"], out_dir)
    erg = run_sweep("erg", SWEEPS["erg"], out_dir)
    print(header(hocbf, erg, commit, dirty))
    print(tables(hocbf, erg))
    counts_w0503, wall = shortened(erg, out_dir)
    print(f"Shortened governor proposals (W0503: steps with λ < 1, and the smallest λ), `ergc simulate` at each ERG point ({len(counts_w0503)} runs, {wall:.1f} s wall):\n")
    print(shortened_table(counts_w0503))
    print("Counts (from the same rows):\n")
    print(counts(hocbf, erg))
    print(f"\nPlots: {out_dir}/hocbf/sweep.svg, {out_dir}/erg/sweep.svg")


if __name__ == "__main__":
    main()
