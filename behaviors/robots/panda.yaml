# yaml-language-server: $schema=../schemas/robot.schema.json
# Franka Emika Panda from PyPI example-robot-data (offline), fingers welded open.
name: panda
urdf: package://example-robot-data/panda_description/urdf/panda.urdf
locked_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
tcp: {parent: panda_hand, offset: [0, 0, 0.1034]}   # = the URDF's panda_hand_tcp
default_configuration: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
planar: false
# Rated limits: Franka's published control limits for the Panda (FCI "Robot and interface specifications";
# the same values NVlabs' FABRICS and libfranka use). The judge fails a run that exceeds velocity (2 % tolerance)
# or needs clipped torques for longer than one control period; the runner scales time to stay within them.
limits:
  velocity: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]          # rad/s
  acceleration: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]             # rad/s²
  jerk: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]   # rad/s³
  effort: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]                  # N·m
  tool_speed: 1.7                                                     # m/s, the tcp's Cartesian speed
# 22 collision spheres (the base link0, links 1-7, hand, fingers), fitted (k-centre on vertices + 20 random surface
# samples per triangle, centres rounded to 5 mm, radii rounded up to 5 mm) so that every point of each
# link's collision geometry lies within radius + 0.015 m of a sphere of that link.
# Coverage, max over points of (distance to nearest sphere centre - radius), in metres:
#   link            spheres  STL vertices  surface samples
#   panda_link0        3       0.0082          -      (fixed: self-collision pairs only, never the world)
#   panda_link1        2       0.0100        0.0107
#   panda_link2        2       0.0105        0.0119
#   panda_link3        2       0.0108        0.0140
#   panda_link4        2       0.0107        0.0148
#   panda_link5        3       0.0123        0.0146
#   panda_link6        2       0.0123        0.0120
#   panda_link7        2       0.0129        0.0139
#   panda_hand         2       0.0141        0.0143
#   fingers (boxes)   1+1      0.0142        0.0142
# i.e. every vertex is within radius + 0.02 m (tests/test_robots.py checks the STL vertices).
collision_points:
  - {name: link0_a, parent: panda_link0, offset: [0.010, 0.000, 0.070], radius: 0.090}
  - {name: link0_b, parent: panda_link0, offset: [-0.075, -0.050, 0.035], radius: 0.090}
  - {name: link0_c, parent: panda_link0, offset: [-0.075, 0.050, 0.030], radius: 0.090}
  - {name: link1_a, parent: panda_link1, offset: [0.000, -0.050, -0.020], radius: 0.080}
  - {name: link1_b, parent: panda_link1, offset: [0.000, -0.010, -0.130], radius: 0.080}
  - {name: link2_a, parent: panda_link2, offset: [-0.005, -0.020, 0.050], radius: 0.080}
  - {name: link2_b, parent: panda_link2, offset: [0.005, -0.130, 0.005], radius: 0.080}
  - {name: link3_a, parent: panda_link3, offset: [0.080, 0.040, -0.015], radius: 0.070}
  - {name: link3_b, parent: panda_link3, offset: [0.005, 0.005, -0.070], radius: 0.075}
  - {name: link4_a, parent: panda_link4, offset: [-0.010, 0.010, 0.040], radius: 0.070}
  - {name: link4_b, parent: panda_link4, offset: [-0.075, 0.075, 0.005], radius: 0.070}
  - {name: link5_a, parent: panda_link5, offset: [0.000, 0.060, -0.020], radius: 0.070}
  - {name: link5_b, parent: panda_link5, offset: [0.000, 0.040, -0.120], radius: 0.070}
  - {name: link5_c, parent: panda_link5, offset: [0.000, 0.015, -0.220], radius: 0.070}
  - {name: link6_a, parent: panda_link6, offset: [0.020, 0.005, 0.005], radius: 0.065}
  - {name: link6_b, parent: panda_link6, offset: [0.085, 0.010, 0.000], radius: 0.065}
  - {name: link7_a, parent: panda_link7, offset: [-0.005, -0.005, 0.075], radius: 0.040}
  - {name: link7_b, parent: panda_link7, offset: [0.035, 0.035, 0.075], radius: 0.040}
  - {name: hand_a, parent: panda_hand, offset: [0.000, 0.045, 0.030], radius: 0.050}
  - {name: hand_b, parent: panda_hand, offset: [0.000, -0.050, 0.020], radius: 0.050}
  - {name: leftfinger, parent: panda_leftfinger, offset: [0.000, 0.015, 0.025], radius: 0.020}
  - {name: rightfinger, parent: panda_rightfinger, offset: [0.000, -0.015, 0.025], radius: 0.020}
# Self-collision pairs: collision spheres of different, non-adjacent bodies (link7, hand and fingers are one;
# the base's spheres pair with the forearm, wrist and hand), for the self_collision term
# (behaviors/franka/layer3_collision.yaml); the judge is MuJoCo's mesh contacts.
# 94 pairs by `python benchmarks/self_pairs.py behaviors/robots/panda.yaml` (20000 samples, seed 0, margin 0.015 m,
# excluded: adjacent bodies, within the margin in > 20%, median distance below
# 0.05 m, never within 0.05 m)
self_collision_pairs:
  - [link0_a, link5_a]
  - [link0_a, link5_b]
  - [link0_a, link5_c]
  - [link0_a, link6_a]
  - [link0_a, link6_b]
  - [link0_a, link7_a]
  - [link0_a, link7_b]
  - [link0_a, hand_a]
  - [link0_a, hand_b]
  - [link0_a, leftfinger]
  - [link0_a, rightfinger]
  - [link0_b, link4_b]
  - [link0_b, link5_a]
  - [link0_b, link5_b]
  - [link0_b, link5_c]
  - [link0_b, link6_a]
  - [link0_b, link6_b]
  - [link0_b, link7_a]
  - [link0_b, link7_b]
  - [link0_b, hand_a]
  - [link0_b, hand_b]
  - [link0_b, leftfinger]
  - [link0_b, rightfinger]
  - [link0_c, link4_b]
  - [link0_c, link5_a]
  - [link0_c, link5_b]
  - [link0_c, link5_c]
  - [link0_c, link6_a]
  - [link0_c, link6_b]
  - [link0_c, link7_a]
  - [link0_c, link7_b]
  - [link0_c, hand_a]
  - [link0_c, hand_b]
  - [link0_c, leftfinger]
  - [link0_c, rightfinger]
  - [link1_a, link5_a]
  - [link1_a, link5_b]
  - [link1_a, link5_c]
  - [link1_a, link6_a]
  - [link1_a, link6_b]
  - [link1_a, link7_a]
  - [link1_a, link7_b]
  - [link1_a, hand_a]
  - [link1_a, hand_b]
  - [link1_a, leftfinger]
  - [link1_a, rightfinger]
  - [link1_b, link5_a]
  - [link1_b, link5_b]
  - [link1_b, link5_c]
  - [link1_b, link6_a]
  - [link1_b, link6_b]
  - [link1_b, link7_a]
  - [link1_b, link7_b]
  - [link1_b, hand_a]
  - [link1_b, hand_b]
  - [link1_b, leftfinger]
  - [link1_b, rightfinger]
  - [link2_a, link5_a]
  - [link2_a, link5_b]
  - [link2_a, link5_c]
  - [link2_a, link6_a]
  - [link2_a, link6_b]
  - [link2_a, link7_a]
  - [link2_a, link7_b]
  - [link2_a, hand_a]
  - [link2_a, hand_b]
  - [link2_a, leftfinger]
  - [link2_a, rightfinger]
  - [link2_b, link4_b]
  - [link2_b, link5_b]
  - [link2_b, link5_c]
  - [link2_b, link7_a]
  - [link2_b, link7_b]
  - [link2_b, hand_a]
  - [link2_b, hand_b]
  - [link2_b, leftfinger]
  - [link2_b, rightfinger]
  - [link3_a, link5_c]
  - [link3_b, link5_c]
  - [link4_b, leftfinger]
  - [link4_b, rightfinger]
  - [link5_a, hand_a]
  - [link5_a, hand_b]
  - [link5_b, link7_a]
  - [link5_b, link7_b]
  - [link5_b, hand_a]
  - [link5_b, hand_b]
  - [link5_b, leftfinger]
  - [link5_b, rightfinger]
  - [link5_c, link7_b]
  - [link5_c, hand_a]
  - [link5_c, hand_b]
  - [link5_c, leftfinger]
  - [link5_c, rightfinger]
