# yaml-language-server: $schema=../behaviors/schemas/scene.schema.json
# Bringing your own world (README): a shelf from a mesh file (scenes/meshes/shelf.obj, six boards, each a closed
# part) in front of the Panda, and pose goals for the hand in both compartments, run with the generic behaviour.
name: shelf_mesh
description: Panda reaches into a two-compartment shelf given as an OBJ mesh, hand pointing into the shelf.
system:
  type: robot
  robot: ../behaviors/robots/panda.yaml
  base_pose: [0.0, 0.0, 0.0]
obstacles:
  - {type: mesh, name: shelf, file: meshes/shelf.obj, center: [0.5, 0.0, 0.25], rpy: [0.0, 0.0, 0.0]}
duration: 15.0
integrator: {method: rk43, dt: 0.005}
tracking: {dt: 0.001, kp: 400.0, kd: 40.0}
success: {tolerance: 0.01, rest_speed: 0.1, stop_at_rest: true, max_speed: 20.0, orientation_tolerance_deg: 15.0}
behavior: ../behaviors/franka/generic.yaml
problems:   # panda_hand's z axis along +x (into the shelf): q = (cos 45°, 0, sin 45°, 0)
  - id: lower
    start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    target: {frame: panda_hand, position: [0.52, 0.1, 0.42], orientation: [0.7071068, 0.0, 0.7071068, 0.0]}
  - id: upper
    start: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    target: {frame: panda_hand, position: [0.52, -0.1, 0.74], orientation: [0.7071068, 0.0, 0.7071068, 0.0]}
