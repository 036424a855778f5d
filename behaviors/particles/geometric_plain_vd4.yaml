# yaml-language-server: $schema=../schemas/behavior.schema.json
# Geometric fabric, position-only barrier metric G_b(x), speed control v_d = 4.
extends: geometric_gated_vd4.yaml
name: geometric_plain_vd4
layers: [obstacle_plain.yaml]
