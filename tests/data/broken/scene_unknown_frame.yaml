# Broken on purpose: its default behaviour names a frame the arm does not have.
name: unknown_frame_scene
system:
  type: robot
  robot: ../../../behaviors/robots/planar_arm.yaml
obstacles:
  - {type: circle, center: [0.75, -0.1, 0.0], radius: 0.1}
duration: 5.0
behavior: unknown_frame.yaml
problems:
  - {id: p0, start: [1.57, -1.57, -1.57], target: [0.6, -0.1, 0.0]}
