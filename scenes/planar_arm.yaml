# yaml-language-server: $schema=../behaviors/schemas/scene.schema.json
# Paper Sec. VIII / Fig. 3: a 3-dof planar arm (links 0.5, 0.4, 0.3 m, joints about z, base at the origin)
# reaches three point targets with its tool frame `tcp`. The behaviours put the default configuration at
# [pi/2, -pi/2, -pi/2] (elbow up-right, hand pointing down; tcp at (0.4, 0.2)).
#   1 near_obstacle: target 0.18 m from the centre of a circle of radius 0.1 (obstacle vs task).
#   2 awkward:       target close in, below the base: the arm must fold far from its default
#                    configuration (redundancy resolution vs task).
#   3 extreme:       limits +-(pi/2 + 0.01) and a target whose only reaching configurations are within
#                    0.11 rad of the limits on all three joints, near q = (pi/2 - 0.1)(1, 1, 1)
#                    (joint limits vs task). The default configuration is itself at these limits.
# Limits +-pi and the obstacle on problems 1 and 2 only.
name: planar_arm
description: Three reaching problems of Sec. VIII (Fig. 3) - near an obstacle, awkward, extreme.
system:
  type: robot
  robot: ../behaviors/robots/planar_arm.yaml
  base_pose: [0.0, 0.0, 0.0]
  joint_limits:
    lower: [-3.141592653589793, -3.141592653589793, -3.141592653589793]
    upper: [3.141592653589793, 3.141592653589793, 3.141592653589793]
obstacles:
  - {type: circle, center: [0.75, -0.1, 0.0], radius: 0.1}   # a cylinder along z in MuJoCo
duration: 10.0
integrator: {method: rk43, dt: 0.01}
tracking: {dt: 0.001, kp: 400.0, kd: 40.0}
success: {tolerance: 0.01, rest_speed: 0.05, stop_at_rest: false}
behavior: ../behaviors/planar_arm/geometric.yaml
problems:
  - id: near_obstacle
    start: [1.5707963267948966, -1.5707963267948966, -1.5707963267948966]
    target: [0.57, -0.1, 0.0]
    obstacles: [0]
  - id: awkward
    start: [1.5707963267948966, -1.5707963267948966, -1.5707963267948966]
    target: [0.1, -0.25, 0.0]
    obstacles: [0]
  - id: extreme
    start: [0.2, 0.2, 0.2]
    target: [-0.43076598, 0.29036887, 0.0]
    obstacles: []
    joint_limits:
      lower: [-1.5807963267948966, -1.5807963267948966, -1.5807963267948966]
      upper: [1.5807963267948966, 1.5807963267948966, 1.5807963267948966]
