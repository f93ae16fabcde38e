#!/usr/bin/env python3
"""The rps-style peer of dcoupling's barrier filter (benchmark only, never a test dependency):
one central QP per step for all robots, solved by Debian's python3-cvxopt, on the antipodal
swap of reproduce's experiment 12 (m robots on a circle of radius m / 4 m, each homing to the
antipode of its start). Written here from the published description of Robotarium's barrier
certificates (Wang, Ames and Egerstedt), not from its code:

    min  sum_i |u_i - u_nom,i|^2
    s.t. -2 e_ij^T (u_i - u_j) <= gamma h_ij^3,   h_ij = |x_i - x_j|^2 - D_s^2   (every pair i < j)
         -u_i,c <= gamma_w (x_i,c - lo_c - r)^3,  u_i,c <= gamma_w (hi_c - r - x_i,c)^3  (walls)

with e_ij = x_i - x_j from the true positions (the central solver knows every position exactly,
as the Robotarium's does), D_s = 2 radius, then each u_i scaled into |u_i| <= max_speed.
The nominal command is dcoupling's homing law with exact positions, u_nom = C (x - x_goal),
C = -I, scaled into the same limit; single integrators, explicit Euler at dt.

Prints one JSON line per swap size: collisions (pairs closer than 2 radius at some step, once
per pair), the minimum distance, arrivals (|x - x_goal|^2 < converged_below held at the end),
time to goal (the first step at which every robot is within it), and the mean wall time of
one step (QP set-up + solve + integration) and of the solve alone.

  /usr/bin/python3 bench/peers/swaps_cvxopt.py [--robots 8 16 32] [--gamma 100] [--json out.json]
"""
import argparse
import json
import sys
import time

import numpy as np

try:
    from cvxopt import matrix, solvers
except ImportError:  # pragma: no cover - the peer needs Debian's python3-cvxopt
    sys.exit("swaps_cvxopt.py needs cvxopt (apt-get install python3-cvxopt; run it with /usr/bin/python3)")


def swap(m):
    radius = 0.25 * m
    angles = 2 * np.pi * np.arange(m) / m
    starts = radius * np.vstack([np.cos(angles), np.sin(angles)])
    return starts, -starts, radius


def clip(u, limit):
    norms = np.linalg.norm(u, axis=0)
    over = norms > limit
    u[:, over] *= limit / norms[over]
    return u


def central_qp(x, nominal, args, lo, hi):
    """The central QP's optimum (2 x m); (u, solve seconds, status)."""
    n, m = x.shape
    pairs = m * (m - 1) // 2
    walls = 2 * n * m if lo is not None else 0
    G = np.zeros((pairs + walls, n * m))
    h = np.zeros(pairs + walls)
    contact = 2.0 * args.radius
    row = 0
    for i in range(m - 1):
        e = x[:, i:i + 1] - x[:, i + 1:]  # n x (m - i - 1)
        barrier = np.sum(e * e, axis=0) - contact * contact
        count = m - i - 1
        rows = slice(row, row + count)
        G[rows, n * i:n * i + n] = -2.0 * e.T
        for k in range(count):
            j = i + 1 + k
            G[row + k, n * j:n * j + n] = 2.0 * e[:, k]
        h[rows] = args.gamma * barrier ** 3
        row += count
    if walls:
        for i in range(m):
            for c in range(n):
                G[row, n * i + c] = -1.0
                h[row] = args.wall_gamma * (x[c, i] - lo[c] - args.radius) ** 3
                G[row + 1, n * i + c] = 1.0
                h[row + 1] = args.wall_gamma * (hi[c] - args.radius - x[c, i]) ** 3
                row += 2
    P = matrix(2.0 * np.eye(n * m))
    q = matrix(-2.0 * nominal.T.reshape(-1))
    start = time.perf_counter()
    result = solvers.qp(P, q, matrix(G), matrix(h))
    seconds = time.perf_counter() - start
    u = np.array(result["x"]).reshape(m, n).T
    return u, seconds, result["status"]


def run(m, args):
    x, goals, circle = swap(m)
    n = x.shape[0]
    lo = hi = None
    if not args.no_walls:
        lo = np.full(n, -(circle + 1.5))
        hi = np.full(n, circle + 1.5)
    contact = 2.0 * args.radius
    steps = int(round(args.duration / args.dt))
    collided = np.zeros((m, m), dtype=bool)
    closest = np.inf
    step_seconds = solve_seconds = 0.0
    arrived_at = None
    not_optimal = 0
    done = 0
    for step in range(steps):
        begin = time.perf_counter()
        nominal = clip(-(x - goals), args.max_speed)
        u, seconds, status = central_qp(x, nominal, args, lo, hi)
        not_optimal += status != "optimal"
        u = clip(u, args.max_speed)
        x = x + args.dt * u
        step_seconds += time.perf_counter() - begin
        solve_seconds += seconds
        done += 1
        d = np.linalg.norm(x[:, :, None] - x[:, None, :], axis=0)
        np.fill_diagonal(d, np.inf)
        closest = min(closest, float(d.min()))
        collided |= d < contact
        if np.all(np.sum((x - goals) ** 2, axis=0) < args.converged_below):
            arrived_at = (step + 1) * args.dt
            break
    arrived = int(np.sum(np.sum((x - goals) ** 2, axis=0) < args.converged_below))
    return {"robots": m, "steps": done, "collisions": int(np.triu(collided, 1).sum()),
            "min_distance": closest, "arrived": arrived, "time_to_goal": arrived_at,
            "not_optimal_steps": not_optimal, "step_seconds": step_seconds / done,
            "solve_seconds": solve_seconds / done}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--robots", type=int, nargs="+", default=[8, 16, 32])
    parser.add_argument("--radius", type=float, default=0.2)
    parser.add_argument("--gamma", type=float, default=100.0, help="pairwise gain of gamma h^3 (rps's default)")
    parser.add_argument("--wall-gamma", type=float, default=100.0)
    parser.add_argument("--no-walls", action="store_true")
    parser.add_argument("--max-speed", type=float, default=1.0)
    parser.add_argument("--dt", type=float, default=0.02)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--converged-below", type=float, default=1e-2)
    parser.add_argument("--json")
    args = parser.parse_args()
    # Loose tolerances and few iterations, as a per-step controller uses the solver.
    solvers.options["show_progress"] = False
    solvers.options["reltol"] = 1e-2
    solvers.options["feastol"] = 1e-2
    solvers.options["maxiters"] = 50
    rows = []
    for m in args.robots:
        row = run(m, args)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
