# Broken on purpose: `parms` instead of `params`.
name: unknown_term_key
layers:
  - name: obstacle
    terms:
      - name: circle
        type: circle_repulsion
        parms: {k_b: 20}
execution: {law: damping, beta: 4.0}
