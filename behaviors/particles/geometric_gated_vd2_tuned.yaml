# yaml-language-server: $schema=../schemas/behavior.schema.json
# Tuned by `fabricctl tune` on 2026-12-16 18:45 UTC: study 'particles-geometric_gated_vd2-train' (runs/tune_study/particles/study.db), sampler tpe (seed 0), best of 24 complete trials (trial 21).
# Chosen on split 'train' of scenes/particles.yaml (8 problems) only; objective J = 1.054120: 8/8 succeeded.
# J = S + (1 - T/D + min(c/0.1 m, 1)) / (4n): success rate S, mean time to target T of the successes, scene duration D, their mean minimum clearance c.
# Hold-out splits (holdout) were never evaluated during the search.
name: geometric_gated_vd2_tuned
extends: geometric_gated_vd2.yaml
overrides:
  goal:
    k: 23.763782777588982
    alpha_psi: 5.996925615478263
execution:
  law: speed_control
  alpha_eta: 11.196403288356215
  alpha_beta: 12.365928632983664
  r: 1.0245060242632757
  B: 16.027392145084935
  k_boost: 4.165810117252817
