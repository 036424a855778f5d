# yaml-language-server: $schema=../../../../behaviors/schemas/layer.schema.json
# Broken on purpose: `term` instead of `terms`.
name: typo
term:
  - {name: circle, type: circle_repulsion}
