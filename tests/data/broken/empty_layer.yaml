# Broken on purpose: an inline layer without terms.
name: empty_layer
layers:
  - name: obstacle
    terms: []
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
