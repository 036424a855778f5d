# yaml-language-server: $schema=../schemas/layer.schema.json
# Approach for pose goals (terms/approach.py): the hand is drawn to a pre-grasp point 0.15 m behind the goal along
# the goal frame's approach axis (panda_hand z) and onto that line, and let go within r of it, where the goal
# attraction pulls it in along the axis. A forcing term as strong as the objective near the goal (k 30, m 5: chosen
# on the tuning part of mb_train.yaml, benchmarks/public_worlds.py; as a geometry it changed no run). No term for a
# goal without an orientation.
name: approach
terms:
  - name: approach
    type: approach_waypoint
    params: {axis: z, distance: 0.15, m: 5.0, switch_alpha: 40.0, r: 0.075, k: 30.0, alpha_psi: 10.0}
