# Homing with a sampled-data controller: ranges sampled at 20 Hz, the command held between
# samples and applied one period after its measurement (`dcoupling check` prints the largest
# stable period and delay).
task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
noise: {model: uniform, magnitude: 0.05}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 10}
control: {period: 0.05, delay: 1}
