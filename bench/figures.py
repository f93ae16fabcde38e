#!/usr/bin/env python3
"""Figure time of `dcoupling run` against agents and steps (figures must cost O(rows), not more).

For each (agents, steps) a circle formation is run twice through the real binary, with
`--figures none` and `--figures all`; the figure time is the difference of the wall times
(best of --repeat). Writes bench/results/figures.json; bench/report.py puts it in
docs/performance.md.

    /usr/bin/python3 bench/figures.py [--cli build/release/apps/dcoupling] [--repeat 3]
"""
import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def scenario(agents, steps):
    points = ", ".join(f"[{10 * math.cos(2 * math.pi * k / agents):.6f}, {10 * math.sin(2 * math.pi * k / agents):.6f}]"
                       for k in range(agents))
    dt = 0.01
    return (f"task: formation\nformation: [{points}]\nstart: {{perturbation: 2}}\ncontroller: {{gain: -5}}\n"
            f"simulation: {{dt: {dt}, duration: {steps * dt:.6g}, converged_below: 0}}\n")


def measure(cli, path, out, figures):
    """(wall seconds, CPU seconds of the run and its gnuplot children): CPU time is what a
    shared, loaded machine does not inflate."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([cli, "run", path, "--out", out, "--figures", figures], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--cli", default=os.path.join(ROOT, "build", "release", "apps", "dcoupling"))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--grid", default="100x200,500x200,2000x200,500x1000,500x5000")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for cell in args.grid.split(","):
            agents, steps = (int(v) for v in cell.split("x"))
            path = os.path.join(tmp, f"f{agents}x{steps}.yaml")
            with open(path, "w") as f:
                f.write(scenario(agents, steps))
            out = os.path.join(tmp, "out")
            none = min(measure(args.cli, path, out, "none") for _ in range(args.repeat))
            full = min(measure(args.cli, path, out, "all") for _ in range(args.repeat))
            rows.append({"agents": agents, "steps": steps, "rows": agents * (steps + 1), "run_seconds": full[0],
                         "data_only_seconds": none[0], "figure_seconds": max(0.0, full[0] - none[0]),
                         "run_cpu_seconds": full[1], "figure_cpu_seconds": max(0.0, full[1] - none[1])})
            print(f"{agents:6d} agents x {steps:5d} steps: run {full[0]:7.2f} s wall ({full[1]:6.2f} s CPU), "
                  f"data only {none[0]:6.2f} s, figures {full[0] - none[0]:6.2f} s wall "
                  f"({full[1] - none[1]:6.2f} s CPU)", flush=True)
    machine = {"cpu": next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?"),
               "cores": os.cpu_count(), "load": open("/proc/loadavg").read().split()[:3],
               "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    with open(os.path.join(ROOT, "bench", "results", "figures.json"), "w") as f:
        json.dump({"machine": machine, "repeat": args.repeat, "results": rows}, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    sys.exit(main())
