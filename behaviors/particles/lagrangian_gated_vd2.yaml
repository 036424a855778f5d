# yaml-language-server: $schema=../schemas/behavior.schema.json
# The same terms and constants as geometric_gated_vd2.yaml, as a Lagrangian fabric (L = ẋᵀGẋ − ψ).
extends: geometric_gated_vd2.yaml
name: lagrangian_gated_vd2
fabric: lagrangian
