# Homing with time-varying targets: each agent's target in force at t is its last waypoint
# with t_k <= t. V(t) in metrics.csv is measured to the equilibrium of the target in force,
# so it jumps at a switch and decays again; the prediction (check) is for the last waypoint.
task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - start: [3, 4]
    waypoints:
      - {t: 0, target: [0, 0]}
      - {t: 2, target: [2, 1]}
      - {t: 4, target: [-1, 2]}
  - {start: [-6, 2], target: [1, -1]}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 8}
