# yaml-language-server: $schema=../schemas/behavior.schema.json
# Tuned by `fabricctl tune` on 2026-12-16 17:49 UTC: study 'franka_cubbies-cubbies_untuned-train,perturbed' (runs/tune_study/franka/study.db), sampler tpe (seed 0), best of 20 complete trials (trial 13).
# Chosen on split 'train,perturbed' of scenes/franka_cubbies.yaml (42 problems) only; objective J = 1.005999: 42/42 succeeded.
# J = S + (1 - T/D + min(c/0.1 m, 1)) / (4n): success rate S, mean time to target T of the successes, scene duration D, their mean minimum clearance c.
# Hold-out splits (validation, test) were never evaluated during the search.
name: franka_cubbies_untuned_tuned
extends: cubbies_untuned.yaml
overrides:
  goal:
    k: 58.90554351648041
    m_high: 6.306465988661569
  extraction:
    a2: 10.962200491644868
    a4: 0.5673642010170415
  target_cubby:
    k: 11.853940441744397
  waypoint:
    k: 33.225097178714826
execution:
  law: speed_control
  boost_max: 5.808025209806207
  brake_horizon: 0.19361224777748717
