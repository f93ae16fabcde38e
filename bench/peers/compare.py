#!/usr/bin/env python3
"""Runs the C++ driver and the numpy peer on the same scenarios, seeds and exact distances
at each size; prints per-step times, their ratios, and the largest coordinate difference
between the two trajectories (checked against 1e-9). Writes the table as JSON (--json).

  compare.py --driver build/bench/bench/dcoupling_bench_peer_driver [--json out.json]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# m -> steps per run (fewer where a numpy step is slow); literal numpy stops at 256 (its
# |I| x m matrix H needs 4 GB at m = 1024).
SIZES = {4: 2000, 16: 1000, 64: 200, 256: 20, 1024: 10, 4096: 4}
LITERAL_MAX = 256
REPEAT = 5
TOLERANCE = 1e-9


def run(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        if line.startswith("seconds_per_step"):
            return [float(v) for v in line.split()[1:]]
    raise RuntimeError("no timing from " + " ".join(cmd))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--driver", required=True)
    parser.add_argument("--json")
    parser.add_argument("--python", default=sys.executable)
    args = parser.parse_args()
    rows, ok = [], True
    with tempfile.TemporaryDirectory() as tmp:
        for m, steps in SIZES.items():
            every = max(1, steps // 4)
            start, cpp_out = os.path.join(tmp, f"start{m}"), os.path.join(tmp, f"cpp{m}")
            common = ["--agents", str(m), "--steps", str(steps), "--repeat", str(REPEAT)]
            fast = run([args.driver, *common, "--path", "fast", "--snapshot-every", str(every),
                        "--start", start, "--out", cpp_out])
            measured = run([args.driver, *common, "--path", "measured"])
            cpp = np.loadtxt(cpp_out, ndmin=2)
            row = {"m": m, "steps": steps, "cpp_fast": fast, "cpp_measured": measured}
            for form in ("allpairs", "literal"):
                if form == "literal" and m > LITERAL_MAX:
                    continue
                py_out = os.path.join(tmp, f"py{form}{m}")
                t = run([args.python, os.path.join(HERE, "formation_numpy.py"), "--start", start, "--form", form,
                         "--steps", str(steps), "--snapshot-every", str(every), "--repeat", str(REPEAT),
                         "--out", py_out])
                py = np.loadtxt(py_out, ndmin=2)
                diff = float(np.max(np.abs(py - cpp))) if py.shape == cpp.shape else float("inf")
                row[f"numpy_{form}"] = t
                row[f"diff_{form}"] = diff
                ok = ok and diff <= TOLERANCE
            best_numpy = min(row[k][0] for k in ("numpy_allpairs", "numpy_literal") if k in row)
            row["ratio_best_numpy_over_cpp_fast"] = best_numpy / fast[0]
            row["ratio_allpairs_over_cpp_measured"] = row["numpy_allpairs"][0] / measured[0]
            rows.append(row)
            print(f"m={m:5d} cpp(c) {fast[0]:.3g}s cpp(b) {measured[0]:.3g}s numpy allpairs "
                  f"{row['numpy_allpairs'][0]:.3g}s" +
                  (f" literal {row['numpy_literal'][0]:.3g}s" if "numpy_literal" in row else "") +
                  f" | best numpy/cpp(c) {row['ratio_best_numpy_over_cpp_fast']:.1f}x"
                  f" allpairs/cpp(b) {row['ratio_allpairs_over_cpp_measured']:.1f}x"
                  f" | max diff allpairs {row['diff_allpairs']:.2e}" +
                  (f" literal {row['diff_literal']:.2e}" if "diff_literal" in row else ""), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "tolerance": TOLERANCE, "agree": ok}, f, indent=1)
    print("trajectories agree to 1e-9" if ok else "TRAJECTORIES DIFFER beyond 1e-9")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
