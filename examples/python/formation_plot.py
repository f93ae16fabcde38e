"""A formation run plotted with matplotlib: paths, the estimates, and W(t).

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/formation_plot.py [SCENARIO] [OUT.png]

SCENARIO defaults to examples/formation.yaml, OUT to formation.png.
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt

import dcoupling

here = pathlib.Path(__file__).resolve().parent
scenario_path = sys.argv[1] if len(sys.argv) > 1 else here.parent / "formation.yaml"
out = sys.argv[2] if len(sys.argv) > 2 else "formation.png"

scenario = dcoupling.load_scenario(scenario_path)
result = dcoupling.simulate(scenario)  # t (steps,), positions (steps, m, 2), metric W (steps,)
print(result, "final W", result.summary["final_W"])

fig, (paths, error) = plt.subplots(1, 2, figsize=(11, 4.5))
for k in range(result.positions.shape[1]):
    line, = paths.plot(result.positions[:, k, 0], result.positions[:, k, 1], lw=1.5, label=f"agent {k}")
    if result.estimates is not None:  # the estimate x~_k the controller used (anchor frame)
        paths.plot(result.estimates[::10, k, 0], result.estimates[::10, k, 1], ".", ms=2, color=line.get_color())
paths.plot(*scenario.formation.T, "k*", ms=10, label="X_eq")
paths.set(title=f"{scenario.law}: paths (lines), estimates (dots)", xlabel="x", ylabel="y", aspect="equal")
paths.legend(fontsize=7)
error.semilogy(result.t, result.metric)
error.set(title="formation error W(t) (eq:formation_error)", xlabel="t", ylabel="W")
fig.tight_layout()
fig.savefig(out, dpi=120)
print("wrote", out)
