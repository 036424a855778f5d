# yaml-language-server: $schema=../schemas/layer.schema.json
# Pose attraction for pose goals {frame, position, orientation}: three points 0.1 m along the goal frame's axes
# attracted to their goal positions (with the objective on the frame's origin they fix the pose). Eq. 15 on the arc
# length of each point's rotation (potential: arc, shapes.ArcNorm): the torque stays k a up to 168° instead of
# falling as cos(θ/2) (chosen on the tuning part of mb_train.yaml). No term for a goal without an orientation.
name: pose
terms:
  - name: orientation
    type: orientation_attraction
    params: {potential: arc, distance: 0.1, m_high: 2.0, m_low: 0.5, alpha_m: 10.0, k: 10.0, alpha_psi: 10.0}
