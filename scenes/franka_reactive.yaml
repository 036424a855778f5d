# yaml-language-server: $schema=../behaviors/schemas/scene.schema.json
# A reactive world (issue 25): the cubby scene with a box crossing the tool's way at 0.25 m/s while the goal moves
# 8.5 cm inside its cubby (problem v000:front_top_middle->front_bottom_left of the `dynamic` family).
#   fabricctl run scenes/franka_reactive.yaml --video --out runs/reactive
name: franka_reactive
description: Panda goes from one cubby to another while a box crosses its way and the goal moves.
system:
  type: robot
  robot: ../behaviors/robots/panda.yaml
  base_pose: [0.0, 0.0, 0.0]          # x, y, yaw of the robot base in the world
cubbies:
  size: 0.3
  wall: 0.02
  target_depth: 0.1                   # targets on the centre line, 0.1 m behind the opening
  sets:
    - {name: front, rows: 2, cols: 3, opening: [0.5, 0.0, 0.62], yaw: 3.141592653589793, row_names: [top, bottom]}
    - {name: left, rows: 2, cols: 1, opening: [0.05, 0.42, 0.62], yaw: -1.5707963267948966, row_names: [high, low]}
    - {name: right, rows: 2, cols: 1, opening: [0.05, -0.42, 0.62], yaw: 1.5707963267948966, row_names: [high, low]}
  # Table I: the same task (from the robot's ready pose) at five speeds, towards seven cubbies
  consistency_targets: [front_top_left, front_top_middle, front_top_right, front_bottom_left, front_bottom_right,
                        left_high, right_high]
  default:
    - [front_top_left, right_low]
duration: 15.0                      # time limit of a problem (s)
integrator: {method: rk43, dt: 0.005}  # RK4 with error control, steps ≤ 5 ms (shorter where the y⁻⁸ walls are stiff)
tracking: {dt: 0.001, kp: 400.0, kd: 40.0}
success: {tolerance: 0.02, rest_speed: 0.1, stop_at_rest: true, max_speed: 20.0}
behavior: ../behaviors/franka/cubbies.yaml
# Problem sets for `fabricctl sweep --split NAME` (paper Sec. IX-C). Base offsets (dx, dy, dtheta) add to
# system.base_pose; a problem's id is `from->to`, or `from->to@dx=…,dy=…,dth=…` under an offset.
obstacles:
  - {type: box, name: crossing, center: [0.355, 0.3553, 0.7473], size: [0.0847, 0.0847, 0.0847],
     orientation: [-0.0129, 0.8137, 0.4972, -0.3008], motion: {velocity: [-0.0051, -0.1281, -0.2105]}}
problems:
  - id: crossing
    start: [0.0, -0.2631, 0.0, -1.9884, -0.0, 3.2961, 0.78]   # the start of front_top_middle
    target: [0.6, 0.3, 0.47]                                   # front_bottom_left's target
    goal_cubby: front_bottom_left
    goal_changes: [{at: 0.689, position: [0.59, 0.36, 0.41], over: 0.312}]
    evadable: true
