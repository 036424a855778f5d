# yaml-language-server: $schema=../schemas/behavior.schema.json
# Speed control v_d = 2.5 on the gated geometric fabric (Fig. 8b).
extends: geometric_gated_vd2.yaml
name: speed_vd2_5
execution: {law: speed_control, v_d: 2.5, alpha_eta: 4.0, B: 6.0, B_low: 0.01, alpha_beta: 10.0, r: 0.3}
