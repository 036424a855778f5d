# Broken on purpose: the URDF does not exist.
name: arm
urdf: no_such_arm.urdf
tcp: {parent: ee}
default_configuration: [0.0, 0.0, 0.0]
