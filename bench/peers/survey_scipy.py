#!/usr/bin/python3
"""The anchor survey of `dcoupling survey` against scipy.optimize.least_squares on the same
problem: data/uwb-planar/dynamic_mid_ranges.csv, planar (anchors at ZA, tags at ZT), the same
Huber loss and scale, both seeded from the same prior (the hand-surveyed anchors, every tag
position at the anchors' centroid for scipy; dcoupling seeds positions itself).

scipy gets an analytic sparse Jacobian (jac_sparsity) and method 'trf' with the 'lsmr'
trust-region solver, the usual choice for large sparse problems. Prints both wall times,
their ratio, both residual RMS values and the largest difference between the two sets of
anchors after rigid alignment to the prior.

  /usr/bin/python3 bench/peers/survey_scipy.py --dcoupling build/release/apps/dcoupling [--json out.json]
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "data", "uwb-planar")
ZA, ZT, SCALE = 1.044, 0.964, 0.1


def load():
    anchors = {}
    with open(os.path.join(DATA, "anchors.csv")) as f:
        for row in csv.DictReader(f):
            anchors[row["anchor_id"]] = (float(row["x"]), float(row["y"]))
    ids = list(anchors)
    positions, rows = {}, []
    with open(os.path.join(DATA, "dynamic_mid_ranges.csv")) as f:
        for row in csv.DictReader(f):
            key = (row["epoch"], row["tag_id"])
            k = positions.setdefault(key, len(positions))
            rows.append((ids.index(row["anchor_id"]), k, float(row["range"])))
    prior = np.array([anchors[i] for i in ids])
    return ids, prior, len(positions), np.array(rows)


def kabsch(points, reference):
    pc, rc = points.mean(0), reference.mean(0)
    u, _, vt = np.linalg.svd((points - pc).T @ (reference - rc))
    d = np.sign(np.linalg.det(u @ vt))
    rot = (u @ np.diag([1, d]) @ vt).T
    return (rot @ (points - pc).T).T + rc


def scipy_survey(prior, m, rows):
    p = len(prior)
    a_idx, k_idx, r = rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2]
    dz2 = (ZA - ZT) ** 2
    # Gauge as in dcoupling: anchor 0 fixed, anchor 1's y fixed.
    free_anchor = [(j, c) for j in range(p) for c in range(2) if not (j == 0 or (j == 1 and c == 1))]
    na = len(free_anchor)
    col_of = {jc: i for i, jc in enumerate(free_anchor)}
    fixed = prior.copy()

    def unpack(x):
        anchors = fixed.copy()
        for i, (j, c) in enumerate(free_anchor):
            anchors[j, c] = x[i]
        return anchors, x[na:].reshape(m, 2)

    def residuals(x):
        anchors, pos = unpack(x)
        d = pos[k_idx] - anchors[a_idx]
        return r - np.sqrt((d ** 2).sum(1) + dz2)

    rows_n = len(r)
    sparsity = lil_matrix((rows_n, na + 2 * m), dtype=int)
    anchor_cols = [[col_of.get((j, c), -1) for c in range(2)] for j in range(p)]
    for i in range(rows_n):
        for c in range(2):
            col = anchor_cols[a_idx[i]][c]
            if col >= 0:
                sparsity[i, col] = 1
            sparsity[i, na + 2 * k_idx[i] + c] = 1
    sparsity = sparsity.tocsr()

    x0 = np.concatenate([[prior[j, c] for j, c in free_anchor], np.tile(prior.mean(0), m)])
    t0 = time.perf_counter()
    sol = least_squares(residuals, x0, jac=jacobian_fast(sparsity, na, free_anchor, unpack, k_idx, a_idx, dz2),
                        jac_sparsity=None, method="trf", tr_solver="lsmr", loss="huber", f_scale=SCALE,
                        x_scale="jac")
    seconds = time.perf_counter() - t0
    anchors, _ = unpack(sol.x)
    return seconds, anchors, np.sqrt(np.mean(sol.fun ** 2)), sol.nfev


def jacobian_fast(sparsity, na, free_anchor, unpack, k_idx, a_idx, dz2):
    """Analytic Jacobian in CSR with the sparsity pattern's layout, vectorised."""
    coo = sparsity.tocoo()
    order = np.lexsort((coo.col, coo.row))
    row, col = coo.row[order], coo.col[order]
    is_pos = col >= na
    comp = np.where(is_pos, (col - na) % 2, np.array([free_anchor[c][1] if c < na else 0 for c in col]))
    sign = np.where(is_pos, -1.0, 1.0)
    from scipy.sparse import csr_matrix
    shape = sparsity.shape

    def jac(x):
        anchors, pos = unpack(x)
        d = pos[k_idx] - anchors[a_idx]
        rho = np.sqrt((d ** 2).sum(1) + dz2)
        u = d / rho[:, None]
        return csr_matrix((sign * u[row, comp], (row, col)), shape=shape)

    return jac


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--dcoupling", required=True)
    parser.add_argument("--json")
    args = parser.parse_args()
    ids, prior, m, rows = load()
    with tempfile.TemporaryDirectory() as tmp:
        summary = os.path.join(tmp, "s.json")
        cmd = [args.dcoupling, "survey", "--ranges", os.path.join(DATA, "dynamic_mid_ranges.csv"), "--anchor-height",
               str(ZA), "--tag-height", str(ZT), "--prior", os.path.join(DATA, "anchors.csv"), "--loss-scale",
               str(SCALE), "--out", os.path.join(tmp, "a.csv"), "--summary", summary]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        wall_cpp = time.perf_counter() - t0
        s = json.load(open(summary))
        cpp = np.array([[e["x"], e["y"]] for e in s["anchor_estimates"]])
    seconds_py, anchors_py, rms_py, nfev = scipy_survey(prior, m, rows)
    diff = np.abs(kabsch(anchors_py, prior) - cpp).max()
    result = {"problem": "dynamic_mid_ranges.csv planar survey", "ranges": int(len(rows)), "positions": m,
              "dcoupling_wall_s": wall_cpp, "dcoupling_solve_s": s["seconds"], "dcoupling_residual_rms": s["residual_rms"],
              "scipy_solve_s": seconds_py, "scipy_nfev": int(nfev), "scipy_residual_rms": float(rms_py),
              "ratio_scipy_over_dcoupling_wall": seconds_py / wall_cpp, "max_anchor_difference_m": float(diff)}
    for k, v in result.items():
        print(f"{k}: {v}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
