#!/usr/bin/env python3
"""Time of each stage of one run (compile, simulate, report) on every mission under
specs/paper and specs/examples, as `ergc simulate --format json` reports it (its `timing`:
wall-clock milliseconds measured inside the process). Each spec is run REPS times in turn (the
specs interleaved, so that a change of load hits all of them alike); the table gives the
median of each stage, the two ratios the performance target is stated in (report / simulate,
compile / simulate, from the medians), and the machine's load average at the start and the end.

    python3 bench/stages.py [REPS]        writes bench/stages.md (default REPS = 7)

Needs the release binary (`cargo build --release`). Not part of CI or the tests.
"""

import glob
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ERGC = os.path.join(ROOT, "target", "release", "ergc")


def missions():
    out = []
    for path in sorted(glob.glob(os.path.join(ROOT, "specs", "paper", "*.stl")) + glob.glob(os.path.join(ROOT, "specs", "examples", "*.stl"))):
        text = open(path).read()
        if "plant " not in text:
            continue  # a monitor-only file: nothing to run
        out.append(os.path.relpath(path, ROOT))
    return out


def timing(spec):
    p = subprocess.run([ERGC, "simulate", spec, "--format", "json", "--no-write"], cwd=ROOT, capture_output=True, text=True)
    if p.returncode not in (0, 3) or not p.stdout.strip():
        return None
    return json.loads(p.stdout)["timing"]


def main():
    reps = int(sys.argv[1]) if len(sys.argv) > 1 else 7
    specs = missions()
    load_start = os.getloadavg()[0]
    runs = {s: [] for s in specs}
    for _ in range(reps):
        for s in specs:
            t = timing(s)
            if t is not None:
                runs[s].append(t)
    load_end = os.getloadavg()[0]
    lines = [
        "# Stage times per run (`bench/stages.py`)",
        "",
        f"{reps} runs of `ergc simulate SPEC --format json --no-write` per spec, interleaved; medians of the "
        f"in-process wall-clock timing, ms. Load average {load_start:.2f} at the start, {load_end:.2f} at the end "
        f"({os.cpu_count()} cores).",
        "",
        "| spec | compile | simulate | report | report / simulate | compile / simulate |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for s in specs:
        r = runs[s]
        if not r:
            lines.append(f"| {s} | — | — | — | — | — |")
            continue
        c, m, p = (statistics.median(x[k] for x in r) for k in ("compile_ms", "simulate_ms", "report_ms"))
        lines.append(f"| {s} | {c:.1f} | {m:.1f} | {p:.1f} | {p / m:.2f} | {c / m:.2f} |")
    met_report = sum(1 for s in specs if runs[s] and statistics.median(x["report_ms"] for x in runs[s]) <= statistics.median(x["simulate_ms"] for x in runs[s]))
    met_compile = sum(1 for s in specs if runs[s] and statistics.median(x["compile_ms"] for x in runs[s]) <= 3 * statistics.median(x["simulate_ms"] for x in runs[s]))
    lines += ["", f"report ≤ simulate on {met_report} of {len(specs)} specs; compile ≤ 3 × simulate on {met_compile} of {len(specs)}.", ""]
    open(os.path.join(ROOT, "bench", "stages.md"), "w").write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
