# Broken on purpose: the default behaviour file does not exist.
name: missing_behavior
system: {type: point, dim: 2}
duration: 5.0
behavior: no_such_behavior.yaml
problems:
  - {id: p0, start: [3.0, 0.0], target: [-3.0, 0.0]}
