# Broken on purpose: a negative damping coefficient.
name: negative_damping
objective: {name: goal, type: attraction}
execution: {law: damping, beta: -4.0}
