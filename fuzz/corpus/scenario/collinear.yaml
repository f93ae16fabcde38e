task: homing
anchors: [[0,0],[1,0],[2,0]]
controller: {gain: -1}
agents: [{start: [1,2]}]
