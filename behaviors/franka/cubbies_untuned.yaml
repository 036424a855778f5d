# yaml-language-server: $schema=../schemas/behavior.schema.json
# The cubby behaviour deliberately detuned, the starting point of `fabricctl tune` (README § Tuning a behaviour):
# the constants before the Table I retune (c12da35: goal k 10, target-cubby k 2, way-point k 5, boost cap 2, no
# braking horizon) and before the first hand-tuning round (635deb2: goal m_high 2, extraction a2 3, a4 0).
name: franka_cubbies_untuned
extends: cubbies.yaml
overrides:
  goal: {k: 10.0, m_high: 2.0}
  extraction: {a2: 3.0, a4: 0.0}
  target_cubby: {k: 2.0}
  waypoint: {k: 5.0}
execution:
  law: speed_control
  boost_max: 2.0
  brake_horizon: 0.0
# What `fabricctl tune` searches: wide ranges around the constants these terms are built from, chosen a priori.
tune:
  params:
    overrides.goal.k: {low: 3.0, high: 60.0, log: true}
    overrides.goal.m_high: {low: 1.0, high: 10.0, log: true}
    overrides.extraction.a2: {low: 1.0, high: 30.0, log: true}
    overrides.extraction.a4: {low: 0.0, high: 1.0}
    overrides.target_cubby.k: {low: 1.0, high: 40.0, log: true}
    overrides.waypoint.k: {low: 1.0, high: 40.0, log: true}
    execution.boost_max: {low: 1.0, high: 10.0, log: true}
    execution.brake_horizon: {low: 0.0, high: 0.3}
