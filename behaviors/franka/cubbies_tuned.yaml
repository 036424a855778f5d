# yaml-language-server: $schema=../schemas/behavior.schema.json
# Tuned by `fabricctl tune` on 2026-12-16 18:42 UTC: study 'franka_cubbies-cubbies_untuned-train,perturbed,train_shelves' (runs/tune_study/franka/study.db), sampler tpe (seed 0), best of 20 complete trials (trial 19).
# Chosen on split 'train,perturbed,train_shelves' of scenes/franka_cubbies.yaml (90 problems) only; objective J = 0.980532: 88/90 succeeded.
# J = S + (1 - T/D + min(c/0.1 m, 1)) / (4n): success rate S, mean time to target T of the successes, scene duration D, their mean minimum clearance c.
# Hold-out splits (validation, test) were never evaluated during the search.
name: franka_cubbies_untuned_tuned
extends: cubbies_untuned.yaml
overrides:
  goal:
    k: 51.15155911972819
    m_high: 3.8765794390075876
  extraction:
    a2: 22.011215839258497
    a4: 0.32067494990415857
  target_cubby:
    k: 1.533755750747866
  waypoint:
    k: 37.42314937621174
execution:
  law: speed_control
  boost_max: 5.65560244725639
  brake_horizon: 0.004133754618624197
