# yaml-language-server: $schema=../../../behaviors/schemas/behavior.schema.json
# Valid YAML, broken design (`fabricctl check ... --scene scenes/particles.yaml` fails): the barrier is a
# forcing term with a velocity-gated metric, so its force M(x, ẋ) ∇ψ₁ depends on the velocity and is no
# potential's gradient.
name: check_gated_forcing
fabric: geometric
layers:
  - name: obstacle
    terms:
      - name: circle
        type: circle_repulsion
        role: forcing
        params: {k_b: 20.0, alpha_b: 0.5, power: 8, metric_gate: true, policy_gate: true}
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
