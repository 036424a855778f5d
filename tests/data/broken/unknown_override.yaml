# Broken on purpose: overrides a term that does not exist.
name: unknown_override
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
overrides:
  gaol: {k: 12}
