# yaml-language-server: $schema=../schemas/layer.schema.json
# Layer 3 (Sec. IX-A3): every collision sphere against every cubby wall, G_b = k_b/y², ψ = α_b/y⁸.
name: collision
terms:
  - name: walls
    type: box_collision
    # velocity gate s(ẏ) = [ẏ < 0] on the metric and the policy (paper Sec. VII-C / IX-A3): without it the
    # walls' k_b/y² mass stalls the tool short of deep targets and feeds null-space energy into divergence.
    params: {k_b: 0.005, alpha_b: 1.0e-15, power: 8, margin: 0.015, metric_gate: true, policy_gate: true}
