# Broken on purpose: a word where a number is expected, and a number where a list is expected.
name: wrong_type
layers: 3
objective:
  name: goal
  type: attraction
  params: {k: ten}
execution: {law: damping, beta: 4.0}
