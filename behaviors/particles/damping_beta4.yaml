# yaml-language-server: $schema=../schemas/behavior.schema.json
# Basic damping β = 4 on the gated geometric fabric (Fig. 8a).
extends: geometric_gated_vd2.yaml
name: damping_beta4
execution: {law: damping, beta: 4.0}
