"""Rest-to-rest moves under an input bound (docs/results.md#input-bounds): for every distance
d ∈ {2, 5, 10, 20} m, bound u_max ∈ {0.3, 0.5, 1, 2} and scene (open space, or past one
obstacle), writes one mission file, runs `ergc simulate` (the ERG at its defaults) and
`ergc simulate --controller hocbf` (the HOCBF baseline) with the release binary, reads each
run's report.json and prints the markdown table of docs/results.md: each controller's agent
completion time t_a, its ratio to the bang-bang lower bound 2·√(d/u_max) (the least time any
controller with |u_i| ≤ u_max needs for a rest-to-rest move of d along one axis), its max |u|
and whether the run was safe, and the gains the program ran with (from `ergc compile --emit json`).
Nothing is filled in: a cell comes from one report.

The mission: `plant double_integrator { kp = auto, kd = auto, start = (0, 0), u_max = U }` (the
gains the checker chooses for the bound, docs/method.md#automatic-gains; `ERGC_GAINS="kp = -2, kd =
-3"` runs the earlier fixed gains instead), goal
`circle((d, 0), 0.1)`, `spec F[0, W] in(goal)` with W = 10·2√(d/u_max) + 10 s (a window that does
not bind), horizon W + 10 s, dt = 0.01 s; the obstacle scene adds `circle((d/2, 0.8), 0.5)`
(0.3 m beside the straight line). Records the load average before and after.

Usage: python3 bench/input_bounds.py [OUT_DIR]   (default bench/out/input_bounds; builds
`cargo build --release -p ergc-cli` first unless ERGC_NO_BUILD=1; ERGC_BIN runs another binary).
"""

import json
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ERGC = os.environ.get("ERGC_BIN", os.path.join(ROOT, "target", "release", "ergc"))
DISTANCES = [2.0, 5.0, 10.0, 20.0]
BOUNDS = [0.3, 0.5, 1.0, 2.0]
SCENES = ["open", "obstacle"]


GAINS = os.environ.get("ERGC_GAINS", "kp = auto, kd = auto")


def mission(d, u_max, scene):
    bang = 2.0 * math.sqrt(d / u_max)
    window = math.ceil(10.0 * bang + 10.0)
    obstacle = f"obstacle rock = circle(({d / 2:g}, 0.8), 0.5)\n" if scene == "obstacle" else ""
    return (
        f"plant double_integrator {{ {GAINS}, start = (0, 0), u_max = {u_max:g} }}\n"
        "hocbf { alpha1 = 1, alpha2 = 1 }\n"
        f"simulate {{ dt = 0.01, horizon = {window + 10} }}\n"
        f"region goal = circle(({d:g}, 0), 0.1)\n"
        f"{obstacle}"
        f"spec F[0, {window}] in(goal)\n"
    )


def run(path, out, controller):
    cmd = [ERGC, "simulate", path, "--out", out, "--force", "--controller", controller]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    report = os.path.join(out, "report.json")
    if not os.path.exists(report):
        raise SystemExit(f"{' '.join(cmd)}: no report ({proc.returncode})\n{proc.stderr}")
    with open(report) as f:
        r = json.load(f)
    return {
        "t_a": r["completion"]["t_a"],
        "safe": r["verdict"]["safe"],
        "summary": r["verdict"]["summary"],
        "max_u": (r.get("max_input") or {}).get("max"),
    }


def gains(path):
    proc = subprocess.run([ERGC, "compile", path, "--emit", "json"], cwd=ROOT, capture_output=True, text=True)
    try:
        k = json.loads(proc.stdout)["plant"]["k"]
    except (json.JSONDecodeError, KeyError):
        return "–"
    kp, kd = k["data"][0], k["data"][k["cols"] // 2]
    return f"{kp:.3g}, {kd:.3g}"


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "bench", "out", "input_bounds")
    os.makedirs(out_dir, exist_ok=True)
    if os.environ.get("ERGC_NO_BUILD") != "1":
        subprocess.run(["cargo", "build", "--release", "-p", "ergc-cli"], cwd=ROOT, check=True)
    load_before = os.getloadavg()
    rows = []
    for scene in SCENES:
        for u_max in BOUNDS:
            for d in DISTANCES:
                name = f"move_{scene}_{d:g}m_u{u_max:g}".replace(".", "p")
                path = os.path.join(out_dir, name + ".stl")
                with open(path, "w") as f:
                    f.write(mission(d, u_max, scene))
                erg = run(path, os.path.join(out_dir, name, "erg"), "erg")
                hocbf = run(path, os.path.join(out_dir, name, "hocbf"), "hocbf")
                erg["gains"] = gains(path)
                rows.append((scene, d, u_max, 2.0 * math.sqrt(d / u_max), erg, hocbf))
                print(f"{name}: erg {erg}, hocbf {hocbf}", file=sys.stderr, flush=True)
    load_after = os.getloadavg()

    def cell(r, bang):
        if r["t_a"] is None:
            return "never", "–"
        return f"{r['t_a']:.2f}", f"{r['t_a'] / bang:.2f}×"

    print(f"Load average {load_before[0]:.2f} before, {load_after[0]:.2f} after (1 min).\n")
    print("| scene | d (m) | u_max | kp, kd | bang-bang (s) | ERG t_a (s) | ERG / bang-bang | ERG max \\|u\\| | ERG verdict | HOCBF t_a (s) | HOCBF / bang-bang | HOCBF max \\|u\\| | HOCBF verdict |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene, d, u_max, bang, erg, hocbf in rows:
        e_t, e_r = cell(erg, bang)
        h_t, h_r = cell(hocbf, bang)
        fmt = lambda v: "–" if v is None else f"{v:.3f}"
        print(
            f"| {scene} | {d:g} | {u_max:g} | {erg['gains']} | {bang:.2f} | {e_t} | {e_r} | {fmt(erg['max_u'])} | {erg['summary']} "
            f"| {h_t} | {h_r} | {fmt(hocbf['max_u'])} | {hocbf['summary']} |"
        )
    open_ratios = [e["t_a"] / b for s, _, _, b, e, _ in rows if s == "open" and e["t_a"] is not None]
    never = sum(1 for s, _, _, _, e, _ in rows if s == "open" and e["t_a"] is None)
    unsafe = sum(1 for *_, e, h in rows for r in (e, h) if not r["safe"])
    print()
    within = sum(1 for s, _, _, b, e, _ in rows if s == "open" and e["t_a"] is not None and e["t_a"] <= 2.0 * b)
    print(f"Open-space rows within 2x of bang-bang: {within} of {sum(1 for r in rows if r[0] == 'open')}.")
    print(f"Open space: ERG / bang-bang from {min(open_ratios):.2f}× to {max(open_ratios):.2f}× ({never} rows never complete); unsafe runs: {unsafe}.")


if __name__ == "__main__":
    main()
