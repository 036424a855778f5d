# Broken on purpose: locks a joint the URDF does not have, and gives 2 values for 3 joints.
name: arm
urdf: package://fabricctl/robots/data/planar_arm.urdf
locked_joints: {joint4: 0.0}
tcp: {parent: ee}
default_configuration: [0.0, 0.0]
