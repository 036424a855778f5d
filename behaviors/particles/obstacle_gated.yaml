# yaml-language-server: $schema=../schemas/layer.schema.json
# Circular-object repulsion with the velocity-gated metric G_b(x, ẋ) = s(ẋ) k_b / x² (App. A-B).
name: obstacle
terms:
  - name: circle
    type: circle_repulsion
    params: {k_b: 20.0, alpha_b: 0.5, power: 8, metric_gate: true, policy_gate: true}  # ψ₁ = α_b/(2x⁸), α_b = 1
