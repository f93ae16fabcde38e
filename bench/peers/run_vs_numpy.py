#!/usr/bin/env python3
"""`dcoupling run` as a whole process against the numpy peer (formation_run_numpy.py) on the
same scenario: 256 agents, 200 noisy Euler steps, `--figures none`. Interleaved repetitions
(the machine is shared: both sides see the same load); prints the medians, the ratios, the
program's write rate (the same run with and without its trajectory rows), with the machine
and the date. Writes the table as JSON with --json.

  run_vs_numpy.py --binary build/release/apps/dcoupling [--repeat 15] [--json out.json]

Times: process CPU time (user + system, from getrusage) for whole processes; the peer's
in-process time is its simulation plus its writing (wall and CPU, printed by the peer).
"""
import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
PEER = os.path.join(HERE, "formation_run_numpy.py")


def child_cpu(cmd, env=None):
    """Runs cmd; (wall seconds, CPU seconds of the child (user + system), stdout)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.decode()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stdout.decode()


def machine():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "load": os.getloadavg(), "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--python", default="/usr/bin/python3")
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--agents", type=int, default=256)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--json")
    args = parser.parse_args()
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")  # one core each side
    with tempfile.TemporaryDirectory() as tmp:
        scenario = os.path.join(tmp, "formation.yaml")
        subprocess.run([args.python, PEER, "--write-scenario", scenario, "--agents", str(args.agents),
                        "--steps", str(args.steps)], check=True)
        # The same run without its trajectory rows: the difference is what the rows cost.
        quiet = os.path.join(tmp, "formation_unrecorded.yaml")
        with open(scenario) as f, open(quiet, "w") as g:
            g.write(f.read().replace("converged_below: 0}", "converged_below: 0, record_every: 1000000}"))
        run = [args.binary, "run", scenario, "--out", os.path.join(tmp, "cpp"), "--figures", "none", "--quiet"]
        unrecorded = [args.binary, "run", quiet, "--out", os.path.join(tmp, "cpp0"), "--figures", "none", "--quiet"]
        version = [args.binary, "--version"]
        peer = [args.python, PEER, "--scenario", scenario, "--out", os.path.join(tmp, "py")]
        t = {k: [] for k in ("cpp_wall", "cpp_cpu", "cpp0_cpu", "start_cpu", "peer_wall", "peer_cpu",
                             "peer_inprocess_wall", "peer_inprocess_cpu", "peer_simulate_wall")}
        for _ in range(args.repeat):
            wall, cpu, _ = child_cpu(run)
            t["cpp_wall"].append(wall)
            t["cpp_cpu"].append(cpu)
            t["cpp0_cpu"].append(child_cpu(unrecorded)[1])
            t["start_cpu"].append(child_cpu(version)[1])
            wall, cpu, out = child_cpu(peer, env)
            fields = out.split()
            t["peer_wall"].append(wall)
            t["peer_cpu"].append(cpu)
            t["peer_simulate_wall"].append(float(fields[1]))
            t["peer_inprocess_wall"].append(float(fields[1]) + float(fields[3]))
            t["peer_inprocess_cpu"].append(float(fields[5]))
        size = os.path.getsize(os.path.join(tmp, "cpp", "trajectory.csv"))
        peer_size = os.path.getsize(os.path.join(tmp, "py", "trajectory.csv"))
    med = {k: statistics.median(v) for k, v in t.items()}
    rows_cpu = med["cpp_cpu"] - med["cpp0_cpu"]
    result = {
        "machine": machine(), "agents": args.agents, "steps": args.steps, "repeat": args.repeat,
        "median_seconds": med, "min_seconds": {k: min(v) for k, v in t.items()},
        "trajectory_bytes": size, "peer_trajectory_bytes": peer_size,
        "rows_cpu_seconds": rows_cpu, "write_mb_per_s": size / rows_cpu / 1e6 if rows_cpu > 0 else float("inf"),
        "ratio_peer_inprocess_cpu_over_cpp_process_cpu": med["peer_inprocess_cpu"] / med["cpp_cpu"],
        "ratio_peer_inprocess_wall_over_cpp_process_wall": med["peer_inprocess_wall"] / med["cpp_wall"],
        "ratio_peer_process_cpu_over_cpp_process_cpu": med["peer_cpu"] / med["cpp_cpu"],
    }
    m = result["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, load {m['load'][0]:.2f}; {m['date']}; "
          f"{args.agents} agents x {args.steps} steps, {args.repeat} interleaved runs, medians")
    print(f"dcoupling run (whole process): CPU {med['cpp_cpu'] * 1e3:.1f} ms, wall {med['cpp_wall'] * 1e3:.1f} ms; "
          f"--version {med['start_cpu'] * 1e3:.1f} ms CPU")
    print(f"  trajectory rows: {rows_cpu * 1e3:.1f} ms CPU for {size / 1e6:.2f} MB -> {result['write_mb_per_s']:.0f} MB/s "
          f"(run {med['cpp_cpu'] * 1e3:.1f} ms - the same run unrecorded {med['cpp0_cpu'] * 1e3:.1f} ms)")
    print(f"numpy peer: in-process CPU {med['peer_inprocess_cpu'] * 1e3:.0f} ms (simulate + write; wall "
          f"{med['peer_inprocess_wall'] * 1e3:.0f} ms, of which simulate {med['peer_simulate_wall'] * 1e3:.0f} ms), "
          f"whole process CPU {med['peer_cpu'] * 1e3:.0f} ms")
    print(f"ratios: peer in-process CPU / dcoupling process CPU = "
          f"{result['ratio_peer_inprocess_cpu_over_cpp_process_cpu']:.2f}x; wall = "
          f"{result['ratio_peer_inprocess_wall_over_cpp_process_wall']:.2f}x; peer process / dcoupling process CPU = "
          f"{result['ratio_peer_process_cpu_over_cpp_process_cpu']:.2f}x")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
