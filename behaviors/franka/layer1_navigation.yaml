# yaml-language-server: $schema=../schemas/layer.schema.json
# Layer 1 (Sec. IX-A1): global cross-body navigation — end-effector attraction, joint-limit avoidance and
# five default configurations (Fig. 4), each weighted by how close the goal is to the region it serves.
name: navigation
terms:
  - name: ee_attraction
    type: attraction
    role: geometry
    # no frame: the target's (a pose goal's frame, else the tool point tcp)
    params: {m_high: 0.2, m_low: 0.05, alpha_m: 2.0, k: 1.0, alpha_psi: 10.0}
  - name: joint_limits
    type: joint_limits
    # a4 0.2 (was 0.1): the soft wall of Eq. 12 engages 0.2 rad before the limit, so left↔right crossings over the
    # top no longer drive the wrist (joint 6) into its limit, where the energized λ/x metric stiffens RK4.
    # escape_pole 5 mrad (issue 21, a priori): the escape potential grows without bound 5 mrad beyond each limit,
    # so no sustained force pushes a joint through it (without it a goal force above k·margin = 20 did)
    # gate_band 0.1 (issue 26, a priori): the velocity gate C¹ in the joint's share q̇ⱼ/‖q̇‖ of the motion, as the walls'
    params: {lam: 0.1, a1: 0.01, a2: 0.5, a3: 20.0, a4: 0.2, margin: 0.02, escape_k: 1000.0, escape_pole: 0.005,
             gate_band: 0.1}
  - name: posture_front_high
    type: default_configuration
    params: {configuration: [0.0, -0.1, 0.0, -1.8, 0.0, 3.2, 0.78], lambda_dc: 0.05, k: 1.0, alpha_psi: 2.0,
             region_center: [0.65, 0.0, 0.77], region_radius: 0.5}
  - name: posture_front_low
    type: default_configuration
    params: {configuration: [0.0, 0.0, 0.0, -2.3, 0.0, 3.5, 0.78], lambda_dc: 0.05, k: 1.0, alpha_psi: 2.0,
             region_center: [0.65, 0.0, 0.47], region_radius: 0.5}
  - name: posture_left
    type: default_configuration
    params: {configuration: [1.85, -0.3, -0.3, -2.2, 0.0, 3.3, 0.78], lambda_dc: 0.05, k: 1.0, alpha_psi: 2.0,
             region_center: [0.05, 0.57, 0.62], region_radius: 0.5}
  - name: posture_right
    type: default_configuration
    params: {configuration: [-1.85, -0.3, 0.3, -2.2, 0.0, 3.3, 0.78], lambda_dc: 0.05, k: 1.0, alpha_psi: 2.0,
             region_center: [0.05, -0.57, 0.62], region_radius: 0.5}
  - name: posture_ready
    type: default_configuration
    params: {configuration: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], lambda_dc: 0.01, k: 1.0, alpha_psi: 2.0}
