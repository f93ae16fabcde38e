#!/usr/bin/env python3
"""`dcoupling run` of a noisy formation, as a researcher would write it in numpy (vectorised).

Same model as the scenario the C++ program runs: n = 2, C = gain I, Euler steps
x <- x + dt C (X̃ - X_eq), every agent k estimating itself from its own m noisy ranges
(d + U[-eps, eps], one draw per range) with the closed form of docs/theory.md §4,
x̃_k = W (d_k ∘ d_k) + c; the formation error W (Kabsch, eq:formation_error) after every
step; the run recorded and written as the program writes it: trajectory.csv
(t,agent,x,y,est_x,est_y, one row per agent per step) and metrics.csv (t,W), numbers with
17 significant digits (numpy's round-trip form for savetxt).

  formation_run_numpy.py --write-scenario FILE [--agents 256] [--steps 200]
      the scenario both sides run (seeded; explicit start positions, so both start alike)
  formation_run_numpy.py --scenario FILE --out DIR
      runs it; prints "simulate_seconds S write_seconds W cpu_seconds C": wall time of the
      simulation and of the writing in this process (after the imports and the scenario
      read), and the process CPU time of both together
"""
import argparse
import os
import time

import numpy as np


def write_scenario(path, agents, steps, seed=27):
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(agents)))
    grid = np.array([(i % side, i // side) for i in range(agents)], dtype=float) * 2.0
    formation = grid + rng.uniform(-0.3, 0.3, grid.shape)  # not collinear, no repeated points
    angle = np.radians(20.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    start = formation @ rotation.T + rng.uniform(-1.0, 1.0, formation.shape) + [5.0, -3.0]

    def points(a):
        return "[" + ", ".join(f"[{x!r}, {y!r}]" for x, y in a) + "]"

    with open(path, "w") as f:
        f.write("# A noisy formation of %d agents over %d Euler steps: bench/peers/formation_run_numpy.py\n"
                % (agents, steps))
        f.write("task: formation\nseed: 1\n")
        f.write("formation: %s\n" % points(formation))
        f.write("start:\n  positions: %s\n" % points(start))
        f.write("controller: {law: distance-coupled, gain: -2}\n")
        f.write("noise: {model: uniform, magnitude: 0.1}\n")
        f.write("simulation: {integrator: euler, dt: 0.01, duration: %r, converged_below: 0}\n" % (steps * 0.01))


def read_scenario(path):
    import yaml  # python3-yaml

    with open(path) as f:
        s = yaml.safe_load(f)
    sim = s["simulation"]
    return (np.array(s["formation"], dtype=float).T, np.array(s["start"]["positions"], dtype=float).T,
            float(s["controller"]["gain"]), float(s["noise"]["magnitude"]), float(sim["dt"]),
            int(np.floor(float(sim["duration"]) / float(sim["dt"]) + 1e-9)), int(s.get("seed", 1)))


def formation_error(X, Xeq):
    """W(X) of eq:formation_error: Kabsch (proper rotation) of X onto X_eq, sum of norms."""
    x_bar, a_bar = X.mean(axis=1, keepdims=True), Xeq.mean(axis=1, keepdims=True)
    U, _, Vt = np.linalg.svd((Xeq - a_bar) @ (X - x_bar).T)
    D = np.eye(X.shape[0])
    D[-1, -1] = np.sign(np.linalg.det(U @ Vt))
    R = U @ D @ Vt
    return np.linalg.norm(R @ (X - x_bar) + a_bar - Xeq, axis=0).sum()


def simulate(Xeq, X0, gain, eps, dt, steps, seed):
    n, m = Xeq.shape
    centred = Xeq - Xeq.mean(axis=1, keepdims=True)
    W = -0.5 * np.linalg.solve(centred @ centred.T, centred)
    c = -W @ (Xeq * Xeq).sum(axis=0)
    rng = np.random.default_rng(seed)
    X = X0.copy()
    record = np.empty((steps + 1, m, 2 * n))
    errors = np.empty(steps + 1)
    for k in range(steps + 1):
        diff = X[:, :, None] - X[:, None, :]
        D = np.sqrt((diff * diff).sum(axis=0)) + rng.uniform(-eps, eps, (m, m))  # row k: agent k's ranges
        np.fill_diagonal(D, 0.0)
        estimates = W @ (D * D).T + c[:, None]  # column k: agent k's estimate of itself
        record[k, :, :n] = X.T
        record[k, :, n:] = estimates.T
        errors[k] = formation_error(X, Xeq)
        if k < steps:
            X = X + dt * gain * (estimates - Xeq)
    return record, errors


def write_outputs(out, record, errors, dt):
    steps, m, columns = record.shape
    t = np.round(np.arange(steps) * dt, 12)
    rows = np.empty((steps * m, 2 + columns))
    rows[:, 0] = np.repeat(t, m)
    rows[:, 1] = np.tile(np.arange(m), steps)
    rows[:, 2:] = record.reshape(steps * m, columns)
    os.makedirs(out, exist_ok=True)
    np.savetxt(os.path.join(out, "trajectory.csv"), rows, delimiter=",", header="t,agent,x,y,est_x,est_y",
               comments="", fmt=["%.15g", "%d"] + ["%.17g"] * columns)
    np.savetxt(os.path.join(out, "metrics.csv"), np.column_stack([t, errors]), delimiter=",", header="t,W",
               comments="", fmt=["%.15g", "%.17g"])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--write-scenario")
    parser.add_argument("--agents", type=int, default=256)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--scenario")
    parser.add_argument("--out")
    args = parser.parse_args()
    if args.write_scenario:
        write_scenario(args.write_scenario, args.agents, args.steps)
        return
    Xeq, X0, gain, eps, dt, steps, seed = read_scenario(args.scenario)
    c0, t0 = time.process_time(), time.perf_counter()
    record, errors = simulate(Xeq, X0, gain, eps, dt, steps, seed)
    t1 = time.perf_counter()
    write_outputs(args.out, record, errors, dt)
    t2, c2 = time.perf_counter(), time.process_time()
    print(f"simulate_seconds {t1 - t0:.6f} write_seconds {t2 - t1:.6f} cpu_seconds {c2 - c0:.6f}")


if __name__ == "__main__":
    main()
