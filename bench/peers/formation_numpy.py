#!/usr/bin/env python3
"""The formation simulation as a researcher would write it in numpy (vectorised).

Same model as dcoupling's simulate_formation with exact distances: n = 2, C = -I, Euler
x <- x + dt C (X̃ - X_eq), X̃ the distance-coupled estimates of all agents, and the
formation error W (Kabsch) after every step as the simulator computes it. Two forms:

  literal   the paper's formula: A, b, K = (A^T A)^{-1} A^T from X_eq over all pairs I,
            H(X) (|I| x m) from the all-pairs distance matrix, X̃ = K (H - B).
  allpairs  the all-pairs distances D (m x m) and the closed form of docs/theory.md §4,
            X̃ = W (D∘D) + c 1^T with W = -1/2 S^{-1} (X_eq - x̄ 1^T), c = -W |x_eq|^2.

Reads X_eq and X(0) from the file the C++ driver wrote (2n rows of m values), runs
--steps steps, prints "seconds_per_step median min max" (process CPU time) over --repeat runs and writes the
snapshots X(0), X(K), ..., X(N) (K = --snapshot-every) like the driver does.
"""
import argparse
import time

import numpy as np


def pairwise_distances(X):
    diff = X[:, :, None] - X[:, None, :]
    return np.sqrt((diff * diff).sum(axis=0))  # D[i, k] = |x_k - x_i|


def literal_estimator(Xeq):
    i, j = np.triu_indices(Xeq.shape[1], 1)
    A = -2.0 * (Xeq[:, i] - Xeq[:, j]).T
    sq = (Xeq * Xeq).sum(axis=0)
    b = sq[i] - sq[j]
    K = np.linalg.solve(A.T @ A, A.T)

    def estimates(X):
        D = pairwise_distances(X)
        H = D[i, :] ** 2 - D[j, :] ** 2
        return K @ (H - b[:, None])

    return estimates


def allpairs_estimator(Xeq):
    centred = Xeq - Xeq.mean(axis=1, keepdims=True)
    W = -0.5 * np.linalg.solve(centred @ centred.T, centred)
    c = -W @ (Xeq * Xeq).sum(axis=0)

    def estimates(X):
        D = pairwise_distances(X)
        return W @ (D * D) + c[:, None]

    return estimates


def formation_error(X, Xeq):
    """W(X) of eq:formation_error: Kabsch (proper rotation) of X onto X_eq, sum of norms."""
    x_bar, a_bar = X.mean(axis=1, keepdims=True), Xeq.mean(axis=1, keepdims=True)
    U, _, Vt = np.linalg.svd((Xeq - a_bar) @ (X - x_bar).T)
    D = np.eye(X.shape[0])
    D[-1, -1] = np.sign(np.linalg.det(U @ Vt))
    R = U @ D @ Vt
    return np.linalg.norm(R @ (X - x_bar) + a_bar - Xeq, axis=0).sum()


def simulate(estimates, Xeq, X0, steps, dt, snapshot_every):
    """Like simulate_formation: W is evaluated after every step (for W(t) and the stop rules)."""
    C = -np.eye(Xeq.shape[0])
    X = X0.copy()
    snapshots, W = [], [formation_error(X, Xeq)]
    for step in range(steps):
        if step % snapshot_every == 0:
            snapshots.append(X.copy())
        X = X + dt * (C @ (estimates(X) - Xeq))
        W.append(formation_error(X, Xeq))
    snapshots.append(X.copy())
    return snapshots


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--start", required=True)
    parser.add_argument("--form", choices=["literal", "allpairs"], default="allpairs")
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--snapshot-every", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--out")
    args = parser.parse_args()
    rows = np.loadtxt(args.start, ndmin=2)
    n = rows.shape[0] // 2
    Xeq, X0 = rows[:n], rows[n:]
    every = args.snapshot_every if args.snapshot_every > 0 else args.steps + 1
    times, snapshots = [], None
    for _ in range(args.repeat):
        estimator = (literal_estimator if args.form == "literal" else allpairs_estimator)(Xeq)
        t0 = time.process_time()  # CPU time of the run only, like the driver (set-up excluded on both sides)
        result = simulate(estimator, Xeq, X0, args.steps, 0.01, every)
        times.append((time.process_time() - t0) / args.steps)
        snapshots = snapshots or result
    times.sort()
    print(f"seconds_per_step {times[len(times) // 2]:.6g} {times[0]:.6g} {times[-1]:.6g}")
    if args.out:
        np.savetxt(args.out, np.vstack(snapshots), fmt="%.17g")


if __name__ == "__main__":
    main()
