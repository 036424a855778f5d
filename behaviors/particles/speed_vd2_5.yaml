# yaml-language-server: $schema=../schemas/behavior.schema.json
# Speed control v_d = 2.5 on the gated geometric fabric (Fig. 8b).
extends: geometric_gated_vd2.yaml
name: speed_vd2_5
execution: {v_d: 2.5}
