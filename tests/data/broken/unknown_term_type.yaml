# Broken on purpose: a misspelt term type.
name: unknown_term_type
objective:
  name: goal
  type: atraction
execution: {law: damping, beta: 4.0}
