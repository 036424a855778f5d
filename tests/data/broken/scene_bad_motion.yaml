# Broken on purpose: a motion with two kinds, a waypoint of the wrong size, a goal change of the wrong size.
name: bad_motion
system: {type: point, dim: 2}
obstacles:
  - {type: circle, center: [0.0, 0.0], radius: 1.0, motion: {velocity: [0.1, 0.0], waypoints: [[1.0, 0.5, 0.0]]}}
  - {type: circle, center: [2.0, 0.0], radius: 0.5, motion: {waypoints: [[1.0, 0.5, 0.0, 1.0]]}}
duration: 5.0
problems:
  - {id: p0, start: [3.0, 0.0], target: [-3.0, 0.0], goal_changes: [{at: 1.0, position: [0.0, 1.0, 2.0]}]}
