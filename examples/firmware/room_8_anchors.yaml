# A tag homing in a 10 m x 6 m room with 8 UWB anchors: the four corners and the middle of
# each wall (three anchors on a wall are collinear: with the others missing, that subset is
# degenerate and dc_estimate_available refuses it). The firmware example's default scenario.
task: homing
anchors: [[0, 0], [5, 0], [10, 0], [10, 3], [10, 6], [5, 6], [0, 6], [0, 3]]
controller: {gain: -1, pairs: all}
agents:
  - {start: [1, 1], target: [5, 3]}
noise: {model: uniform, magnitude: 0.05}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 10, converged_below: 1.0e-6, diverged_above: 1.0e6}
