# yaml-language-server: $schema=../schemas/behavior.schema.json
# Geometric fabric, gated barrier metric G_b(x, ẋ), speed control v_d = 4 (App. A-C, Fig. 7).
extends: geometric_gated_vd2.yaml
name: geometric_gated_vd4
execution: {v_d: 4.0}
