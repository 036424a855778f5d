# yaml-language-server: $schema=../../../behaviors/schemas/behavior.schema.json
# Broken on purpose: an unclosed flow mapping.
name: bad_yaml_syntax
objective: {name: goal, type: attraction, params: {k: 10}
execution: {law: damping, beta: 4.0}
