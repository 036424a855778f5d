# Broken on purpose: an override with an out-of-range value.
name: bad_override_param
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
overrides:
  goal: {k: -12}
