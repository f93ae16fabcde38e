# The same group, start and noise as formation.yaml under the gradient baseline
# u_i = -k sum_j (|x_i - x_j|^2 - d*_ij^2)(x_i - x_j) on the complete graph.
task: formation
formation: [[0, 0], [10, 0], [10, 10], [0, 10]]
start:
  perturbation: 5
  rotation: 0
  translation: [20, 5]
controller:
  law: gradient
  gain: 0.01                 # k > 0; its scale is 1/distance^2 (this is not the distance-coupled alpha)
  edges: complete            # or a list such as [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]]
noise: {model: none}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 20, converged_below: 1.0e-6, diverged_above: 1.0e6}
