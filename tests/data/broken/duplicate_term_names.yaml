# Broken on purpose: two terms named `circle`.
name: duplicate_term_names
layers:
  - name: obstacle
    terms:
      - {name: circle, type: circle_repulsion}
  - name: more
    terms:
      - {name: circle, type: circle_repulsion, params: {k_b: 5}}
execution: {law: damping, beta: 4.0}
