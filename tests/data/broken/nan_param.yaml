# Broken on purpose: NaN as a gain.
name: nan_param
objective:
  name: goal
  type: attraction
  params: {k: .nan}
execution: {law: damping, beta: 4.0}
