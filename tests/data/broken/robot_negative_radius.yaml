# Broken on purpose: a negative collision sphere radius.
name: arm
urdf: package://fabricctl/robots/data/planar_arm.urdf
tcp: {parent: ee}
default_configuration: [0.0, 0.0, 0.0]
collision_points:
  - {name: p1, parent: link1, offset: [0.25, 0, 0], radius: -0.03}
