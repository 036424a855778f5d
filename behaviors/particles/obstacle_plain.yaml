# yaml-language-server: $schema=../schemas/layer.schema.json
# Circular-object repulsion with the position-only metric G_b(x) = k_b / x² (App. A-B); k_b = 5 as in
# obstacle_gated.yaml.
name: obstacle
terms:
  - name: circle
    type: circle_repulsion
    params: {k_b: 5.0, alpha_b: 0.5, power: 8, metric_gate: false, policy_gate: true}  # ψ₁ = α_b/(2x⁸), α_b = 1
