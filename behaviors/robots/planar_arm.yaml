# yaml-language-server: $schema=../schemas/robot.schema.json
# 3-dof planar arm of the paper's Sec. VIII (link lengths 0.5, 0.4, 0.3 m, joints about z).
name: planar_arm
urdf: package://fabricctl/robots/data/planar_arm.urdf
planar: true
tcp: {parent: ee, offset: [0, 0, 0]}
# [pi/2, -pi/2, -pi/2]; positive = counter-clockwise
default_configuration: [1.5707963267948966, -1.5707963267948966, -1.5707963267948966]
# Paper: +-pi (experiments 1, 2) or +-(pi/2 + 0.01) (experiment 3); scenes override.
joint_limits:
  lower: [-3.141592653589793, -3.141592653589793, -3.141592653589793]
  upper: [3.141592653589793, 3.141592653589793, 3.141592653589793]
# Rated limits of this project's (fictitious, paper-scale) arm — the paper gives none: 3 rad/s, 30 rad/s²,
# 3000 rad/s³ and 50 N·m per joint. Its three experiments (geometric fabric) peak at 43 % of the speed, 25 % of
# the acceleration, 42 % of the jerk and 7 % of the torque: the judge checks the arm as it checks the Panda
# without making the paper's experiments about actuators.
limits:
  velocity: [3.0, 3.0, 3.0]
  acceleration: [30.0, 30.0, 30.0]
  jerk: [3000.0, 3000.0, 3000.0]
  effort: [50.0, 50.0, 50.0]
# Three points per link at 1/6, 1/2 and 5/6 of its length.
collision_points:
  - {name: link1_a, parent: link1, offset: [0.08333333333333333, 0, 0], radius: 0.03}
  - {name: link1_b, parent: link1, offset: [0.25, 0, 0], radius: 0.03}
  - {name: link1_c, parent: link1, offset: [0.4166666666666667, 0, 0], radius: 0.03}
  - {name: link2_a, parent: link2, offset: [0.06666666666666667, 0, 0], radius: 0.03}
  - {name: link2_b, parent: link2, offset: [0.2, 0, 0], radius: 0.03}
  - {name: link2_c, parent: link2, offset: [0.33333333333333337, 0, 0], radius: 0.03}
  - {name: link3_a, parent: link3, offset: [0.05, 0, 0], radius: 0.03}
  - {name: link3_b, parent: link3, offset: [0.15, 0, 0], radius: 0.03}
  - {name: link3_c, parent: link3, offset: [0.25, 0, 0], radius: 0.03}
