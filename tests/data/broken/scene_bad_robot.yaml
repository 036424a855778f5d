# Broken on purpose: its robot file names an unknown parent frame.
name: bad_robot_scene
system:
  type: robot
  robot: robot_unknown_parent.yaml
duration: 5.0
problems:
  - {id: p0, start: [1.57, -1.57, -1.57], target: [0.6, -0.1, 0.0]}
