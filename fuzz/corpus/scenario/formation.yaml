# Four agents driven into a square by the distance-coupled formation controller
# (eq:formation_control), each measuring only its ranges to the others.
task: formation
formation: [[0, 0], [10, 0], [10, 10], [0, 10]]   # X_eq, one row per agent (also the policy's anchors)
start:                       # X(0) = R (X_eq + U[-eps, eps]) + r, seeded
  perturbation: 5            # eps
  rotation: 0                # degrees (2-D) / {axis: [x, y, z], angle: degrees} (3-D)
  translation: [20, 5]
  # or instead: positions: [[1, 2], [9, 1], [11, 9], [0, 12]]
controller: {law: distance-coupled, gain: -5, pairs: all}
noise: {model: none}         # or {model: uniform, magnitude: 0.1}: W then settles near, not at, 0
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 20, converged_below: 1.0e-6, diverged_above: 1.0e6}
