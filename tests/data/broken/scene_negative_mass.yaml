# yaml-language-server: $schema=../../../behaviors/schemas/scene.schema.json
# Broken on purpose: a negative mass.
name: negative_mass
system: {type: point, dim: 2, radius: 0.01, mass: -1.0}
duration: 5.0
problems:
  - {id: p0, start: [3.0, 0.0], target: [-3.0, 0.0]}
