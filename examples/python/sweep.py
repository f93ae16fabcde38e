"""Region of attraction of a formation against the start rotation: the simulated diverged
fraction and the prediction (C R^T Hurwitz), as `dcoupling sweep` computes it.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/sweep.py [OUT.png]
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import dcoupling

out = sys.argv[1] if len(sys.argv) > 1 else "sweep.png"
scenario = dcoupling.scenario_from_dict({
    "task": "formation",
    "formation": [[0, 0], [10, 0], [10, 10], [0, 10]],
    "start": {"perturbation": 0.1},
    "controller": {"gain": -1},
    "simulation": {"dt": 0.01, "duration": 30, "converged_below": 1e-6},
})
roa = dcoupling.sweep(scenario, rotations=(-180, 180, 10), trials=20)  # dict of numpy columns
unstable = roa["prediction"] == "unstable"  # roa.csv's verdicts: stable | marginal | unstable
print(f"{int(roa['diverged'].sum())}/{int(roa['trials'].sum())} trials diverged; "
      f"predicted unstable for |theta| > 90: {roa['rotation_deg'][unstable].min()} .. {roa['rotation_deg'][unstable].max()}")

fig, ax = plt.subplots(figsize=(7, 3.5))
ax.fill_between(roa["rotation_deg"], 0, unstable.astype(float), step="mid", alpha=0.25, color="tab:red",
                label="predicted unstable")
ax.plot(roa["rotation_deg"], roa["diverged_fraction"], "o-", label="diverged fraction (simulated)")
ax.set(xlabel="start rotation theta (degrees)", ylabel="diverged fraction", ylim=(-0.02, 1.05),
       xticks=np.arange(-180, 181, 90))
ax.legend()
fig.tight_layout()
fig.savefig(out, dpi=120)
print("wrote", out)
