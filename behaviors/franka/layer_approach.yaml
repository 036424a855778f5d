# yaml-language-server: $schema=../schemas/layer.schema.json
# Approach for pose goals: the hand is drawn to a pre-grasp point 0.15 m behind the goal along the goal frame's
# approach axis (panda_hand z) and let go on the approach line, where the goal attraction pulls it in along the
# axis (terms/approach.py). No term for a goal without an orientation.
name: approach
terms:
  - name: approach
    type: approach_waypoint
    params: {axis: z, distance: 0.15, m_high: 2.0, m_low: 0.5, alpha_m: 2.0, switch_alpha: 40.0, r: 0.075, k: 15.0, alpha_psi: 10.0}
