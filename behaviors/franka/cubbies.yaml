# yaml-language-server: $schema=../schemas/behavior.schema.json
# The cubby fabric of Sec. IX: three layers, the objective and damping of Sec. IX-B, speed control on the tool.
name: franka_cubbies
fabric: geometric
layers: [layer1_navigation.yaml, layer2_cubbies.yaml, layer3_collision.yaml]
objective:
  name: goal
  type: attraction
  # m_high 5 (was 2): near the target the goal's priority must beat the gated wall masses of the wrist, else the
  # tool stalls 2–3 cm short of deep targets. k 30 (was 10): the forcing bends a path by ∝ k/‖ẋ‖², so a strong pull
  # that the braking region (below) meets at every speed lands fast runs on the slow runs' path (Table I).
  params: {frame: tcp, metric: tanh, m_high: 5.0, m_low: 1.0, alpha_m: 10.0, r0: 0.15, k: 30.0, alpha_psi: 10.0}
execution:
  law: speed_control
  frame: tcp           # execution energy: ½‖ẋ_tcp‖²
  v_d: 0.5
  alpha_eta: 20.0
  alpha_shift: 2.0
  B: 8.0
  B_low: 0.5
  alpha_beta: 20.0
  r: 0.08
  brake_horizon: 0.125  # = 1/B: brake τ‖ẋ‖ earlier, so a 2 m/s run slows before the cubby as a 0.5 m/s run does
  k_boost: 1.0
  boost_max: 6.0      # cap α_boost: no unbounded injection while only the null space moves
