#!/usr/bin/env python3
"""`ergc monitor` end to end on the 800,001-row CSV against STLRom's Python API, and the online
monitors' cost per sample (ergc's `monitor::Monitor`, rtamt's and STLRom's online monitors), in
one run, with the machine load before and after. Writes bench/online.md.

    target/bench-venv/bin/python bench/online.py      (after `cargo build --release --bin ergc
                                                       --example bench_ergc` and bench_ergc traces)

Reuses bench/run.py's traces (bench/out/traces/reach_avoid_800001.csv, written by
`bench_ergc traces`), timing rule (median of REPS after one untimed warm-up) and CSV reader.
"""
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run  # noqa: E402  (bench/run.py: FORMULAS, timed, read_csv, stlrom_driver, ergc)

import rtamt  # noqa: E402
import stlrom  # noqa: E402

ROOT = run.ROOT
TRACE = os.path.join(run.OUT, "traces", "reach_avoid_800001.csv")
SPEC = os.path.join(run.OUT, "reach_avoid.stl")
NESTED = "G[0,10] F[0,2] (a > 0)"
DT = 0.01


def load():
    return open("/proc/loadavg").read().split()[:3]


def main():
    lines = []
    before = load()
    if not os.path.exists(TRACE):
        run.ergc("traces", os.path.join(run.OUT, "traces"))
    f = run.FORMULAS["reach_avoid"]
    with open(SPEC, "w") as fh:
        fh.write("signal r1, r2, r3\nspec " + f["title"] + "\n")

    # 1. End to end on the 800,001-row CSV.
    def cli():
        out = subprocess.run([run.ERGC, "monitor", SPEC, "--trace", TRACE, "--format", "json"], capture_output=True, text=True)
        if out.returncode not in (0, 3):
            raise RuntimeError(out.stderr)
        return float(__import__("json").loads(out.stdout)["robustness"])

    cli_med, cli_min, cli_value = run.timed(11, cli)
    header, columns = run.read_csv(TRACE)
    api_med, api_min, api_value = run.timed(5, lambda: run.stlrom_driver(stlrom, f, header, columns).get_rob("phi", 0.0))
    lines.append("## `ergc monitor` end to end on the 800,001-row CSV\n")
    lines.append(f"Formula `{f['title']}`, trace `bench/out/traces/reach_avoid_800001.csv` ({os.path.getsize(TRACE):,} bytes).\n")
    lines.append("| tool | median | min | robustness at t0 |")
    lines.append("|---|---|---|---|")
    lines.append(f"| `ergc monitor` (process start, read, parse, evaluate, print; 11 runs) | {cli_med * 1e3:.1f} ms | {cli_min * 1e3:.1f} ms | {cli_value!r} |")
    lines.append(f"| STLRom Python API (add_sample × 800,001 from lists already in memory + get_rob; 5 runs) | {api_med * 1e3:.1f} ms | {api_min * 1e3:.1f} ms | {api_value!r} |")
    lines.append(f"\nRatio (STLRom API / ergc end to end, medians): **{api_med / cli_med:.2f}×**. Same value: {abs(api_value - cli_value) <= 1e-9}.\n")

    # 2. Online cost per sample, G[0,10] F[0,2] (a > 0) on a 10 ms grid (a window of 1,200 samples).
    n = 20_000
    a = [__import__("math").sin(0.37 * k * DT + 0.5) - 0.2 for k in range(n)]
    ergc_online = run.ergc("online", NESTED, str(200_000), "5")

    def rtamt_run():
        s = rtamt.StlDiscreteTimeSpecification()
        s.declare_var("a", "float")
        s.set_sampling_period(10, "ms", 0.1)
        s.spec = "always[0:10](eventually[0:2](a > 0))"
        s.parse()
        s.pastify()
        r = None
        for k in range(n):
            r = s.update(k * 10, [("a", a[k])])  # time in ms, the sampling period's unit
        return r

    def stlrom_run():
        d = stlrom.STLDriver()
        d.parse_string("signal a\nphi := alw_[0,10] (ev_[0,2] (a[t] > 0))\n")
        r = None
        for k in range(n):
            d.add_sample([k * DT, a[k]])
            r = d.get_online_rob("phi")
        return r

    rt_med, rt_min, rt_value = run.timed(3, rtamt_run)
    sr_med, sr_min, sr_value = run.timed(3, stlrom_run)
    lines.append("## Online update cost per sample\n")
    lines.append(f"`{NESTED}` on a 10 ms grid (the window spans 1,200 samples); one sample per call, the verdicts read after each.\n")
    lines.append("| monitor | samples per run | median per sample | min per sample | last value |")
    lines.append("|---|---|---|---|---|")
    lines.append(f"| ergc `Monitor::update` + `take_finalized` (Rust, 5 runs) | 200,000 | {ergc_online['median_s_per_sample'] * 1e9:.0f} ns | {ergc_online['min_s_per_sample'] * 1e9:.0f} ns | {ergc_online['last']!r} (final verdict, 1,201 samples = 12.01 s late) |")
    lines.append(f"| rtamt 0.4.10 `update` after `pastify` (discrete time, 10 ms period; 3 runs) | {n:,} | {rt_med / n * 1e6:.1f} µs | {rt_min / n * 1e6:.1f} µs | {rt_value!r} (pastified: the verdict 12 s back) |")
    lines.append(f"| STLRom 0.4.0 `add_sample` + `get_online_rob` (3 runs) | {n:,} | {sr_med / n * 1e6:.1f} µs | {sr_min / n * 1e6:.1f} µs | {sr_value!r} (value, lower, upper at t0) |")
    ratio_rt = rt_med / n / ergc_online["median_s_per_sample"]
    ratio_sr = sr_med / n / ergc_online["median_s_per_sample"]
    lines.append(f"\nPer sample, ergc is {ratio_rt:,.0f}× faster than rtamt and {ratio_sr:,.0f}× faster than STLRom here. The three do not compute the same thing at each step: ergc emits each verdict once, when final; rtamt's pastified monitor reports the verdict of the sample 12 s back; STLRom re-evaluates the robustness interval at t0 on the whole prefix.\n")
    after = load()
    head = ["# Online monitoring and end-to-end trace reading (bench/online.py)\n",
            f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {os.cpu_count()} CPUs shared with other builds; load average (1, 5, 15 min) {' '.join(before)} before, {' '.join(after)} after.\n"]
    open(os.path.join(ROOT, "bench", "online.md"), "w").write("\n".join(head + lines) + "\n")
    print("\n".join(head + lines))


if __name__ == "__main__":
    main()
