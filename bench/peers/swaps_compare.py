#!/usr/bin/env python3
"""dcoupling's decentralised barrier filter against the rps-style central QP (swaps_cvxopt.py)
on the same antipodal swaps: m robots on a circle of radius m / 4 m homing to the antipodes of
their starts, radius 0.2 m, |u| <= 1 m/s, C = -I, dt = 0.02 s, walls 1.5 m outside the circle.
Exact positions on both sides (the central solver knows them; dcoupling gets exact ranges,
so margin: auto is 0), dcoupling with deadlock.sidestep (the exact swap is symmetric: without
it the ring pins at the centre, docs/theory.md §8.5). Prints collisions, time to goal and time
per step side by side, and the ratios, with the machine and the date.

  /usr/bin/python3 bench/peers/swaps_compare.py --binary build/release/apps/dcoupling [--json out.json]

dcoupling's time per step is its whole process (`run --figures none`, nothing recorded but the
summary: simulation.record_every past the end) in CPU seconds over the steps it ran, so it also
pays for start-up, parsing and the summary; the peer's is its loop's wall time per step.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from run_vs_numpy import child_cpu, machine  # noqa: E402


def scenario(m, duration):
    radius = 0.25 * m
    anchor, wall = radius + 2.0, radius + 1.5
    lines = [
        "task: homing",
        f"anchors: [[{-anchor}, {-anchor}], [{anchor}, {-anchor}], [{anchor}, {anchor}], [{-anchor}, {anchor}]]",
        "controller: {gain: -1}",
        "agents:",
    ]
    for k in range(m):
        a = 2 * math.pi * k / m
        x, y = radius * math.cos(a), radius * math.sin(a)
        lines.append(f"  - {{start: [{x!r}, {y!r}], target: [{-x!r}, {-y!r}]}}")
    lines += [
        f"simulation: {{dt: 0.02, duration: {duration}, converged_below: 0.01, record_every: 100000000}}",
        "agent_model: {max_speed: 1}",
        f"safety: {{radius: 0.2, gamma: 5, boundary: [[{-wall}, {-wall}], [{wall}, {wall}]], margin: auto, "
        "neighbours: 8, deadlock: {sidestep: true}}",
    ]
    return "\n".join(lines) + "\n"


def dcoupling(binary, m, duration, folder):
    path = os.path.join(folder, f"swap{m}.yaml")
    with open(path, "w") as f:
        f.write(scenario(m, duration))
    out = os.path.join(folder, f"out{m}")
    wall, cpu, _ = child_cpu([binary, "run", path, "--figures", "none", "--out", out])
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    steps = summary["steps"]
    agents = summary["agents"]
    arrived = sum(a["status"] == "converged" for a in agents)
    safety = summary["safety"]
    return {"robots": m, "steps": steps, "collisions": safety["collisions"],
            "min_distance": safety["min_distance"], "arrived": arrived,
            "time_to_goal": summary["time"] if arrived == m else None,
            "deadlocked": safety["deadlocked"], "step_seconds": cpu / max(steps, 1), "process_seconds": cpu}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--python", default="/usr/bin/python3")
    parser.add_argument("--robots", type=int, nargs="+", default=[8, 16, 32])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for m in args.robots:
            ours = dcoupling(args.binary, m, args.duration, folder)
            _, _, text = child_cpu([args.python, os.path.join(HERE, "swaps_cvxopt.py"), "--robots", str(m),
                                    "--duration", str(args.duration)])
            peer = json.loads(text.strip().splitlines()[-1])
            rows.append({"robots": m, "dcoupling": ours, "central_qp": peer,
                         "step_time_ratio": peer["step_seconds"] / ours["step_seconds"]})
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, load {info['load'][0]:.2f}; {info['date']}")
    print(f"{'robots':>6} | {'collisions':>15} | {'min distance (m)':>17} | {'time to goal (s)':>17} | "
          f"{'time per step (ms)':>21} | ratio")
    print(f"{'':>6} | {'ours':>7} {'peer':>7} | {'ours':>8} {'peer':>8} | {'ours':>8} {'peer':>8} | "
          f"{'ours':>10} {'peer':>10} |")

    def t(v):
        return "none" if v is None else f"{v:.2f}"

    for r in rows:
        a, b = r["dcoupling"], r["central_qp"]
        print(f"{r['robots']:>6} | {a['collisions']:>7} {b['collisions']:>7} | {a['min_distance']:>8.4f} "
              f"{b['min_distance']:>8.4f} | {t(a['time_to_goal']):>8} {t(b['time_to_goal']):>8} | "
              f"{1e3 * a['step_seconds']:>10.4f} {1e3 * b['step_seconds']:>10.3f} | {r['step_time_ratio']:.0f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": info, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
