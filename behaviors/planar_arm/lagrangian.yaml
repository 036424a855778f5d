# yaml-language-server: $schema=../schemas/behavior.schema.json
# The same terms and constants as geometric.yaml, as a Lagrangian fabric (L = ẋᵀGẋ − ψ; Fig. 3 left column).
extends: geometric.yaml
name: planar_arm_lagrangian
fabric: lagrangian
