# yaml-language-server: $schema=../schemas/behavior.schema.json
# Tuned by `fabricctl tune` on 2026-12-16 18:11 UTC: study 'franka_cubbies-cubbies_untuned-train,perturbed' (runs/tune_study/franka/study.db), sampler tpe (seed 0), best of 20 complete trials (trial 13).
# Chosen on split 'train,perturbed' of scenes/franka_cubbies.yaml (42 problems) only; objective J = 1.005962: 42/42 succeeded.
# J = S + (1 - T/D + min(c/0.1 m, 1)) / (4n): success rate S, mean time to target T of the successes, scene duration D, their mean minimum clearance c.
# Hold-out splits (validation, test) were never evaluated during the search.
name: franka_cubbies_untuned_tuned
extends: cubbies_untuned.yaml
overrides:
  goal:
    k: 58.932045137741106
    m_high: 4.026106009738397
  extraction:
    a2: 11.604880598211999
    a4: 0.6279572464968348
  target_cubby:
    k: 21.28565783620401
  waypoint:
    k: 31.947273581407817
execution:
  law: speed_control
  boost_max: 3.2952227766613715
  brake_horizon: 0.0845113323896517
