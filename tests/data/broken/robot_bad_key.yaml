# yaml-language-server: $schema=../../../behaviors/schemas/robot.schema.json
# Broken on purpose: `tcp_frame` is not a robot file key (`tcp`).
name: arm
urdf: package://fabricctl/robots/data/planar_arm.urdf
tcp_frame: {parent: ee}
default_configuration: [0.0, 0.0, 0.0]
