task: formation
formation: [[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10], [5, 5, 5]]
start: {perturbation: 1, rotation: {axis: [0, 0, 1], angle: 30}, translation: [1, 2, 3]}
controller: {law: gradient, gain: 0.01, edges: [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3], [4, 0], [4, 1], [4, 2]]}
noise: {model: gaussian, magnitude: 0.1}
simulation: {integrator: rk4, dt: 0.01, duration: 1}
