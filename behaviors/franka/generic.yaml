# yaml-language-server: $schema=../schemas/behavior.schema.json
# The Panda in an arbitrary world: navigation (end-effector attraction, joint limits, the ready posture), the
# approach along a pose goal's axis (layer_approach.yaml, the generic counterpart of the cubby layer), pose
# attraction and collision with every obstacle of the problem's world (any shape). No cubby heuristics: the
# navigation and collision layers and the execution law are the cubby behaviour's own, without its four
# shelf-specific postures and its cubby layer.
extends: cubbies.yaml
name: franka_generic
layers: [layer1_navigation.yaml, layer_approach.yaml, layer_pose.yaml, layer3_collision.yaml]
disable: [posture_front_high, posture_front_low, posture_left, posture_right]
objective:
  name: goal
  type: attraction
  # no frame: the goal's (panda_hand for robometrics goals, tcp for position targets); constants of cubbies.yaml
  params: {frame: null, metric: tanh, m_high: 5.0, m_low: 1.0, alpha_m: 10.0, r0: 0.15, k: 30.0, alpha_psi: 10.0}
overrides:
  # A sphere a sustained force presses on a wall (a local minimum of the goal among obstacles: a dresser, under a
  # table) is held at rest 1 cm out (escape_hold: the escape potential ½k min(y − h, 0)² from h = 1 cm) instead of
  # creeping into the barrier's steep band below y0 = 5 mm, where the gated geometry's stiffness ∂ÿ/∂ẏ = 2|ẏ ψ₁'|
  # forced rk43 to 0.45 ms steps (dresser_task_oriented_0000: 34k steps in 15 s, 1.1 s of wall time per simulated
  # second); below y0 ψ₁ continues linearly (bounded slope). Chosen on the public worlds' tuning part (its stalls
  # dresser_task_oriented_0000 and table_under_pick_panda_0000): 34k → 8.7k and 27k → 5.9k steps, successes
  # unchanged (10/14). Not in the cubby behaviour: there the 1 cm hold keeps the hand from deep targets
  # (robust_tune 827 → 812 of 836).
  walls: {escape_hold: 0.01, continuation: linear}
