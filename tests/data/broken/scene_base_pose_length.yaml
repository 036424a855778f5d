# Broken on purpose: base_pose needs x, y and yaw.
name: base_pose_length
system:
  type: robot
  robot: ../../../behaviors/robots/planar_arm.yaml
  base_pose: [0.0, 0.0]
duration: 5.0
problems:
  - {id: p0, start: [1.57, -1.57, -1.57], target: [0.6, -0.1, 0.0]}
