# yaml-language-server: $schema=../schemas/layer.schema.json
# Circular-object repulsion with the velocity-gated metric G_b(x, ẋ) = s(ẋ) k_b / x² (App. A-B).
# k_b = 5 (the paper: 20): with 20 the unit circle's priority reaches ~2 radii, every path keeps that far away,
# and the speed dependence of the paths comes from the goal potential alone.
name: obstacle
terms:
  - name: circle
    type: circle_repulsion
    params: {k_b: 5.0, alpha_b: 0.5, power: 8, metric_gate: true, policy_gate: true}  # ψ₁ = α_b/(2x⁸), α_b = 1
