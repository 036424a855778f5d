# Broken on purpose: a parameter the term type does not have.
name: unknown_param
layers:
  - name: obstacle
    terms:
      - name: circle
        type: circle_repulsion
        params: {k_bb: 20.0, alpha_b: 0.5}
execution: {law: damping, beta: 4.0}
