# yaml-language-server: $schema=../schemas/behavior.schema.json
# Geometric fabric, position-only barrier metric G_b(x), speed control v_d = 2.
extends: geometric_gated_vd2.yaml
name: geometric_plain_vd2
layers: [obstacle_plain.yaml]
