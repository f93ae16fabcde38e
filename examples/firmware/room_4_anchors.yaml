# The room of room_8_anchors.yaml with anchors in its four corners only.
task: homing
anchors: [[0, 0], [10, 0], [10, 6], [0, 6]]
controller: {gain: -1, pairs: all}
agents:
  - {start: [1, 1], target: [5, 3]}
noise: {model: uniform, magnitude: 0.05}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 10, converged_below: 1.0e-6, diverged_above: 1.0e6}
