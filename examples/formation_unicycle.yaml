# Four differential-drive robots (unicycles) with their ranging tag 0.2 ahead of the axle,
# starting with mixed headings, driven into a square by the distance-coupled law.
task: formation
formation: [[0, 0], [10, 0], [10, 10], [0, 10]]
start: {perturbation: 3, heading: [0, 90, 180, -90]}   # headings in degrees
controller: {law: distance-coupled, gain: -1}
agent_model: {dynamics: unicycle, offset: 0.2, max_speed: 2.0, max_turn_rate: 4.0}
noise: {model: uniform, magnitude: 0.02}
seed: 1
simulation: {integrator: rk4, dt: 0.01, duration: 30, converged_below: 1.0e-6}
