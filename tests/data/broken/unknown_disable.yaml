# Broken on purpose: disables a term that does not exist.
name: unknown_disable
layers:
  - name: obstacle
    terms:
      - {name: circle, type: circle_repulsion}
objective: {name: goal, type: attraction}
execution: {law: damping, beta: 4.0}
disable: [circel]
