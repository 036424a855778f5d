# Broken on purpose: the robot file does not exist.
name: missing_robot
system:
  type: robot
  robot: no_such_robot.yaml
duration: 5.0
problems:
  - {id: p0, start: [0.0, 0.0, 0.0], target: [0.6, -0.1, 0.0]}
