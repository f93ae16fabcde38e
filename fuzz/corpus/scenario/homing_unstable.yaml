# The paper's instability (fig:single_break): anchors rotated 135 degrees; cos(theta) < 0 diverges.
task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
anchor_error: {rotation: 135}
controller: {gain: -5}
agents:
  - {start: [1, 1], target: [0, 0]}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 20, diverged_above: 1.0e6}
