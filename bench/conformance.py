#!/usr/bin/env python3
"""Conformance of `ergc monitor` against rtamt and STLRom on generated formulas and traces.

    bench/conformance.sh            (sets up target/bench-venv, builds ergc, runs this)
    python bench/conformance.py ERGC N_CASES SEED > bench/conformance.md

For each case (a random formula over signals a, b and a random trace on a 1 s grid):
- rtamt 0.4 (discrete time, offline `evaluate`) gives the robustness at every sample; it is
  compared with `ergc monitor --formula F --semantics rtamt --signal` at every sample, and with
  ergc's own semantics (to show where the two semantics differ and why).
- STLRom (future-time formulas only; it has no past operators) gives the robustness at t0; it is
  compared with ergc's own semantics at t0. STLRom interpolates the signals linearly between
  samples and evaluates in continuous time, so the two can differ where an extremum falls
  between samples. Such a disagreement counts as explained only if it is checked: ergc on the
  trace refined 16x by linear interpolation must come closer to STLRom's value.

The same formula text goes to ergc and rtamt (ergc accepts rtamt's spellings); STLRom gets a
translation. Nothing is filled in: a tool that fails on a case is reported as such.
"""
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile

import rtamt

try:
    import stlrom
except ImportError:  # reported in the table
    stlrom = None

ERGC = sys.argv[1] if len(sys.argv) > 1 else "target/release/ergc"
N = int(sys.argv[2]) if len(sys.argv) > 2 else 300
SEED = int(sys.argv[3]) if len(sys.argv) > 3 else 18
SAMPLES = 16
TOL = 1e-9


def gen(rng, depth, past_ok):
    """(rtamt/ergc text, stlrom text or None, uses past)."""
    if depth == 0 or rng.random() < 0.25:
        s = rng.choice("ab")
        op = rng.choice([">", "<", ">=", "<="])
        c = rng.choice([-1, -0.5, 0, 0.5, 1])
        return f"({s} {op} {c})", f"({s}[t] {op} {c})", False
    kind = rng.choice(["not", "and", "or", "implies", "always", "eventually", "until"] + (["once", "historically", "since"] if past_ok else []))
    lo = rng.choice([0, 0, 1, 2])
    hi = lo + rng.choice([0, 1, 2, 3])
    if kind == "not":
        x, y, p = gen(rng, depth - 1, past_ok)
        return f"(not {x})", (f"(not {y})" if y else None), p
    if kind in ("and", "or", "implies"):
        x1, y1, p1 = gen(rng, depth - 1, past_ok)
        x2, y2, p2 = gen(rng, depth - 1, past_ok)
        sop = {"and": "and", "or": "or", "implies": "=>"}[kind]
        y = f"({y1} {sop} {y2})" if y1 and y2 else None
        return f"({x1} {kind} {x2})", y, p1 or p2
    if kind in ("always", "eventually", "once", "historically"):
        x, y, p = gen(rng, depth - 1, past_ok)
        sop = {"always": "alw_", "eventually": "ev_"}.get(kind)
        y = f"({sop}[{lo},{hi}] {y})" if y and sop else None
        return f"({kind}[{lo}:{hi}] {x})", y, p or kind in ("once", "historically")
    x1, y1, p1 = gen(rng, depth - 1, past_ok)
    x2, y2, p2 = gen(rng, depth - 1, past_ok)
    y = f"({y1} until_[{lo},{hi}] {y2})" if y1 and y2 and kind == "until" else None
    return f"({x1} {kind}[{lo}:{hi}] {x2})", y, p1 or p2 or kind == "since"


def ergc_signal(formula, path, semantics):
    out = subprocess.run([ERGC, "monitor", "--formula", formula, "--trace", path, "--format", "json", "--signal", "--semantics", semantics], capture_output=True, text=True, timeout=60)
    if out.returncode not in (0, 3):
        raise RuntimeError(out.stderr.strip())
    rob = json.loads(out.stdout)["signal"]["robustness"]
    return [float(v) if isinstance(v, str) else v for v in rob]


def rtamt_signal(formula, times, a, b):
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("a", "float")
    spec.declare_var("b", "float")
    spec.spec = formula
    spec.parse()
    return [v for _, v in spec.evaluate({"time": times, "a": a, "b": b})]


STLROM_CHILD = """
import json, sys, stlrom
f, times, a, b = json.load(sys.stdin)
d = stlrom.STLDriver()
d.parse_string("signal a, b\\nphi := " + f + "\\n")
for row in zip(times, a, b):
    d.add_sample([float(x) for x in row])
sys.stdout.write("ROB " + repr(d.get_rob("phi", float(times[0]))) + "\\n")
"""


def stlrom_t0(formula, times, a, b):
    """STLRom in a child process: it crashes (SIGSEGV) on some formulas."""
    out = subprocess.run([sys.executable, "-c", STLROM_CHILD], input=json.dumps([formula, times, a, b]), capture_output=True, text=True, timeout=60)
    line = [l for l in out.stdout.splitlines() if l.startswith("ROB ")]
    if out.returncode != 0 or not line:
        raise RuntimeError(f"STLRom exited {out.returncode} ({'signal ' + str(-out.returncode) if out.returncode < 0 else out.stderr.strip()[-150:]})")
    return float(line[0][4:])


def write_csv(path, times, a, b):
    with open(path, "w") as f:
        f.write("time,a,b\n")
        for row in zip(times, a, b):
            f.write(",".join(repr(float(x)) for x in row) + "\n")


def same(x, y):
    if x is None or y is None:
        return False
    if math.isinf(x) or math.isinf(y):
        return x == y
    return abs(x - y) <= TOL * max(1.0, abs(x), abs(y))


def main():
    rng = random.Random(SEED)
    tmp = tempfile.mkdtemp(prefix="ergc-conformance-")
    rows = []
    stats = {"cases": 0, "rtamt_agree": 0, "rtamt_samples": 0, "rtamt_sample_agree": 0, "ergc_vs_rtamt_differs": 0,
             "stlrom_cases": 0, "stlrom_errors": 0, "stlrom_point_until": 0, "own_explained": 0, "stlrom_agree": 0, "stlrom_explained": 0, "errors": 0}
    disagreements = []
    own_diffs = []
    for case in range(N):
        past_ok = case % 3 == 0
        formula, slf, _ = gen(rng, rng.choice([1, 2, 3]), past_ok)
        times = list(range(SAMPLES))
        a = [rng.choice([-2, -1, -0.5, 0, 0.5, 1, 2]) for _ in times]
        b = [rng.choice([-2, -1, -0.5, 0, 0.5, 1, 2]) for _ in times]
        print(f"case {case}: {formula}", file=sys.stderr, flush=True)
        path = os.path.join(tmp, f"case{case}.csv")
        write_csv(path, times, a, b)
        stats["cases"] += 1
        try:
            r = rtamt_signal(formula, times, a, b)
            e_rt = ergc_signal(formula, path, "rtamt")
            e_own = ergc_signal(formula, path, "ergc")
        except Exception as ex:  # noqa: BLE001 - reported
            stats["errors"] += 1
            disagreements.append((case, formula, "error", str(ex)[:200]))
            continue
        agree = [same(x, y) for x, y in zip(e_rt, r)]
        stats["rtamt_samples"] += len(agree)
        stats["rtamt_sample_agree"] += sum(agree)
        if all(agree) and len(e_rt) == len(r):
            stats["rtamt_agree"] += 1
        else:
            k = agree.index(False) if False in agree else len(agree)
            disagreements.append((case, formula, "rtamt", f"sample {k}: ergc --semantics rtamt {e_rt[k] if k < len(e_rt) else None}, rtamt {r[k] if k < len(r) else None}"))
        if any(not same(x, y) for x, y in zip(e_own, e_rt)):
            stats["ergc_vs_rtamt_differs"] += 1
            # The semantics differ only in until, since, iff and xor (docs/semantics.md).
            if re.search(r"\b(until|since|iff|xor)\b", formula):
                stats["own_explained"] += 1
            k = next(i for i, (x, y) in enumerate(zip(e_own, e_rt)) if not same(x, y))
            own_diffs.append((case, formula, k, e_own[k], e_rt[k]))
        if slf is not None and stlrom is not None:
            stats["stlrom_cases"] += 1
            try:
                s0 = stlrom_t0(slf, times, a, b)
            except Exception as ex:  # noqa: BLE001 - reported
                stats["stlrom_errors"] += 1
                if re.search(r"until_\[(\d+),\1\]", slf):
                    stats["stlrom_point_until"] += 1
                disagreements.append((case, formula, "stlrom error", str(ex)[:200]))
                continue
            if same(e_own[0], s0) or (abs(s0) <= 1e-9 and abs(e_own[0]) <= 1e-9):
                stats["stlrom_agree"] += 1
            else:
                # Check the interpolation explanation: refine the trace 16x linearly.
                fine_t, fine_a, fine_b = [], [], []
                for k in range(SAMPLES - 1):
                    for m in range(16):
                        w = m / 16
                        fine_t.append(times[k] + w)
                        fine_a.append(a[k] + w * (a[k + 1] - a[k]))
                        fine_b.append(b[k] + w * (b[k + 1] - b[k]))
                fine_t.append(times[-1]); fine_a.append(a[-1]); fine_b.append(b[-1])
                fine = os.path.join(tmp, f"case{case}_fine.csv")
                write_csv(fine, fine_t, fine_a, fine_b)
                e_fine = ergc_signal(formula, fine, "ergc")[0]
                closer = abs(e_fine - s0) < abs(e_own[0] - s0) if not (math.isinf(e_fine) or math.isinf(s0)) else e_fine == s0
                if closer:
                    stats["stlrom_explained"] += 1
                disagreements.append((case, formula, "stlrom", f"t0: ergc {e_own[0]}, STLRom {s0}, ergc on the 16x linearly refined trace {e_fine}: {'closer (interpolation)' if closer else 'NOT explained by interpolation'}"))
    print(f"# Conformance: ergc against rtamt {rtamt.__version__ if hasattr(rtamt, '__version__') else '0.4'} and STLRom\n")
    print(f"Generated by `bench/conformance.py` (seed {SEED}, {N} formulas of depth 1–3 over signals a, b, each on its own {SAMPLES}-sample trace on a 1 s grid, values in {{−2, −1, −0.5, 0, 0.5, 1, 2}}; a third of the formulas may use past-time operators).\n")
    print("| comparison | agree | of |")
    print("|---|---|---|")
    print(f"| `ergc --semantics rtamt` = rtamt at every sample (cases) | {stats['rtamt_agree']} | {stats['cases'] - stats['errors']} |")
    print(f"| `ergc --semantics rtamt` = rtamt (samples) | {stats['rtamt_sample_agree']} | {stats['rtamt_samples']} |")
    print(f"| ergc's own semantics = rtamt's at every sample (cases) | {stats['cases'] - stats['errors'] - stats['ergc_vs_rtamt_differs']} | {stats['cases'] - stats['errors']} |")
    ran = stats['stlrom_cases'] - stats['stlrom_errors']
    print(f"| ergc = STLRom at t0 (future-time cases STLRom ran) | {stats['stlrom_agree']} | {ran} |")
    print(f"| … of the STLRom disagreements, checked as interpolation (16× refined trace closer) | {stats['stlrom_explained']} | {ran - stats['stlrom_agree']} |")
    print(f"| STLRom crashed or refused | {stats['stlrom_errors']} | {stats['stlrom_cases']} |")
    print(f"| … of those, with an until on a one-point interval `until_[c,c]` | {stats['stlrom_point_until']} | {stats['stlrom_errors']} |")
    print(f"| ergc's own semantics ≠ rtamt's: formulas with until/since/iff/xor (the operators whose semantics differ) | {stats['own_explained']} | {stats['ergc_vs_rtamt_differs']} |")
    print(f"\nTool errors: {stats['errors']}.\n")
    if own_diffs:
        print("## Where ergc's own semantics differs from rtamt's (first differing sample)\n")
        print("| case | formula | sample | ergc | rtamt (= `ergc --semantics rtamt`) |")
        print("|---|---|---|---|---|")
        for case, f, k, x, y in own_diffs:
            print(f"| {case} | `{f}` | {k} | {x} | {y} |")
        print()
    if disagreements:
        print("## Disagreements\n")
        print("| case | formula | with | detail |")
        print("|---|---|---|---|")
        for case, f, tool, detail in disagreements:
            print(f"| {case} | `{f}` | {tool} | {detail} |")


if __name__ == "__main__":
    main()
