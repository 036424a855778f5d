# yaml-language-server: $schema=../schemas/behavior.schema.json
# Planar 3-dof arm of Sec. VIII (Fig. 3, right column): a geometric fabric. End-effector attraction
# (Eq. 10/11) is the only potential; joint-limit avoidance (Eq. 12), default configuration (lambda_dc I, Eq. 15)
# and circular-object repulsion are HD2 geometries (pi = -|xd|^2 dpsi1), so they bend the path but vanish at
# rest and cannot hold the arm away from the target. lagrangian.yaml runs the same terms and constants as a
# Lagrangian fabric (pi = -dpsi1, every term a potential), whose potentials fight the task.
# Execution: basic damping q'' = pi_f + (alpha_Le - beta) q' (no target-dependent damping switch, so the
# Lagrangian fabric settles at the minimum of its summed potentials and the comparison is about the terms).
name: planar_arm_geometric
fabric: geometric
layers:
  - name: posture
    description: joint-limit avoidance and redundancy resolution, on every problem
    terms:
      - name: limits
        type: joint_limits
        # G_l = s(xd) lam/x; psi = a1/x^2 + a2 log(exp(-a3 (x - a4)) + 1)  (Eq. 12)
        # a1 = 0.1 (term default 0.4): a softer 1/x^2 barrier, since problem 3 must come within 0.08 rad of
        # three limits at once (3/3 and 0/3 hold for a1 = 0.05 ... 0.4 as well).
        params: {lam: 0.25, a1: 0.1, a2: 0.2, a3: 20.0, a4: 0.0, metric_gate: true, policy_gate: true}
      - name: default
        type: default_configuration
        # G_dc = lambda_dc I, psi1 of Eq. 15 about q0 = [pi/2, -pi/2, -pi/2]. As a Lagrangian term it pulls
        # with up to 2 lambda_dc k = 4 N m towards q0, against the task on the awkward target.
        params:
          configuration: [1.5707963267948966, -1.5707963267948966, -1.5707963267948966]
          lambda_dc: 0.5
          k: 4.0
          alpha_psi: 1.0
  - name: obstacle
    description: circular-object repulsion on the arm's collision points and its tool frame
    terms:
      - name: circle
        type: circle_repulsion
        # G_b = s(xd) k_b/x^2, psi1 = alpha_b/x^8 on x = |p - c|/r - 1. k_b = 0.2 (not 20 as for the unit
        # circle of App. A): x is normalised by r = 0.1 m, so the metric in metres is k_b/(r x)^2 and
        # k_b = 20 r^2 keeps the particle experiment's priority.
        params:
          k_b: 0.2
          alpha_b: 0.5
          power: 8
          metric_gate: true
          policy_gate: true
          points: [link1_a, link1_b, link1_c, link2_a, link2_b, link2_c, link3_a, link3_b, link3_c, tcp]
objective:
  name: goal
  type: attraction
  # G_psi = (m_high - m_low) exp(-(alpha_m |x|)^2) I + m_low I (Eq. 10), psi1 of Eq. 11 on x = p_tcp - p_target.
  # alpha_psi = 5: the pull grows linearly within 1/alpha_psi = 0.2 m of the target.
  params: {frame: tcp, metric: rbf, m_high: 2.0, m_low: 0.2, alpha_m: 0.75, k: 10.0, alpha_psi: 5.0}
execution: {law: damping, beta: 4.0}
