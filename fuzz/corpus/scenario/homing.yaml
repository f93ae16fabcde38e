# One agent homing on three anchors whose true placement is rotated 45 degrees and shifted.
task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]   # where the controller believes the anchors are
anchor_error:                           # where they really are: a = T ã + r
  rotation: 45
  translation: [1, 2]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
noise: {model: uniform, magnitude: 0.1}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 10, converged_below: 1.0e-9, diverged_above: 1.0e6}
