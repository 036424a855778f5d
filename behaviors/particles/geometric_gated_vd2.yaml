# yaml-language-server: $schema=../schemas/behavior.schema.json
# Geometric fabric, gated barrier metric G_b(x, ẋ), speed control v_d = 2 (App. A-C, Fig. 7).
name: geometric_gated_vd2
fabric: geometric
layers: [obstacle_gated.yaml]
objective:
  name: goal
  type: attraction
  params: {m_high: 2.0, m_low: 0.2, alpha_m: 0.75, k: 10.0, alpha_psi: 10.0}   # Eq. 14, 15
execution:
  law: speed_control
  v_d: 2.0
  alpha_eta: 4.0     # η switch rate (Eq. 9), on L_ex = ½‖q̇‖²
  alpha_shift: 1.0   # η ≈ 0.12 at the desired speed
  B: 6.0             # damping near the target
  B_low: 0.5         # baseline damping: bleeds energy so no orbit is sustained
  alpha_beta: 5.0    # s_β rate (Eq. 8)
  r: 1.0             # s_β half-on radius: room to brake from v_d = 4
  k_boost: 2.0       # transient boost from rest
