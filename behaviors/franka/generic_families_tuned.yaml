# yaml-language-server: $schema=../schemas/behavior.schema.json
# Tuned by `fabricctl tune` on 2026-12-18 07:17 UTC: study 'mb_train-generic-tune' (runs/tune_study/families-generic/study.db), sampler tpe (seed 0), best of 20 complete trials (trial 18).
# Chosen on split 'tune' of runs/tune_study/mb_train.yaml (benchmarks/tune_study.py: ../shared/data/robometrics/mb_train.yaml imported with --set all, split into tune and holdout by benchmarks/public_worlds.py; 14 problems) only; objective J = 0.799399: 11/14 succeeded.
# J = S + (1 - T/D + min(c/0.1 m, 1)) / (4n): success rate S, mean time to target T of the successes, scene duration D, their mean minimum clearance c.
# Hold-out splits (holdout) were never evaluated during the search.
name: franka_generic_tuned
extends: generic.yaml
overrides:
  goal:
    k: 33.96436881226635
    m_high: 8.525193134322842
  orientation:
    k: 6.882738929777128
    m_high: 0.9507997870095506
  approach:
    k: 26.71796198776207
    distance: 0.06128328375787286
    r: 0.06935217021284563
execution:
  law: speed_control
  boost_max: 5.208602049558129
