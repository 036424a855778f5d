# yaml-language-server: $schema=../behaviors/schemas/scene.schema.json
# Franka Panda navigating cubbies (paper Sec. IX): a 2 × 3 shelf in front, a column of two on each side;
# every cubby a 0.3 m cube of box walls, its target on the centre line `target_depth` behind the opening.
# Ten cubbies, 90 ordered pairs.
name: franka_cubbies
description: Panda moves its tool from the target point of one cubby to that of another without contact.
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
splits:
  train:                              # tune on these only: front<->side, left<->right, top<->bottom moves
    description: the 6 tuning pairs
    pairs:
      - [front_top_left, right_low]
      - [right_high, front_bottom_left]
      - [left_low, right_high]
      - [front_bottom_right, left_high]
      - [left_high, front_bottom_middle]
      - [front_top_right, front_bottom_left]
  validation: {description: all 90 ordered pairs, pairs: all}
  test:                               # the robot base rotated 30° counter-clockwise
    description: all 90 ordered pairs, base rotated 30° CCW
    pairs: all
    base_offset: [0.0, 0.0, 0.5235987755982988]
  perturbed:                          # the robot relocated: (-0.1, ±0.1, ±π/6) and (-0.1, ±0.1, 0)
    description: the training pairs under 6 base offsets
    pairs: train
    base_offsets: {dx: [-0.1], dy: [-0.1, 0.1], dtheta: [-0.5235987755982988, 0.0, 0.5235987755982988]}
  # The training pairs on drawn shelves (for tuning: a seed of its own, milder ranges than `stress`).
  train_shelves:
    description: the 6 training pairs on 8 shelves drawn around this one
    family: {seed: 3, variants: 8, pairs: train, size: [0.27, 0.33], distance: [-0.03, 0.03], height: [-0.05, 0.05],
             dx: [-0.05, 0.05], dy: [-0.05, 0.05], dtheta: [-0.2, 0.2]}
  # A stress family (never tuned on): 100 shelves drawn around this one — cubby size, shelf distance and height,
  # side columns dropped, base pose — with tight starts (the first contact-free IK start, whatever its clearance),
  # 5 cubby pairs on each.
  stress:
    description: 500 pairs on 100 drawn shelves (size, distance, height, side columns, base pose), tight starts
    family: {seed: 12, variants: 100, pairs: 5, size: [0.24, 0.34], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             optional_sets: [left, right], keep_probability: 0.7, dx: [-0.15, 0.15], dy: [-0.15, 0.15],
             dtheta: [-0.6, 0.6], start_clearance: 0.0}
  stress_sample:                      # the first 3 variants of `stress` (the same seed and ranges), 2 pairs each
    description: a small sample of the stress family, for CI
    family: {seed: 12, variants: 3, pairs: 2, size: [0.24, 0.34], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             optional_sets: [left, right], keep_probability: 0.7, dx: [-0.15, 0.15], dy: [-0.15, 0.15],
             dtheta: [-0.6, 0.6], start_clearance: 0.0}
  # The robustness family (issue 21; never tuned on): every ordered pair on 16 drawn shelves — the front shelf
  # 2 × 3, 3 × 3 or 2 × 4 with posts half the time, cubbies 0.24–0.30 m, shelves moved, side columns dropped, the
  # base moved — and every start drawn across the barriers' margins: the smallest sphere–wall clearance uniform in
  # −0.5 … 2.5 cm (the walls' 1.5 cm margin −2 cm … +1 cm; the real geometry clear), and in 30 % of the starts one
  # joint 5–40 mrad from its limit (the limits' margin is 20 mrad).
  robust:
    description: every pair on 16 drawn shelves (2x3, 3x3, 2x4, posts), starts across the barriers' margins
    family: {seed: 21, variants: 16, pairs: all, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  # The tuning part of the robustness family: its ranges with a seed of its own (121), 8 shelves, every pair —
  # the split the cubby layer's constants since issue 21's wrist-alignment term were chosen on (`robust` never).
  robust_tune:
    description: every pair on 8 drawn shelves like `robust`'s (its ranges, another seed), for tuning
    family: {seed: 121, variants: 8, pairs: all, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  # Hold-out families of other worlds (issue 27; never tuned on, never looked at while choosing a constant): each
  # draws robust's worlds with a seed of its own and one range apart from `robust_tune`'s, so `fabricctl tune
  # --split robust_tune… --holdout held_3x4,held_far` accepts them (tune.check_holdouts).
  held_3x4:
    description: pairs on 4 drawn 3 x 4 shelves (a layout no tuning family draws), starts across the margins
    family: {seed: 2701, variants: 4, pairs: 25, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[3, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  held_far:
    description: pairs on 4 drawn shelves 3.5-7 cm farther than any tuning shelf, starts across the margins
    family: {seed: 2702, variants: 4, pairs: 25, size: [0.24, 0.3], distance: [0.035, 0.07], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  # The turned-base tuning families (issue 21; tuned on): robust's worlds with the base turned 0.4–0.6 rad one way
  # or the other — the tuning shelves above happen to draw |dθ| ≤ 0.38 only, and the held-out failures cluster at
  # large turns. Seeds of their own (2104, 2105, 2106), 3 shelves each, every pair; the third also with the base
  # 10–15 cm nearer the shelf (dx > 0), where the bottom cubbies are closest to the base.
  robust_turned_neg:
    description: every pair on 3 drawn shelves with the base turned -0.6 to -0.4 rad, for tuning
    family: {seed: 2104, variants: 3, pairs: all, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, -0.4], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  robust_turned_pos:
    description: every pair on 3 drawn shelves with the base turned 0.4 to 0.6 rad, for tuning
    family: {seed: 2105, variants: 3, pairs: all, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [0.4, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  robust_near_turned:
    description: every pair on 3 drawn shelves with the base 10-15 cm nearer and turned -0.6 to -0.45 rad, for tuning
    family: {seed: 2106, variants: 3, pairs: all, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [0.1, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, -0.45], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  # The tuning sample of `robust_tune` for studies (its seed and ranges, its 8 shelves, 20 pairs on each).
  robust_tune_sample:
    description: 20 pairs on each of the 8 shelves of robust_tune, for tuning studies
    family: {seed: 121, variants: 8, pairs: 20, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  robust_sample:                      # the first 2 shelves of `robust`, 4 random pairs each, for CI
    description: a small sample of the robustness family, for CI
    family: {seed: 21, variants: 2, pairs: 4, size: [0.24, 0.3], distance: [-0.05, 0.03], height: [-0.1, 0.05],
             layouts: [[2, 3], [3, 3], [2, 4]], posts_probability: 0.5, optional_sets: [left, right],
             keep_probability: 0.8, dx: [-0.15, 0.15], dy: [-0.15, 0.15], dtheta: [-0.6, 0.6], start_clearance: 0.0,
             start_band: [-0.005, 0.025], joint_gap: [0.005, 0.04], joint_probability: 0.3}
  # The reactive-world family (issue 25; never tuned on): the validation pairs on the scene's own shelf, each
  # with a box, sphere or cylinder crossing the tool's way or aimed at the arm at 0.1–0.5 m/s (85 %), and/or
  # the goal moved 5–30 cm mid-run (kept inside its cubby). Each problem states whether an evasion exists by
  # construction (`evadable`: waiting at the start is safe and the obstacle leaves; experiments/dynamic.py).
  dynamic:
    description: 360 reactive-world problems (moving obstacles, moving goals) on the validation pairs
    family: {seed: 25, variants: 4, pairs: validation, dynamic: {}}
  dynamic_train:                      # the reactive-world family on the train pairs: where its constants are tuned
    description: 60 reactive-world problems on the train pairs (10 draws), the tuning split of the moving barrier
    family: {seed: 26, variants: 10, pairs: train, dynamic: {}}
  # The chase family (issue 25; tuned on): the train pairs, each with a fast obstacle (0.35–0.5 m/s, near and above the
  # tool's desired 0.5 m/s) crossing the tool's way, no goal moves — where an obstacle that comes along the tool's
  # path can be outrun only faster than the tool's desired speed.
  dynamic_chase:
    description: 180 fast crossings of the tool's way on the train pairs (30 draws), for tuning
    family: {seed: 251, variants: 30, pairs: train, dynamic: {speed: [0.35, 0.5], aim_arm: 0.0,
                                                              obstacle_probability: 1.0, goal_probability: 0.0}}
  dynamic_sample:                     # 2 problems of each of 3 dynamic draws, for CI
    description: a small sample of the reactive-world family, for CI
    family: {seed: 25, variants: 1, pairs: train, dynamic: {}}
