# Broken on purpose: no duration.
name: missing_duration
system: {type: point, dim: 2}
problems:
  - {id: p0, start: [3.0, 0.0], target: [-3.0, 0.0]}
