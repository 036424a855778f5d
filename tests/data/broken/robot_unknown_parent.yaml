# Broken on purpose: collision point on a link the URDF does not have.
name: arm
urdf: package://fabricctl/robots/data/planar_arm.urdf
tcp: {parent: ee}
default_configuration: [0.0, 0.0, 0.0]
collision_points:
  - {name: p1, parent: link1, offset: [0.25, 0, 0], radius: 0.03}
  - {name: p2, parent: lnk2, offset: [0.2, 0, 0], radius: 0.03}
