# Broken on purpose: there is no obstacle type `cone` (circle, box, sphere, cylinder, capsule or mesh).
name: unknown_obstacle_type
system: {type: point, dim: 2}
obstacles:
  - {type: cone, center: [0.0, 0.0], radius: 1.0}
duration: 5.0
problems:
  - {id: p0, start: [3.0, 0.0], target: [-3.0, 0.0]}
