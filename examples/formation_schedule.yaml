# A formation change: four agents form a square, then at t = 5 a triangle with one agent at
# its centre. The policy matrices of each shape are built once; W(t) in metrics.csv is to
# the shape in force (it jumps at the switch), and `check` predicts for the last shape.
task: formation
formation_schedule:
  - {t: 0, formation: [[0, 0], [10, 0], [10, 10], [0, 10]]}
  - {t: 5, formation: [[0, 0], [12, 0], [6, 10], [6, 3.5]]}
start: {perturbation: 2, translation: [5, 5]}   # perturbs the first shape
controller: {law: distance-coupled, gain: -5, pairs: all}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 12, converged_below: 1.0e-6}
