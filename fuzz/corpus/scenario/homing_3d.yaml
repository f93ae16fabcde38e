# A 3-D agent homing on four anchors rotated 30 degrees about a tilted axis, with Gaussian range noise.
task: homing
anchors: [[0, 0, 0], [6, 0, 0], [0, 6, 0], [0, 0, 6]]
anchor_error:
  rotation: {axis: [1, 1, 1], angle: 30}
  translation: [0.5, 0, -0.5]
controller: {gain: -2, pairs: all}
agents:
  - {start: [4, 4, 4], target: [1, 1, 1]}
noise: {model: gaussian, magnitude: 0.02}
seed: 7
simulation: {integrator: rk4, dt: 0.01, duration: 8, converged_below: 1.0e-9, diverged_above: 1.0e6}
