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
