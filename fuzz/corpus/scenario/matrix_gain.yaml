task: homing
anchors: [[0,0],[1,0],[0,1]]
controller: {gain: [[-1, 0], [0, -2]], pairs: [[0,1],[1,2]]}
agents: [{start: [1,2]}]
