# Broken on purpose: a 3-value start for a 2-D point, an obstacle index that does not exist, a duplicate id.
name: problem_sizes
system: {type: point, dim: 2}
obstacles:
  - {type: circle, center: [0.0, 0.0], radius: 1.0}
duration: 5.0
problems:
  - {id: p0, start: [3.0, 0.0, 1.0], target: [-3.0, 0.0]}
  - {id: p0, start: [3.0, 0.5], target: [-3.0, 0.0], obstacles: [1]}
